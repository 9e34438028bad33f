//! What GeNav does on frames it cannot see in ([`super::blind`]), on
//! synthetic frames with a robot that executes the commands exactly: a
//! gravel band on grass (quality high), and gravel and grass mixed pixel
//! by pixel (quality low).
use super::tests::{camera, Robot};
use super::*;
use crate::crossing::OdomPose;
use crate::service::description;
use vtm_geom::geometry::wrap_deg;
use vtm_shared::payloads::{behaviour, crossing_flags};

const DT: f64 = 1.0 / 15.0;

const GRAVEL: [u8; 3] = [165, 145, 115];
const GRASS: [u8; 3] = [75, 125, 55];

/// `ground` everywhere, with a gravel band in the middle columns when
/// `path`; a little noise (+-2). `ground` `None`: gravel and grass mixed
/// pixel by pixel, classes vision cannot see regions in.
fn frame(ground: Option<[u8; 3]>, path: bool, seq: u32) -> Vec<u8> {
    let mut f = vec![0u8; 640 * 480 * 3];
    for (k, px) in f.chunks_exact_mut(3).enumerate() {
        let u = k % 640;
        let h = (k as u32).wrapping_mul(2654435761) ^ seq.wrapping_mul(40503);
        let c = match ground {
            _ if path && (220..420).contains(&u) => GRAVEL,
            Some(g) => g,
            None if h.wrapping_mul(2246822519) >> 31 == 1 => GRAVEL,
            None => GRASS,
        };
        for (p, c) in px.iter_mut().zip(c) {
            *p = (c as i32 + (h >> 30) as i32 - 2).clamp(0, 255) as u8;
        }
    }
    f
}

/// A robot at the origin facing `az` (degrees).
fn robot(az: f64) -> Robot {
    Robot {
        az,
        x: 0.0,
        y: 0.0,
        t: 0.0,
    }
}

/// Traversing a path, then frames of mixed classes with no path region in
/// them (a good frame without a path would start a search, turning on the
/// spot): the robot coasts straight, stops after
/// `supervision.low_quality_frames`, stands for `low_quality_wait_s`, then
/// creeps along its heading; it never searches or turns; good frames
/// again end it, and it traverses on.
#[test]
fn frames_it_cannot_see_in_stop_it_then_it_creeps_straight_and_decides_nothing() {
    let cfg = VisionConfig::default();
    let sup = cfg.supervision.clone();
    let mut g = Genav::new(cfg.clone(), camera());
    let mut r = robot(30.0);
    let good = frame(Some(GRASS), true, 1);
    // Fewer frames than crossing detection needs to arm: this band of
    // fixed width in the image widens on the ground.
    for _ in 1..cfg.crossing.arm_frames - 1 {
        let out = r.step(&mut g, &good);
        assert_eq!(out.steering.mode, behaviour::TRAVERSE);
        assert!(g.segmentation_quality() >= sup.min_segmentation_quality);
    }
    let cruising = r.step(&mut g, &good).steering.forward_mps;
    assert!(cruising > 0.1, "{cruising}");
    let blind = frame(None, false, 2);
    let frames = ((sup.low_quality_wait_s + 20.0) / DT) as u32;
    let mut stopped_at = None;
    let mut crept = 0;
    for k in 1..=frames {
        let out = r.step(&mut g, &blind);
        let s = out.steering;
        assert!(g.segmentation_quality() < sup.min_segmentation_quality);
        assert_eq!(s.mode, behaviour::WAIT_SEE, "frame {k}");
        assert!(out.crossing.is_none() && out.fault.is_none());
        assert!(s.turn_rate_radps.abs() <= 0.05, "frame {k} turns: {s:?}");
        if k < sup.low_quality_frames {
            assert_eq!(
                (s.forward_mps, s.turn_rate_radps),
                (cruising, 0.0),
                "coasts"
            );
            continue;
        }
        let since = *stopped_at.get_or_insert(r.t);
        if r.t - since < sup.low_quality_wait_s - DT {
            assert_eq!(
                (s.forward_mps, s.turn_rate_radps),
                (0.0, 0.0),
                "stands at {k}"
            );
        } else if r.t - since > sup.low_quality_wait_s + DT {
            assert_eq!(s.forward_mps, sup.low_quality_creep_mps, "creeps at {k}");
            crept += 1;
        }
    }
    assert!(crept > 100, "{crept}");
    assert!(matches!(g.phase(), Phase::Traverse(_)), "{:?}", g.phase());
    assert_eq!(g.searches(), 0);
    assert!(g.blind());
    assert_eq!(g.low_quality_stops(), 1);
    assert_eq!(g.low_quality_frames(), u64::from(frames));
    assert!(
        (wrap_deg(r.az - 30.0 + 180.0) - 180.0).abs() < 2.0,
        "heading {}",
        r.az
    );
    // Good frames again: still stopped until `good_quality_frames` of them.
    for k in 1..=sup.good_quality_frames + 5 {
        let mode = r.step(&mut g, &good).steering.mode;
        if k < sup.good_quality_frames {
            assert_eq!(mode, behaviour::WAIT_SEE, "good frame {k}");
        } else {
            let on = [behaviour::TRAVERSE, behaviour::APPROACH];
            assert!(on.contains(&mode), "good frame {k}: mode {mode}");
        }
    }
    assert!(!g.blind());
    assert_eq!(g.low_quality_stops(), 1);
}

/// Stopped at a crossing for a decision, frames vision cannot see in;
/// then, sent to an exit that is not there, it reports the crossing again
/// with that exit unavailable: the report is uncertain, and its payload
/// carries `crossing_flags::UNCERTAIN`. The same run with good frames
/// throughout reports without it.
#[test]
fn a_report_made_after_frames_it_could_not_see_in_is_uncertain() {
    let run = |blind_frames: usize| {
        let cfg = VisionConfig::default();
        let mut g = Genav::new(cfg, camera());
        let report = CrossingReport {
            seq: 1,
            exits_azimuth_deg: vec![90.0, 180.0],
            entry_azimuth_deg: Some(270.0),
            odom: OdomPose {
                session: 1,
                ..OdomPose::default()
            },
            compass_azimuth_deg: 90.0,
            ..CrossingReport::default()
        };
        g.state.kept.seq = 1;
        g.set_phase(Phase::Wait(phase::Wait { report }));
        let mut r = robot(89.0);
        let blind = frame(None, false, 5);
        for _ in 0..blind_frames {
            let out = r.step(&mut g, &blind);
            assert_eq!(out.steering.mode, behaviour::WAIT_DECISION);
        }
        g.on_decision(&Decision::Exit {
            seq: 1,
            azimuth_deg: 90.0,
        });
        let path = frame(Some(GRASS), true, 3);
        let grass = frame(Some(GRASS), false, 4);
        for k in 0..2000 {
            let f = if g.mode() == behaviour::TURN && !g.searching() && k < 100 {
                &path
            } else {
                &grass
            };
            if let Some(rep) = r.step(&mut g, f).crossing {
                assert_eq!(rep.unavailable_azimuth_deg, Some(90.0));
                assert_eq!(g.pending_report().map(|p| p.uncertain), Some(rep.uncertain));
                return rep;
            }
        }
        panic!("no new report");
    };
    let sure = run(0);
    assert!(!sure.uncertain);
    assert_eq!(description(&sure, 7).flags & crossing_flags::UNCERTAIN, 0);
    let doubtful = run(5);
    assert!(doubtful.uncertain);
    let d = description(&doubtful, 7);
    assert_ne!(d.flags & crossing_flags::UNCERTAIN, 0);
    assert_ne!(d.flags & crossing_flags::EXIT_UNAVAILABLE, 0);
}
