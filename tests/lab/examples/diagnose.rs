//! Failure diagnosis for the default strategy: runs many seeds per world
//! and prints, for every failing run, the vision errors that happened and
//! the scorer's reasons.
//!
//! `cargo run --release -p vtm-lab --example diagnose -- [SEEDS] [MODE] [WORLD]`
//! MODE: `typical` (default), `none`, `miss`, `count`, `spurious`, `noise`, `heavy`
//! ([`VisionErrors::by_name`](vtm_lab::graphsim::VisionErrors::by_name)).

use std::path::PathBuf;
use vtm_explorer::{ExplorerConfig, StrategyKind};
use vtm_lab::graphsim::{run, start_of, OdomDrift, SimConfig, VisionErrors};
use vtm_world::score::GroundTruth;
use vtm_world::World;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let seeds: u64 = args.next().map(|s| s.parse()).transpose()?.unwrap_or(100);
    let mode = args.next().unwrap_or_else(|| "typical".into());
    let only = args.next();
    let errors = VisionErrors::by_name(&mode).ok_or_else(|| {
        format!("unknown mode {mode:?}: none, typical, miss, count, spurious, noise or heavy")
    })?;
    let dir = PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../worlds"));
    let names = ["minimal", "small", "middle", "large", "rosarium", "default"];
    let verbose = std::env::var_os("VERBOSE").is_some();
    let mut all_fail = 0;
    for name in names {
        if only.as_deref().is_some_and(|o| o != name) {
            continue;
        }
        let world = World::load(&dir.join(format!("{name}.toml")))?;
        let truth = GroundTruth::from_world(&world);
        let sim = SimConfig::new(errors, OdomDrift::TYPICAL);
        let (mut fails, mut total, mut max) = (0, 0u64, 0u64);
        for seed in 0..seeds {
            let r = run(
                &truth,
                start_of(&world),
                ExplorerConfig::new(StrategyKind::Default),
                seed,
                &sim,
            );
            total += r.traversals;
            max = max.max(r.traversals);
            if !r.correct {
                fails += 1;
                println!(
                    "{name} seed {seed}: complete {} traversals {} events {:?} reasons {:?}",
                    r.complete, r.traversals, r.events, r.score.reasons
                );
                if verbose {
                    println!("  visited {:?}", r.visited);
                    println!("  decisions {:?}", r.decisions);
                    println!("  map {}", serde_json::to_string(&r.map)?);
                }
            }
        }
        all_fail += fails;
        println!(
            "== {name}: m {} mean {:.2} ratio {:.2} max {max} fails {fails}/{seeds}",
            truth.paths(),
            total as f64 / seeds as f64,
            total as f64 / seeds as f64 / truth.paths() as f64
        );
    }
    println!("total failures {all_fail}");
    Ok(())
}
