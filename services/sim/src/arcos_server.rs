//! The ARCOS server side (sans-io): bytes from the client in, echoes and SIPs out, driving a
//! [`SimRobot`].

use crate::robot::SimRobot;
use std::f64::consts::TAU;
use vtm_proto::arcos::{
    self, decode_command, ArcosDecoder, ArcosEvent, Command, ConfigPacket, DecoderStats,
    RobotIdentity, Sip, SipTail, Tcm2Packet,
};

/// SIP period, ns (ARCOS default SIPCycle 100 ms).
pub const SIP_PERIOD_NS: u64 = 100_000_000;
/// Watchdog: the robot stops after this long without a packet.
pub const WATCHDOG_NS: u64 = 2_000_000_000;

/// Connection state of the server.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ServerState {
    /// Waiting for SYNC0 (or a stray SYNC2, which AMRISim and the firmware answer).
    Idle,
    /// SYNC0 echoed, waiting for SYNC1.
    GotSync0,
    /// SYNC1 echoed, waiting for SYNC2.
    GotSync1,
    /// SYNC2 echoed, waiting for OPEN.
    Synced,
    /// Servers open: SIPs flow.
    Open,
}

/// Counters the server keeps.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct ServerStats {
    pub decoder: DecoderStats,
    pub commands: u64,
    pub bad_commands: u64,
    pub sips: u64,
    pub watchdog_stops: u64,
    pub sessions_opened: u64,
    pub config_packets: u64,
    /// SYNC2 answered out of sequence (outside a session).
    pub stray_sync2: u64,
}

/// Sans-io ARCOS server.
#[derive(Debug)]
pub struct ArcosServer {
    robot: SimRobot,
    identity: RobotIdentity,
    dec: ArcosDecoder,
    state: ServerState,
    next_sip_ns: Option<u64>,
    last_packet_ns: u64,
    watchdog_tripped: bool,
    sonar_on: bool,
    tcm2_in_sip: bool,
    /// TCM2 packets (0xC0) to send: continuous, or one pending.
    tcm2_continuous: bool,
    tcm2_one: bool,
    compass_deg: f64,
    stats: ServerStats,
    battery_dv: u8,
    last_command: Option<Command>,
}

impl ArcosServer {
    /// A server for `robot` answering SYNC2 with `identity`.
    pub fn new(robot: SimRobot, identity: RobotIdentity) -> Self {
        ArcosServer {
            robot,
            identity,
            dec: ArcosDecoder::new(),
            state: ServerState::Idle,
            next_sip_ns: None,
            last_packet_ns: 0,
            watchdog_tripped: false,
            sonar_on: true,
            tcm2_in_sip: false,
            tcm2_continuous: false,
            tcm2_one: false,
            compass_deg: 0.0,
            stats: ServerStats::default(),
            battery_dv: 130,
            last_command: None,
        }
    }

    /// The identity `vtm-sim` reports: ("vtm-sim", "Pioneer", "p3at-sh").
    pub fn default_identity() -> RobotIdentity {
        RobotIdentity {
            name: "vtm-sim".into(),
            class: "Pioneer".into(),
            subclass: "p3at-sh".into(),
        }
    }

    pub fn robot(&self) -> &SimRobot {
        &self.robot
    }
    pub fn robot_mut(&mut self) -> &mut SimRobot {
        &mut self.robot
    }
    pub fn state(&self) -> ServerState {
        self.state
    }
    pub fn stats(&self) -> ServerStats {
        let mut s = self.stats;
        s.decoder = self.dec.stats();
        s
    }
    /// The last command decoded (for logs and tests).
    pub fn last_command(&self) -> Option<&Command> {
        self.last_command.as_ref()
    }
    /// Compass value reported in the SIP COMPASS byte (degrees) when TCM2 mode 1 is on.
    pub fn set_compass_deg(&mut self, deg: f64) {
        self.compass_deg = deg;
    }

    /// The link went away (TCP peer closed, a new peer connected): forget partial input and
    /// the sync progress. An open session stays open, as a real robot whose cable was pulled:
    /// it keeps sending SIPs until CLOSE or the watchdog.
    pub fn link_reset(&mut self) {
        self.dec.reset();
        if self.state != ServerState::Open {
            self.state = ServerState::Idle;
        }
    }

    fn close(&mut self) {
        self.state = ServerState::Idle;
        self.next_sip_ns = None;
        self.robot.stop();
        self.robot.enable_motors(false);
        self.sonar_on = true;
        self.tcm2_in_sip = false;
        self.tcm2_continuous = false;
        self.tcm2_one = false;
    }

    /// Feeds bytes received at `now_ns`; returns bytes to send back (sync echoes).
    pub fn handle_bytes(&mut self, bytes: &[u8], now_ns: u64) -> Vec<u8> {
        let mut out = Vec::new();
        let mut packets = Vec::new();
        for ev in self.dec.consume(bytes) {
            if let ArcosEvent::Packet(p) = ev {
                packets.push(p);
            }
        }
        for p in packets {
            self.last_packet_ns = now_ns;
            if self.watchdog_tripped {
                self.watchdog_tripped = false;
            }
            let cmd = match decode_command(p.payload()) {
                Ok(c) => c,
                Err(_) => {
                    self.stats.bad_commands += 1;
                    continue;
                }
            };
            self.stats.commands += 1;
            self.handle_command(cmd, now_ns, &mut out);
        }
        out
    }

    fn echo(&self, idx: u8, out: &mut Vec<u8>) {
        if idx == 2 {
            let _ = arcos::frame(&self.identity.sync2_payload(), out);
        } else {
            let _ = arcos::frame(&[idx], out);
        }
    }

    fn handle_command(&mut self, cmd: Command, now_ns: u64, out: &mut Vec<u8>) {
        use ServerState::*;
        self.last_command = Some(cmd.clone());
        if self.state != Open {
            // Before OPEN only the sync sequence and OPEN mean anything. `FA FB 03 02 00 02`
            // is both SYNC2 and a bare CLOSE: outside a session it is SYNC2, answered with the
            // identity even out of sequence (as AMRISim does), which starts a session.
            match (self.state, cmd.sync_index()) {
                (Synced, Some(1)) => {
                    // OPEN: SIPs start; motors on, odometry at zero (as AMRISim).
                    self.state = Open;
                    self.stats.sessions_opened += 1;
                    self.robot.reset_odometry();
                    self.robot.enable_motors(true);
                    self.sonar_on = true;
                    self.next_sip_ns = Some(now_ns);
                }
                // SYNC0 always starts the handshake again, also after a stray SYNC2 (a client
                // such as soar sends a bare CLOSE before syncing, as it does to a real robot;
                // AMRISim ignores SYNC0 there).
                (_, Some(0)) => {
                    self.echo(0, out);
                    self.state = GotSync0;
                }
                (GotSync0, Some(1)) => {
                    self.echo(1, out);
                    self.state = GotSync1;
                }
                (st, Some(2)) => {
                    if st != GotSync1 {
                        self.stats.stray_sync2 += 1;
                    }
                    self.echo(2, out);
                    self.state = Synced;
                }
                _ => self.state = Idle,
            }
            return;
        }
        let mm = |v: i16| f64::from(v) / 1000.0;
        if let Command::Config = cmd {
            self.stats.config_packets += 1;
            let _ = arcos::frame(&self.config_packet().payload(), out);
            return;
        }
        let r = &mut self.robot;
        match cmd {
            Command::Pulse | Command::Open | Command::Sync0 | Command::Sync1 => {}
            // Inside a session these bytes are CLOSE: the session ends (AMRISim then also
            // stops reading the socket; the firmware, and vtm-sim, wait for SYNC0 again).
            Command::Close | Command::Sync2 => self.close(),
            Command::Move(d) => r.move_by(mm(d)),
            Command::Head(h) => r.head_to(f64::from(h).to_radians()),
            Command::DHead(h) => r.head_by(f64::from(h).to_radians()),
            Command::Enable(on) => r.enable_motors(on),
            Command::SetA(a) => r.set_accel(mm(a)),
            Command::SetV(v) => r.set_max_vel(f64::from(v) / 1000.0),
            Command::SetO => r.reset_odometry(),
            Command::SetRv(w) => r.set_max_rot_vel(f64::from(w).to_radians()),
            Command::Vel(v) => r.set_vel(mm(v)),
            Command::RVel(w) => r.set_rot_vel(f64::from(w).to_radians()),
            Command::SetRa(a) => r.set_rot_accel(f64::from(a).to_radians()),
            Command::Vel2(left, right) => {
                r.set_wheels(f64::from(left) * 0.020, f64::from(right) * 0.020)
            }
            Command::Stop => r.stop(),
            Command::EStop => r.estop(),
            Command::Sonar(v) => self.sonar_on = v != 0,
            Command::Tcm2(m) => match m {
                0 => {
                    self.tcm2_in_sip = false;
                    self.tcm2_continuous = false;
                }
                1 => self.tcm2_in_sip = true,
                2 => self.tcm2_one = true,
                3 => self.tcm2_continuous = true,
                // Calibration and reset: accepted, nothing to simulate.
                _ => {}
            },
            // Accepted, not simulated: ROTATE, SAY, HOSTBAUD, ...
            _ => {}
        }
    }

    /// Called regularly with the injected clock: runs the watchdog and returns a SIP when one
    /// is due (every [`SIP_PERIOD_NS`] while open).
    pub fn poll(&mut self, now_ns: u64) -> Vec<u8> {
        let mut out = Vec::new();
        if self.state != ServerState::Open {
            return out;
        }
        if !self.watchdog_tripped && now_ns.saturating_sub(self.last_packet_ns) >= WATCHDOG_NS {
            self.watchdog_tripped = true;
            self.stats.watchdog_stops += 1;
            self.robot.stop();
        }
        if let Some(due) = self.next_sip_ns {
            if now_ns >= due {
                self.sip().encode(&mut out);
                self.stats.sips += 1;
                if self.tcm2_continuous || std::mem::take(&mut self.tcm2_one) {
                    let _ = arcos::frame(&self.tcm2_packet().payload(), &mut out);
                }
                // Keep the cadence; skip missed slots instead of bursting.
                let mut next = due + SIP_PERIOD_NS;
                if next <= now_ns {
                    next = now_ns + SIP_PERIOD_NS - (now_ns - due) % SIP_PERIOD_NS;
                }
                self.next_sip_ns = Some(next);
            }
        }
        out
    }

    /// Time the next SIP is due, if open.
    pub fn next_sip_due_ns(&self) -> Option<u64> {
        self.next_sip_ns
    }

    /// The 0xC0 compass packet for the current compass value (set with
    /// [`set_compass_deg`](Self::set_compass_deg)).
    pub fn tcm2_packet(&self) -> Tcm2Packet {
        let h = self.compass_deg.rem_euclid(360.0);
        Tcm2Packet {
            heading_x10: ((h * 10.0).round() as i16).rem_euclid(3600),
            pitch_x10: 0,
            roll_x10: 0,
            bx_x100: (2000.0 * h.to_radians().cos()).round() as i16,
            by_x100: (-2000.0 * h.to_radians().sin()).round() as i16,
            bz_x100: 4000,
            temp_x10: 215,
            error: 0,
            cal_h: 0,
            cal_v: 0,
            cal_m_x100: 0,
        }
    }

    /// The CONFIG packet (type 0x20) for the robot's current settings, in AMRISim's layout.
    pub fn config_packet(&self) -> ConfigPacket {
        let r = &self.robot;
        let lim = r.limits();
        let (v, w) = r.speed_caps();
        let (a, d, ra, rd) = r.ramps();
        let u = |x: f64| x.round().clamp(0.0, 65535.0) as u16;
        ConfigPacket {
            robot_type: self.identity.class.clone(),
            subtype: self.identity.subclass.clone(),
            serial: "VTMSIM".into(),
            four_mots: 0,
            rot_vel_top: u(lim.max_rot_vel_rad_s.to_degrees()),
            trans_vel_top: u(lim.max_vel_mps * 1000.0),
            rot_accel_top: u(lim.estop_rot_decel_rad_s2.to_degrees()),
            trans_accel_top: u(lim.estop_decel_mps2 * 1000.0),
            pwm_max: 400,
            name: self.identity.name.clone(),
            sip_cycle: (SIP_PERIOD_NS / 1_000_000) as u8,
            front_sonar: 1,
            rear_sonar: 1,
            watchdog: (WATCHDOG_NS / 1_000_000) as u16,
            rot_vel_max: u(w.to_degrees()),
            trans_vel_max: u(v * 1000.0),
            rot_accel: u(ra.to_degrees()),
            rot_decel: u(rd.to_degrees()),
            trans_accel: u(a * 1000.0),
            trans_decel: u(d * 1000.0),
            reset_baud: 2,
            firmware_version: "vtm-sim".into(),
            // What AMRISim sends after the firmware version (gyro, lateral-motion tops of
            // 9999, power settings); ARIA warns about a lateral top <= 0 without it.
            trailer: vec![
                0, 0, 0, 0, 0, 0, 0x0f, 0x27, 0x0f, 0x27, 0, 0, 0, 0, 0, 0, 0, 0,
            ],
            ..Default::default()
        }
    }

    /// The SIP for the current robot state (p3at-sh units: mm, DistConvFactor 1.0).
    pub fn sip(&self) -> Sip {
        let odo = self.robot.odometry_pose();
        let wrap15 = |m: f64| ((m * 1000.0).round() as i64).rem_euclid(0x8000) as u16;
        let th = ((odo.yaw_rad / TAU) * 4096.0).round() as i64;
        let th = ((th + 2048).rem_euclid(4096) - 2048) as i16;
        let (l, rgt) = self.robot.wheel_speeds();
        let (_, w) = self.robot.velocity();
        let mut flags = u16::from(self.robot.motors_enabled());
        if self.sonar_on {
            // Four sonar arrays present and on (AMRISim: 0x1E); no readings are sent.
            flags |= 0x1E;
        }
        let control = match self.robot.heading_setpoint() {
            Some(h) => {
                let c = ((h / TAU) * 4096.0).round() as i64;
                ((c + 2048).rem_euclid(4096) - 2048) as i16
            }
            None => th,
        };
        let compass = if self.tcm2_in_sip {
            (self.compass_deg.rem_euclid(360.0) / 2.0).round() as u8
        } else {
            0
        };
        Sip {
            moving: self.robot.is_moving(),
            x_raw: wrap15(odo.east_m),
            y_raw: wrap15(odo.north_m),
            th_raw: th,
            left_vel: (l * 1000.0).round().clamp(-32768.0, 32767.0) as i16,
            right_vel: (rgt * 1000.0).round().clamp(-32768.0, 32767.0) as i16,
            battery: self.battery_dv,
            stall_bumpers: 0,
            control,
            flags,
            compass,
            sonars: Vec::new(),
            tail: SipTail {
                grip_state: Some(0),
                anport: Some(0),
                analog: Some(0),
                digin: Some(0),
                digout: Some(0),
                // Tenths of a volt, like byte 10 (ARIA: getRealBatteryVoltage() = × 0.1).
                battery_x10: Some(u16::from(self.battery_dv)),
                charge_state: Some(0),
                rot_vel: Some((w.to_degrees() * 10.0).round().clamp(-32768.0, 32767.0) as i16),
                fault_flags: Some(0),
                ..Default::default()
            },
        }
    }
}
