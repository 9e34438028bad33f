//! The walk's bounds: dead ends, exits reported unavailable and repeated
//! arrivals never loop for ever.

use super::*;
use crate::StrategyKind;

/// A report of exits `exits` with the way in `entry` at `odom`.
pub(super) fn obs(seq: u64, exits: &[f64], entry: f64, odom: [f64; 2]) -> CrossingObs {
    CrossingObs {
        seq,
        exits_deg: exits.to_vec(),
        entry_deg: Some(entry),
        base_seen: false,
        odom_m: odom,
        time_ns: seq * 1_000_000_000,
        uncertain: false,
    }
}

/// Vision failing to find the way back out of a dead end must never end
/// the exploration while exits remain unexplored (seen in the real
/// pipeline: the explorer answered COMPLETE with a half-built map).
#[test]
fn lost_way_back_from_a_dead_end_is_retried_not_completed() {
    for strategy in [StrategyKind::Default, StrategyKind::Paper] {
        let mut e = Explorer::new(ExplorerConfig::new(strategy), 3);
        let d1 = e.on_crossing(&obs(1, &[0.0, 90.0], 180.0, [0.0, 0.0]));
        let Decision::Exit {
            azimuth_deg: a1, ..
        } = d1
        else {
            panic!("{strategy:?}: first decision {d1:?}");
        };
        // Arrive at a dead end 20 m along that exit.
        let back = wrap_deg(a1 + 180.0);
        let far = [20.0 * a1.to_radians().sin(), 20.0 * a1.to_radians().cos()];
        let d2 = e.on_crossing(&obs(2, &[], back, far));
        let Decision::Exit {
            azimuth_deg: a2, ..
        } = d2
        else {
            panic!("{strategy:?}: at the dead end {d2:?}");
        };
        assert!(azimuth_diff_deg(a2, back).abs() < 1.0);
        let d3 = e.on_exit_unavailable(2, a2);
        match d3 {
            Decision::Exit { azimuth_deg, .. } => {
                assert!(
                    azimuth_diff_deg(azimuth_deg, back).abs() < 1.0,
                    "{strategy:?}: {d3:?}"
                )
            }
            Decision::Complete { .. } => {
                panic!("{strategy:?}: completed with unexplored exits")
            }
        }
        assert!(!e.progress().complete);
    }
}

/// Issue 10's livelock: after a base restart vision reported the way
/// back out of a dead end unavailable, the explorer answered that same
/// azimuth, and so on 20 times a second. The only way out is now tried a
/// bounded number of times, then the run ends with a clear failure.
#[test]
fn the_dead_end_livelock_of_issue_10_ends() {
    for strategy in [StrategyKind::Default, StrategyKind::Paper] {
        let mut e = Explorer::new(ExplorerConfig::new(strategy), 3);
        let Decision::Exit {
            azimuth_deg: a1, ..
        } = e.on_crossing(&obs(1, &[0.0, 90.0], 180.0, [0.0, 0.0]))
        else {
            panic!("first decision");
        };
        let back = wrap_deg(a1 + 180.0);
        let far = [20.0 * a1.to_radians().sin(), 20.0 * a1.to_radians().cos()];
        let mut d = e.on_crossing(&obs(2, &[], back, far));
        let mut answers = 0;
        let ended = loop {
            match d {
                Decision::Complete { .. } => break true,
                Decision::Exit { azimuth_deg, .. } if answers < 1000 => {
                    answers += 1;
                    d = e.on_exit_unavailable(2, azimuth_deg);
                }
                Decision::Exit { .. } => break false,
            }
        };
        assert!(
            ended,
            "{strategy:?}: still answering after {answers} reports"
        );
        assert!(
            answers <= MAX_ONLY_WAY_RETRIES + 1,
            "{strategy:?}: {answers}"
        );
        let why = e.failure().expect("a failure, not a completion");
        assert!(why.contains("only way out"), "{why}");
        // The map does not claim to be complete.
        assert!(
            !e.map().complete,
            "{strategy:?}: a given-up map is not complete"
        );
        // A restarted explorer keeps the verdict.
        let e2 = Explorer::from_state_json(&e.to_state_json().unwrap()).unwrap();
        assert!(e2.failure().is_some() && e2.progress().complete);
        assert!(!e2.map().complete);
    }
}

/// Known exits vision cannot find at a crossing (the robot is not where
/// the map says) are skipped, never answered again from there: two
/// explored exits reported unavailable in turn used to alternate forever.
#[test]
fn an_exit_just_reported_unavailable_is_never_answered_again_there() {
    let mut e = Explorer::new(ExplorerConfig::new(StrategyKind::Default), 5);
    // A crossing with three exits besides the way in.
    let mut d = e.on_crossing(&obs(1, &[0.0, 90.0, 270.0], 180.0, [0.0, 0.0]));
    let mut refused: Vec<f64> = Vec::new();
    for _ in 0..20 {
        let Decision::Exit { azimuth_deg, .. } = d else {
            break;
        };
        assert!(
            refused
                .iter()
                .all(|r| azimuth_diff_deg(*r, azimuth_deg).abs() > 1.0),
            "answered {azimuth_deg} again after it was reported unavailable: {refused:?}"
        );
        refused.push(azimuth_deg);
        d = e.on_exit_unavailable(1, azimuth_deg);
    }
    assert!(
        matches!(d, Decision::Complete { .. }),
        "the reports did not end: {d:?}"
    );
    assert!(refused.len() <= MAX_REPEATS as usize, "{refused:?}");
}

/// Arrivals again and again at the same place with nothing new end the run.
#[test]
fn the_same_arrival_over_and_over_ends_the_run() {
    let mut e = Explorer::new(ExplorerConfig::new(StrategyKind::Default), 5);
    let mut d = e.on_crossing(&obs(1, &[0.0, 90.0], 180.0, [0.0, 0.0]));
    let mut n = 1;
    while let Decision::Exit { .. } = d {
        n += 1;
        assert!(n < 100, "never ends");
        d = e.on_crossing(&obs(n, &[], 45.0, [0.1, 0.0]));
    }
    assert!(
        e.failure().is_some_and(|w| w.contains("same place")),
        "{:?}",
        e.failure()
    );
}

/// Recorded from the real vision on a held-out generated lattice
/// (issue 13, `gen-lattice-40-s5` seed 1, reports 26, 38, 74-76): a
/// five-exit crossing W known from an earlier report, the robot leaves
/// U by its exit at 44.6 degrees toward W and vision loses the path
/// 4.7 m short of W, reporting a dead end with the way in at 213.1
/// (W's unexplored exit back to U is at 211.2). Before, the dead end
/// was a 41st vertex for 40 crossings. It is W: the edge is linked, the
/// robot drives back, no vertex is added, and the next arrival at U is U.
#[test]
fn a_dead_end_short_of_a_known_crossing_is_that_crossing() {
    use crate::model::Graph;
    let mut g = Graph::default();
    let mut vertex =
        |pos: [f64; 2], slots: &[(f64, Option<VertexId>)]| g.test_vertex(pos, slots, 2);
    // U's and W's other neighbours (far away; only their ids matter).
    let n: Vec<VertexId> = (0..6)
        .map(|i| vertex([100.0 + 20.0 * i as f64, 100.0], &[(0.0, None)]))
        .collect();
    let u = vertex(
        [-39.3, 24.6],
        &[
            (51.0, None),
            (89.0, Some(n[0])),
            (149.0, Some(n[1])),
            (268.0, Some(n[2])),
            (331.0, Some(n[3])),
        ],
    );
    let w = vertex(
        [-31.0, 38.7],
        &[
            (20.0, None),
            (86.9, Some(n[4])),
            (211.2, None),
            (271.3, Some(n[5])),
            (330.5, None),
        ],
    );
    let vertices = g.alive().count();
    let mut e = Explorer::new(ExplorerConfig::new(StrategyKind::Default), 5);
    e.walk.g = g;
    e.walk.at = Some(u);
    e.walk.at_odom = [-39.86, 24.99];
    e.walk.last = Some((
        74,
        Decision::Exit {
            seq: 74,
            azimuth_deg: 44.6,
        },
    ));
    e.walk.leg = Some(Leg {
        from: u,
        azimuth_deg: 44.6,
        odom_m: [-39.86, 24.99],
        length_m: 0.0,
        time_ns: 0,
    });
    let d = e.on_crossing(&obs(75, &[], 213.1, [-33.38, 34.29]));
    assert!(
        matches!(d, Decision::Exit { azimuth_deg, .. } if (azimuth_deg - 213.1).abs() < 1e-9),
        "{d:?}"
    );
    assert_eq!(e.at_vertex(), Some(w));
    let g = &e.walk.g;
    assert_eq!(g.alive().count(), vertices, "a vertex was added");
    let ku = g.slot_near(u, 44.6, 20.0).unwrap();
    let kw = g.slot_near(w, 213.1, 20.0).unwrap();
    assert_eq!((g[u].slots[ku].to, g[w].slots[kw].to), (Some(w), Some(u)));
    // W itself is not moved to the dead end, nor counted as reported.
    assert_eq!((g[w].pos, g[w].reports), ([-31.0, 38.7], 2));
    // The way back is its only way out: retried, not replaced by
    // W's other exits (which the robot, short of W, cannot see).
    let d = e.on_exit_unavailable(75, 213.1);
    assert!(
        matches!(d, Decision::Exit { azimuth_deg, .. } if (azimuth_deg - 213.1).abs() < 1e-9),
        "{d:?}"
    );
    // Back at U (report 76): U, along the edge just linked.
    let d = e.on_crossing(&obs(
        76,
        &[80.6, 142.9, 270.4, 337.5],
        33.8,
        [-39.17, 25.68],
    ));
    assert!(matches!(d, Decision::Exit { .. }), "{d:?}");
    assert_eq!(e.at_vertex(), Some(u));
    assert_eq!(e.walk.g.alive().count(), vertices, "a vertex was added");
    // And the state survives a restart.
    let e2 = Explorer::from_state_json(&e.to_state_json().unwrap()).unwrap();
    assert_eq!(e2.at_vertex(), Some(u));
}

/// A state written before the run budget, the spurious-report count and
/// the dead-end verification existed loads, with them at their defaults.
#[test]
fn a_state_without_the_budget_fields_loads() {
    let mut e = Explorer::new(ExplorerConfig::new(StrategyKind::Default), 2);
    e.on_crossing(&obs(1, &[0.0, 90.0], 180.0, [0.0, 0.0]));
    let mut v: serde_json::Value = serde_json::from_str(&e.to_state_json().unwrap()).unwrap();
    for key in ["explored_max", "stale", "failed_at"] {
        assert!(
            v["walk"].as_object_mut().unwrap().remove(key).is_some(),
            "{key}"
        );
    }
    assert!(v["walk"]["g"]
        .as_object_mut()
        .unwrap()
        .remove("spurious_found")
        .is_some());
    let cfg = v["strategy"]["Default"]["cfg"].as_object_mut().unwrap();
    assert!(cfg.remove("verify_dead_ends").is_some());
    let back = Explorer::from_state_json(&v.to_string()).unwrap();
    assert_eq!(back.map(), e.map());
    assert_eq!(back.config(), e.config());
}

/// Drives a path with a dead end at each end, the robot starting at its
/// middle heading north, to the end of the exploration; `base_at_south`
/// says whether vision sees the base at the south end. Returns the map.
fn two_dead_ends(strategy: StrategyKind, base_at_south: bool) -> TopoMap {
    let mut e = Explorer::new(ExplorerConfig::new(strategy), 3);
    // North end, 10 m ahead: a dead end, the way back south.
    let d = e.on_crossing(&obs(1, &[], 180.0, [0.0, 10.0]));
    assert!(
        matches!(d, Decision::Exit { azimuth_deg, .. } if azimuth_diff_deg(azimuth_deg, 180.0).abs() < 1.0),
        "{strategy:?}: at the north end {d:?}"
    );
    // South end, 20 m back: a dead end, the way back north.
    let mut south = obs(2, &[], 0.0, [0.0, -10.0]);
    south.base_seen = base_at_south;
    let d = e.on_crossing(&south);
    assert!(
        matches!(d, Decision::Complete { .. }),
        "{strategy:?}: both ends seen, the only path driven: {d:?}"
    );
    assert!(e.progress().complete, "{strategy:?}");
    e.map()
}

/// A world has a base. An exploration that ends without vision ever
/// seeing it (a missed blob) must not hand out a complete map: the map
/// says it is incomplete, so that it is never a wrong map asserted (seen
/// in a generated campus world: every exit explored, no base, complete).
#[test]
fn a_map_finished_without_seeing_the_base_is_not_complete() {
    for strategy in [StrategyKind::Default, StrategyKind::Paper] {
        let seen = two_dead_ends(strategy, true);
        assert!(seen.complete, "{strategy:?}: base seen: {seen:?}");
        assert_eq!(seen.vertices.len(), 2, "{strategy:?}");
        assert!(seen.base.is_some(), "{strategy:?}");
        let missed = two_dead_ends(strategy, false);
        assert_eq!(missed.base, None, "{strategy:?}");
        assert_eq!(missed.vertices.len(), 2, "{strategy:?}");
        assert!(!missed.complete, "{strategy:?}: no base, yet complete");
    }
}
