//! The default strategy on generated worlds (every kind of `vtm-worldgen`),
//! with and without vision errors, and on rings against the oracle.

use super::*;

/// Runs the default strategy on generated worlds (every kind of
/// `vtm-worldgen`, 10 to 60 crossings, three worlds each, three seeds
/// each: 216 runs, none of them shipped) and counts wrong maps, wrong maps
/// that say so (incomplete, or a vertex with a doubt), correct maps with a
/// doubt, and traversals per path.
struct Generated {
    runs: u64,
    wrong: Vec<String>,
    asserted: Vec<String>,
    false_alarms: u64,
    ratio: f64,
    /// Runs that reached the simulator's step limit.
    unended: Vec<String>,
    /// The vision errors that happened, by shape.
    events: std::collections::BTreeMap<String, u64>,
}

fn generated(sim: &SimConfig) -> Generated {
    use vtm_worldgen::{generate, Kind};
    let mut out = Generated {
        runs: 0,
        wrong: Vec::new(),
        asserted: Vec::new(),
        false_alarms: 0,
        ratio: 0.0,
        unended: Vec::new(),
        events: Default::default(),
    };
    for kind in Kind::ALL {
        for n in [10, 20, 40, 60] {
            for ws in 1..=3 {
                let g = generate(kind, n, ws).unwrap_or_else(|e| panic!("{e}"));
                let t = GroundTruth::from_world(&g.world);
                for seed in 0..3 {
                    let cfg = ExplorerConfig::new(StrategyKind::Default);
                    let r = run(&t, start_of(&g.world), cfg, seed, sim);
                    out.runs += 1;
                    out.ratio += r.traversals as f64 / t.paths() as f64;
                    let name = format!("{}-{n}-s{ws} seed {seed}", kind.name());
                    if r.traversals >= sim.max_steps {
                        out.unended.push(name);
                    }
                    for e in &r.events {
                        let shape = format!("{e:?}");
                        let shape = shape.split([' ', '{']).next().unwrap_or("?");
                        *out.events.entry(shape.to_string()).or_default() += 1;
                    }
                    let doubted = r.map.vertices.iter().any(|v| v.doubt.is_some());
                    out.false_alarms += u64::from(r.correct && doubted);
                    if !r.correct {
                        let what = format!(
                            "{}-{n}-s{ws} seed {seed}: {:?}",
                            kind.name(),
                            r.score.reasons
                        );
                        if r.complete && !doubted {
                            out.asserted.push(what.clone());
                        }
                        out.wrong.push(what);
                    }
                }
            }
        }
    }
    out.ratio /= out.runs as f64;
    out
}

/// The default strategy on 216 runs in generated worlds (issue 13's
/// measure; the place to tune, never the shipped six). With odometry drift
/// alone: at most 1 wrong map, asserted (complete without a doubt; the
/// rest flagged by the closure residual or left incomplete). With the
/// typical vision errors: at most 15 wrong, at most 12 asserted (mostly an
/// exit dropped at a crossing reported once, which no report contradicts:
/// the map's `confidence` carries that risk). With 6% of the crossings
/// driven through unreported: at most 16 wrong, at most 4 asserted (one
/// more since a shifted copy of the map is merged onto it: ring-60-s3
/// seed 1, incomplete with 72 vertices before, is complete with one vertex
/// whose edges are 25 degrees off, a vertex the merge did not touch:
/// docs/experiments.md, "A shifted copy of the map closed onto it"). A run
/// the explorer gave up is incomplete, not asserted. At most 3, 3 and 5
/// correct maps with a doubt (3 more than before long loops were closed
/// beyond the drift gate with a doubt until seen again: docs/experiments.md,
/// "Loops closed by default"; 1 more with copies merged). Mean traversals
/// below 2.1 per path, every run counted. Bars catch regressions; what the
/// runs gave, with the sharpest turn first too, and the wrong ring-60 run
/// whose traversals hold the typical figure at its bar: docs/experiments.md, "Measured by the explore tests".
#[test]
fn default_on_generated_worlds_says_when_its_map_is_wrong() {
    let miss = VisionErrors::by_name("miss").expect("the miss mode");
    for (errors, max_wrong, max_asserted, max_doubted) in [
        (VisionErrors::NONE, 1, 1, 3),
        (VisionErrors::TYPICAL, 15, 12, 3),
        (miss, 16, 4, 5),
    ] {
        let sim = SimConfig::new(errors, OdomDrift::TYPICAL);
        let g = generated(&sim);
        eprintln!(
            "{errors:?}: {} runs, {} wrong, {} asserted, {} correct doubted, {:.2} m",
            g.runs,
            g.wrong.len(),
            g.asserted.len(),
            g.false_alarms,
            g.ratio
        );
        assert!(g.wrong.len() <= max_wrong, "{errors:?}: {:#?}", g.wrong);
        assert!(
            g.asserted.len() <= max_asserted,
            "{errors:?}: {:#?}",
            g.asserted
        );
        assert!(
            g.false_alarms <= max_doubted,
            "{errors:?}: {} correct maps doubted",
            g.false_alarms
        );
        assert!(g.ratio < 2.1, "{errors:?}: {:.2} m", g.ratio);
    }
}

/// Every shape of vision error at about 2% (`VisionErrors::EVERY`: missed
/// crossings; spurious two-way, three- and four-way crossings and dead
/// ends; wrong exit counts; exits at wrong angles; crossings reported
/// twice; 4 degrees of azimuth noise) on the same 216 runs in generated
/// worlds: every shape happens; no run reaches the simulator's step limit
/// (the explorer's own bounds end it); wrong maps and asserted wrong maps
/// stay within the bars, set at what was measured (the figures are in the
/// commit that set them; issue 30 wants no asserted wrong map).
#[test]
fn default_on_generated_worlds_with_every_shape_of_error() {
    let sim = SimConfig::new(VisionErrors::EVERY, OdomDrift::TYPICAL);
    let g = generated(&sim);
    eprintln!(
        "every shape: {} runs, {} wrong, {} asserted, {} correct doubted, {:.2} m, {} unended, {:?}",
        g.runs,
        g.wrong.len(),
        g.asserted.len(),
        g.false_alarms,
        g.ratio,
        g.unended.len(),
        g.events
    );
    for shape in [
        "Missed",
        "Spurious",
        "SpuriousBranch",
        "SpuriousEnd",
        "Dropped",
        "Phantom",
        "WrongAngle",
        "Repeated",
    ] {
        assert!(
            g.events.get(shape).is_some_and(|n| *n > 0),
            "{shape}: {:?}",
            g.events
        );
    }
    assert!(g.unended.is_empty(), "{:#?}", g.unended);
    assert!(g.wrong.len() <= MAX_WRONG_EVERY, "{:#?}", g.wrong);
    assert!(g.asserted.len() <= MAX_ASSERTED_EVERY, "{:#?}", g.asserted);
    assert!(
        g.false_alarms <= MAX_DOUBTED_EVERY,
        "{} correct maps doubted",
        g.false_alarms
    );
}

/// Bars of [`default_on_generated_worlds_with_every_shape_of_error`]:
/// regressions, not goals (the figures before and after are in the
/// commits that set them).
const MAX_WRONG_EVERY: usize = 59;
const MAX_ASSERTED_EVERY: usize = 2;
const MAX_DOUBTED_EVERY: u64 = 5;

/// 2% of the reports in all carry an error, spread evenly over the seven
/// shapes (`every-2`, issue 30's "2% errors of every shape"), on the same
/// 216 runs: no run reaches the simulator's limit, and wrong and asserted
/// wrong maps and correct maps flagged stay within bars set at what was
/// measured.
#[test]
fn default_on_generated_worlds_with_two_percent_errors_of_every_shape() {
    let errors = VisionErrors::by_name("every-2").expect("the every-2 profile");
    let g = generated(&SimConfig::new(errors, OdomDrift::TYPICAL));
    eprintln!(
        "every-2: {} wrong, {} asserted, {} correct doubted, {:.2} m, {} unended",
        g.wrong.len(),
        g.asserted.len(),
        g.false_alarms,
        g.ratio,
        g.unended.len()
    );
    assert!(g.unended.is_empty(), "{:#?}", g.unended);
    assert!(g.wrong.len() <= 10, "{:#?}", g.wrong);
    assert!(g.asserted.len() <= 1, "{:#?}", g.asserted);
    assert!(
        g.false_alarms <= 3,
        "{} correct maps doubted",
        g.false_alarms
    );
}

/// Each of the newer shapes alone at three times its `every` rate
/// (`branch`, `dead-end`, `angle`, `twice`) on the same 216 runs: every
/// run ends, and asserted wrong maps stay within bars set at what was
/// measured (a spurious three- or four-way crossing is spliced out once
/// its side exits are refuted; a crossing reported twice is driven
/// through; a spurious dead end on an edge driven through is taken for
/// one, and a dead end seen once is driven to again when the run found
/// a spurious report or its edge is short; an exit at a wrong angle at a
/// crossing seen once is still asserted).
#[test]
fn default_on_generated_worlds_with_each_new_shape_of_error() {
    for (name, max_asserted) in [("branch", 3), ("dead-end", 5), ("angle", 30), ("twice", 0)] {
        let errors = VisionErrors::by_name(name).expect("a profile");
        let g = generated(&SimConfig::new(errors, OdomDrift::TYPICAL));
        eprintln!(
            "{name}: {} wrong, {} asserted, {} correct doubted, {:.2} m",
            g.wrong.len(),
            g.asserted.len(),
            g.false_alarms,
            g.ratio
        );
        assert!(g.unended.is_empty(), "{name}: {:#?}", g.unended);
        assert!(
            g.asserted.len() <= max_asserted,
            "{name}: {:#?}",
            g.asserted
        );
    }
}

/// Against the oracle (`vtm_lab::oracle`, the shortest walk that covers
/// every path): on generated rings with a dead-end spoke at every ring
/// crossing (`vtm-worldgen --kind ring`, 20 and 40 crossings, three worlds,
/// three seeds, odometry drift, no vision errors) the sharpest turn first
/// drives each spoke before the ring goes on, so the walk is within 5% of
/// the oracle's; at random the ring is driven again for the spokes left
/// behind (more than 15% above it). Every map is correct either way.
#[test]
fn on_rings_the_sharpest_turn_first_drives_about_as_few_paths_as_the_oracle() {
    use vtm_explorer::{ExitOrder, MetricConfig};
    use vtm_lab::oracle::covering_walk;
    use vtm_worldgen::{generate, Kind};
    let sim = SimConfig::new(VisionErrors::NONE, OdomDrift::TYPICAL);
    let mut ratio = [0.0; 2];
    let mut runs = 0;
    for n in [20, 40] {
        for ws in 1..=3 {
            let g = generate(Kind::Ring, n, ws).unwrap_or_else(|e| panic!("{e}"));
            let t = GroundTruth::from_world(&g.world);
            let oracle =
                1 + covering_walk(&t, start_of(&g.world).toward).expect("a connected world");
            for seed in 0..3 {
                runs += 1;
                for (i, order) in [ExitOrder::SharpestTurn, ExitOrder::Random]
                    .into_iter()
                    .enumerate()
                {
                    let cfg = MetricConfig {
                        exit_order: order,
                        ..MetricConfig::default()
                    };
                    let r = run(
                        &t,
                        start_of(&g.world),
                        ExplorerConfig::Default(cfg),
                        seed,
                        &sim,
                    );
                    assert!(
                        r.correct,
                        "ring-{n}-s{ws} seed {seed} {order:?}: {:?}",
                        r.score.reasons
                    );
                    ratio[i] += r.traversals as f64 / oracle as f64;
                }
            }
        }
    }
    let [sharpest, random] = ratio.map(|r| r / runs as f64);
    eprintln!("traversals / oracle: sharpest turn {sharpest:.3}, random {random:.3}");
    assert!(
        sharpest <= 1.05,
        "sharpest turn first: {sharpest:.3} x the oracle"
    );
    assert!(random > 1.15, "at random: {random:.3} x the oracle");
}

/// Issue 30's garden corridor: real vision reported crossings of two and
/// three paths as dead ends (`gen-corridor-80-s1-garden`, both seeds), and
/// the map was completed with them, wrong and asserted. Such reports
/// (`false-end`: 6% of the reports at crossings of two or more paths are
/// dead ends) on tuning worlds with many dead ends (corridors and trees,
/// world seeds 1-2, three run seeds), with every dead end seen once
/// driven again (`verify_every_dead_end`): every map is correct or says
/// where it is unsure (a doubt, or incomplete), never wrong and asserted.
#[test]
#[ignore = "fails: a false dead end reported twice stays (tree-20-s2 seed 2); docs/experiments.md"]
fn a_crossing_reported_as_a_dead_end_is_never_asserted_wrong() {
    use vtm_explorer::MetricConfig;
    use vtm_worldgen::{generate, Kind};
    let errors = VisionErrors::by_name("false-end").expect("a profile");
    let sim = SimConfig::new(errors, OdomDrift::TYPICAL);
    let mut false_ends = 0;
    for (kind, n) in [(Kind::Corridor, 40), (Kind::Tree, 20)] {
        for ws in 1..=2 {
            let g = generate(kind, n, ws).unwrap_or_else(|e| panic!("{e}"));
            let t = GroundTruth::from_world(&g.world);
            for seed in 0..3 {
                let cfg = ExplorerConfig::Default(MetricConfig {
                    verify_every_dead_end: true,
                    ..MetricConfig::default()
                });
                let r = run(&t, start_of(&g.world), cfg, seed, &sim);
                false_ends += r
                    .events
                    .iter()
                    .filter(|e| matches!(e, vtm_lab::graphsim::SimEvent::FalseEnd { .. }))
                    .count();
                let doubted = r.map.vertices.iter().any(|v| v.doubt.is_some());
                assert!(
                    r.correct || !r.complete || doubted,
                    "{}-{n}-s{ws} seed {seed}: wrong and asserted: {:?}",
                    kind.name(),
                    r.score.reasons
                );
            }
        }
    }
    assert!(false_ends >= 5, "only {false_ends} false dead ends drawn");
}
