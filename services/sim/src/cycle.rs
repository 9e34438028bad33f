//! The decisions of `vtm-sim`'s loop, without its I/O: which link the robot answers on, the
//! fixed physics step and its catch-up, the ground-truth message, when to log. The binary
//! reads the ports, hands the bytes here and writes back what a cycle returns.

use vtm_shared::payloads::GroundTruthPose;

use crate::{ArcosServer, Tcm2Emulator};

/// Never more than this much physics catch-up after a stall, ns of launch time.
pub const MAX_CATCH_UP_NS: u64 = 1_000_000_000;
/// Period of the status log line, ns of launch time.
pub const STATUS_EVERY_NS: u64 = 10_000_000_000;

/// The ARCOS link a client last spoke on; SIPs go there.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
pub enum Active {
    Pty,
    Tcp,
}

/// What the end of one cycle asks the binary to do.
#[derive(Debug, Clone, PartialEq)]
pub struct CycleOut {
    /// SIP bytes for the active link (may be empty).
    pub sip: Vec<u8>,
    /// Where the SIP goes.
    pub sip_to: Active,
    /// Compass output for the TCM2 port (may be empty).
    pub compass: Vec<u8>,
    /// The true pose, published when the robot was stepped.
    pub ground_truth: Option<GroundTruthPose>,
    /// The loop fell this far behind (ms) and skipped ahead.
    pub skipped_ms: Option<u64>,
    /// Time for the status log line.
    pub log_status: bool,
}

/// The simulator's state between cycles: the ARCOS server (with the robot), the compass
/// emulator, the physics clock and the active link.
pub struct Simulation {
    pub server: ArcosServer,
    pub emu: Tcm2Emulator,
    dt_ns: u64,
    next_step_ns: u64,
    active: Active,
    gt_seq: u64,
    last_log_ns: u64,
    /// True yaw at the start of the cycle (what the compass is asked about).
    yaw: f64,
    now_ns: u64,
}

impl Simulation {
    /// A simulation stepping every `dt_ns` from `now_ns` on.
    pub fn new(server: ArcosServer, emu: Tcm2Emulator, dt_ns: u64, now_ns: u64) -> Self {
        let yaw = server.robot().true_pose().yaw_rad;
        Simulation {
            server,
            emu,
            dt_ns,
            next_step_ns: now_ns,
            active: Active::Pty,
            gt_seq: 0,
            last_log_ns: now_ns,
            yaw,
            now_ns,
        }
    }

    /// How long the loop may wait for input, ns of launch time: until the next step.
    pub fn wait_ns(&self, now_ns: u64) -> u64 {
        self.next_step_ns.saturating_sub(now_ns)
    }

    /// The link SIPs currently go to.
    pub fn active(&self) -> Active {
        self.active
    }

    /// Starts a cycle at `now_ns` (after the wait, before any input is handled).
    pub fn begin(&mut self, now_ns: u64) {
        self.now_ns = now_ns;
        self.yaw = self.server.robot().true_pose().yaw_rad;
    }

    /// ARCOS bytes from a client on link `from`; returns the reply for that link.
    pub fn arcos_bytes(&mut self, from: Active, bytes: &[u8]) -> Vec<u8> {
        self.active = from;
        self.server.handle_bytes(bytes, self.now_ns)
    }

    /// TCM2 command bytes; returns the reply.
    pub fn tcm2_bytes(&mut self, bytes: &[u8]) -> Vec<u8> {
        self.emu.handle_bytes(bytes, self.now_ns, self.yaw)
    }

    /// A TCP client connected (replacing any other): the ARCOS session starts over.
    pub fn tcp_connected(&mut self) {
        self.server.link_reset();
    }

    /// The TCP client went away: the session starts over and SIPs go back to the pty.
    pub fn tcp_disconnected(&mut self) {
        self.server.link_reset();
        if self.active == Active::Tcp {
            self.active = Active::Pty;
        }
    }

    /// Ends the cycle: physics on the fixed step (never more than 1 s of catch-up), then the
    /// SIP and the compass output that are due.
    pub fn end(&mut self) -> CycleOut {
        let now = self.now_ns;
        let mut skipped_ms = None;
        if now.saturating_sub(self.next_step_ns) > MAX_CATCH_UP_NS {
            skipped_ms = Some((now - self.next_step_ns) / 1_000_000);
            self.next_step_ns = now;
        }
        let mut stepped = false;
        while self.next_step_ns <= now {
            self.server.robot_mut().step(self.dt_ns as f64 * 1e-9);
            self.next_step_ns += self.dt_ns;
            stepped = true;
        }
        let ground_truth = stepped.then(|| {
            self.gt_seq += 1;
            ground_truth(&self.server, self.gt_seq, now)
        });
        let yaw = self.server.robot().true_pose().yaw_rad;
        self.server
            .set_compass_deg(self.emu.expected_heading_deg(yaw));
        let sip = self.server.poll(now);
        let compass = self.emu.poll(now, yaw);
        let log_status = now.saturating_sub(self.last_log_ns) >= STATUS_EVERY_NS;
        if log_status {
            self.last_log_ns = now;
        }
        CycleOut {
            sip,
            sip_to: self.active,
            compass,
            ground_truth,
            skipped_ms,
            log_status,
        }
    }
}

/// The `sim/ground_truth` message for the server's robot now.
pub fn ground_truth(server: &ArcosServer, seq: u64, now_ns: u64) -> GroundTruthPose {
    let pose = server.robot().true_pose();
    let (v, w) = server.robot().velocity();
    GroundTruthPose {
        seq,
        time_ns: now_ns,
        east_m: pose.east_m,
        north_m: pose.north_m,
        yaw_rad: pose.yaw_rad,
        forward_mps: v,
        turn_rate_radps: w,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{OdometryErrorModel, RobotLimits, SimRobot, Tcm2Config};
    use vtm_world::geometry::Pose2;

    const DT: u64 = 10_000_000;

    fn sim(now: u64) -> Simulation {
        let robot = SimRobot::new(
            Pose2::default(),
            RobotLimits::default(),
            OdometryErrorModel::exact(),
            1,
        );
        let server = ArcosServer::new(robot, ArcosServer::default_identity());
        Simulation::new(server, Tcm2Emulator::new(Tcm2Config::default()), DT, now)
    }

    #[test]
    fn steps_on_the_fixed_period_and_publishes_only_when_stepped() {
        let mut s = sim(0);
        s.begin(0);
        let out = s.end();
        assert_eq!(out.ground_truth.map(|g| g.seq), Some(1), "due at start");
        assert_eq!(s.wait_ns(0), DT);
        s.begin(DT / 2);
        assert!(s.end().ground_truth.is_none(), "half a step: none due");
        s.begin(3 * DT);
        let g = s.end().ground_truth.expect("steps were due");
        assert_eq!((g.seq, g.time_ns), (2, 3 * DT));
        assert_eq!(s.wait_ns(3 * DT), DT);
    }

    #[test]
    fn a_stall_of_more_than_a_second_is_skipped_not_replayed() {
        let mut s = sim(0);
        s.begin(0);
        s.end();
        s.begin(5_000_000_000);
        let out = s.end();
        assert_eq!(out.skipped_ms, Some(4_990));
        assert_eq!(s.wait_ns(5_000_000_000), DT);
        s.begin(5_000_000_000 + DT / 2);
        assert_eq!(s.end().skipped_ms, None);
    }

    #[test]
    fn sips_follow_the_link_last_spoken_on_and_fall_back_to_the_pty() {
        let mut s = sim(0);
        assert_eq!(s.active(), Active::Pty);
        s.begin(0);
        s.arcos_bytes(Active::Tcp, &[]);
        assert_eq!(s.end().sip_to, Active::Tcp);
        s.tcp_disconnected();
        assert_eq!(s.active(), Active::Pty);
        s.arcos_bytes(Active::Tcp, &[]);
        s.tcp_connected();
        assert_eq!(
            s.active(),
            Active::Tcp,
            "a new client alone does not move the SIPs"
        );
    }

    #[test]
    fn the_status_line_is_due_every_ten_seconds() {
        let mut s = sim(0);
        s.begin(STATUS_EVERY_NS - 1);
        assert!(!s.end().log_status);
        s.begin(STATUS_EVERY_NS);
        assert!(s.end().log_status);
        s.begin(STATUS_EVERY_NS + 1);
        assert!(!s.end().log_status);
    }
}
