//! Parallel paths (issue 30, item 2): two paths between one pair of
//! crossings, a long path and a short one, a lollipop (a loop through one
//! crossing off it). The default strategy on the tuning worlds of
//! `tests/worlds/`, in the graph simulator, against ground truth.

use vtm_explorer::{ExplorerConfig, StrategyKind};
use vtm_tests::graphsim::{run, start_of, OdomDrift, SimConfig, VisionErrors};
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

/// With dead reckoning's drift (no vision error), every run on every
/// parallel world ends in the exact map: each path its own edge, with its
/// own exits at both ends (the scorer matches edges path by path). The
/// curved path of each pair is driven twice before it is linked (its exits
/// do not point at each other, as at a crossing missed where the path
/// turns) and its exit carries a doubt: asserted here only as "no wrong
/// map without a doubt".
#[test]
fn default_maps_parallel_paths_with_drift() {
    let sim = SimConfig::new(VisionErrors::NONE, OdomDrift::TYPICAL);
    let mut bad = Vec::new();
    for name in WORLDS {
        let w = world(name);
        let t = GroundTruth::from_world(&w);
        for seed in 0..12 {
            let r = run(
                &t,
                start_of(&w),
                ExplorerConfig::new(StrategyKind::Default),
                seed,
                &sim,
            );
            if !r.correct {
                bad.push(format!(
                    "{name} seed {seed}: complete {} {:?}",
                    r.complete, r.score.reasons
                ));
            }
        }
    }
    assert!(bad.is_empty(), "{bad:#?}");
}
