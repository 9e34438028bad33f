//! Behaviour of both strategies against ground truth (the simulated world
//! and the scorer), on abstract graphs and the shipped worlds.

use vtm_explorer::{to_dot, to_svg, CrossingObs, Decision, Explorer, ExplorerConfig, StrategyKind};
use vtm_lab::graphsim::{run, start_of, OdomDrift, SimConfig, SimStart, VisionErrors};
use vtm_world::score::GroundTruth;
use vtm_world::World;

#[path = "explore/generated.rs"]
mod generated;

fn exact() -> SimConfig {
    SimConfig::new(VisionErrors::NONE, OdomDrift::NONE)
}

fn world(name: &str) -> World {
    let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../worlds")
        .join(format!("{name}.toml"));
    World::load(&p).unwrap_or_else(|e| panic!("{e}"))
}

/// A tree of 7 crossings: a hub with three branches, two of them forking.
fn tree() -> GroundTruth {
    GroundTruth::straight(
        &[
            [0.0, 0.0],
            [20.0, 0.0],
            [0.0, 20.0],
            [-20.0, 0.0],
            [35.0, 10.0],
            [35.0, -10.0],
            [-5.0, 38.0],
        ],
        &[(0, 1), (0, 2), (0, 3), (1, 4), (1, 5), (2, 6)],
        3,
    )
}

/// A loop of four (away from the base) with a tail to the base and a chord.
fn loopy() -> GroundTruth {
    GroundTruth::straight(
        &[
            [0.0, 0.0],
            [20.0, 0.0],
            [20.0, 20.0],
            [0.0, 20.0],
            [-15.0, -5.0],
        ],
        &[(0, 1), (1, 2), (2, 3), (3, 0), (0, 4), (1, 3)],
        4,
    )
}

fn start(from: usize, toward: usize, path: usize) -> SimStart {
    SimStart {
        from,
        toward,
        path,
        fraction: 0.5,
    }
}

#[test]
fn paper_explores_a_tree_in_at_most_2n_steps() {
    let t = tree();
    let n = t.exits.len() as u64;
    for seed in 0..20 {
        let r = run(
            &t,
            start(3, 0, 2),
            ExplorerConfig::new(StrategyKind::Paper),
            seed,
            &exact(),
        );
        assert!(r.correct, "seed {seed}: {:?}", r.score.reasons);
        assert!(
            r.traversals <= 2 * n,
            "seed {seed}: {} steps for n = {n}",
            r.traversals
        );
    }
}

#[test]
fn paper_merging_on_base_sighting_recovers_loops() {
    // Crossings look alike, so the paper strategy gives every crossing reached
    // by an unexplored exit a new vertex; the loop away from the base is closed
    // only by merging when the base is seen. A correct map therefore needs base
    // merges that folded the duplicates: at least one per run.
    let t = loopy();
    for seed in 0..10 {
        let ex = Explorer::new(ExplorerConfig::new(StrategyKind::Paper), seed);
        let r = vtm_lab::graphsim::run_with(&t, start(4, 0, 4), ex, seed, &exact());
        assert!(r.correct, "seed {seed}: {:?}", r.score.reasons);
        assert!(r.traversals > t.paths() as u64);
        assert!(
            r.progress.base_merges >= 1,
            "seed {seed}: no base merge: {}",
            r.progress
        );
        assert_eq!(
            r.progress.closures, 0,
            "seed {seed}: the paper closes no loop otherwise"
        );
        assert_eq!(
            r.map.vertices.len(),
            t.positions.len(),
            "seed {seed}: duplicates left"
        );
    }
}

#[test]
fn terminal_condition_no_unexplored_exit() {
    // A single path between two dead ends, the base at one of them.
    let t = GroundTruth::straight(&[[0.0, 0.0], [0.0, 30.0]], &[(0, 1)], 0);
    let mut ex = Explorer::new(ExplorerConfig::new(StrategyKind::Paper), 1);
    let obs = |seq, entry: f64, base, y| CrossingObs {
        seq,
        exits_deg: vec![],
        entry_deg: Some(entry),
        base_seen: base,
        odom_m: [0.0, y],
        time_ns: seq * 1_000_000_000,
        uncertain: false,
    };
    // Arrive at the north dead end (coming from the south): one unexplored exit.
    let d = ex.on_crossing(&obs(1, 180.0, false, 30.0));
    assert!(matches!(d, Decision::Exit { azimuth_deg, .. } if (azimuth_deg - 180.0).abs() < 1e-9));
    assert!(!ex.map().complete);
    assert_eq!(ex.progress().unexplored_exits, 1);
    // Arrive at the base: nothing unexplored anywhere, so exploration is complete.
    let d = ex.on_crossing(&obs(2, 0.0, true, 0.0));
    assert_eq!(d, Decision::Complete { seq: 2 });
    let m = ex.map();
    assert!(m.complete && m.unexplored() == 0);
    assert!(vtm_world::score::score_truth(&m, &t).correct);
    // Repeated and later reports keep saying complete.
    assert_eq!(
        ex.on_crossing(&obs(2, 0.0, true, 0.0)),
        Decision::Complete { seq: 2 }
    );
}

#[test]
fn repeated_seq_returns_the_same_decision() {
    let mut ex = Explorer::new(ExplorerConfig::new(StrategyKind::Default), 3);
    let o = CrossingObs {
        seq: 7,
        exits_deg: vec![10.0, 100.0, 200.0],
        entry_deg: Some(280.0),
        base_seen: false,
        odom_m: [1.0, 2.0],
        time_ns: 5,
        uncertain: false,
    };
    let d = ex.on_crossing(&o);
    for _ in 0..5 {
        assert_eq!(ex.on_crossing(&o), d);
    }
    assert_eq!(ex.progress().traversals, 1);
}

const WORLDS: [&str; 6] = ["minimal", "small", "middle", "large", "rosarium", "default"];

/// Seeds per world in the sweeps below.
const SEEDS: u64 = 30;

/// One world's sweep: paths, total traversals, the failing seeds with the
/// scorer's reasons, and how many runs never ended (the simulator's
/// `max_steps`).
struct Sweep {
    name: &'static str,
    paths: usize,
    traversals: u64,
    fails: Vec<String>,
    unfinished: usize,
}

/// Runs `strategy` on every shipped world for seeds 0..[`SEEDS`].
fn sweep(strategy: StrategyKind, sim: &SimConfig) -> Vec<Sweep> {
    WORLDS
        .iter()
        .map(|&name| {
            let w = world(name);
            let t = GroundTruth::from_world(&w);
            let mut s = Sweep {
                name,
                paths: t.paths(),
                traversals: 0,
                fails: Vec::new(),
                unfinished: 0,
            };
            for seed in 0..SEEDS {
                let r = run(&t, start_of(&w), ExplorerConfig::new(strategy), seed, sim);
                s.traversals += r.traversals;
                if r.traversals >= sim.max_steps {
                    s.unfinished += 1;
                }
                if !r.correct {
                    s.fails
                        .push(format!("seed {seed}: {:?} {:?}", r.events, r.score.reasons));
                }
            }
            s
        })
        .collect()
}

/// Checks a sweep of the default strategy: every run ends, at most
/// `max_fails` wrong maps over all worlds, and (with `max_ratio`) at most
/// that many traversals per path on average per world.
fn check(label: &str, sweep: &[Sweep], max_fails: usize, max_ratio: Option<f64>) -> u64 {
    let mut fails = Vec::new();
    let mut total = 0;
    for s in sweep {
        assert_eq!(
            s.unfinished, 0,
            "{label}: {} runs on {} never ended",
            s.unfinished, s.name
        );
        fails.extend(s.fails.iter().map(|f| format!("{}: {f}", s.name)));
        if let Some(r) = max_ratio {
            let mean = s.traversals as f64 / SEEDS as f64;
            assert!(
                mean <= r * s.paths as f64,
                "{label}: {}: mean {mean} traversals for m = {}",
                s.name,
                s.paths
            );
        }
        total += s.traversals;
    }
    eprintln!(
        "{label}: {} wrong maps of {} runs",
        fails.len(),
        SEEDS as usize * sweep.len()
    );
    assert!(
        fails.len() <= max_fails,
        "{label}: {} wrong maps (at most {max_fails}): {fails:#?}",
        fails.len()
    );
    total
}

/// The bar, on every shipped world x 30 seeds with odometry drift: without
/// vision errors every map is correct; with the vision error model at most
/// 4 of 180 are wrong; every run ends;
/// at most 1.6 m crossings traversed on average per world, and at least 2.5
/// times fewer than `paper` on the same runs. What the runs gave: docs/experiments.md, "Measured by the explore tests".
#[test]
fn default_meets_the_bar_on_every_shipped_world_with_and_without_errors() {
    for (errors, max_fails) in [(VisionErrors::NONE, 0), (VisionErrors::TYPICAL, 4)] {
        let sim = SimConfig::new(errors, OdomDrift::TYPICAL);
        let label = format!("default with {errors:?}");
        let d_total = check(
            &label,
            &sweep(StrategyKind::Default, &sim),
            max_fails,
            Some(1.6),
        );
        let p_total: u64 = sweep(StrategyKind::Paper, &sim)
            .iter()
            .map(|s| s.traversals)
            .sum();
        assert!(
            p_total as f64 >= 2.5 * d_total as f64,
            "with {errors:?}: paper {p_total} vs default {d_total} traversals"
        );
    }
}

/// Each error alone at three times the typical rate, at most 3 wrong maps
/// of 180 for missed crossings (the base missed twice in a row is one no
/// explorer can tell) and 2 for spurious crossings with azimuth noise.
/// The bars catch a regression; what the runs gave: docs/experiments.md, "Measured by the explore tests".
/// Every run ends: a map that no longer matches the paths ends the run
/// with a failure instead of routing for ever.
#[test]
fn default_is_correct_under_missed_and_spurious_crossings_at_three_times_the_rate() {
    let t = VisionErrors::TYPICAL;
    for (errors, max_fails) in [
        (
            VisionErrors {
                miss_p: 3.0 * t.miss_p,
                ..VisionErrors::NONE
            },
            3,
        ),
        (
            VisionErrors {
                spurious_p: 3.0 * t.spurious_p,
                azimuth_sigma_deg: t.azimuth_sigma_deg,
                ..VisionErrors::NONE
            },
            2,
        ),
    ] {
        let sim = SimConfig::new(errors, OdomDrift::TYPICAL);
        check(
            &format!("default with {errors:?}"),
            &sweep(StrategyKind::Default, &sim),
            max_fails,
            None,
        );
    }
}

/// The runs that routed for ever before the explorer bounded its routing
/// and recorded a leg contradicting the map one way after its second try
/// (`large`, missed crossings at 3x, seeds 30, 81 and 88 of the `diagnose`
/// example: 2000 reports each, the simulator's limit): they now end with
/// the exploration complete, in at most 2.6 m crossings (what they take:
/// docs/experiments.md, "Measured by the explore tests").
#[test]
fn runs_that_routed_for_ever_now_end() {
    let w = world("large");
    let t = GroundTruth::from_world(&w);
    let errors = VisionErrors {
        miss_p: 3.0 * VisionErrors::TYPICAL.miss_p,
        ..VisionErrors::NONE
    };
    let sim = SimConfig::new(errors, OdomDrift::TYPICAL);
    for seed in [30, 81, 88] {
        let r = run(
            &t,
            start_of(&w),
            ExplorerConfig::new(StrategyKind::Default),
            seed,
            &sim,
        );
        assert!(
            r.complete && r.traversals as f64 <= 2.6 * t.paths() as f64,
            "seed {seed}: complete {} after {} traversals",
            r.complete,
            r.traversals
        );
    }
}

/// A dead end that vision reports with one phantom exit straight on looks
/// like a spurious crossing; when that exit is unavailable the report is
/// placed as the real crossing it is and the map completes correctly.
#[test]
fn a_pass_through_without_a_way_on_is_a_real_crossing() {
    let t = GroundTruth::straight(&[[0.0, 0.0], [-20.0, 0.0]], &[(0, 1)], 0);
    let mut ex = Explorer::new(ExplorerConfig::new(StrategyKind::Default), 5);
    let obs = |seq, exits: Vec<f64>, entry: f64, base, x| CrossingObs {
        seq,
        exits_deg: exits,
        entry_deg: Some(entry),
        base_seen: base,
        odom_m: [x, 0.0],
        time_ns: seq * 1_000_000_000,
        uncertain: false,
    };
    // The base is a dead end whose only exit leads west.
    let d = ex.on_crossing(&obs(1, vec![], 270.0, true, 0.0));
    assert!(matches!(d, Decision::Exit { azimuth_deg, .. } if (azimuth_deg - 270.0).abs() < 1e-9));
    // The west dead end, entered from the east, with a phantom exit straight on.
    let d = ex.on_crossing(&obs(2, vec![270.0], 90.0, false, -20.0));
    assert!(matches!(d, Decision::Exit { azimuth_deg, .. } if (azimuth_deg - 270.0).abs() < 1e-9));
    let d = ex.on_exit_unavailable(2, 270.0);
    assert_eq!(d, Decision::Complete { seq: 2 });
    let m = ex.map();
    let s = vtm_world::score::score_truth(&m, &t);
    assert!(m.complete && s.correct, "{:?}", s.reasons);
}

#[test]
fn a_restored_explorer_makes_the_same_decisions() {
    for (name, strategy) in [
        ("middle", StrategyKind::Default),
        ("small", StrategyKind::Paper),
    ] {
        let w = world(name);
        let t = GroundTruth::from_world(&w);
        for seed in 0..3 {
            let base = SimConfig::new(VisionErrors::TYPICAL, OdomDrift::TYPICAL);
            let plain = run(&t, start_of(&w), ExplorerConfig::new(strategy), seed, &base);
            for k in [1, 3, 6] {
                let sim = SimConfig {
                    restart_at: Some(k),
                    ..base
                };
                let resumed = run(&t, start_of(&w), ExplorerConfig::new(strategy), seed, &sim);
                assert_eq!(
                    resumed.decisions, plain.decisions,
                    "{name} seed {seed} restart at {k}"
                );
                assert_eq!(resumed.map, plain.map);
            }
        }
    }
}

#[test]
fn state_json_round_trips_and_rejects_garbage() {
    let w = world("small");
    let t = GroundTruth::from_world(&w);
    let mut sim = SimConfig::new(VisionErrors::NONE, OdomDrift::TYPICAL);
    sim.max_steps = 4;
    let r = run(
        &t,
        start_of(&w),
        ExplorerConfig::new(StrategyKind::Default),
        1,
        &sim,
    );
    assert!(!r.complete);
    let mut ex = Explorer::new(ExplorerConfig::new(StrategyKind::Default), 1);
    ex.on_crossing(&CrossingObs {
        seq: 1,
        exits_deg: vec![90.0, 200.0],
        entry_deg: Some(0.0),
        base_seen: true,
        odom_m: [0.0, 0.0],
        time_ns: 0,
        uncertain: false,
    });
    let json = ex.to_state_json().unwrap();
    let back = Explorer::from_state_json(&json).unwrap();
    assert_eq!(back.to_state_json().unwrap(), json);
    assert_eq!(back.map(), ex.map());
    for bad in [
        "",
        "{}",
        "[1,2]",
        &json[..json.len() / 2],
        &json.replace(vtm_explorer::STATE_FORMAT, "other/9"),
    ] {
        let e = Explorer::from_state_json(bad).unwrap_err();
        assert_eq!(e.kind, vtm_explorer::ExplorerErrorKind::State);
    }
}

#[test]
fn outputs_name_every_vertex_and_edge() {
    let w = world("minimal");
    let m = vtm_world::score::exact_map(&w);
    let dot = to_dot(&m);
    assert!(dot.starts_with("digraph"));
    assert_eq!(dot.matches(" -> ").count(), m.edges.len());
    assert!(dot.contains("(base)"));
    let svg = to_svg(&m);
    assert!(svg.starts_with("<svg"));
    assert_eq!(svg.matches("<circle").count(), m.vertices.len());
    assert_eq!(svg.matches("<line").count(), m.edges.len());
    assert!(svg.contains("#d22828"));
}

/// A crossing first reported with two of its exits fused into one (seen in
/// the real pipeline right after a vision restart: 10 deg for 346 and 41
/// deg) became a vertex of its own; later visits of the same crossing, with
/// all its exits, made a second vertex at the same place, and the map
/// routed between the base and that second vertex for ever toward the
/// phantom exit of the first. The known edge driven along now says where
/// the robot is: the run completes with one vertex per crossing.
///
/// World: base B with exits 91 (to C) and 227 (to dead end D); C 16.5 m
/// east of B with exits 272 (to B), 346 and 41 (to dead ends E and F). The
/// robot starts on the way from B to C.
#[test]
fn a_crossing_first_seen_with_fused_exits_is_not_mapped_twice() {
    use nalgebra::Vector2;
    use vtm_world::geometry::{azimuth_diff_deg, bearing_deg};
    let pos = [
        Vector2::new(-5.4, -1.0),                     // B, the base
        Vector2::new(11.1, -0.9),                     // C
        Vector2::new(-5.4, -1.0) + 15.0 * dir(227.0), // D
        Vector2::new(11.1, -0.9) + 15.0 * dir(346.0), // E
        Vector2::new(11.1, -0.9) + 15.0 * dir(41.0),  // F
    ];
    fn dir(az: f64) -> Vector2<f64> {
        Vector2::new(az.to_radians().sin(), az.to_radians().cos())
    }
    let edges = [(0, 1), (0, 2), (1, 3), (1, 4)];
    let exits = |c: usize| -> Vec<(f64, usize)> {
        edges
            .iter()
            .filter_map(|&(a, b)| match c {
                _ if a == c => Some((bearing_deg(pos[a], pos[b]), b)),
                _ if b == c => Some((bearing_deg(pos[b], pos[a]), a)),
                _ => None,
            })
            .collect()
    };
    let report = |seq: u64, at: usize, from: usize| {
        let all = exits(at);
        let entry = all.iter().find(|e| e.1 == from).map(|e| e.0);
        CrossingObs {
            seq,
            exits_deg: all.iter().filter(|e| e.1 != from).map(|e| e.0).collect(),
            entry_deg: entry,
            base_seen: at == 0,
            odom_m: [pos[at].x, pos[at].y],
            time_ns: seq * 20_000_000_000,
            uncertain: false,
        }
    };
    let mut e = Explorer::new(ExplorerConfig::new(StrategyKind::Default), 1);
    // The first report at C: 346 and 41 fused into one exit at 10 degrees.
    let mut first = report(1, 1, 0);
    first.exits_deg = vec![10.0];
    let (mut at, mut d) = (1, e.on_crossing(&first));
    let mut seq = 1;
    while let Decision::Exit { azimuth_deg, .. } = d {
        assert!(seq < 60, "no end after {seq} reports: {:?}", e.progress());
        seq += 1;
        let (az, next) = exits(at)
            .into_iter()
            .min_by(|a, b| {
                azimuth_diff_deg(a.0, azimuth_deg)
                    .abs()
                    .total_cmp(&azimuth_diff_deg(b.0, azimuth_deg).abs())
            })
            .unwrap();
        d = if azimuth_diff_deg(az, azimuth_deg).abs() > 35.0 {
            e.on_exit_unavailable(seq - 1, azimuth_deg)
        } else {
            let r = report(seq, next, at);
            at = next;
            e.on_crossing(&r)
        };
    }
    assert!(e.failure().is_none(), "{:?}", e.failure());
    let map = e.map();
    assert_eq!(map.vertices.len(), 5, "one vertex per crossing: {map:?}");
    assert!(seq <= 16, "{seq} reports");
}
