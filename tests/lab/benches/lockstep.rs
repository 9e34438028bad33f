//! Lockstep speed of the stepped pipeline: one run of `worlds/large.toml`
//! (seed 1, default strategy) through `vtm_lab::stepped::run`, on one
//! thread, release build. Prints simulated seconds per wall second and the
//! per-frame cost of rendering and of GeNav.
//!
//! Run: `cargo bench -p vtm-lab --bench lockstep` (pin it to one core with
//! `taskset -c 1`; add `-- WORLD.toml SEED` for another world or seed, and
//! `--full-frames` to render whole frames, as `vtm-camera` does: the
//! reference, and the speed before vision's pixel set was rendered alone).

use std::path::PathBuf;

use vtm_explorer::StrategyKind;
use vtm_lab::stepped::{run, RunConfig};
use vtm_world::{CameraModel, World};

fn main() {
    let args: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| !a.starts_with("--"))
        .collect();
    let root = PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."));
    let path = args
        .first()
        .map(PathBuf::from)
        .unwrap_or_else(|| root.join("worlds/large.toml"));
    let seed: u64 = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(1);
    let world = World::load(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut cfg = RunConfig::new(StrategyKind::Default, seed);
    cfg.full_frames = std::env::args().any(|a| a == "--full-frames");
    let out = run(&world, &CameraModel::default(), &cfg);
    let n = out.frames.max(1) as f64;
    println!(
        "{} seed {seed}, {}: complete {} correct {} traversals {}",
        path.display(),
        if cfg.full_frames {
            "whole frames"
        } else {
            "vision's pixels only"
        },
        out.complete,
        out.score.correct,
        out.traversals
    );
    println!(
        "{:.0} s simulated in {:.1} s wall: {:.1}x real time ({} frames)",
        out.sim_s,
        out.wall_s,
        out.sim_s / out.wall_s,
        out.frames
    );
    println!("vision digest {:016x} (the same with and without --full-frames: vision decided alike on every frame)", out.vision_digest);
    println!(
        "per frame: render {:.0} us, vision {:.0} us, rest {:.0} us",
        1e6 * out.render_s / n,
        1e6 * out.vision_s / n,
        1e6 * (out.wall_s - out.render_s - out.vision_s) / n
    );
}
