//! The paper's Table 1 analogue: every shipped world x {paper, default} x 10
//! seeds x {no errors, errors}, on the abstract-world simulator.
//!
//! `cargo run -p vtm-lab --example compare [-- WORLDS_DIR [SEEDS]]`

use std::path::PathBuf;
use vtm_explorer::{ExplorerConfig, StrategyKind};
use vtm_lab::graphsim::{run, start_of, OdomDrift, SimConfig, VisionErrors};
use vtm_world::score::GroundTruth;
use vtm_world::World;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let dir = args
        .next()
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../worlds")));
    let seeds: u64 = args.next().map(|s| s.parse()).transpose()?.unwrap_or(10);
    let names = ["minimal", "small", "middle", "large", "rosarium", "default"];
    println!(
        "{:<9} {:>3} {:>3} {:<8} {:<7} {:>8} {:>7} {:>6} {:>8}",
        "world", "n", "m", "strategy", "errors", "mean", "ratio", "fails", "max"
    );
    let mut sums = [[0.0f64; 2]; 2]; // [strategy][errors] sum of ratios
    let mut counts = [[0usize; 2]; 2];
    let mut fails = [[0usize; 2]; 2];
    for name in names {
        let world = World::load(&dir.join(format!("{name}.toml")))?;
        let truth = GroundTruth::from_world(&world);
        let start = start_of(&world);
        let m = truth.paths();
        for (si, strat) in [StrategyKind::Paper, StrategyKind::Default]
            .into_iter()
            .enumerate()
        {
            for (ei, (label, err, drift)) in [
                ("none", VisionErrors::NONE, OdomDrift::TYPICAL),
                ("typical", VisionErrors::TYPICAL, OdomDrift::TYPICAL),
            ]
            .into_iter()
            .enumerate()
            {
                let sim = SimConfig::new(err, drift);
                let mut total = 0u64;
                let mut max = 0u64;
                let mut failures = 0;
                for seed in 0..seeds {
                    let r = run(&truth, start, ExplorerConfig::new(strat), seed, &sim);
                    total += r.traversals;
                    max = max.max(r.traversals);
                    if !r.correct {
                        failures += 1;
                    }
                }
                let mean = total as f64 / seeds as f64;
                sums[si][ei] += mean / m as f64;
                counts[si][ei] += 1;
                fails[si][ei] += failures;
                println!(
                    "{:<9} {:>3} {:>3} {:<8} {:<7} {:>8.1} {:>7.2} {:>6} {:>8}",
                    name,
                    truth.exits.len(),
                    m,
                    format!("{strat:?}").to_lowercase(),
                    label,
                    mean,
                    mean / m as f64,
                    failures,
                    max
                );
            }
        }
    }
    for (si, s) in ["paper", "default"].iter().enumerate() {
        for (ei, e) in ["none", "typical"].iter().enumerate() {
            println!(
                "mean ratio to m: {s:<8} errors {e:<7} {:.2}  failures {}",
                sums[si][ei] / counts[si][ei] as f64,
                fails[si][ei]
            );
        }
    }
    Ok(())
}
