//! The driver core (`ArcosClient`) wired to the simulator core (`vtm_sim::ArcosServer`) with a
//! simulated clock: fast and deterministic. The ground truth is the simulated robot's own
//! odometry and true pose.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::f64::consts::{FRAC_PI_2, PI};
use vtm_base::{ArcosClient, ClientConfig, ClientEvent, LinkPhase, OdometryState};
use vtm_sim::{ArcosServer, OdometryErrorModel, RobotLimits, ServerState, SimRobot};
use vtm_world::geometry::wrap_pi;
use vtm_world::Pose2;

const MS: u64 = 1_000_000;
const DT_NS: u64 = 10 * MS;

type Mangle = Box<dyn FnMut(&mut Vec<u8>)>;

struct Harness {
    server: ArcosServer,
    client: ArcosClient,
    now: u64,
    /// Link cut: bytes are dropped both ways.
    cut: bool,
    to_robot: Option<Mangle>,
    to_client: Option<Mangle>,
    events: Vec<(u64, ClientEvent)>,
    start_truth: Pose2,
}

impl Harness {
    fn new(err: OdometryErrorModel, cfg: ClientConfig) -> Self {
        let start = Pose2::new(3.0, -2.0, 0.4);
        let robot = SimRobot::new(start, RobotLimits::default(), err, 11);
        Harness {
            server: ArcosServer::new(robot, ArcosServer::default_identity()),
            client: ArcosClient::new(cfg),
            now: 1_000 * MS,
            cut: false,
            to_robot: None,
            to_client: None,
            events: Vec::new(),
            start_truth: start,
        }
    }

    fn deliver_to_client(&mut self, mut b: Vec<u8>) {
        if self.cut || b.is_empty() {
            return;
        }
        if let Some(m) = self.to_client.as_mut() {
            m(&mut b);
        }
        self.client.handle_bytes(&b, self.now);
    }

    fn step(&mut self) {
        self.now += DT_NS;
        self.server.robot_mut().step(DT_NS as f64 * 1e-9);
        let mut out = self.client.tick(self.now);
        if !self.cut && !out.is_empty() {
            if let Some(m) = self.to_robot.as_mut() {
                m(&mut out);
            }
            let echo = self.server.handle_bytes(&out, self.now);
            self.deliver_to_client(echo);
        }
        let sip = self.server.poll(self.now);
        self.deliver_to_client(sip);
        // Answers to what the client just queued (sync steps) go out on the next tick.
        while let Some(e) = self.client.poll_event() {
            if let ClientEvent::ReopenLink { .. } = &e {
                // The I/O layer's part: close and reopen the link (the server sees a new
                // peer), then tell the client.
                self.server.link_reset();
                self.client.link_up(self.now);
            }
            if let ClientEvent::Odometry(o) = &e {
                if o.session == 1 && o.seq == 1 {
                    // Odometry frame starts where the robot was at OPEN.
                    self.start_truth = self.server.robot().true_pose();
                }
            }
            self.events.push((self.now, e));
        }
    }

    fn run_for(&mut self, ns: u64) {
        let end = self.now + ns;
        while self.now < end {
            self.step();
        }
    }

    /// Steps until `cond` holds, at most `limit_ns`; returns the time it took.
    fn run_until(&mut self, limit_ns: u64, mut cond: impl FnMut(&Harness) -> bool) -> Option<u64> {
        let t0 = self.now;
        while self.now - t0 <= limit_ns {
            if cond(self) {
                return Some(self.now - t0);
            }
            self.step();
        }
        None
    }

    /// Drive with steering published at 10 Hz for `ns`.
    fn drive(&mut self, v: f64, w: f64, ns: u64) {
        let end = self.now + ns;
        let mut next = self.now;
        while self.now < end {
            if self.now >= next {
                self.client.set_steering(v, w, self.now);
                next += 100 * MS;
            }
            self.step();
        }
    }

    fn connect(&mut self) {
        let t = self.run_until(2_000 * MS, |h| h.client.phase() == LinkPhase::Connected);
        assert!(
            t.is_some(),
            "not connected: phase {:?}",
            self.client.phase()
        );
    }

    /// The true pose in the odometry frame (relative to the pose at OPEN).
    fn truth_in_odo_frame(&self) -> Pose2 {
        let s = self.start_truth;
        let t = self.server.robot().true_pose();
        let p = s.to_robot(t.position());
        Pose2::new(p.x, p.y, wrap_pi(t.yaw_rad - s.yaw_rad))
    }
}

fn odo(h: &Harness) -> OdometryState {
    *h.client.odometry()
}

#[test]
fn connects_and_reads_identity() {
    let mut h = Harness::new(OdometryErrorModel::exact(), ClientConfig::default());
    h.connect();
    assert!(
        h.now - 1_000 * MS < 500 * MS,
        "handshake took {} ms",
        (h.now - 1_000 * MS) / MS
    );
    let ev = h.events.iter().find_map(|(_, e)| match e {
        ClientEvent::Connected {
            session,
            identity,
            params,
        } => Some((*session, identity.clone(), params.clone())),
        _ => None,
    });
    let (session, id, params) = ev.expect("Connected event");
    assert_eq!(session, 1);
    assert_eq!(
        (id.name.as_str(), id.class.as_str(), id.subclass.as_str()),
        ("vtm-sim", "Pioneer", "p3at-sh")
    );
    assert_eq!(params.dist_conv_factor, 1.0);
    assert_eq!(h.server.state(), ServerState::Open);
    h.run_for(300 * MS);
    assert!(h.server.robot().motors_enabled(), "ENABLE 1 was not sent");
    assert!(odo(&h).motors_on);
}

fn drive_square(h: &mut Harness, side_m: f64) {
    let v = 0.4;
    let w = 30f64.to_radians();
    for _ in 0..4 {
        h.drive(v, 0.0, ((side_m / v) * 1e9) as u64);
        h.drive(0.0, w, ((FRAC_PI_2 / w) * 1e9) as u64);
    }
    h.client.stop(h.now);
    h.run_for(2_000 * MS);
}

#[test]
fn square_odometry_matches_simulator() {
    let err = OdometryErrorModel::default();
    let mut h = Harness::new(err, ClientConfig::default());
    h.connect();
    drive_square(&mut h, 3.0);
    let o = odo(&h);
    let sim_odo = h.server.robot().odometry_pose();
    // The driver's odometry equals what the robot's encoders measured, to the SIP resolution
    // (1 mm per SIP step accumulated over ~400 SIPs is far below this bound; angle unit 2pi/4096).
    assert!(
        (o.x_m - sim_odo.east_m).abs() < 0.01,
        "x {} vs {}",
        o.x_m,
        sim_odo.east_m
    );
    assert!(
        (o.y_m - sim_odo.north_m).abs() < 0.01,
        "y {} vs {}",
        o.y_m,
        sim_odo.north_m
    );
    assert!(wrap_pi(o.heading_rad - sim_odo.yaw_rad).abs() < 0.003);
    // And it is within the modelled error of the true motion.
    let truth = h.truth_in_odo_frame();
    let (dist, turned) = h.server.robot().travelled();
    assert!(
        dist > 10.0 && turned > 1.8 * PI,
        "the square was not driven: {dist} m {turned} rad"
    );
    let pos_err = ((o.x_m - truth.east_m).powi(2) + (o.y_m - truth.north_m).powi(2)).sqrt();
    let hdg_err = wrap_pi(o.heading_rad - truth.yaw_rad).abs();
    assert!(
        pos_err <= err.position_error_bound_m(dist, turned) + 0.01,
        "pos err {pos_err}"
    );
    assert!(
        hdg_err <= err.heading_error_bound_rad(dist, turned) + 0.003,
        "hdg err {hdg_err}"
    );
    // With the error model switched on the odometry is measurably off the truth.
    assert!(
        pos_err > 0.005,
        "odometry error model had no effect: {pos_err}"
    );
    // The square closes (to within the motion control, not odometry): true pose near start.
    assert!(
        truth.position().norm() < 0.6,
        "square did not close: {:?}",
        truth
    );
}

#[test]
fn exact_odometry_square_is_exact() {
    let mut h = Harness::new(OdometryErrorModel::exact(), ClientConfig::default());
    h.connect();
    drive_square(&mut h, 2.0);
    let o = odo(&h);
    let truth = h.truth_in_odo_frame();
    assert!(
        (o.x_m - truth.east_m).abs() < 0.01 && (o.y_m - truth.north_m).abs() < 0.01,
        "{o:?} vs {truth:?}"
    );
    assert!(wrap_pi(o.heading_rad - truth.yaw_rad).abs() < 0.003);
}

#[test]
fn long_drive_crosses_the_15_bit_wrap() {
    // 0x8000 mm = 32.8 m: drive 40 m straight, the raw XPOS wraps; odometry must not jump.
    let mut h = Harness::new(OdometryErrorModel::exact(), ClientConfig::default());
    h.connect();
    h.drive(1.0, 0.0, 52_000 * MS);
    let o = odo(&h);
    let truth = h.truth_in_odo_frame();
    assert!(truth.east_m > 35.0, "{truth:?}");
    assert!(
        (o.x_m - truth.east_m).abs() < 0.02,
        "{} vs {}",
        o.x_m,
        truth.east_m
    );
}

#[test]
fn steering_stops_robot_stops_within_0_6_s() {
    let mut h = Harness::new(OdometryErrorModel::exact(), ClientConfig::default());
    h.connect();
    h.drive(0.5, 0.2, 3_000 * MS);
    assert!(h.server.robot().velocity().0 > 0.45);
    // Steering stops arriving now.
    let t = h.run_until(2_000 * MS, |h| {
        let (v, w) = h.server.robot().velocity();
        v.abs() < 1e-6 && w.abs() < 1e-6
    });
    let t = t.expect("robot never stopped");
    eprintln!(
        "figure: robot at rest {} ms after the last steering",
        t / MS
    );
    assert!(t <= 600 * MS, "robot stopped after {} ms", t / MS);
    assert!(h
        .events
        .iter()
        .any(|(_, e)| *e == ClientEvent::SteeringTimeout));
    // Steering again: it moves again (E-STOP does not latch).
    h.drive(0.3, 0.0, 2_000 * MS);
    assert!(h.server.robot().velocity().0 > 0.25);
}

#[test]
fn resends_at_least_every_500_ms_and_pulses_when_idle() {
    let mut h = Harness::new(OdometryErrorModel::exact(), ClientConfig::default());
    h.connect();
    // Idle 5 s: only PULSEs keep the watchdog happy (no watchdog stop).
    h.run_for(5_000 * MS);
    assert_eq!(h.server.stats().watchdog_stops, 0);
    // Constant steering: the robot keeps receiving VEL; count commands per second.
    let c0 = h.server.stats().commands;
    h.drive(0.2, 0.0, 2_000 * MS);
    let per_s = (h.server.stats().commands - c0) as f64 / 2.0;
    assert!(per_s >= 4.0, "only {per_s} commands/s while steering");
    assert_eq!(h.server.stats().watchdog_stops, 0);
}

#[test]
fn clamps_to_robot_limits() {
    let mut h = Harness::new(OdometryErrorModel::exact(), ClientConfig::default());
    h.connect();
    h.drive(5.0, 0.0, 300 * MS);
    match h.server.last_command() {
        Some(vtm_proto::Command::Vel(v)) | Some(vtm_proto::Command::RVel(v)) if *v > 1200 => {
            panic!("sent {v}")
        }
        _ => {}
    }
    // A huge turn rate is clamped to the robot's 300 deg/s.
    h.drive(0.0, 100.0, 4_000 * MS);
    let w = h.server.robot().velocity().1;
    assert!(w <= 300f64.to_radians() + 1e-9, "turn rate {w}");
    // Non-finite steering becomes a stop, not a panic or a wild command.
    h.drive(f64::NAN, f64::INFINITY, 3_000 * MS);
    assert!(h.server.robot().velocity().0.abs() < 1e-6);
}

#[test]
fn link_drop_and_return_reconnects_within_2_s() {
    let mut h = Harness::new(OdometryErrorModel::exact(), ClientConfig::default());
    h.connect();
    h.drive(0.3, 0.0, 1_000 * MS);
    h.cut = true;
    let t_cut = h.now;
    let lost = h.run_until(3_000 * MS, |h| {
        h.events
            .iter()
            .any(|(t, e)| *t >= t_cut && matches!(e, ClientEvent::LinkLost { session: 1 }))
    });
    let lost = lost.expect("link loss not noticed");
    eprintln!("figure: link loss noticed after {} ms", lost / MS);
    assert!(
        lost <= 1_000 * MS,
        "link loss noticed after {} ms",
        lost / MS
    );
    // The robot's watchdog stops it while the link is down.
    h.run_for(3_000 * MS);
    assert!(h.server.robot().velocity().0.abs() < 1e-6);
    assert!(h.server.stats().watchdog_stops >= 1);
    // The link comes back; the robot is still open (no CLOSE got through).
    h.cut = false;
    let back = h.run_until(3_000 * MS, |h| {
        h.client.session() == 2 && h.client.is_connected()
    });
    let back = back.expect("no reconnect");
    eprintln!(
        "figure: reconnected {} ms after the link returned",
        back / MS
    );
    assert!(back <= 2_000 * MS, "reconnected after {} ms", back / MS);
    assert!(
        h.client.stats().stale_session_closes >= 1,
        "stale session was not closed"
    );
    // Odometry restarted with the new session.
    h.run_for(300 * MS);
    assert_eq!(odo(&h).session, 2);
    assert!(odo(&h).x_m.abs() < 0.01);
}

#[test]
fn garbage_and_bit_flips_on_the_link_are_survived() {
    let mut h = Harness::new(OdometryErrorModel::exact(), ClientConfig::default());
    let mut rng_a = ChaCha8Rng::seed_from_u64(1);
    let mut rng_b = ChaCha8Rng::seed_from_u64(2);
    let mangle = |rng: &mut ChaCha8Rng, b: &mut Vec<u8>| {
        // Each bit flipped with probability 1/1600 (about 0.5 % of bytes hit), and in 5 % of
        // the writes a burst of 1-39 random bytes.
        for byte in b.iter_mut() {
            for bit in 0..8 {
                if rng.gen_bool(1.0 / 1600.0) {
                    *byte ^= 1 << bit;
                }
            }
        }
        if rng.gen_bool(0.05) {
            let n = rng.gen_range(1..40);
            let at = rng.gen_range(0..=b.len());
            let junk: Vec<u8> = (0..n).map(|_| rng.gen()).collect();
            b.splice(at..at, junk);
        }
    };
    h.to_robot = Some(Box::new(move |b| mangle(&mut rng_a, b)));
    h.to_client = Some(Box::new(move |b| mangle(&mut rng_b, b)));
    h.connect();
    drive_square(&mut h, 2.0);
    let st = h.client.stats();
    assert!(
        st.decoder.garbage_bytes + st.decoder.bad_checksums + st.decoder.truncated > 0,
        "{st:?}"
    );
    assert!(h.server.stats().decoder.garbage_bytes + h.server.stats().decoder.bad_checksums > 0);
    // The link stayed up or came back; the driver's odometry tracks the robot's, within the
    // loss of the SIPs that were corrupted (none of them moves the pose: positions are absolute).
    assert!(h.client.is_connected());
    let o = odo(&h);
    if o.session == 1 {
        let sim = h.server.robot().odometry_pose();
        assert!(
            (o.x_m - sim.east_m).abs() < 0.01 && (o.y_m - sim.north_m).abs() < 0.01,
            "{o:?} vs {sim:?}"
        );
    }
    let (dist, _) = h.server.robot().travelled();
    assert!(
        dist > 6.0,
        "the robot hardly moved through the noisy link: {dist} m"
    );
}

#[test]
fn shutdown_disables_motors_and_closes() {
    let mut h = Harness::new(OdometryErrorModel::exact(), ClientConfig::default());
    h.connect();
    h.drive(0.3, 0.0, 1_000 * MS);
    h.client.shutdown(h.now);
    h.run_for(2_000 * MS);
    assert_eq!(h.server.state(), ServerState::Idle);
    assert!(!h.server.robot().motors_enabled());
    assert!(h.server.robot().velocity().0.abs() < 1e-6);
    assert_eq!(h.client.phase(), LinkPhase::Closed);
}

#[test]
fn baud_switch_falls_back_when_robot_does_not_follow() {
    // The simulated robot ignores HOSTBAUD; after the client switches, the two sides talk at
    // different rates (modelled as garbage) until the client falls back to 9600.
    let cfg = ClientConfig {
        host_baud_code: Some(2),
        ..ClientConfig::default()
    };
    let mut h = Harness::new(OdometryErrorModel::exact(), cfg);
    let mut client_baud = 9600;
    let t0 = h.now;
    let mut fallback_at = None;
    while h.now - t0 < 5_000 * MS {
        h.cut = client_baud != 9600;
        h.step();
        for (t, e) in &h.events {
            if let ClientEvent::SetBaud(b) = e {
                if *t == h.now {
                    client_baud = *b;
                    if *b == 9600 {
                        fallback_at = Some(*t);
                    }
                }
            }
        }
        if fallback_at.is_some() && h.client.is_connected() && h.client.session() == 2 {
            break;
        }
    }
    let fb = fallback_at.expect("no fallback to 9600");
    let switched = h
        .events
        .iter()
        .find(|(_, e)| *e == ClientEvent::SetBaud(38400))
        .map(|(t, _)| *t)
        .expect("no switch to 38400");
    assert!(
        fb - switched <= 1_100 * MS,
        "fallback after {} ms",
        (fb - switched) / MS
    );
    assert!(
        fb - switched >= 800 * MS,
        "fallback too early: {} ms",
        (fb - switched) / MS
    );
    assert_eq!(h.client.stats().baud_fallbacks, 1);
    assert!(h.client.is_connected() && h.client.session() == 2);
}

#[test]
fn baud_switch_succeeds_when_sips_keep_coming() {
    // A link where the robot follows HOSTBAUD (modelled as the bytes still flowing).
    let cfg = ClientConfig {
        host_baud_code: Some(2),
        ..ClientConfig::default()
    };
    let mut h = Harness::new(OdometryErrorModel::exact(), cfg);
    h.connect();
    h.run_for(2_000 * MS);
    assert!(h
        .events
        .iter()
        .any(|(_, e)| *e == ClientEvent::SetBaud(38400)));
    assert!(!h
        .events
        .iter()
        .any(|(_, e)| *e == ClientEvent::SetBaud(9600)));
    assert_eq!(h.client.phase(), LinkPhase::Connected);
    assert_eq!(h.client.stats().baud_fallbacks, 0);
    assert_eq!(h.client.session(), 1);
}

#[test]
fn robot_compass_packets_follow_the_true_heading() {
    let cfg = ClientConfig {
        robot_compass: true,
        ..ClientConfig::default()
    };
    let mut h = Harness::new(OdometryErrorModel::exact(), cfg);
    h.connect();
    let mut readings = Vec::new();
    let end = h.now + 4_000 * MS;
    let mut next = h.now;
    while h.now < end {
        if h.now >= next {
            h.client.set_steering(0.0, 0.5, h.now);
            next += 100 * MS;
        }
        let az = vtm_world::geometry::yaw_to_azimuth(h.server.robot().true_pose().yaw_rad);
        h.server.set_compass_deg(az);
        let n0 = h.events.len();
        h.step();
        for (_, e) in &h.events[n0..] {
            if let ClientEvent::RobotCompass { heading_deg, error } = e {
                readings.push((*heading_deg, *error, az));
            }
        }
    }
    assert!(readings.len() >= 35, "only {} 0xC0 packets", readings.len());
    for (hd, err, az) in readings {
        assert_eq!(err, 0);
        // Turning at 0.5 rad/s, a 10 ms step moves 0.3 deg; the packet carries 0.1 deg.
        assert!(
            vtm_world::geometry::azimuth_diff_deg(hd, az).abs() < 0.5,
            "{hd} vs {az}"
        );
    }
}
