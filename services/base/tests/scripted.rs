//! `ArcosClient` against a scripted robot speaking the reference's literal bytes
//! (`p3at-arcos-tcm2.md` worked examples and the AMRISim SYNC2 capture).

use vtm_base::{ArcosClient, ClientConfig, ClientEvent, LinkPhase};
use vtm_proto::arcos::{frame, Sip};

const MS: u64 = 1_000_000;
const CLOSE: &[u8] = &[0xFA, 0xFB, 0x03, 0x02, 0x00, 0x02];
const SYNC0: &[u8] = &[0xFA, 0xFB, 0x03, 0x00, 0x00, 0x00];
const SYNC1: &[u8] = &[0xFA, 0xFB, 0x03, 0x01, 0x00, 0x01];
const SYNC2: &[u8] = &[0xFA, 0xFB, 0x03, 0x02, 0x00, 0x02];
const OPEN: &[u8] = &[0xFA, 0xFB, 0x03, 0x01, 0x00, 0x01];
const ENABLE1: &[u8] = &[0xFA, 0xFB, 0x06, 0x04, 0x3B, 0x01, 0x00, 0x05, 0x3B];
const VEL_M200: &[u8] = &[0xFA, 0xFB, 0x06, 0x0B, 0x1B, 0xC8, 0x00, 0xD3, 0x1B];
const RVEL_M15: &[u8] = &[0xFA, 0xFB, 0x06, 0x15, 0x1B, 0x0F, 0x00, 0x24, 0x1B];
const ESTOP: &[u8] = &[0xFA, 0xFB, 0x03, 0x37, 0x00, 0x37];

fn amrisim_sync2() -> Vec<u8> {
    let mut v = vec![0xFA, 0xFB, 0x1B, 0x02];
    v.extend_from_slice(b"AMRISim\0Pioneer\0p3at-sh\0");
    v.extend_from_slice(&[0x5B, 0x4F]);
    v
}

fn sip(x: u16, y: u16, th: i16) -> Vec<u8> {
    let s = Sip {
        x_raw: x,
        y_raw: y,
        th_raw: th,
        flags: 1,
        battery: 125,
        ..Default::default()
    };
    let mut out = Vec::new();
    s.encode(&mut out);
    out
}

/// Runs the handshake up to the SYNC2 echo `echo2`; returns the client at t = 200 ms.
fn handshake(echo2: &[u8]) -> ArcosClient {
    let mut c = ArcosClient::new(ClientConfig::default());
    assert_eq!(c.tick(0), CLOSE, "a stale session is closed first");
    assert!(c.tick(50 * MS).is_empty());
    assert_eq!(c.tick(100 * MS), SYNC0);
    c.handle_bytes(SYNC0, 110 * MS);
    assert_eq!(c.tick(110 * MS), SYNC1);
    c.handle_bytes(SYNC1, 120 * MS);
    assert_eq!(c.tick(120 * MS), SYNC2);
    c.handle_bytes(echo2, 130 * MS);
    let mut want = OPEN.to_vec();
    want.extend_from_slice(ENABLE1);
    assert_eq!(c.tick(130 * MS), want);
    assert_eq!(c.phase(), LinkPhase::Opening);
    c
}

#[test]
fn handshake_with_amrisim_capture() {
    let mut c = handshake(&amrisim_sync2());
    let id = c.identity().unwrap().clone();
    assert_eq!(
        (id.name.as_str(), id.subclass.as_str()),
        ("AMRISim", "p3at-sh")
    );
    assert_eq!(c.params().dist_conv_factor, 1.0);
    c.handle_bytes(&sip(1000, 0x7FFF, 1024), 200 * MS);
    assert_eq!(c.phase(), LinkPhase::Connected);
    let o = *c.odometry();
    assert!((o.x_m - 1.0).abs() < 1e-9);
    assert!(
        (o.y_m + 0.001).abs() < 1e-9,
        "15-bit 0x7FFF is -1 mm: {}",
        o.y_m
    );
    assert!((o.heading_rad - 1024.0 * 0.001534).abs() < 1e-9);
    assert!((o.battery_v - 12.5).abs() < 1e-9);
    assert!(o.motors_on);
    assert!(matches!(
        c.poll_event(),
        Some(ClientEvent::Connected { session: 1, .. })
    ));
}

#[test]
fn old_p3at_firmware_uses_its_dist_conv_factor() {
    let mut p = vec![2u8];
    p.extend_from_slice(b"robot\0Pioneer\0p3at\0");
    let mut echo = Vec::new();
    frame(&p, &mut echo).unwrap();
    let mut c = handshake(&echo);
    assert_eq!(c.params().dist_conv_factor, 0.465);
    c.handle_bytes(&sip(1000, 0, 0), 200 * MS);
    c.handle_bytes(&sip(3000, 0, 0), 300 * MS);
    assert!((c.odometry().x_m - 3000.0 * 0.465 / 1000.0).abs() < 1e-9);
}

#[test]
fn steering_becomes_reference_vel_rvel_bytes_and_timeout_estops() {
    let mut c = handshake(&amrisim_sync2());
    c.handle_bytes(&sip(0, 0, 0), 200 * MS);
    c.tick(200 * MS);
    c.set_steering(-0.2, (-15f64).to_radians(), 210 * MS);
    let mut want = VEL_M200.to_vec();
    want.extend_from_slice(RVEL_M15);
    assert_eq!(c.tick(210 * MS), want);
    // Unchanged steering is re-sent after the resend period, not before.
    c.handle_bytes(&sip(0, 0, 0), 300 * MS);
    c.set_steering(-0.2, (-15f64).to_radians(), 300 * MS);
    assert!(c.tick(300 * MS).is_empty());
    c.handle_bytes(&sip(0, 0, 0), 400 * MS);
    c.set_steering(-0.2, (-15f64).to_radians(), 400 * MS);
    assert_eq!(c.tick(410 * MS), want);
    // No steering for the timeout: E-STOP.
    c.handle_bytes(&sip(0, 0, 0), 500 * MS);
    c.handle_bytes(&sip(0, 0, 0), 600 * MS);
    assert_eq!(c.tick(700 * MS), ESTOP);
}

#[test]
fn out_of_sequence_echo_restarts_and_sip_while_syncing_closes() {
    let mut c = ArcosClient::new(ClientConfig::default());
    c.tick(0);
    assert_eq!(c.tick(100 * MS), SYNC0);
    c.handle_bytes(SYNC0, 110 * MS);
    assert_eq!(c.tick(110 * MS), SYNC1);
    // The robot answers SYNC0 again: out of sequence, restart.
    c.handle_bytes(SYNC0, 120 * MS);
    assert_eq!(c.tick(120 * MS), SYNC0);
    assert_eq!(c.stats().sync_restarts, 1);
    // A SIP: the robot is already open. CLOSE, then sync again.
    c.handle_bytes(&sip(0, 0, 0), 130 * MS);
    assert_eq!(c.tick(130 * MS), CLOSE);
    assert_eq!(c.tick(230 * MS), SYNC0);
    assert_eq!(c.stats().stale_session_closes, 1);
    // Silence: the attempt times out and is retried after a backoff.
    let mut t = 230 * MS;
    let mut retried = false;
    while t < 2_000 * MS {
        t += 10 * MS;
        if c.tick(t) == CLOSE {
            retried = true;
            break;
        }
    }
    assert!(retried && c.stats().sync_timeouts == 1);
}
