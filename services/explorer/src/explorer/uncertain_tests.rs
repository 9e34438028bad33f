//! Reports vision made while it could not see well (`uncertain`): their
//! vertex is doubted unless reports from different ways in agree on it
//! (`MetricConfig::uncertain_agreeing_reports`).

use super::*;
use crate::{MetricConfig, StrategyKind};
use vtm_geom::geometry::wrap_deg;

/// [`super::dead_end_tests::obs`], made when vision could not see well.
fn obs(seq: u64, exits: &[f64], entry: f64, odom: [f64; 2]) -> CrossingObs {
    CrossingObs {
        uncertain: true,
        ..super::dead_end_tests::obs(seq, exits, entry, odom)
    }
}

fn exit(d: Decision) -> f64 {
    match d {
        Decision::Exit { azimuth_deg, .. } => azimuth_deg,
        other => panic!("not an exit: {other:?}"),
    }
}

/// A T crossing X (exits 0, 90, 180 degrees) reported uncertain on the way
/// in from the south, then a dead end 20 m along the exit the explorer
/// took, then X again uncertain on the way back, showing `again` of the
/// exits that are not the way in: X's doubt after that second report.
fn doubt_at_x(cfg: MetricConfig, again: impl Fn(&[f64]) -> Vec<f64>) -> Option<String> {
    let mut e = Explorer::new(ExplorerConfig::Default(cfg), 5);
    let a1 = exit(e.on_crossing(&obs(1, &[0.0, 90.0], 180.0, [0.0, 0.0])));
    let far = [20.0 * a1.to_radians().sin(), 20.0 * a1.to_radians().cos()];
    let back = exit(e.on_crossing(&obs(2, &[], wrap_deg(a1 + 180.0), far)));
    assert!(
        (wrap_deg(back - a1) - 180.0).abs() < 1.0,
        "back {back}, out {a1}"
    );
    let others: Vec<f64> = [0.0, 90.0, 180.0]
        .into_iter()
        .filter(|a| (wrap_deg(a - a1 + 180.0) - 180.0).abs() > 1.0)
        .collect();
    e.on_crossing(&obs(3, &again(&others), a1, [0.0, 0.0]));
    let map = e.map();
    assert_eq!(map.vertices.len(), 2, "{map:?}");
    map.vertices[0].doubt.clone()
}

#[test]
fn two_uncertain_reports_from_different_ways_in_that_agree_are_not_doubted() {
    let ExplorerConfig::Default(cfg) = ExplorerConfig::new(StrategyKind::Default) else {
        panic!("the default strategy's config");
    };
    assert_eq!(doubt_at_x(cfg, |o| o.to_vec()), None);
    // One of X's exits missing from the second report: they disagree.
    let why = doubt_at_x(cfg, |o| o[..1].to_vec()).expect("doubted");
    assert!(why.contains("could not see well"), "{why}");
    // Agreement not counted: always doubted.
    let never = MetricConfig {
        uncertain_agreeing_reports: 0,
        ..cfg
    };
    let why = doubt_at_x(never, |o| o.to_vec()).expect("doubted");
    assert!(why.contains("could not see well"), "{why}");
}
