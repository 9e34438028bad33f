//! Parallel paths (issue 30, item 2): two paths between one pair of
//! crossings, a long path and a short one, a lollipop (a loop through one
//! crossing off it). The default strategy on the tuning worlds of
//! `tests/worlds/`, in the graph simulator, against ground truth.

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
