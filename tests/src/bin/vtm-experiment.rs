//! `vtm-experiment`: the paper's Table 1 with the real vision in the loop.
//!
//! For each world and strategy, runs the stepped pipeline (simulated P3AT,
//! rendered camera, GeNav, explorer; see `vtm_tests::stepped`) for a number
//! of seeds and prints crossings traversed, failures (incomplete or wrong
//! maps, scored against the world) and exploration time, beside the number
//! of paths m.
//!
//! `cargo run --release -p vtm-tests --bin vtm-experiment -- --seeds 10 worlds/minimal.toml worlds/small.toml`

use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::Parser;
use vtm_explorer::StrategyKind;
use vtm_tests::stepped::{run, RunConfig};
use vtm_world::{CameraModel, World};

#[derive(Debug, Parser)]
#[command(
    name = "vtm-experiment",
    about = "Table 1 of the paper, with real vision in the loop"
)]
struct Args {
    /// World files (default: the four of Table 1 and the rosarium).
    worlds: Vec<PathBuf>,
    /// Seeds per world and strategy.
    #[arg(long, default_value_t = 10)]
    seeds: u64,
    /// First seed.
    #[arg(long, default_value_t = 1)]
    first_seed: u64,
    /// Strategies to compare.
    #[arg(long, value_delimiter = ',', default_value = "paper,default")]
    strategies: Vec<String>,
    /// Camera calibration.
    #[arg(long, default_value = "launch/config/camera.toml")]
    camera_config: PathBuf,
    /// Simulated time limit per run, seconds.
    #[arg(long, default_value_t = 7200.0)]
    max_sim_s: f64,
    /// Print one line per run.
    #[arg(long)]
    verbose: bool,
}

fn main() -> Result<()> {
    let args = Args::parse();
    let camera = CameraModel::load(&args.camera_config)?;
    let worlds = if args.worlds.is_empty() {
        ["minimal", "small", "middle", "large", "rosarium"]
            .iter()
            .map(|n| PathBuf::from(format!("worlds/{n}.toml")))
            .collect()
    } else {
        args.worlds.clone()
    };
    println!(
        "{:<10} {:>3} {:>3} {:<8} {:>6} {:>10} {:>7} {:>9} {:>9}",
        "world", "n", "m", "strategy", "runs", "traversed", "ratio", "failures", "time (s)"
    );
    for path in &worlds {
        let world = World::load(path).with_context(|| format!("loading {}", path.display()))?;
        for s in &args.strategies {
            let strategy: StrategyKind = s.parse()?;
            let (mut trav, mut fails, mut time) = (0.0, 0, 0.0);
            for seed in args.first_seed..args.first_seed + args.seeds {
                let mut cfg = RunConfig::new(strategy, seed);
                cfg.max_sim_s = args.max_sim_s;
                let out = run(&world, &camera, &cfg);
                let ok = out.complete && out.score.correct;
                if !ok {
                    fails += 1;
                }
                trav += out.traversals as f64;
                time += out.sim_s;
                if args.verbose {
                    let bad = out
                        .reports
                        .iter()
                        .filter(|r| r.exits_reported != r.exits_true || r.distance_m > 3.0)
                        .count();
                    println!(
                        "  {} {s} seed {seed}: {} traversals, {:.0} s simulated in {:.1} s, {}, {} of {} reports off; {}",
                        world.name,
                        out.traversals,
                        out.sim_s,
                        out.wall_s,
                        if ok { "correct" } else { "FAILED" },
                        bad,
                        out.reports.len(),
                        out.score.reasons.join("; ")
                    );
                }
            }
            let n = args.seeds as f64;
            let m = world.paths.len() as f64;
            println!(
                "{:<10} {:>3} {:>3} {:<8} {:>6} {:>10.1} {:>7.2} {:>9} {:>9.0}",
                world.name,
                world.crossings.len(),
                world.paths.len(),
                s,
                args.seeds,
                trav / n,
                trav / n / m,
                fails,
                time / n
            );
        }
    }
    Ok(())
}
