use super::*;
use nalgebra::Vector2;
use vtm_vision::genav::phase::Depart;

use crate::vision_errors::{SIDE_EXIT_DEG, WRONG_ANGLE_DEG};

fn report(seq: u64, exits: &[f64], entry: f64) -> CrossingReport {
    CrossingReport {
        seq,
        time_ns: 0,
        exits_azimuth_deg: exits.to_vec(),
        entry_azimuth_deg: Some(entry),
        base_seen: false,
        dead_end: false,
        unavailable_azimuth_deg: None,
        odom: OdomPose::default(),
        dr_east_m: 0.0,
        dr_north_m: 0.0,
        compass_azimuth_deg: 0.0,
        uncertain: false,
    }
}

fn traversing() -> Phase {
    Phase::default()
}

fn departing() -> Phase {
    Phase::Depart(Depart {
        start: Vector2::zeros(),
        centre: Vector2::zeros(),
        target_deg: 90.0,
        report: report(1, &[90.0], 270.0),
    })
}

/// Vision's report `v` handed over and decided on (heading `az`): the
/// explorer's version of it.
fn decided(inj: &mut Injector, v: u64, exits: &[f64], entry: f64, az: f64) -> CrossingReport {
    let Route::Explorer(out) = inj.on_report(&report(v, exits, entry)) else {
        panic!("report {v} missed")
    };
    inj.to_vision(Decision::Exit {
        seq: out.seq,
        azimuth_deg: az,
    })
    .expect("a decision on one of vision's reports reaches vision");
    out
}

/// The report made once vision drove 5.1 m east, heading `heading`.
fn made_after_5_m(inj: &mut Injector, heading: f64) -> Option<Made> {
    let odom = OdomPose::default();
    assert!(inj
        .poll(&traversing(), [0.0, 0.0], odom, heading, 0)
        .is_none());
    assert!(inj
        .poll(&traversing(), [1.9, 0.0], odom, heading, 0)
        .is_none());
    inj.poll(&traversing(), [5.1, 0.0], odom, heading, 7)
}

fn only(errors: impl FnOnce(&mut VisionErrors)) -> VisionErrors {
    let mut e = VisionErrors::NONE;
    errors(&mut e);
    e
}

#[test]
fn without_errors_reports_pass_unchanged_and_decisions_map_back() {
    let mut inj = Injector::new(VisionErrors::NONE, 1);
    for v in [3u64, 4, 7] {
        let rep = report(v, &[10.0, 100.0], 190.0);
        let Route::Explorer(out) = inj.on_report(&rep) else {
            panic!("a report was missed without errors")
        };
        assert_eq!(out.exits_azimuth_deg, rep.exits_azimuth_deg);
        let d = inj.to_vision(Decision::Exit {
            seq: out.seq,
            azimuth_deg: 100.0,
        });
        assert_eq!(
            d,
            Some(Decision::Exit {
                seq: v,
                azimuth_deg: 100.0
            })
        );
    }
    assert_eq!(inj.counts, InjectedCounts::default());
    let odom = OdomPose::default();
    assert!(inj.poll(&traversing(), [50.0, 0.0], odom, 0.0, 0).is_none());
}

#[test]
fn a_missed_crossing_goes_straight_on_without_the_explorer() {
    let mut inj = Injector::new(only(|e| e.miss_p = 1.0), 1);
    // Arrived heading north (entry seen at 180): straight on is ~0.
    let r = inj.on_report(&report(5, &[85.0, 355.0, 270.0], 180.0));
    assert_eq!(
        r,
        Route::Vision(Decision::Exit {
            seq: 5,
            azimuth_deg: 355.0
        })
    );
    assert_eq!(inj.counts.missed, 1);
}

#[test]
fn spurious_reports_come_mid_path_and_their_answers_never_reach_vision() {
    let mut inj = Injector::new(only(|e| e.spurious_p = 1.0), 2);
    decided(&mut inj, 1, &[90.0], 270.0, 90.0);
    let odom = OdomPose::default();
    assert!(inj
        .poll(&Phase::Complete, [9.0, 0.0], odom, 90.0, 0)
        .is_none());
    let Some(Made::DriveOn(sp)) = made_after_5_m(&mut inj, 90.0) else {
        panic!("no two-way report")
    };
    assert_eq!(sp.exits_azimuth_deg, vec![90.0]);
    assert_eq!(sp.entry_azimuth_deg, Some(270.0));
    assert_eq!(sp.seq, 2);
    assert_eq!(inj.counts.spurious, 1);
    assert_eq!(
        inj.to_vision(Decision::Exit {
            seq: 2,
            azimuth_deg: 90.0
        }),
        None
    );
    // Vision's next report is the explorer's number 3.
    let Route::Explorer(next) = inj.on_report(&report(2, &[0.0], 180.0)) else {
        panic!()
    };
    assert_eq!(next.seq, 3);
}

#[test]
fn an_added_exit_is_clear_of_the_real_ones() {
    let mut inj = Injector::new(only(|e| e.wrong_count_p = 1.0), 3);
    for v in 1..50 {
        let rep = report(v, &[0.0], 180.0);
        let Route::Explorer(out) = inj.on_report(&rep) else {
            panic!()
        };
        assert_eq!(out.exits_azimuth_deg.len(), 2, "{out:?}");
        let added = out.exits_azimuth_deg[1];
        assert!(azimuth_diff_deg(added, 0.0).abs() >= FAKE_EXIT_CLEARANCE_DEG);
        assert!(azimuth_diff_deg(added, 180.0).abs() >= FAKE_EXIT_CLEARANCE_DEG);
    }
    assert_eq!(inj.counts.added_exits, 49);
}

/// A spurious three- or four-way crossing: vision stops for it (the report
/// in its numbering, far from its own), the explorer gets it with the
/// next number, the explorer's answer reaches vision, and vision's
/// unavailable answer for a side exit goes back under a new number.
#[test]
fn a_spurious_branch_stops_vision_and_its_side_exits_are_answered_by_vision() {
    let mut inj = Injector::new(only(|e| e.spurious_branch_p = 1.0), 4);
    decided(&mut inj, 1, &[90.0], 270.0, 90.0);
    let Some(Made::Stop { vision, explorer }) = made_after_5_m(&mut inj, 90.0) else {
        panic!("no branch")
    };
    assert_eq!(inj.counts.spurious_branches, 1);
    assert!(vision.seq > MADE_SEQ_BASE);
    assert_eq!(explorer.seq, 2);
    assert_eq!((explorer.dr_east_m, explorer.time_ns), (5.1, 7));
    let exits = &explorer.exits_azimuth_deg;
    assert!(matches!(exits.len(), 2 | 3), "{exits:?}");
    assert_eq!(exits[0], 90.0);
    assert_eq!(explorer.entry_azimuth_deg, Some(270.0));
    assert!(!explorer.dead_end);
    for side in &exits[1..] {
        assert!(SIDE_EXIT_DEG.contains(&azimuth_diff_deg(*side, 90.0).abs()));
    }
    let side = exits[1];
    assert_eq!(
        inj.to_vision(Decision::Exit {
            seq: 2,
            azimuth_deg: side
        }),
        Some(Decision::Exit {
            seq: vision.seq,
            azimuth_deg: side
        })
    );
    // Vision found no path there: its own next report, unavailable.
    let mut answer = vision.clone();
    answer.seq = 2;
    answer.unavailable_azimuth_deg = Some(side);
    let Route::Explorer(out) = inj.on_report(&answer) else {
        panic!()
    };
    assert_eq!(out.seq, 3);
    assert_eq!(out.unavailable_azimuth_deg, Some(side));
}

#[test]
fn three_and_four_way_branches_both_come() {
    let mut inj = Injector::new(only(|e| e.spurious_branch_p = 1.0), 5);
    let mut sizes = [0u32; 4];
    for v in 1..=60 {
        decided(&mut inj, v, &[90.0], 270.0, 90.0);
        let Some(Made::Stop { explorer, .. }) = made_after_5_m(&mut inj, 90.0) else {
            panic!()
        };
        sizes[explorer.exits_azimuth_deg.len()] += 1;
    }
    assert_eq!(inj.counts.spurious_branches, 60);
    assert!(sizes[2] > 10 && sizes[3] > 10, "{sizes:?}");
}

#[test]
fn a_spurious_dead_end_has_only_the_way_back() {
    let mut inj = Injector::new(only(|e| e.spurious_end_p = 1.0), 6);
    decided(&mut inj, 1, &[0.0], 180.0, 0.0);
    let Some(Made::Stop { explorer, vision }) = made_after_5_m(&mut inj, 0.0) else {
        panic!("no dead end")
    };
    assert!(explorer.exits_azimuth_deg.is_empty());
    assert!(explorer.dead_end);
    assert_eq!(explorer.entry_azimuth_deg, Some(180.0));
    assert_eq!(inj.counts.spurious_ends, 1);
    let back = Decision::Exit {
        seq: explorer.seq,
        azimuth_deg: 180.0,
    };
    assert_eq!(
        inj.to_vision(back),
        Some(Decision::Exit {
            seq: vision.seq,
            azimuth_deg: 180.0
        })
    );
}

#[test]
fn an_exit_at_a_wrong_angle_is_off_by_twenty_to_sixty_degrees() {
    let mut inj = Injector::new(only(|e| e.wrong_angle_p = 1.0), 7);
    let truth = [10.0, 100.0];
    for v in 1..=40 {
        let Route::Explorer(out) = inj.on_report(&report(v, &truth, 280.0)) else {
            panic!()
        };
        let off: Vec<f64> = out
            .exits_azimuth_deg
            .iter()
            .zip(truth)
            .map(|(a, t)| azimuth_diff_deg(*a, t).abs())
            .filter(|d| *d > 1e-9)
            .collect();
        assert_eq!(off.len(), 1, "{out:?}");
        assert!(WRONG_ANGLE_DEG.contains(&off[0]), "{out:?}");
        assert_eq!(out.entry_azimuth_deg, Some(280.0));
    }
    assert_eq!(inj.counts.wrong_angles, 40);
    // Vision's unavailable answers are never altered.
    let mut answer = report(41, &truth, 280.0);
    answer.unavailable_azimuth_deg = Some(190.0);
    let Route::Explorer(out) = inj.on_report(&answer) else {
        panic!()
    };
    assert_eq!(out.exits_azimuth_deg, truth);
    assert_eq!(inj.counts.wrong_angles, 40);
}

/// A crossing reported twice: the report the explorer got, again with a
/// new number, once the robot is 0.5-2 m on (departing counts), where it
/// is then; vision stops for it; the answer to the repeat is not repeated.
#[test]
fn a_crossing_reported_twice_repeats_its_report_once_the_robot_moved_on() {
    let mut inj = Injector::new(only(|e| e.repeat_p = 1.0), 8);
    let first = decided(&mut inj, 1, &[90.0, 0.0], 270.0, 90.0);
    let odom = OdomPose::default();
    assert!(inj.poll(&departing(), [0.4, 0.0], odom, 90.0, 0).is_none());
    let made = inj.poll(&departing(), [2.01, 0.0], odom, 91.0, 5);
    let Some(Made::Stop { vision, explorer }) = made else {
        panic!("no repeat")
    };
    assert_eq!(inj.counts.repeated, 1);
    assert_eq!(explorer.seq, 2);
    assert!(vision.seq > MADE_SEQ_BASE);
    assert_eq!(explorer.exits_azimuth_deg, first.exits_azimuth_deg);
    assert_eq!(explorer.entry_azimuth_deg, first.entry_azimuth_deg);
    assert_eq!(
        (
            explorer.dr_east_m,
            explorer.compass_azimuth_deg,
            explorer.time_ns
        ),
        (2.01, 91.0, 5)
    );
    let on = Decision::Exit {
        seq: 2,
        azimuth_deg: 90.0,
    };
    assert!(inj.to_vision(on).is_some());
    assert!(inj.poll(&departing(), [9.0, 0.0], odom, 90.0, 9).is_none());
    assert_eq!(inj.counts.repeated, 1);
}

/// The `every` profile over a scripted run of 3000 crossings: each shape
/// happens at about its rate and the counts count them; the same seed
/// gives the same reports.
#[test]
fn every_shape_is_injected_and_counted_deterministically() {
    let script = |seed: u64| {
        let mut inj = Injector::new(VisionErrors::EVERY, seed);
        let mut made = Vec::new();
        let odom = OdomPose::default();
        for v in 1..=3000u64 {
            let x = v as f64 * 100.0;
            let mut rep = report(v, &[80.0, 170.0], 260.0);
            rep.dr_east_m = x;
            let Route::Explorer(out) = inj.on_report(&rep) else {
                continue;
            };
            inj.to_vision(Decision::Exit {
                seq: out.seq,
                azimuth_deg: 80.0,
            });
            for d in [1.0, 3.0, 6.0] {
                if let Some(m) = inj.poll(&traversing(), [x + d, 0.0], odom, 80.0, v) {
                    made.push(m);
                }
            }
        }
        (inj.counts, made)
    };
    let (counts, made) = script(9);
    let c = counts;
    for (name, n) in [
        ("missed", c.missed),
        ("two-way", c.spurious),
        ("dropped", c.dropped_exits),
        ("added", c.added_exits),
        ("branches", c.spurious_branches),
        ("dead ends", c.spurious_ends),
        ("wrong angles", c.wrong_angles),
        ("repeated", c.repeated),
    ] {
        // About 2% of 3000 (wrong counts split between dropped and added).
        assert!((10..=100).contains(&n), "{name}: {n} in {c:?}");
    }
    let stops = made
        .iter()
        .filter(|m| matches!(m, Made::Stop { .. }))
        .count();
    assert_eq!(
        stops as u32,
        c.spurious_branches + c.spurious_ends + c.repeated
    );
    assert_eq!(made.len() as u32 - stops as u32, c.spurious);
    assert_eq!(script(9), (counts, made));
}
