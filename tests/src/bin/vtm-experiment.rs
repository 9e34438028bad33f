//! `vtm-experiment` (`launch/vtm experiment`): the paper's Table 1 with the
//! real vision in the loop, and the same on any set of worlds.
//!
//! Runs the stepped pipeline (simulated P3AT, rendered camera, GeNav,
//! explorer; `vtm_tests::stepped`) for every world, strategy and seed, in
//! parallel over the machine's cores, optionally with vision errors injected
//! on top of the real vision (`vtm_tests::inject`). Writes `DIR/results.json`
//! (every run), `DIR/results.md` (the table laid out like the paper's, the
//! paper's row beside ours), `DIR/maps/*.json` and the plots
//! `DIR/{traversals,failures,time}.svg`; `--update-readme README.md`
//! regenerates the README's table from the same results.
//!
//! `launch/vtm experiment --out docs/experiments/table1 table1` (the paper's
//! four maps, 10 seeds, both strategies). `--merge DIR` (repeated) runs
//! nothing: it joins earlier results directories into `--out` (a run of a
//! later one replaces the same run of an earlier one) and writes the same
//! outputs, e.g. to rerun only the runs a change can affect.

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::Instant;

use anyhow::{bail, Context, Result};
use clap::Parser;
use indicatif::{ProgressBar, ProgressStyle};
use vtm_explorer::store::load_config;
use vtm_explorer::{ExplorerConfig, StrategyKind};
use vtm_tests::experiment::{
    expand_world, plot_svg, readme_block, replace_readme_block, results_markdown, summarise,
    table_markdown, Plot, Provenance, Results, RunResult, WorldEntry, RESULTS_FORMAT,
};
use vtm_tests::graphsim::VisionErrors;
use vtm_tests::stepped::{run, RunConfig};
use vtm_world::CameraModel;

#[derive(Debug, Parser)]
#[command(
    name = "vtm-experiment",
    about = "The paper's Table 1 with real vision in the loop, on shipped or generated worlds"
)]
struct Args {
    /// Worlds: shipped names (minimal small middle large rosarium default),
    /// `table1` (the paper's four), `shipped` (all six), world files, or
    /// generated worlds `gen:KINDS:SIZES:SEEDS` (e.g. `gen:all:10,20,40:1-3`,
    /// kinds grid lattice ring garden tree random). Default: `table1`.
    worlds: Vec<String>,
    /// Seeds per world and strategy.
    #[arg(long, default_value_t = 10)]
    seeds: u64,
    /// First seed.
    #[arg(long, default_value_t = 1)]
    first_seed: u64,
    /// Strategies to compare (`paper`, `default`), each with its default
    /// tunables or as `STRATEGY:FILE` with those of FILE (a TOML file of
    /// the strategy's config fields, as the explorer service's `--config`;
    /// absent ones keep their default). Such runs are named `STRATEGY:STEM`
    /// (STEM the file's name without extension) in the results.
    #[arg(long, value_delimiter = ',', default_value = "paper,default")]
    strategies: Vec<String>,
    /// Vision errors injected on top of the real vision, by name: none,
    /// typical (4 deg azimuth noise, 2% missed, 2% spurious, 3% wrong
    /// counts), every (each shape of error at about 2%), miss, spurious,
    /// count, noise (one error at 3x), heavy.
    #[arg(long, default_value = "none")]
    errors: String,
    /// Probability that a crossing is driven through unreported (overrides --errors).
    #[arg(long)]
    miss: Option<f64>,
    /// Probability per path of a spurious crossing report (overrides --errors).
    #[arg(long = "false")]
    spurious: Option<f64>,
    /// Gaussian noise on reported azimuths, degrees (overrides --errors).
    #[arg(long)]
    azimuth_sigma: Option<f64>,
    /// Probability that a report drops or adds an exit (overrides --errors).
    #[arg(long)]
    wrong_count: Option<f64>,
    /// Parallel runs (default: the machine's cores).
    #[arg(long, short)]
    jobs: Option<usize>,
    /// Results directory.
    #[arg(long, default_value = "out/experiment")]
    out: PathBuf,
    /// Camera calibration.
    #[arg(long, default_value = "launch/config/camera.toml")]
    camera_config: PathBuf,
    /// Simulated time limit per run, seconds.
    #[arg(long, default_value_t = 7200.0)]
    max_sim_s: f64,
    /// Regenerate the experiment block of this README from the results.
    #[arg(long)]
    update_readme: Option<PathBuf>,
    /// Print one line per run also on a terminal.
    #[arg(long)]
    verbose: bool,
    /// Also write `DIR/traces/*.json`: every crossing report of a run with
    /// what vision reported, the true crossing and the explorer's vertex;
    /// and `DIR/traces/*.inputs.json`: every report the explorer got, in
    /// order (exit-unavailable answers and injected errors included), for
    /// the `replay` example.
    #[arg(long)]
    trace: bool,
    /// Run nothing: join the results of these directories (their
    /// `results.json`, maps and traces) into `--out`; a run (world,
    /// strategy, seed, errors) of a later directory replaces the same run
    /// of an earlier one. Repeat for each directory.
    #[arg(long, value_name = "DIR")]
    merge: Vec<PathBuf>,
}

fn errors_of(a: &Args) -> Result<VisionErrors> {
    let Some(mut e) = VisionErrors::by_name(&a.errors) else {
        bail!(
            "--errors {:?}: one of none, typical, every, miss, spurious, count, noise, heavy",
            a.errors
        );
    };
    let prob = |name: &str, v: Option<f64>, into: &mut f64| -> Result<()> {
        if let Some(v) = v {
            if !(0.0..=1.0).contains(&v) {
                bail!("--{name} {v}: a probability, 0 to 1");
            }
            *into = v;
        }
        Ok(())
    };
    prob("miss", a.miss, &mut e.miss_p)?;
    prob("false", a.spurious, &mut e.spurious_p)?;
    prob("wrong-count", a.wrong_count, &mut e.wrong_count_p)?;
    if let Some(s) = a.azimuth_sigma {
        if !(0.0..=90.0).contains(&s) {
            bail!("--azimuth-sigma {s}: degrees, 0 to 90");
        }
        e.azimuth_sigma_deg = s;
    }
    Ok(e)
}

/// A `--strategies` entry: `STRATEGY` with its default tunables, or
/// `STRATEGY:FILE` with those of FILE, named `STRATEGY:STEM`.
fn strategy_of(spec: &str) -> Result<(String, ExplorerConfig)> {
    let (kind_name, file) = match spec.split_once(':') {
        Some((kind, file)) => (kind, Some(Path::new(file))),
        None => (spec, None),
    };
    let kind: StrategyKind = kind_name
        .parse()
        .with_context(|| format!("--strategies {spec:?}"))?;
    let cfg = load_config(kind, file).with_context(|| format!("--strategies {spec:?}"))?;
    let name = match file {
        None => spec.to_string(),
        Some(f) => {
            let stem = f
                .file_stem()
                .map(|s| s.to_string_lossy())
                .unwrap_or_default();
            if stem.is_empty() {
                bail!("--strategies {spec:?}: no file name after the colon");
            }
            format!("{kind_name}:{stem}")
        }
    };
    Ok((name, cfg))
}

/// One run to do.
struct Job<'a> {
    world: &'a WorldEntry,
    explorer: ExplorerConfig,
    strategy_name: String,
    seed: u64,
}

fn run_one(
    job: &Job,
    camera: &CameraModel,
    args: &Args,
    errors: VisionErrors,
) -> Result<RunResult> {
    let mut cfg = RunConfig::new(StrategyKind::Default, job.seed);
    cfg.explorer = job.explorer;
    cfg.max_sim_s = args.max_sim_s;
    cfg.errors = errors;
    let out = run(&job.world.world, camera, &cfg);
    let map_file = format!(
        "maps/{}-{}-{}.json",
        job.world.name, job.strategy_name, job.seed
    );
    let text = serde_json::to_string_pretty(&out.map).context("serialising a map")?;
    let path = args.out.join(&map_file);
    std::fs::write(&path, text).with_context(|| format!("writing {}", path.display()))?;
    if args.trace {
        let file = args.out.join(format!(
            "traces/{}-{}-{}.json",
            job.world.name, job.strategy_name, job.seed
        ));
        let text = serde_json::to_string(&out.reports).context("serialising a trace")?;
        std::fs::write(&file, text).with_context(|| format!("writing {}", file.display()))?;
        let file = vtm_tests::stepped::inputs_file(&file);
        let text = serde_json::to_string(&out.inputs).context("serialising a trace's inputs")?;
        std::fs::write(&file, text).with_context(|| format!("writing {}", file.display()))?;
    }
    let w = &job.world.world;
    Ok(RunResult {
        world: job.world.name.clone(),
        group: job.world.group.clone(),
        source: job.world.source.clone(),
        crossings: w.crossings.len(),
        paths: w.paths.len(),
        strategy: job.strategy_name.clone(),
        seed: job.seed,
        errors,
        complete: out.complete,
        given_up: out.given_up.clone(),
        map_correct: out.score.correct,
        crossings_traversed: out.traversals,
        exploration_time_s: out.sim_s,
        wall_time_s: out.wall_s,
        frames: out.frames,
        map_file,
        reasons: out.score.reasons.clone(),
        injected: out.injected,
        reports_off: out
            .reports
            .iter()
            .filter(|r| r.exits_reported != r.exits_true || r.distance_m > 3.0)
            .count(),
        reports: out.reports.len(),
        doubted_vertices: out
            .map
            .vertices
            .iter()
            .filter(|v| v.doubt.is_some())
            .count(),
        confidence: out.map.confidence,
    })
}

fn line(r: &RunResult) -> String {
    format!(
        "{} {} seed {}: {} traversals, {:.0} s simulated in {:.1} s, {}{}",
        r.world,
        r.strategy,
        r.seed,
        r.crossings_traversed,
        r.exploration_time_s,
        r.wall_time_s,
        if r.failed() { "FAILED" } else { "correct" },
        if r.failed() {
            format!(" ({})", r.reasons.join("; "))
        } else {
            String::new()
        }
    )
}

fn git(args: &[&str]) -> Option<String> {
    let out = Command::new("git").args(args).output().ok()?;
    out.status
        .success()
        .then(|| String::from_utf8_lossy(&out.stdout).trim().to_string())
}

/// The commit the runs' code was built from (`tests/build.rs`); when the
/// working directory is a checkout at another commit, that one is named
/// too (a binary copied away for a long evaluation runs in a checkout
/// that has moved on).
fn commit() -> String {
    let built = env!("VTM_BUILD_COMMIT");
    let Some(head) = git(&["rev-parse", "--short", "HEAD"]) else {
        return built.to_string();
    };
    let dirty =
        git(&["status", "--porcelain", "--untracked-files=no"]).is_some_and(|s| !s.is_empty());
    let here = if dirty { format!("{head}-dirty") } else { head };
    if here == built {
        here
    } else {
        format!("{built} (built; run in a checkout at {here})")
    }
}

fn now_utc() -> String {
    Command::new("date")
        .args(["-u", "+%Y-%m-%d %H:%M UTC"])
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map_or_else(
            || "unknown".into(),
            |o| String::from_utf8_lossy(&o.stdout).trim().to_string(),
        )
}

fn write(path: &Path, text: &str) -> Result<()> {
    std::fs::write(path, text).with_context(|| format!("writing {}", path.display()))
}

/// The command line as `results.json` records it.
fn command_line() -> String {
    std::iter::once("launch/vtm experiment".to_string())
        .chain(std::env::args().skip(1))
        .collect::<Vec<_>>()
        .join(" ")
}

/// `--merge`: the runs of every directory, later ones replacing earlier
/// ones, with their maps and traces copied into `--out`.
fn merge(args: &Args) -> Result<Results> {
    if !args.worlds.is_empty() {
        bail!("--merge joins results directories and runs nothing: give no worlds");
    }
    let out = std::fs::canonicalize(&args.out).ok();
    let mut runs: Vec<RunResult> = Vec::new();
    let mut commits: Vec<String> = Vec::new();
    let mut started: Option<String> = None;
    let (mut jobs, mut wall_time_s) = (0, 0.0);
    for dir in &args.merge {
        if out.is_some() && std::fs::canonicalize(dir).ok() == out {
            bail!(
                "--merge {}: it is the --out directory; merge into another one",
                dir.display()
            );
        }
        let file = dir.join("results.json");
        let text = std::fs::read_to_string(&file).with_context(|| {
            format!(
                "reading {} (--merge takes results directories)",
                file.display()
            )
        })?;
        let res: Results =
            serde_json::from_str(&text).with_context(|| format!("parsing {}", file.display()))?;
        if res.format != RESULTS_FORMAT {
            bail!(
                "{}: format {:?}, this vtm-experiment reads {RESULTS_FORMAT:?}",
                file.display(),
                res.format
            );
        }
        let p = &res.provenance;
        if !commits.contains(&p.commit) {
            commits.push(p.commit.clone());
        }
        if started.as_ref().is_none_or(|s| p.started < *s) {
            started = Some(p.started.clone());
        }
        jobs = jobs.max(p.jobs);
        wall_time_s += p.wall_time_s;
        for r in res.runs {
            let trace = r.map_file.replacen("maps/", "traces/", 1);
            let inputs = vtm_tests::stepped::inputs_file(Path::new(&trace));
            let inputs = inputs.to_string_lossy();
            for rel in [r.map_file.as_str(), trace.as_str(), &inputs] {
                let (from, to) = (dir.join(rel), args.out.join(rel));
                if rel == r.map_file || from.exists() {
                    if let Some(parent) = to.parent() {
                        std::fs::create_dir_all(parent)
                            .with_context(|| format!("creating {}", parent.display()))?;
                    }
                    std::fs::copy(&from, &to).with_context(|| {
                        format!("copying {} to {}", from.display(), to.display())
                    })?;
                }
            }
            runs.retain(|o| {
                (&o.world, &o.strategy, o.seed, o.errors)
                    != (&r.world, &r.strategy, r.seed, r.errors)
            });
            runs.push(r);
        }
    }
    Ok(Results {
        format: RESULTS_FORMAT.into(),
        provenance: Provenance {
            commit: commits.join("+"),
            started: started.unwrap_or_else(|| "unknown".into()),
            command: command_line(),
            jobs,
            wall_time_s,
        },
        runs,
    })
}

fn main() -> Result<()> {
    let args = Args::parse();
    if !args.merge.is_empty() {
        std::fs::create_dir_all(&args.out)
            .with_context(|| format!("creating {}", args.out.display()))?;
        let mut results = merge(&args)?;
        sort_runs(&mut results.runs);
        return write_outputs(&args, &results);
    }
    let errors = errors_of(&args)?;
    let camera = CameraModel::load(&args.camera_config)?;
    let root = std::env::current_dir()?;
    let specs = if args.worlds.is_empty() {
        vec!["table1".to_string()]
    } else {
        args.worlds.clone()
    };
    let mut worlds = Vec::new();
    for s in &specs {
        worlds.extend(expand_world(s, &root)?);
    }
    let strategies: Vec<(String, ExplorerConfig)> = args
        .strategies
        .iter()
        .map(|s| strategy_of(s))
        .collect::<Result<_>>()?;
    let mut jobs: Vec<Job> = Vec::new();
    for w in &worlds {
        for (name, explorer) in &strategies {
            for seed in args.first_seed..args.first_seed + args.seeds {
                jobs.push(Job {
                    world: w,
                    explorer: *explorer,
                    strategy_name: name.clone(),
                    seed,
                });
            }
        }
    }
    // Longest first, so the last runs to finish are short ones.
    jobs.sort_by_key(|j| {
        let paper = matches!(j.explorer, ExplorerConfig::Paper(_));
        let cost = j.world.world.paths.len() * if paper { 4 } else { 1 };
        std::cmp::Reverse(cost)
    });
    let maps = args.out.join("maps");
    std::fs::create_dir_all(&maps).with_context(|| format!("creating {}", maps.display()))?;
    if args.trace {
        let traces = args.out.join("traces");
        std::fs::create_dir_all(&traces)
            .with_context(|| format!("creating {}", traces.display()))?;
    }
    let threads = args
        .jobs
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .context("starting the worker threads")?;
    let command = command_line();
    let provenance_start = (commit(), now_utc());
    let tty = std::io::stderr().is_terminal();
    let bar = if tty {
        ProgressBar::new(jobs.len() as u64)
    } else {
        ProgressBar::hidden()
    };
    bar.set_style(
        ProgressStyle::with_template(
            "{spinner} {pos}/{len} runs [{bar:30}] {elapsed} elapsed, about {eta} to go | {msg}",
        )
        .expect("a valid template")
        .progress_chars("=> "),
    );
    let failed = Mutex::new(0usize);
    eprintln!(
        "vtm-experiment: {} runs ({} worlds x {} strategies x {} seeds) on {threads} threads, results in {}",
        jobs.len(),
        worlds.len(),
        strategies.len(),
        args.seeds,
        args.out.display()
    );
    let wall = Instant::now();
    // A work queue in the sorted order (rayon's `par_iter` splits the list
    // in halves, so a second thread would start in the middle of it): each
    // worker takes the next longest run, and the last to finish are short.
    let next = AtomicUsize::new(0);
    let done: Mutex<Vec<Result<RunResult>>> = Mutex::new(Vec::with_capacity(jobs.len()));
    pool.scope(|s| {
        for _ in 0..threads {
            s.spawn(|_| loop {
                let i = next.fetch_add(1, Ordering::Relaxed);
                let Some(j) = jobs.get(i) else { break };
                let r = run_one(j, &camera, &args, errors);
                if let Ok(r) = &r {
                    let mut f = failed.lock().expect("no thread panicked holding it");
                    *f += r.failed() as usize;
                    bar.set_message(format!("{} failed", *f));
                    if tty && args.verbose {
                        bar.println(line(r));
                    } else if !tty {
                        eprintln!("{}", line(r));
                    }
                }
                if r.is_err() {
                    // Start no more runs: the error ends the experiment.
                    next.store(jobs.len(), Ordering::Relaxed);
                }
                bar.inc(1);
                done.lock().expect("no thread panicked holding it").push(r);
            });
        }
    });
    let mut runs = done
        .into_inner()
        .expect("no thread panicked holding it")
        .into_iter()
        .collect::<Result<Vec<RunResult>>>()?;
    bar.finish_and_clear();
    sort_runs(&mut runs);
    let results = Results {
        format: RESULTS_FORMAT.into(),
        provenance: Provenance {
            commit: provenance_start.0,
            started: provenance_start.1,
            command,
            jobs: threads,
            wall_time_s: wall.elapsed().as_secs_f64(),
        },
        runs,
    };
    write_outputs(&args, &results)
}

/// Runs in the order of the results files: by size, world, strategy, seed.
fn sort_runs(runs: &mut [RunResult]) {
    runs.sort_by(|a, b| {
        (a.crossings, &a.world, &a.strategy, a.seed).cmp(&(
            b.crossings,
            &b.world,
            &b.strategy,
            b.seed,
        ))
    });
}

/// `results.json`, `results.md`, the plots, the table on stdout and, with
/// `--update-readme`, the README block.
fn write_outputs(args: &Args, results: &Results) -> Result<()> {
    write(
        &args.out.join("results.json"),
        &serde_json::to_string_pretty(&results)?,
    )?;
    write(&args.out.join("results.md"), &results_markdown(results))?;
    let rows = summarise(&results.runs);
    for p in Plot::ALL {
        write(&args.out.join(p.file()), &plot_svg(&rows, p)?)?;
    }
    print!("{}", table_markdown(&rows));
    let failures = results.runs.iter().filter(|r| r.failed()).count();
    println!(
        "{} runs, {failures} failed, {:.0} s wall time; {}/results.md, results.json, maps/, traversals.svg, failures.svg, time.svg",
        results.runs.len(),
        results.provenance.wall_time_s,
        args.out.display()
    );
    if let Some(readme) = &args.update_readme {
        let text = std::fs::read_to_string(readme)
            .with_context(|| format!("reading {}", readme.display()))?;
        let block = readme_block(results, &args.out.display().to_string());
        write(readme, &replace_readme_block(&text, &block, readme)?)?;
        println!("regenerated the experiment table in {}", readme.display());
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use vtm_explorer::{ExitOrder, MetricConfig};

    fn file(name: &str, text: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("vtm-experiment-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        p
    }

    #[test]
    fn a_strategy_takes_its_tunables_from_a_file_and_is_named_after_it() {
        let (name, cfg) = strategy_of("default").unwrap();
        assert_eq!(name, "default");
        assert_eq!(cfg, ExplorerConfig::Default(MetricConfig::default()));
        let p = file("turn.toml", "exit_order = \"sharpest_turn\"\n");
        let (name, cfg) = strategy_of(&format!("default:{}", p.display())).unwrap();
        assert_eq!(name, "default:turn");
        let ExplorerConfig::Default(m) = cfg else {
            panic!("{cfg:?}")
        };
        assert_eq!(m.exit_order, ExitOrder::SharpestTurn);
        // The other tunables keep their defaults.
        assert_eq!(m.verify_long_legs, MetricConfig::default().verify_long_legs);
    }

    #[test]
    fn a_bad_strategy_file_says_which_and_why() {
        let p = file("bad.toml", "exit_ordre = \"sharpest_turn\"\n");
        let e = format!(
            "{:#}",
            strategy_of(&format!("default:{}", p.display())).unwrap_err()
        );
        assert!(e.contains("bad.toml") && e.contains("exit_ordre"), "{e}");
        let e = format!(
            "{:#}",
            strategy_of("default:/no/such/file.toml").unwrap_err()
        );
        assert!(e.contains("/no/such/file.toml"), "{e}");
        assert!(strategy_of("greedy").is_err());
    }
}
