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

use std::error::Error;

use vtm_explorer::{ExplorerConfig, MetricConfig};
use vtm_lab::graphsim::{run, start_of, OdomDrift, RunResult, SimConfig, VisionErrors};
use vtm_world::score::GroundTruth;
use vtm_worldgen::{generate, Kind};

/// The bounds of the map confidence's calibration bins.
const BINS: [f64; 5] = [0.0, 0.5, 0.8, 0.95, 1.0];

/// What the command line asks for.
struct Args {
    mode: String,
    sizes: Vec<usize>,
    world_seeds: u64,
    run_seeds: u64,
    kinds: Vec<Kind>,
    /// `VERBOSE` set: each failure's decisions and map too.
    verbose: bool,
}

impl Args {
    fn parse() -> Result<Args, Box<dyn Error>> {
        let a = vtm_lab::sweep::SweepArgs::from_env("typical")?;
        let kinds: Vec<Kind> = match a.rest.first() {
            Some(k) => k.split(',').map(str::parse).collect::<Result<_, _>>()?,
            None => Kind::ALL.to_vec(),
        };
        let verbose = std::env::var_os("VERBOSE").is_some();
        Ok(Args {
            mode: a.mode,
            sizes: a.sizes,
            world_seeds: a.world_seeds,
            run_seeds: a.run_seeds,
            kinds,
            verbose,
        })
    }
}

/// The runs of one kind and size: how many, the failed ones, and the sum
/// and the worst of their traversals per path.
#[derive(Default)]
struct Group {
    runs: u64,
    fails: u64,
    ratio: f64,
    worst: f64,
}

/// The totals over every run.
#[derive(Default)]
struct Totals {
    runs: u64,
    fails: u64,
    sum_ratio: f64,
    /// Failed runs that said so (incomplete or doubted).
    said: u64,
    /// Correct maps doubted.
    false_alarms: u64,
    /// Calibration of the map's confidence: runs and correct maps per bin.
    calib: [[u64; 2]; 4],
}

impl Totals {
    /// Counts a run's confidence and doubt.
    fn record(&mut self, r: &RunResult, doubted: bool) {
        let c = r.map.confidence.unwrap_or(1.0);
        let bin = (0..4).find(|&i| c < BINS[i + 1]).unwrap_or(3);
        self.calib[bin][0] += 1;
        self.calib[bin][1] += u64::from(r.correct);
        if doubted && r.correct {
            self.false_alarms += 1;
        }
        if !r.correct && (doubted || !r.complete) {
            self.said += 1;
        }
    }

    fn add(&mut self, g: &Group) {
        self.runs += g.runs;
        self.fails += g.fails;
        self.sum_ratio += g.ratio;
    }

    fn print(&self) {
        let (runs, fails, said, false_alarms) =
            (self.runs, self.fails, self.said, self.false_alarms);
        println!(
            "all: {runs} runs, mean {:.2} m, {fails} failed ({:.1}%), {said} of them said so (incomplete or doubted), {} asserted wrong; {false_alarms} correct maps doubted",
            self.sum_ratio / runs as f64,
            100.0 * fails as f64 / runs as f64,
            fails - said
        );
        for (i, [n, ok]) in self.calib.iter().enumerate() {
            println!(
                "confidence [{:.2}, {:.2}): {n} runs, {ok} correct",
                BINS[i],
                BINS[i + 1]
            );
        }
    }
}

fn main() -> Result<(), Box<dyn Error>> {
    let args = Args::parse()?;
    let mode = args.mode.as_str();
    let errors = VisionErrors::by_name(mode).ok_or_else(|| {
        format!("unknown mode {mode:?}: none, typical, miss, count, spurious, noise or heavy")
    })?;
    let sim = SimConfig::new(errors, OdomDrift::TYPICAL);
    let mut cfg = MetricConfig::default();
    if let Some(v) = std::env::var_os("VERIFY_CONFIDENCE") {
        cfg.verify_confidence = v.to_string_lossy().parse()?;
    }
    let mut totals = Totals::default();
    println!("mode {mode}: kind crossings | runs, mean traversals / m, worst / m, failed");
    for &kind in &args.kinds {
        for &n in &args.sizes {
            let g = group(kind, n, &args, &sim, cfg, &mut totals)?;
            println!(
                "{:>8} {n:>3} | {:>3} runs, {:.2} m, worst {:.2} m, {} failed",
                kind.name(),
                g.runs,
                g.ratio / g.runs as f64,
                g.worst,
                g.fails
            );
            totals.add(&g);
        }
    }
    totals.print();
    Ok(())
}

/// Every world seed and run seed of `kind` with `n` crossings, each failure
/// printed as it comes.
fn group(
    kind: Kind,
    n: usize,
    args: &Args,
    sim: &SimConfig,
    cfg: MetricConfig,
    totals: &mut Totals,
) -> Result<Group, Box<dyn Error>> {
    let mut g = Group::default();
    for ws in 1..=args.world_seeds {
        let w = generate(kind, n, ws)?;
        let truth = GroundTruth::from_world(&w.world);
        let m = w.world.paths.len() as f64;
        for seed in 0..args.run_seeds {
            let r = run(
                &truth,
                start_of(&w.world),
                ExplorerConfig::Default(cfg),
                seed,
                sim,
            );
            let ratio = r.traversals as f64 / m;
            g.runs += 1;
            g.ratio += ratio;
            g.worst = g.worst.max(ratio);
            let doubted = r.map.vertices.iter().any(|v| v.doubt.is_some());
            totals.record(&r, doubted);
            if !r.correct {
                g.fails += 1;
                println!(
                    "  FAIL {}-{n}-s{ws} run seed {seed}: complete {} doubted {doubted} traversals {} events {:?} reasons {:?}",
                    kind.name(),
                    r.complete,
                    r.traversals,
                    r.events,
                    r.score.reasons
                );
                if args.verbose {
                    println!("    decisions {:?}", r.decisions);
                    println!("    map {}", serde_json::to_string(&r.map)?);
                }
            }
        }
    }
    Ok(g)
}
