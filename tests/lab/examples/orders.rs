//! The explorer alone (`graphsim`) on generated worlds, against the oracle:
//! every exit order ([`ExitOrder`]) with the long-leg verification always,
//! only once the map has found a missed crossing
//! (`verify_long_legs_after = 1`) and never. Prints per error mode a table
//! of traversals per path (the mean of the correct runs' ratios, per kind
//! and over all, and the correct runs' total traversals over their total
//! paths), the oracle's walk on the same runs (`vtm_lab::oracle`, as
//! the `coverage` example) and the wrong maps. The place to weigh an exit
//! order or a verification rule before the real vision runs
//! (`docs/experiments.md`, "Traversals against the oracle, and exit orders").
//!
//! `cargo run --release -p vtm-lab --example orders -- [MODES] [WORLD_SEEDS]`
//! MODES a comma list: `none` (drift only), `injected` (2% missed and 2%
//! false crossings, as the real-vision injected set) or a `diagnose` mode
//! (`typical`, `miss`, ...); default `none,injected`. WORLD_SEEDS a count
//! (default 6); sizes 10-60 crossings, run seeds 0-2.

use vtm_explorer::{ExitOrder, ExplorerConfig, MetricConfig};
use vtm_lab::graphsim::{run, start_of, OdomDrift, SimConfig, VisionErrors};
use vtm_lab::oracle::covering_walk;
use vtm_world::score::GroundTruth;
use vtm_worldgen::{generate, Kind};

/// Sums over the correct runs of one kind.
#[derive(Default, Clone, Copy)]
struct Sums {
    runs: u64,
    wrong: u64,
    ratio: f64,
    oracle: f64,
    traversals: f64,
    paths: f64,
}

impl Sums {
    fn add(&mut self, o: &Sums) {
        self.runs += o.runs;
        self.wrong += o.wrong;
        self.ratio += o.ratio;
        self.oracle += o.oracle;
        self.traversals += o.traversals;
        self.paths += o.paths;
    }
    fn mean(&self) -> f64 {
        self.ratio / self.runs.max(1) as f64
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let modes = args.first().map_or("none,injected", |s| s.as_str());
    let world_seeds: u64 = args.get(1).map_or(Ok(6), |s| s.parse())?;
    let orders = [
        ("random", ExitOrder::Random),
        ("sharpest_turn", ExitOrder::SharpestTurn),
        ("turn_and_outward", ExitOrder::TurnAndOutward),
    ];
    // verify_long_legs, verify_long_legs_after
    let base = MetricConfig::default();
    let checks = [
        ("always", base.verify_long_legs, 0),
        ("after a miss", base.verify_long_legs, 1),
        ("never", 0.0, 0),
    ];
    for mode in modes.split(',') {
        let errors = match mode {
            "injected" => VisionErrors {
                miss_p: 0.02,
                spurious_p: 0.02,
                ..VisionErrors::NONE
            },
            m => VisionErrors::by_name(m).ok_or_else(|| format!("unknown mode {m:?}"))?,
        };
        let sim = SimConfig::new(errors, OdomDrift::TYPICAL);
        println!("\n## {mode}\n");
        let kinds: Vec<&str> = Kind::ALL.iter().map(|k| k.name()).collect();
        println!(
            "| order | long legs | {} | all | totals | oracle | wrong |",
            kinds.join(" | ")
        );
        println!("|---|---|{}---|---|---|---|", "---|".repeat(kinds.len()));
        for (oname, order) in orders {
            for (cname, long, after) in checks {
                let cfg = MetricConfig {
                    exit_order: order,
                    verify_long_legs: long,
                    verify_long_legs_after: after,
                    ..base
                };
                let mut all = Sums::default();
                let mut cells = Vec::new();
                for kind in Kind::ALL {
                    let mut k = Sums::default();
                    for n in [10usize, 20, 30, 40, 50, 60] {
                        for ws in 1..=world_seeds {
                            let g = generate(kind, n, ws)?;
                            let truth = GroundTruth::from_world(&g.world);
                            let m = g.world.paths.len() as f64;
                            for seed in 0..3 {
                                let r = run(
                                    &truth,
                                    start_of(&g.world),
                                    ExplorerConfig::Default(cfg),
                                    seed,
                                    &sim,
                                );
                                if !r.correct {
                                    k.wrong += 1;
                                    continue;
                                }
                                let first = r.visited.iter().flatten().next().copied();
                                let walk = first.and_then(|f| covering_walk(&truth, f));
                                // Reaching the first crossing counts, as in the runs.
                                let oracle = walk.ok_or("a world the oracle cannot cover")? + 1;
                                k.runs += 1;
                                k.ratio += r.traversals as f64 / m;
                                k.oracle += oracle as f64 / m;
                                k.traversals += r.traversals as f64;
                                k.paths += m;
                            }
                        }
                    }
                    cells.push(format!("{:.3}", k.mean()));
                    all.add(&k);
                }
                println!(
                    "| {oname} | {cname} | {} | {:.3} | {:.3} | {:.3} | {} of {} |",
                    cells.join(" | "),
                    all.mean(),
                    all.traversals / all.paths,
                    all.oracle / all.runs.max(1) as f64,
                    all.wrong,
                    all.wrong + all.runs
                );
            }
        }
    }
    Ok(())
}
