//! The stepped pipeline runs vision's input policy
//! ([`vtm_vision::intake::Intake`]) as `vtm-vision` does: a compass whose
//! last reading is further than `supervision.compass_timeout_s` from the
//! frame is no compass, and vision stops the robot.

use super::*;

/// The shipped default world with the robot 4 m short of the crossing its
/// start path leads to.
fn short_of_a_crossing() -> World {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../worlds/default.toml");
    let mut world = World::load(std::path::Path::new(path)).unwrap();
    let s = &mut world.start;
    s.fraction = (1.0 - 4.0 / world.paths[s.path].length_m).max(0.0);
    world
}

/// 40 s from 4 m short of a crossing, the compass sending words at
/// `rate_hz`, vision's compass timeout `timeout_s`: the crossings of the
/// world nearest to the robot at each report.
fn reported(rate_hz: f64, timeout_s: f64) -> Vec<usize> {
    let mut cfg = RunConfig::new(StrategyKind::Default, 2);
    cfg.max_sim_s = 40.0;
    cfg.sensors.compass.rate_hz = rate_hz;
    cfg.vision.supervision.compass_timeout_s = timeout_s;
    let out = run(&short_of_a_crossing(), &CameraModel::default(), &cfg);
    out.reports.iter().map(|r| r.crossing).collect()
}

/// With the compass at its rate the robot reaches the crossing and reports
/// it there; with the compass silent after its first word (one word every
/// 100 s) it stops within the timeout and reports nothing; with that same
/// compass and a timeout longer than the run, the stale reading is taken
/// and the crossing reported again: the timeout is what stopped it.
#[test]
fn a_compass_silent_for_longer_than_the_timeout_stops_the_stepped_robot() {
    let ahead = short_of_a_crossing().start.toward;
    assert_eq!(reported(8.0, 1.0).first(), Some(&ahead), "at the rate");
    assert_eq!(reported(0.01, 1.0), Vec::<usize>::new(), "silent");
    assert_eq!(reported(0.01, 200.0).first(), Some(&ahead), "tolerated");
}
