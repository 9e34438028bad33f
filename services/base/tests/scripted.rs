//! `ArcosClient` against a scripted robot speaking the reference's literal bytes
//! (`docs/wire/p3at-arcos-tcm2.md` worked examples and the AMRISim SYNC2 capture).

use vtm_base::carry::{Outcome, SteerTracker};
use vtm_base::{ArcosClient, ClientConfig, ClientEvent, LinkPhase};
use vtm_proto::arcos::{frame, Sip};
use vtm_shared::payloads::Steering;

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
    assert_eq!(
        c.tick(0),
        SYNC0,
        "SYNC0 first: never a bare CLOSE, whose bytes are SYNC2's"
    );
    assert!(c.tick(50 * MS).is_empty());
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

fn steering(seq: u64, frame_seq: u64) -> Steering {
    Steering {
        seq,
        frame_seq,
        frame_capture_ns: frame_seq * MS,
        vision_done_ns: frame_seq * MS + 3 * MS,
        crossing_seq: 2,
        forward_mps: -0.2,
        turn_rate_radps: (-15f64).to_radians(),
        ..Default::default()
    }
}

#[test]
fn tick_bytes_name_the_steering_they_carry_out() {
    let mut c = handshake(&amrisim_sync2());
    let mut t = SteerTracker::new();
    c.handle_bytes(&sip(0, 0, 0), 200 * MS);
    assert_eq!(t.tick(&mut c, 200 * MS).resolved, None);
    // A new command: the reference VEL/RVEL bytes carry steering 1 (frame 10).
    assert_eq!(t.steer(&mut c, &steering(1, 10), 205 * MS), None);
    let tick = t.tick(&mut c, 210 * MS);
    let mut want = VEL_M200.to_vec();
    want.extend_from_slice(RVEL_M15);
    assert_eq!(tick.bytes, want);
    let carried = tick.carries().expect("the bytes carry steering 1");
    assert_eq!(
        (
            carried.steering_seq,
            carried.frame_seq,
            carried.crossing_seq
        ),
        (1, 10, 2)
    );
    assert_eq!(
        (
            carried.capture_ns,
            carried.vision_done_ns,
            carried.base_received_ns
        ),
        (10 * MS, 13 * MS, 205 * MS)
    );
    // The same command again before the re-send is due: no bytes carry it.
    c.handle_bytes(&sip(0, 0, 0), 300 * MS);
    t.steer(&mut c, &steering(2, 11), 300 * MS);
    let tick = t.tick(&mut c, 300 * MS);
    assert!(tick.bytes.is_empty());
    assert_eq!(tick.resolved.unwrap().outcome, Outcome::Unchanged);
    assert_eq!(tick.carries(), None);
    // The re-send carries the latest steering.
    c.handle_bytes(&sip(0, 0, 0), 400 * MS);
    t.steer(&mut c, &steering(3, 12), 400 * MS);
    let tick = t.tick(&mut c, 410 * MS);
    assert_eq!(tick.bytes, want);
    assert_eq!(tick.carries().map(|s| s.frame_seq), Some(12));
    // Two before a tick: the first is superseded.
    let old = t.steer(&mut c, &steering(4, 13), 420 * MS);
    let old = t.steer(&mut c, &steering(5, 14), 421 * MS).or(old).unwrap();
    assert_eq!(
        (old.stamps.frame_seq, old.outcome),
        (13, Outcome::Superseded)
    );
    // The latest is resolved at the next tick (unchanged, so no bytes).
    assert_eq!(
        t.tick(&mut c, 430 * MS).resolved.unwrap().stamps.frame_seq,
        14
    );
    c.handle_bytes(&sip(0, 0, 0), 500 * MS);
    c.handle_bytes(&sip(0, 0, 0), 600 * MS);
    // Nothing pending: the E-STOP of a steering timeout carries none.
    let tick = t.tick(&mut c, 800 * MS);
    assert_eq!((tick.bytes.as_slice(), tick.resolved), (ESTOP, None));
}

#[test]
fn out_of_sequence_echo_restarts_and_sip_while_syncing_closes() {
    let mut c = ArcosClient::new(ClientConfig::default());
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
    // Silence: the attempt times out and is retried with SYNC0 (no CLOSE: no SIPs came).
    let mut t = 230 * MS;
    let mut retried = false;
    while t < 2_000 * MS {
        t += 10 * MS;
        let out = c.tick(t);
        assert_ne!(out, CLOSE, "CLOSE without SIPs arriving at {t} ns");
        if out == SYNC0 {
            retried = true;
            break;
        }
    }
    assert!(retried && c.stats().sync_timeouts == 1);
}

/// A model of AMRISim's port (its README, "How AMRISim behaves"): outside a session the bytes
/// `FA FB 03 02 00 02` are an out-of-sequence SYNC2, answered with its SYNC2 and a session;
/// CLOSE inside a session makes it stop reading the socket, which stays open. A new
/// connection gets a fresh robot.
struct AmrisimLikePeer {
    in_session: bool,
    open: bool,
    deaf: bool,
    rx: vtm_proto::arcos::ArcosDecoder,
}

impl AmrisimLikePeer {
    fn new() -> Self {
        AmrisimLikePeer {
            in_session: false,
            open: false,
            deaf: false,
            rx: vtm_proto::arcos::ArcosDecoder::new(),
        }
    }
    fn handle(&mut self, bytes: &[u8]) -> Vec<u8> {
        let mut out = Vec::new();
        if self.deaf {
            return out;
        }
        let pkts: Vec<Vec<u8>> = self
            .rx
            .consume(bytes)
            .filter_map(|e| match e {
                vtm_proto::arcos::ArcosEvent::Packet(p) => Some(p.payload().to_vec()),
                _ => None,
            })
            .collect();
        for p in pkts {
            match (self.in_session, p.as_slice()) {
                (false, [0]) => out.extend_from_slice(SYNC0),
                (false, [1]) => out.extend_from_slice(SYNC1),
                // SYNC2 (or a bare CLOSE: the same bytes) outside a session.
                (false, [2]) => {
                    out.extend_from_slice(&amrisim_sync2());
                    self.in_session = true;
                }
                (true, [2]) => {
                    self.deaf = true;
                    return out;
                }
                (true, [1]) => self.open = true,
                _ => {}
            }
        }
        out
    }
    fn sip(&self) -> Vec<u8> {
        if self.open && !self.deaf {
            sip(0, 0, 0)
        } else {
            Vec::new()
        }
    }
}

/// Runs `c` against a fresh AMRISim-like peer per (re)opened link for up to `limit_ms` of
/// simulated time; returns the time of the first Connected event, the events seen and the
/// number of connections made.
fn run_against_peer(c: &mut ArcosClient, limit_ms: u64) -> (Option<u64>, Vec<ClientEvent>, u32) {
    let mut peer = AmrisimLikePeer::new();
    let mut links = 1;
    let mut events = Vec::new();
    let mut connected = None;
    c.link_up(0);
    let mut reopen_at = None;
    for ms in 0..limit_ms {
        let t = ms * MS;
        if reopen_at == Some(ms) {
            peer = AmrisimLikePeer::new();
            links += 1;
            reopen_at = None;
            c.link_up(t);
        }
        let out = c.tick(t);
        let back = peer.handle(&out);
        if !back.is_empty() {
            c.handle_bytes(&back, t);
        }
        if ms % 100 == 0 {
            let s = peer.sip();
            if !s.is_empty() {
                c.handle_bytes(&s, t);
            }
        }
        while let Some(e) = c.poll_event() {
            if matches!(e, ClientEvent::Connected { .. }) && connected.is_none() {
                connected = Some(ms);
            }
            if matches!(e, ClientEvent::ReopenLink { .. }) {
                reopen_at = Some(ms + 200);
            }
            events.push(e);
        }
        if connected.is_some() {
            break;
        }
    }
    (connected, events, links)
}

#[test]
fn peer_that_takes_close_bytes_for_sync2_still_gets_a_session() {
    let mut c = ArcosClient::new(ClientConfig::default());
    let (connected, events, links) = run_against_peer(&mut c, 5_000);
    let at = connected.unwrap_or_else(|| panic!("no session in 5 s; events: {events:?}"));
    assert_eq!(links, 1, "connected on the first link, no reopen needed");
    assert_eq!(c.session(), 1);
    println!("connected to the AMRISim-like peer after {at} ms (simulated)");
}

#[test]
fn a_peer_that_stopped_reading_is_reopened_after_n_failures_and_each_failure_says_what_came() {
    // The peer already took a CLOSE in its session and went deaf (the issue-11 state):
    // every handshake on that link times out; after N of them the client asks for a reopen,
    // and the fresh connection gives a session.
    let cfg = ClientConfig::default();
    let n = cfg.reopen_after_failures;
    let mut c = ArcosClient::new(cfg);
    let mut peer = AmrisimLikePeer::new();
    peer.deaf = true;
    c.link_up(0);
    let mut failures = Vec::new();
    let mut reopen = None;
    for ms in 0..20_000u64 {
        let out = c.tick(ms * MS);
        let _ = peer.handle(&out);
        if ms == 5 {
            // Some noise while waiting for the SYNC0 echo: reported with the failure.
            c.handle_bytes(&[0x55, 0xAA], ms * MS);
        }
        while let Some(e) = c.poll_event() {
            match e {
                ClientEvent::HandshakeFailed {
                    received,
                    failures: k,
                    ..
                } => failures.push((k, received)),
                ClientEvent::ReopenLink { failures: k } => reopen = Some((ms, k)),
                _ => {}
            }
        }
        if reopen.is_some() {
            break;
        }
    }
    let (at, k) = reopen.expect("no ReopenLink in 20 s of silence");
    assert_eq!(k, n);
    assert_eq!(failures.len() as u32, n, "{failures:?}");
    assert_eq!(
        failures[0].1,
        vec![0x55, 0xAA],
        "the bytes received are reported"
    );
    // Nothing is sent while waiting for the reopen.
    assert!(c.tick(at * MS + MS).is_empty());
    let (connected, events, _) = run_against_peer(&mut c, 5_000);
    assert!(
        connected.is_some(),
        "no session after the reopen: {events:?}"
    );
    assert_eq!(c.session(), 1);
}

#[test]
fn battery_is_tenths_of_a_volt_in_both_fields() {
    // AMRISim's SIP: byte 10 = 130 and BATTERYX10 = 130, both meaning 13.0 V (ARIA reads
    // both × 0.1).
    let mut c = handshake(&amrisim_sync2());
    let s = Sip {
        flags: 1,
        battery: 130,
        tail: vtm_proto::arcos::SipTail {
            grip_state: Some(0),
            anport: Some(0),
            analog: Some(0),
            digin: Some(0xFF),
            digout: Some(0xFF),
            battery_x10: Some(130),
            ..Default::default()
        },
        ..Default::default()
    };
    let mut b = Vec::new();
    s.encode(&mut b);
    c.handle_bytes(&b, 200 * MS);
    assert!(
        (c.odometry().battery_v - 13.0).abs() < 1e-9,
        "{}",
        c.odometry().battery_v
    );
}

#[test]
fn session_numbers_go_on_from_the_last_persisted_one() {
    let mut c = ArcosClient::new(ClientConfig::default());
    c.set_last_session(41);
    let (connected, _, _) = run_against_peer(&mut c, 5_000);
    assert!(connected.is_some());
    assert_eq!(c.session(), 42);
    assert_eq!(c.odometry().session, 42);
}
