//! Each rule of vision's input policy ([`vtm_vision::intake`]) against
//! what it must do.

use vtm_geom::CameraModel;
use vtm_shared::payloads::{
    behaviour, compass_flags, decision_kind, CompassHeading, ExitDecision, Odometry,
};
use vtm_vision::genav::phase::Wait;
use vtm_vision::genav::Phase;
use vtm_vision::intake::{Answers, Intake, RateLimit, Taken};
use vtm_vision::{CrossingReport, Genav, InputFault, OdomPose, SteeringCmd, VisionConfig};

const S: u64 = 1_000_000_000;

fn intake() -> Intake {
    Intake::new(&VisionConfig::default(), S / 2)
}

fn compass(azimuth_deg: f64, time_ns: u64, valid: bool) -> CompassHeading {
    CompassHeading {
        time_ns,
        azimuth_deg,
        flags: if valid { compass_flags::VALID } else { 0 },
        ..Default::default()
    }
}

/// A gravel band ahead on grass: a path to follow.
fn path_frame() -> Vec<u8> {
    let mut f = vec![0u8; 640 * 480 * 3];
    for (k, px) in f.chunks_exact_mut(3).enumerate() {
        let n = ((k as u32).wrapping_mul(2654435761) >> 28) as i32 - 8;
        let c = if (220..420).contains(&(k % 640)) {
            [165, 145, 115]
        } else {
            [75, 125, 55]
        };
        for (p, c) in px.iter_mut().zip(c) {
            *p = (c + n).clamp(0, 255) as u8;
        }
    }
    f
}

fn genav() -> Genav {
    Genav::new(VisionConfig::default(), CameraModel::default())
}

/// A compass reading older (or newer) than the timeout is no reading:
/// GeNav stops the robot for a silent compass; within it, it drives.
#[test]
fn a_stale_compass_reading_stops_steering() {
    let mut i = intake();
    i.compass(&compass(10.0, 2 * S, true));
    i.odometry(&Odometry {
        session: 1,
        ..Default::default()
    });
    assert_eq!(i.step_input(3 * S).compass_deg, Some(10.0), "1 s old");
    assert_eq!(i.step_input(S).compass_deg, Some(10.0), "1 s ahead");
    assert_eq!(i.step_input(3 * S + 1).compass_deg, None, "older");
    assert_eq!(i.step_input(S - 1).compass_deg, None, "further ahead");
    let frame = path_frame();
    let mut g = genav();
    let out = g.step(&frame, &i.step_input(2 * S + S / 2));
    assert_eq!(out.fault, None);
    assert!(out.steering.forward_mps > 0.0, "{out:?}");
    let out = g.step(&frame, &i.step_input(4 * S));
    assert_eq!(out.fault, Some(InputFault::CompassSilent));
    assert_eq!(out.steering, SteeringCmd::stop(behaviour::FAULT));
}

/// An invalid or non-finite reading never replaces the last valid one.
#[test]
fn only_valid_compass_readings_are_kept() {
    let mut i = intake();
    assert_eq!(i.step_input(0).compass_deg, None, "none yet");
    i.compass(&compass(20.0, S, true));
    i.compass(&compass(99.0, S + 1, false));
    i.compass(&compass(f64::NAN, S + 2, true));
    assert_eq!(i.step_input(S).compass_deg, Some(20.0));
    assert_eq!(i.step_input(S).odom, None, "no odometry yet");
}

/// No frame yet, or none for longer than the timeout: a stop is due.
#[test]
fn frames_gone_stale_call_for_a_stop() {
    let mut i = intake();
    assert!(i.frames_stale(0), "no frame yet");
    i.frame_arrived(10 * S);
    assert!(!i.frames_stale(10 * S));
    assert!(!i.frames_stale(10 * S + S / 2), "at the timeout");
    assert!(i.frames_stale(10 * S + S / 2 + 1), "past it");
    i.frame_arrived(11 * S);
    assert!(!i.frames_stale(11 * S + S / 4));
}

fn waiting(seq: u64) -> Genav {
    let mut g = genav();
    let report = CrossingReport {
        seq,
        time_ns: 0,
        exits_azimuth_deg: vec![90.0, 270.0],
        entry_azimuth_deg: Some(180.0),
        base_seen: false,
        dead_end: false,
        unavailable_azimuth_deg: None,
        odom: OdomPose::default(),
        dr_east_m: 0.0,
        dr_north_m: 0.0,
        compass_azimuth_deg: 0.0,
        uncertain: false,
    };
    g.set_phase(Phase::Wait(Wait { report }));
    g
}

fn exit_msg(session: u64, crossing_seq: u64, kind: u32) -> ExitDecision {
    ExitDecision {
        vision_session: session,
        crossing_seq,
        kind,
        azimuth_deg: 90.0,
        ..Default::default()
    }
}

/// Steering is numbered from 1 and names the crossing whose decision it
/// carries out: none before a decision, the decided one after it, none
/// again from the next report on.
#[test]
fn steering_is_numbered_and_names_the_decision_carried_out() {
    let mut i = intake();
    let mut g = waiting(4);
    let cmd = SteeringCmd::stop(behaviour::WAIT_DECISION);
    let a = Answers {
        frame_seq: 9,
        capture_ns: 5,
        received_ns: 6,
    };
    let s1 = i.steering(&cmd, 5, Some(a), 7);
    assert_eq!((s1.seq, s1.crossing_seq), (1, 0));
    assert_eq!((s1.frame_seq, s1.frame_capture_ns), (9, 5));
    assert_eq!((s1.frame_received_ns, s1.vision_done_ns), (6, 7));
    let taken = i.decision(&mut g, &exit_msg(77, 4, decision_kind::EXIT), 77);
    assert!(matches!(taken, Taken::CarriedOut(_)), "{taken:?}");
    assert!(g.pending_report().is_none());
    let s2 = i.steering(&cmd, 8, None, 8);
    assert_eq!((s2.seq, s2.crossing_seq, s2.frame_seq), (2, 4, 0));
    i.reported();
    assert_eq!(i.steering(&cmd, 9, None, 9).crossing_seq, 0);
}

/// A decision of another session, of an unknown kind or for another
/// report changes nothing.
#[test]
fn decisions_not_for_the_pending_report_are_ignored() {
    let mut i = intake();
    let mut g = waiting(4);
    let other = i.decision(&mut g, &exit_msg(1, 4, decision_kind::EXIT), 77);
    assert_eq!(other, Taken::OtherSession);
    let unknown = i.decision(&mut g, &exit_msg(77, 4, 99), 77);
    assert_eq!(unknown, Taken::UnknownKind(99));
    let stale = i.decision(&mut g, &exit_msg(77, 3, decision_kind::EXIT), 77);
    assert!(matches!(stale, Taken::NotPending(_)), "{stale:?}");
    assert_eq!(g.pending_report().map(|r| r.seq), Some(4));
    assert_eq!(i.carrying_out(), 0);
}

/// One warning per period, then the count of those suppressed meanwhile.
#[test]
fn a_recurring_warning_is_rate_limited_with_a_count() {
    let mut r = RateLimit::new(2 * S);
    assert_eq!(r.admit(S), Some(0), "the first");
    assert_eq!(r.admit(S + 1), None);
    assert_eq!(r.admit(2 * S), None);
    assert_eq!(r.admit(3 * S - 1), None);
    assert_eq!(
        r.admit(3 * S),
        Some(3),
        "a period on, with the 3 suppressed"
    );
    assert_eq!(r.admit(6 * S), Some(0));
}
