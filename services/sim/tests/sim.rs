//! The simulated robot against closed-form kinematics, the ARCOS server against the reference's
//! wire facts, and the TCM2 emulator against its configured heading model.

use std::f64::consts::{FRAC_PI_2, PI};
use vtm_proto::arcos::{encode, ArcosDecoder, ArcosEvent, Command, ServerPacket};
use vtm_proto::tcm2::{Tcm2Event, Tcm2Parser};
use vtm_sim::{
    ArcosServer, OdometryErrorModel, RobotLimits, ServerState, SimRobot, Tcm2Config, Tcm2Emulator,
};
use vtm_world::geometry::{azimuth_diff_deg, wrap_pi};
use vtm_world::Pose2;

const MS: u64 = 1_000_000;

fn robot(err: OdometryErrorModel) -> SimRobot {
    let mut r = SimRobot::new(Pose2::new(1.0, 2.0, 0.0), RobotLimits::default(), err, 3);
    r.enable_motors(true);
    r
}

fn run(r: &mut SimRobot, secs: f64) {
    let n = (secs / 0.001).round() as usize;
    for _ in 0..n {
        r.step(0.001);
    }
}

#[test]
fn acceleration_limited_straight_line_matches_closed_form() {
    let mut r = robot(OdometryErrorModel::exact());
    r.set_vel(0.6);
    run(&mut r, 1.0);
    // a = 0.3 m/s²: v = 0.3 m/s, s = a t² / 2 = 0.15 m after 1 s.
    assert!((r.velocity().0 - 0.3).abs() < 1e-6);
    assert!((r.true_pose().east_m - 1.15).abs() < 1e-3);
    run(&mut r, 3.0);
    // Reaches 0.6 at t = 2 s (s = 0.6), then cruises 2 s more (1.2): 1.8 m in 4 s.
    assert!(
        (r.true_pose().east_m - 2.8).abs() < 1e-3,
        "{:?}",
        r.true_pose()
    );
    r.stop();
    run(&mut r, 3.0);
    // Decelerates over 2 s: another 0.6 m.
    assert!((r.true_pose().east_m - 3.4).abs() < 1e-3);
    assert_eq!(r.velocity(), (0.0, 0.0));
    assert!((r.true_pose().north_m - 2.0).abs() < 1e-9);
}

#[test]
fn rotation_profile_and_caps() {
    let mut r = robot(OdometryErrorModel::exact());
    r.set_rot_vel(30f64.to_radians());
    run(&mut r, 3.0);
    // Rot accel 100 deg/s² reaches 30 deg/s after 0.3 s (4.5 deg), then 2.7 s cruise (81 deg).
    let yaw = r.true_pose().yaw_rad.to_degrees();
    assert!((yaw - 85.5).abs() < 0.05, "{yaw}");
    // SETRV caps the commanded rate.
    r.set_max_rot_vel(10f64.to_radians());
    run(&mut r, 2.0);
    assert!((r.velocity().1 - 10f64.to_radians()).abs() < 1e-9);
    // The hardware cap wins over SETV.
    r.set_max_vel(5.0);
    assert_eq!(r.speed_caps().0, 1.2);
}

#[test]
fn vel2_drives_wheels_skid_steer() {
    let mut r = robot(OdometryErrorModel::exact());
    r.set_max_rot_vel(PI);
    let track = r.limits().track_m;
    r.set_wheels(-0.2, 0.2);
    run(&mut r, 5.0);
    let (v, w) = r.velocity();
    assert!(v.abs() < 1e-9);
    assert!((w - 0.4 / track).abs() < 1e-6, "{w}");
    let (l, rr) = r.wheel_speeds();
    assert!((l + 0.2).abs() < 1e-6 && (rr - 0.2).abs() < 1e-6);
}

#[test]
fn estop_stops_faster_than_stop_and_disabled_motors_do_not_move() {
    let mut a = robot(OdometryErrorModel::exact());
    a.set_vel(0.6);
    run(&mut a, 3.0);
    let mut b = a.clone();
    a.stop();
    b.estop();
    run(&mut a, 0.5);
    run(&mut b, 0.5);
    assert!(a.velocity().0 > 0.4);
    assert_eq!(b.velocity().0, 0.0);
    let mut c = SimRobot::new(
        Pose2::default(),
        RobotLimits::default(),
        OdometryErrorModel::exact(),
        1,
    );
    c.set_vel(0.5);
    run(&mut c, 2.0);
    assert_eq!(c.true_pose(), Pose2::default());
}

#[test]
fn odometry_scale_error_and_drift_are_as_configured() {
    let err = OdometryErrorModel {
        scale_error: 0.02,
        rot_scale_error: 0.0,
        heading_drift_rad_per_m: 0.01,
        dist_noise_m_per_sqrt_m: 0.0,
        heading_noise_rad_per_sqrt_m: 0.0,
    };
    let mut r = robot(err);
    r.set_vel(0.5);
    run(&mut r, 21.0);
    let (dist, _) = r.travelled();
    let o = r.odometry_pose();
    let odo_dist = o.east_m.hypot(o.north_m);
    // Odometry arc length is 2 % longer; the heading drifted 0.01 rad per true metre.
    assert!(
        (o.yaw_rad - 0.01 * dist).abs() < 1e-6,
        "{} vs {}",
        o.yaw_rad,
        0.01 * dist
    );
    assert!(
        odo_dist > dist * 1.019 && odo_dist < dist * 1.021,
        "{odo_dist} vs {dist}"
    );
    // Seeded: the same seed gives the same noisy odometry.
    let noisy = OdometryErrorModel::default();
    let mut p = robot(noisy);
    let mut q = robot(noisy);
    for r in [&mut p, &mut q] {
        r.set_vel(0.5);
        r.set_rot_vel(0.1);
        run(r, 5.0);
    }
    assert_eq!(p.odometry_pose(), q.odometry_pose());
}

fn packets(dec: &mut ArcosDecoder, bytes: &[u8]) -> Vec<ServerPacket> {
    dec.consume(bytes)
        .filter_map(|e| match e {
            ArcosEvent::Packet(p) => Some(ServerPacket::parse(&p)),
            _ => None,
        })
        .collect()
}

fn cmd(c: Command) -> Vec<u8> {
    let mut v = Vec::new();
    encode(&c, &mut v);
    v
}

/// A server on an exact robot at the origin, with a decoder for its replies.
fn new_server() -> (ArcosServer, ArcosDecoder) {
    let r = SimRobot::new(
        Pose2::default(),
        RobotLimits::default(),
        OdometryErrorModel::exact(),
        1,
    );
    (
        ArcosServer::new(r, ArcosServer::default_identity()),
        ArcosDecoder::new(),
    )
}

fn open_server(now: u64) -> (ArcosServer, ArcosDecoder) {
    let (mut s, mut dec) = new_server();
    // Reference bytes: SYNC0, SYNC1, SYNC2 echo exactly.
    assert_eq!(
        s.handle_bytes(&[0xFA, 0xFB, 0x03, 0x00, 0x00, 0x00], now),
        vec![0xFA, 0xFB, 0x03, 0x00, 0x00, 0x00]
    );
    assert_eq!(
        s.handle_bytes(&[0xFA, 0xFB, 0x03, 0x01, 0x00, 0x01], now),
        vec![0xFA, 0xFB, 0x03, 0x01, 0x00, 0x01]
    );
    let e = s.handle_bytes(&[0xFA, 0xFB, 0x03, 0x02, 0x00, 0x02], now);
    let p = packets(&mut dec, &e);
    match &p[..] {
        [ServerPacket::Sync2(id)] => {
            assert_eq!(
                (id.name.as_str(), id.class.as_str(), id.subclass.as_str()),
                ("vtm-sim", "Pioneer", "p3at-sh")
            )
        }
        other => panic!("{other:?}"),
    }
    assert_eq!(&e[..4], &[0xFA, 0xFB, 3 + 8 + 8 + 8, 0x02]);
    assert_eq!(s.state(), ServerState::Synced);
    assert!(s.handle_bytes(&cmd(Command::Open), now).is_empty());
    assert_eq!(s.state(), ServerState::Open);
    (s, dec)
}

#[test]
fn stray_sync2_outside_a_session_is_answered_as_amrisim_does() {
    // AMRISim (peers README): outside a session `FA FB 03 02 00 02` is an out-of-sequence
    // SYNC2, answered with its SYNC2, and a session starts; OPEN then starts the SIPs.
    for before in [vec![], vec![Command::Sync0]] {
        let (mut s, mut dec) = new_server();
        for c in &before {
            s.handle_bytes(&cmd(c.clone()), 0);
        }
        let e = s.handle_bytes(&[0xFA, 0xFB, 0x03, 0x02, 0x00, 0x02], 0);
        assert!(
            matches!(&packets(&mut dec, &e)[..], [ServerPacket::Sync2(_)]),
            "after {before:?}: {e:?}"
        );
        assert_eq!(s.state(), ServerState::Synced);
        assert!(s.poll(1_000 * MS).is_empty(), "SIPs before OPEN");
        s.handle_bytes(&cmd(Command::Open), 1_000 * MS);
        assert!(matches!(
            &packets(&mut dec, &s.poll(1_000 * MS))[..],
            [ServerPacket::Sip(_)]
        ));
        // Inside the session the same bytes are CLOSE.
        s.handle_bytes(&[0xFA, 0xFB, 0x03, 0x02, 0x00, 0x02], 1_000 * MS);
        assert_eq!(s.state(), ServerState::Idle);
        assert!(s.poll(1_200 * MS).is_empty(), "SIPs after CLOSE");
    }
}

#[test]
fn config_packet_battery_sonar_and_motors_as_amrisim() {
    let (mut s, mut dec) = open_server(0);
    let sip = s.sip();
    // Motors on after OPEN, four sonar arrays flagged (AMRISim: FLAGS 0x1F).
    assert_eq!(sip.flags & 0x1F, 0x1F);
    // 13.0 V in tenths of a volt in both fields (AMRISim: 130 and 130).
    assert_eq!((sip.battery, sip.tail.battery_x10), (130, Some(130)));
    let out = s.handle_bytes(&cmd(Command::Config), 0);
    match &packets(&mut dec, &out)[..] {
        [ServerPacket::Config(c)] => {
            assert_eq!(
                (c.robot_type.as_str(), c.subtype.as_str()),
                ("Pioneer", "p3at-sh")
            );
            assert_eq!(c.name, "vtm-sim");
            let (v, w) = s.robot().speed_caps();
            assert_eq!(c.trans_vel_max, (v * 1000.0).round() as u16);
            assert_eq!(c.rot_vel_max, w.to_degrees().round() as u16);
            assert_eq!((c.sip_cycle, c.watchdog), (100, 2000));
            assert!(c.trans_vel_top >= c.trans_vel_max && c.rot_vel_top >= c.rot_vel_max);
        }
        other => panic!("{other:?}"),
    }
}

/// MOVE, HEAD and DHEAD against the robot's own odometry (exact model): within 5 mm / 1 deg.
#[test]
fn move_head_and_dhead_are_carried_out() {
    let (mut s, _) = open_server(0);
    let mut t = 0;
    fn run(s: &mut ArcosServer, t: &mut u64, secs: f64) {
        for _ in 0..(secs * 100.0) as usize {
            *t += 10 * MS;
            s.handle_bytes(&cmd(Command::Pulse), *t);
            s.robot_mut().step(0.01);
            s.poll(*t);
        }
    }
    s.handle_bytes(&cmd(Command::Move(500)), 0);
    run(&mut s, &mut t, 4.0);
    let p = s.robot().odometry_pose();
    assert!(
        (p.east_m - 0.5).abs() < 0.005 && p.north_m.abs() < 1e-6,
        "{p:?}"
    );
    assert!(!s.robot().is_moving());
    s.handle_bytes(&cmd(Command::Move(-200)), t);
    run(&mut s, &mut t, 3.0);
    assert!((s.robot().odometry_pose().east_m - 0.3).abs() < 0.005);
    s.handle_bytes(&cmd(Command::Head(90)), t);
    run(&mut s, &mut t, 3.0);
    let yaw = s.robot().odometry_pose().yaw_rad.to_degrees();
    assert!((yaw - 90.0).abs() < 1.0, "{yaw}");
    s.handle_bytes(&cmd(Command::DHead(-135)), t);
    run(&mut s, &mut t, 4.0);
    let yaw = s.robot().odometry_pose().yaw_rad.to_degrees();
    assert!((yaw + 45.0).abs() < 1.0, "{yaw}");
    assert_eq!(s.sip().control, (-45.0f64 / 360.0 * 4096.0).round() as i16);
    // RVEL takes over from HEAD.
    s.handle_bytes(&cmd(Command::RVel(20)), t);
    run(&mut s, &mut t, 2.0);
    assert!(s.robot().velocity().1 > 0.3);
}

#[test]
fn sips_every_100_ms_with_motion_and_15_bit_positions() {
    let (mut s, mut dec) = open_server(0);
    let mut sips = 0;
    for t in (0..=1_000).step_by(10) {
        for p in packets(&mut dec, &s.poll(t * MS)) {
            assert!(matches!(p, ServerPacket::Sip(_)));
            sips += 1;
        }
    }
    assert_eq!(sips, 11); // t = 0, 100, ..., 1000 ms
                          // Motors disabled: no motion.
    s.handle_bytes(&cmd(Command::Enable(false)), 1_000 * MS);
    s.handle_bytes(&cmd(Command::Vel(300)), 1_000 * MS);
    s.robot_mut().step(1.0);
    assert_eq!(s.robot().velocity().0, 0.0);
    s.handle_bytes(&cmd(Command::Enable(true)), 1_000 * MS);
    s.handle_bytes(&cmd(Command::SetV(1200)), 1_000 * MS);
    s.handle_bytes(&cmd(Command::Vel(1000)), 1_000 * MS);
    let mut t = 1_000 * MS;
    let mut last = None;
    for _ in 0..400 {
        t += 100 * MS;
        s.handle_bytes(&cmd(Command::Pulse), t);
        s.robot_mut().step(0.1);
        for p in packets(&mut dec, &s.poll(t)) {
            if let ServerPacket::Sip(sip) = p {
                last = Some(sip);
            }
        }
    }
    let sip = last.unwrap();
    let x_mm = (s.robot().odometry_pose().east_m * 1000.0).round() as i64;
    assert!(x_mm > 0x8000, "{x_mm}");
    assert_eq!(i64::from(sip.x_raw), x_mm % 0x8000);
    assert!(sip.motors_on() && sip.moving);
    assert_eq!(sip.left_vel, 1000);
    assert_eq!(sip.tail.rot_vel, Some(0));
}

#[test]
fn watchdog_stops_the_robot_after_2_s_and_next_command_resumes() {
    let (mut s, _) = open_server(0);
    s.handle_bytes(&cmd(Command::Enable(true)), 0);
    s.handle_bytes(&cmd(Command::Vel(400)), 0);
    let mut t = 0;
    while t < 1_900 * MS {
        t += 10 * MS;
        s.robot_mut().step(0.01);
        s.poll(t);
    }
    assert!(s.robot().velocity().0 > 0.39);
    while t < 4_000 * MS {
        t += 10 * MS;
        s.robot_mut().step(0.01);
        s.poll(t);
    }
    assert_eq!(s.stats().watchdog_stops, 1);
    assert_eq!(s.robot().velocity().0, 0.0);
    s.handle_bytes(&cmd(Command::Vel(200)), t);
    s.robot_mut().step(1.0);
    assert!(s.robot().velocity().0 > 0.19);
    // E-STOP and CLOSE.
    s.handle_bytes(&cmd(Command::EStop), t);
    s.robot_mut().step(0.5);
    assert_eq!(s.robot().velocity().0, 0.0);
    s.handle_bytes(&cmd(Command::Close), t);
    assert_eq!(s.state(), ServerState::Idle);
    assert!(!s.robot().motors_enabled());
}

#[test]
fn soar_string_argument_and_unknown_commands_are_tolerated() {
    let (mut s, _) = open_server(0);
    // soar's SAY: 0x2B, bytes, NUL without a length byte.
    let mut raw = Vec::new();
    vtm_proto::arcos::frame(&[15, 0x2B, 1, 10, 60, 0], &mut raw).unwrap();
    s.handle_bytes(&raw, 0);
    assert_eq!(s.last_command(), Some(&Command::Say(vec![1, 10, 60])));
    s.handle_bytes(&cmd(Command::Sonar(1)), 0);
    let sip = s.sip();
    assert_eq!(sip.flags & 0x2, 0x2);
    assert_eq!(s.state(), ServerState::Open);
}

fn words(emu: &mut Tcm2Emulator, bytes: &[u8], yaw: f64) -> Vec<Tcm2Event> {
    let mut p = Tcm2Parser::new();
    let out = emu.handle_bytes(bytes, 0, yaw);
    p.consume(&out)
}

#[test]
fn tcm2_words_carry_checksums_and_follow_the_heading_model() {
    let cfg = Tcm2Config {
        noise_deg: 0.0,
        distortion_amplitude_deg: 4.0,
        distortion_phase_deg: 0.0,
        ..Tcm2Config::default()
    };
    let mut emu = Tcm2Emulator::new(cfg);
    let mut parser = Tcm2Parser::new();
    // Continuous output at the configured rate: 8 Hz for 2 s.
    let mut n = 0;
    for t in (0..2_000).step_by(5) {
        for ev in parser.consume(&emu.poll(t * MS, FRAC_PI_2)) {
            let Tcm2Event::Standard(r) = ev else {
                panic!("{ev:?}")
            };
            // Facing north (yaw pi/2): azimuth 0, distortion 4 sin(0) = 0.
            assert!(azimuth_diff_deg(r.heading_deg.unwrap(), 0.0).abs() < 0.051);
            n += 1;
        }
    }
    assert_eq!(n, 16);
    assert_eq!(parser.stats().bad_checksums, 0);
    // Facing east (azimuth 90): +4 deg distortion.
    let ev = words(&mut emu, b"s?\r", 0.0);
    let [Tcm2Event::Standard(r)] = &ev[..] else {
        panic!("{ev:?}")
    };
    assert!((r.heading_deg.unwrap() - 94.0).abs() < 0.051, "{r:?}");
}

#[test]
fn tcm2_noise_statistics() {
    let mut emu = Tcm2Emulator::new(Tcm2Config {
        noise_deg: 1.0,
        distortion_amplitude_deg: 0.0,
        ..Tcm2Config::default()
    });
    let yaw = wrap_pi((90.0f64 - 200.0).to_radians());
    let mut errs = Vec::new();
    for _ in 0..2000 {
        for ev in words(&mut emu, b"s?\r", yaw) {
            if let Tcm2Event::Standard(r) = ev {
                errs.push(azimuth_diff_deg(r.heading_deg.unwrap(), 200.0));
            }
        }
    }
    let mean = errs.iter().sum::<f64>() / errs.len() as f64;
    let sd = (errs.iter().map(|e| (e - mean).powi(2)).sum::<f64>() / errs.len() as f64).sqrt();
    assert!(mean.abs() < 0.1, "{mean}");
    assert!((sd - 1.0).abs() < 0.1, "{sd}");
}

#[test]
fn tcm2_commands() {
    let mut emu = Tcm2Emulator::new(Tcm2Config::default());
    assert_eq!(words(&mut emu, b"h\r", 0.0), vec![Tcm2Event::Ok]);
    assert!(!emu.continuous());
    assert!(emu.poll(1_000 * MS, 0.0).is_empty());
    assert_eq!(words(&mut emu, b"sdo=n\r", 0.0), vec![Tcm2Event::Ok]);
    assert!(matches!(
        words(&mut emu, b"s?\r", 0.0)[..],
        [Tcm2Event::Nmea { .. }]
    ));
    words(&mut emu, b"sdo=t\rec=d\r", 0.0);
    let ev = words(&mut emu, b"s?\r", 0.0);
    let [Tcm2Event::Standard(r)] = &ev[..] else {
        panic!()
    };
    assert!(r.heading_deg.is_none() && r.pitch_deg.is_some());
    assert_eq!(
        words(&mut emu, b"bogus\r", 0.0),
        vec![Tcm2Event::Error(0x010)]
    );
    assert_eq!(
        words(&mut emu, b"sdo=x\r", 0.0),
        vec![Tcm2Event::Error(0x040)]
    );
    words(&mut emu, b"ec=e\rgo\r", 0.0);
    assert!(emu.continuous());
    assert!(!emu.poll(2_000 * MS, 0.0).is_empty());
}

#[test]
fn sync0_after_a_stray_sync2_starts_the_handshake_again() {
    // soar sends a bare CLOSE (= SYNC2 outside a session) before SYNC0/1/2, as to a robot.
    let r = SimRobot::new(
        Pose2::default(),
        RobotLimits::default(),
        OdometryErrorModel::exact(),
        1,
    );
    let mut s = ArcosServer::new(r, ArcosServer::default_identity());
    s.handle_bytes(&cmd(Command::Close), 0);
    assert_eq!(s.state(), ServerState::Synced);
    assert_eq!(
        s.handle_bytes(&cmd(Command::Sync0), 0),
        vec![0xFA, 0xFB, 0x03, 0x00, 0x00, 0x00]
    );
    assert_eq!(s.state(), ServerState::GotSync0);
    assert_eq!(s.stats().stray_sync2, 1);
}
