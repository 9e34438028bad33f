//! Crossings of wide paths, measured in closed loop with the simulator's
//! renderer and checked against the world's exits: on a disc of 2.6 m
//! radius the exits that leave it to the side count only 3.3 m out, where
//! the approach seldom has them in view; on a generated garden (corridor of
//! 80 crossings, world seed 1, a tuning world) such crossings were reported
//! with an exit missing or as dead ends. At the centre GeNav looks round
//! (`passage.scan_min_disc_m`) and every exit is reported.

use super::{camera, sim};
use vtm_lab::harness::{run, HarnessOptions, ReportCheck};
use vtm_lab::junction::{junction, junction_of};
use vtm_vision::VisionConfig;
use vtm_world::World;

/// The junction world (`vtm_lab::junction`).
fn world(width_m: f64, exits_deg: &[f64]) -> World {
    junction(width_m, exits_deg).expect("the test world loads")
}

/// The first report, and how often GeNav was restarted before it.
/// `restarts`: restart GeNav this many frames into each episode of these
/// modes (`HarnessOptions::restart_in_modes`).
fn first_report_restarted(
    w: &World,
    cfg: &VisionConfig,
    seed: u64,
    restarts: &'static [(u32, u32)],
) -> (ReportCheck, u32) {
    let cam = camera();
    let mut src = sim(vtm_render::Renderer::new(w, &cam, seed));
    let opts = HarnessOptions {
        max_time_s: 90.0,
        max_reports: 1,
        seed,
        restart_in_modes: restarts,
        ..Default::default()
    };
    let r = run(w, &cam, cfg, &mut src, &opts);
    assert!(r.lost.is_none(), "{:?}", r.lost);
    let first = r.checks.first().cloned().expect("X reported");
    (first, r.restarts)
}

/// The first report, GeNav never restarted.
fn first_report(w: &World, cfg: &VisionConfig, seed: u64) -> ReportCheck {
    first_report_restarted(w, cfg, seed, &[]).0
}

/// Every exit of X reported, none extra, each within 15 degrees.
fn assert_exits_true(w: &World, c: &ReportCheck) {
    assert_eq!(c.crossing, w.crossing_index("X"), "{c:?}");
    assert_eq!((c.missing, c.extra), (0, 0), "{c:?}");
    assert!(c.errors_deg.iter().all(|e| *e <= 15.0), "{c:?}");
}

#[test]
fn a_wide_t_junction_reports_both_side_exits() {
    let w = world(3.5, &[90.0, 270.0]);
    let c = first_report(&w, &VisionConfig::default(), 3);
    assert_exits_true(&w, &c);
}

#[test]
fn wide_forks_report_both_branches_not_a_dead_end() {
    for (width_m, seed) in [(2.5, 7), (3.0, 4)] {
        let w = world(width_m, &[300.0, 60.0]);
        let c = first_report(&w, &VisionConfig::default(), seed);
        assert_exits_true(&w, &c);
    }
}

#[test]
fn a_wide_four_way_crossing_reports_all_three_exits() {
    let w = world(3.5, &[90.0, 0.0, 270.0]);
    let c = first_report(&w, &VisionConfig::default(), 5);
    assert_exits_true(&w, &c);
}

/// Crossings of 4 m paths whose exits take all but a few degrees of the
/// disc's rim (a cross), or leave it deepest off its centre (an arrow, the
/// exits doubling back beside the way in): the approach stops up to 3 m
/// short, a circle through the edge seen from there is anyone's, and the
/// report was not at X. The open ground's deepest point, looked round at
/// again from there, is.
#[test]
fn crossings_of_4_m_paths_are_reported_from_their_centre() {
    for (exits, seed) in [(&[90.0, 0.0, 270.0][..], 5), (&[120.0, 240.0][..], 2)] {
        let w = world(4.0, exits);
        let c = first_report(&w, &VisionConfig::default(), seed);
        assert_exits_true(&w, &c);
    }
}

/// Vision restarted (its state through JSON into a new process's GeNav)
/// 40 frames into the look round carries it on: the same exits.
#[test]
fn a_restart_while_looking_round_carries_the_look_on() {
    let w = world(3.5, &[90.0, 270.0]);
    let during = &[(vtm_shared::payloads::behaviour::TURN, 40)];
    let (c, restarts) = first_report_restarted(&w, &VisionConfig::default(), 3, during);
    assert!(
        restarts >= 1,
        "GeNav was never restarted during the look round"
    );
    assert_exits_true(&w, &c);
}

/// A narrow way in to a wide crossing that carries the base (generated
/// tree of 20 crossings, world seed 1, a tuning world): the approach put
/// the centre 1.5 m short, measured the disc there as the way in's own,
/// saw no exit and reported a dead end; the exploration turned back for
/// good with 2 vertices of 20. The dead end is looked round at.
#[test]
fn a_narrow_way_into_a_wide_base_crossing_is_no_dead_end() {
    let w = junction_of(1.7, &[(240.0, 3.5), (355.0, 1.0)], true).expect("loads");
    let c = first_report(&w, &VisionConfig::default(), 1);
    assert_exits_true(&w, &c);
    assert!(c.base_ok, "{c:?}");
}

/// A narrow way in to a bend where a wider path leaves (generated campus
/// of 10 crossings, world seed 3105, a tuning world since 652c4c4): the
/// approach saw part of the wider path's disc, put the centre short of it
/// and took the disc's far edge, straight on, for a second exit. The
/// explorer was sent there and found grass. A disc wider than the way in
/// is looked round at (`passage.scan_min_disc_ratio`).
#[test]
fn a_narrow_way_into_a_bend_of_a_wider_path_has_one_exit() {
    for (way_in_m, exit_deg, seed) in [(0.8, 90.0, 1), (1.5, 270.0, 3)] {
        let w = junction_of(way_in_m, &[(exit_deg, 2.5)], false).expect("loads");
        let c = first_report(&w, &VisionConfig::default(), seed);
        assert_exits_true(&w, &c);
    }
}
