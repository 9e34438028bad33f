//! The explorer alone (`graphsim`) on generated worlds, the ones the
//! repository does not contain: every kind of `vtm-worldgen`, several sizes
//! and world seeds, several run seeds each. Prints per kind and size the
//! crossings traversed (as a multiple of the paths m) and the failed runs,
//! and every failure with the vision errors that happened and the scorer's
//! reasons. The place to tune the default strategy (never the shipped six).
//!
//! `cargo run --release -p vtm-lab --example generated -- [MODE] [SIZES] [WORLD_SEEDS] [RUN_SEEDS] [KINDS]`
//! MODE as `diagnose` (`typical`, `none`, `miss`, `count`, `spurious`,
//! `noise`, `heavy`); SIZES a comma list of crossings (default `10,20,40,60`);
//! WORLD_SEEDS and RUN_SEEDS counts (default 3 and 3); KINDS a comma list
//! (default all). `VERBOSE=1` adds each failure's decisions and map.

use vtm_explorer::{ExplorerConfig, MetricConfig};
use vtm_lab::graphsim::{run, start_of, OdomDrift, SimConfig, VisionErrors};
use vtm_world::score::GroundTruth;
use vtm_worldgen::{generate, Kind};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let mode = args.first().map_or("typical", |s| s.as_str());
    let sizes: Vec<usize> = args
        .get(1)
        .map_or("10,20,40,60", |s| s.as_str())
        .split(',')
        .map(str::parse)
        .collect::<Result<_, _>>()?;
    let world_seeds: u64 = args.get(2).map_or(Ok(3), |s| s.parse())?;
    let run_seeds: u64 = args.get(3).map_or(Ok(3), |s| s.parse())?;
    let kinds: Vec<Kind> = match args.get(4) {
        Some(k) => k.split(',').map(str::parse).collect::<Result<_, _>>()?,
        None => Kind::ALL.to_vec(),
    };
    let verbose = std::env::var_os("VERBOSE").is_some();
    let errors = VisionErrors::by_name(mode).ok_or_else(|| {
        format!("unknown mode {mode:?}: none, typical, miss, count, spurious, noise or heavy")
    })?;
    let sim = SimConfig::new(errors, OdomDrift::TYPICAL);
    let mut cfg = MetricConfig::default();
    if let Some(v) = std::env::var_os("VERIFY_CONFIDENCE") {
        cfg.verify_confidence = v.to_string_lossy().parse()?;
    }
    // Calibration of the map's confidence: runs and correct maps per bin.
    const BINS: [f64; 5] = [0.0, 0.5, 0.8, 0.95, 1.0];
    let mut calib = [[0u64; 2]; 4];
    let (mut runs, mut fails, mut sum_ratio) = (0u64, 0u64, 0.0);
    let (mut said, mut false_alarms) = (0u64, 0u64);
    println!("mode {mode}: kind crossings | runs, mean traversals / m, worst / m, failed");
    for kind in kinds {
        for &n in &sizes {
            let (mut k_runs, mut k_fails, mut k_ratio, mut k_worst) = (0u64, 0u64, 0.0, 0.0f64);
            for ws in 1..=world_seeds {
                let g = generate(kind, n, ws)?;
                let truth = GroundTruth::from_world(&g.world);
                let m = g.world.paths.len() as f64;
                for seed in 0..run_seeds {
                    let r = run(
                        &truth,
                        start_of(&g.world),
                        ExplorerConfig::Default(cfg),
                        seed,
                        &sim,
                    );
                    let ratio = r.traversals as f64 / m;
                    k_runs += 1;
                    k_ratio += ratio;
                    k_worst = k_worst.max(ratio);
                    let doubted = r.map.vertices.iter().any(|v| v.doubt.is_some());
                    let c = r.map.confidence.unwrap_or(1.0);
                    let bin = (0..4).find(|&i| c < BINS[i + 1]).unwrap_or(3);
                    calib[bin][0] += 1;
                    calib[bin][1] += u64::from(r.correct);
                    if doubted && r.correct {
                        false_alarms += 1;
                    }
                    if !r.correct && (doubted || !r.complete) {
                        said += 1;
                    }
                    if !r.correct {
                        k_fails += 1;
                        println!(
                            "  FAIL {}-{n}-s{ws} run seed {seed}: complete {} doubted {doubted} traversals {} events {:?} reasons {:?}",
                            kind.name(),
                            r.complete,
                            r.traversals,
                            r.events,
                            r.score.reasons
                        );
                        if verbose {
                            println!("    decisions {:?}", r.decisions);
                            println!("    map {}", serde_json::to_string(&r.map)?);
                        }
                    }
                }
            }
            println!(
                "{:>8} {n:>3} | {k_runs:>3} runs, {:.2} m, worst {:.2} m, {k_fails} failed",
                kind.name(),
                k_ratio / k_runs as f64,
                k_worst
            );
            runs += k_runs;
            fails += k_fails;
            sum_ratio += k_ratio;
        }
    }
    println!(
        "all: {runs} runs, mean {:.2} m, {fails} failed ({:.1}%), {said} of them said so (incomplete or doubted), {} asserted wrong; {false_alarms} correct maps doubted",
        sum_ratio / runs as f64,
        100.0 * fails as f64 / runs as f64,
        fails - said
    );
    for (i, [n, ok]) in calib.iter().enumerate() {
        println!(
            "confidence [{:.2}, {:.2}): {n} runs, {ok} correct",
            BINS[i],
            BINS[i + 1]
        );
    }
    Ok(())
}
