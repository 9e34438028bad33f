//! Parallel paths (issue 30, item 2): two paths between one pair of
//! crossings, a long path and a short one, a lollipop (a loop through one
//! crossing off it). The default strategy on the tuning worlds of
//! `tests/worlds/`, in the graph simulator, against ground truth.

use vtm_explorer::{ExplorerConfig, StrategyKind};
use vtm_lab::graphsim::{run, start_of, OdomDrift, SimConfig, VisionErrors};
use vtm_world::score::GroundTruth;
use vtm_world::World;

/// The tuning worlds with parallel paths.
const WORLDS: [&str; 3] = ["parallel-bed", "long-short", "lollipop"];

fn world(name: &str) -> World {
    let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("worlds")
        .join(format!("{name}.toml"));
    World::load(&p).unwrap_or_else(|e| panic!("{e}"))
}

/// Each world really has two paths between one pair of crossings, each
/// with its own exits at both ends (what the explorer must map).
#[test]
fn the_parallel_worlds_have_two_paths_between_one_pair() {
    for name in WORLDS {
        let t = GroundTruth::from_world(&world(name));
        let parallel = (0..t.exits.len()).any(|c| {
            let mut to: Vec<usize> = t.exits[c].iter().map(|x| x.to).collect();
            to.sort_unstable();
            to.windows(2).any(|w| w[0] == w[1])
        });
        assert!(parallel, "{name}: no pair joined twice");
    }
}

/// The paths of `t` that join a pair of crossings another path joins too.
fn parallel_paths(t: &GroundTruth) -> Vec<usize> {
    let mut out = Vec::new();
    for exits in &t.exits {
        for x in exits {
            let twice = exits.iter().filter(|y| y.to == x.to).count() > 1;
            if twice && !out.contains(&x.path) {
                out.push(x.path);
            }
        }
    }
    out
}

/// With dead reckoning's drift (no vision error), every run on every
/// parallel world ends in the exact map, each path its own edge with its
/// own exits at both ends (the scorer matches edges path by path), and
/// without a doubt: the curved path of each pair, whose exits do not
/// point at each other, is linked by its length (its duration at the pace
/// of the legs that fitted) cutting inside the corner a crossing driven
/// through would make (a curved path driven before the map has the pace
/// of two fitted legs is still driven again). Prints each run's
/// traversals and how often each path of the pair was driven.
#[test]
fn default_maps_parallel_paths_with_drift_without_a_doubt() {
    let sim = SimConfig::new(VisionErrors::NONE, OdomDrift::TYPICAL);
    let mut bad = Vec::new();
    for name in WORLDS {
        let w = world(name);
        let t = GroundTruth::from_world(&w);
        let pair = parallel_paths(&t);
        assert!(pair.len() >= 2, "{name}: {pair:?}");
        for seed in 0..12 {
            let cfg = ExplorerConfig::new(StrategyKind::Default);
            let r = run(&t, start_of(&w), cfg, seed, &sim);
            let doubts: Vec<_> = r
                .map
                .vertices
                .iter()
                .filter_map(|v| v.doubt.clone())
                .collect();
            if !r.correct || !doubts.is_empty() {
                bad.push(format!(
                    "{name} seed {seed}: complete {} {:?} doubts {doubts:?}",
                    r.complete, r.score.reasons
                ));
            }
            let drives: Vec<u32> = pair
                .iter()
                .map(|&p| r.path_drives.get(p).copied().unwrap_or(0))
                .collect();
            eprintln!(
                "{name} seed {seed}: {} traversals, the pair's paths driven {drives:?}",
                r.traversals
            );
        }
    }
    assert!(bad.is_empty(), "{bad:#?}");
}
