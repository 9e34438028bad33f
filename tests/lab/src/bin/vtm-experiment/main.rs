//! `vtm-experiment` (`launch/vtm experiment`): the paper's Table 1 with the
//! real vision in the loop, and the same on any set of worlds.
//!
//! Runs the stepped pipeline (simulated P3AT, rendered camera, GeNav,
//! explorer; `vtm_lab::stepped`) for every world, strategy and seed, in
//! parallel over the machine's cores, optionally with vision errors injected
//! on top of the real vision (`vtm_lab::inject`) and under several camera
//! looks (`--appearance`, `vtm_world::world::Look`). Writes `DIR/results.json`
//! (every run), `DIR/results.md` (the table laid out like the paper's, the
//! paper's row beside ours), `DIR/maps/*.json` and the plots
//! `DIR/{traversals,failures,time}.svg`. `results.md` also holds the
//! calibration (confidence and flags against the verdicts) and the
//! traversals beside the greedy bound and the oracle.
//!
//! `launch/vtm experiment --out docs/experiments/table1 table1` (the paper's
//! four maps, 10 seeds, both strategies). `--set NAME` runs a set of the
//! registry (`docs/evaluation/sets.toml`, `docs/evaluation.md`) exactly as
//! registered, an evaluation set only once and from a clean checkout.
//! `--merge DIR` (repeated) runs nothing: it joins earlier results
//! directories into `--out` (a run of a later one replaces the same run of
//! an earlier one) and writes the same outputs, e.g. to rerun only the runs
//! a change can affect.

mod merge;
mod run;
mod set;

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

use anyhow::{bail, Context, Result};
use clap::Parser;
use vtm_explorer::store::load_config;
use vtm_explorer::{ExplorerConfig, StrategyKind};
use vtm_lab::bounds;
use vtm_lab::calibration::calibrate;
use vtm_lab::experiment::{
    expand_world, look_key, plot_svg, results_markdown, summarise, table_markdown, Plot,
    Provenance, Results, RunResult, OWN_LOOK, RESULTS_FORMAT,
};
use vtm_lab::graphsim::VisionErrors;
use vtm_lab::protocol::REGISTRY_FILE;
use vtm_world::world::Look;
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
    /// Seeds per world and strategy [default: 10].
    #[arg(long)]
    seeds: Option<u64>,
    /// First seed [default: 1].
    #[arg(long)]
    first_seed: Option<u64>,
    /// Strategies to compare (`paper`, `default`), each with its default
    /// tunables or as `STRATEGY:FILE` with those of FILE (a TOML file of
    /// the strategy's config fields, as the explorer service's `--config`;
    /// absent ones keep their default). Such runs are named `STRATEGY:STEM`
    /// (STEM the file's name without extension) in the results
    /// [default: paper,default].
    #[arg(long, value_delimiter = ',')]
    strategies: Option<Vec<String>>,
    /// Vision errors injected on top of the real vision, by name: none,
    /// typical (4 deg azimuth noise, 2% missed, 2% spurious, 3% wrong
    /// counts), every (each shape of error at about 2%), miss, spurious,
    /// count, noise (one error at 3x), heavy
    /// [default: none].
    #[arg(long)]
    errors: Option<String>,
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
    /// Camera looks, a comma list: every run is repeated under each.
    /// `none` (the world's own look: its `[appearance]` if any, else the
    /// built-in one), `random:SEED` or `random:A-B` (the seeded random
    /// looks of seeds A to B), or TOML files with an `[appearance]` table
    /// (a world file's will do), named by their file stem in the results
    /// [default: none].
    #[arg(long, value_name = "LIST")]
    appearance: Option<String>,
    /// Parallel runs (default: the machine's cores).
    #[arg(long, short)]
    jobs: Option<usize>,
    /// Results directory [default: out/experiment; with --set,
    /// docs/experiments/NAME].
    #[arg(long)]
    out: Option<PathBuf>,
    /// Camera calibration [default: launch/config/camera.toml].
    #[arg(long)]
    camera_config: Option<PathBuf>,
    /// Simulated time limit per run, seconds [default: 7200].
    #[arg(long)]
    max_sim_s: Option<f64>,
    /// Run the registered set NAME exactly as registered (no worlds,
    /// seeds, strategies, errors, looks or time limit on the command line): an
    /// evaluation set only while its status is `fixed`, from a clean
    /// checkout at or after the commit it was fixed at; the registry then
    /// records the run. See docs/evaluation.md.
    #[arg(long, value_name = "NAME")]
    set: Option<String>,
    /// The registry of run sets.
    #[arg(long, default_value = REGISTRY_FILE)]
    registry: PathBuf,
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
    /// strategy, seed, errors, look) of a later directory replaces the
    /// same run of an earlier one. Repeat for each directory.
    #[arg(long, value_name = "DIR")]
    merge: Vec<PathBuf>,
}

/// The vision errors of `--errors NAME` and its overrides.
fn errors_of(
    name: &str,
    miss: Option<f64>,
    spurious: Option<f64>,
    azimuth_sigma: Option<f64>,
    wrong_count: Option<f64>,
) -> Result<VisionErrors> {
    let Some(mut e) = VisionErrors::by_name(name) else {
        bail!(
            "--errors {name:?}: one of none, typical, every, miss, spurious, count, noise, heavy"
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
    prob("miss", miss, &mut e.miss_p)?;
    prob("false", spurious, &mut e.spurious_p)?;
    prob("wrong-count", wrong_count, &mut e.wrong_count_p)?;
    if let Some(s) = azimuth_sigma {
        if !(0.0..=90.0).contains(&s) {
            bail!("--azimuth-sigma {s}: degrees, 0 to 90");
        }
        e.azimuth_sigma_deg = s;
    }
    Ok(e)
}

/// What to run, from the command line or a registered set.
struct Plan {
    worlds: Vec<String>,
    first_seed: u64,
    seeds: u64,
    strategies: Vec<String>,
    errors: VisionErrors,
    /// The camera looks, each run repeated under every one.
    looks: Vec<Look>,
    max_sim_s: f64,
    out: PathBuf,
    set: Option<set::SetRun>,
}

impl Plan {
    /// The plan of the command line's worlds and options.
    fn of_args(a: &Args) -> Result<Plan> {
        Ok(Plan {
            worlds: if a.worlds.is_empty() {
                vec!["table1".to_string()]
            } else {
                a.worlds.clone()
            },
            first_seed: a.first_seed.unwrap_or(1),
            seeds: a.seeds.unwrap_or(10),
            strategies: a
                .strategies
                .clone()
                .unwrap_or_else(|| vec!["paper".into(), "default".into()]),
            errors: errors_of(
                a.errors.as_deref().unwrap_or("none"),
                a.miss,
                a.spurious,
                a.azimuth_sigma,
                a.wrong_count,
            )?,
            looks: Look::parse_list(a.appearance.as_deref().unwrap_or(OWN_LOOK))?,
            max_sim_s: a.max_sim_s.unwrap_or(7200.0),
            out: a.out.clone().unwrap_or_else(|| "out/experiment".into()),
            set: None,
        })
    }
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

fn git(args: &[&str]) -> Option<String> {
    let out = Command::new("git").args(args).output().ok()?;
    out.status
        .success()
        .then(|| String::from_utf8_lossy(&out.stdout).trim().to_string())
}

/// The commit the runs' code was built from (`tests/lab/build.rs`); when the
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

fn main() -> Result<()> {
    let args = Args::parse();
    if !args.merge.is_empty() {
        if args.set.is_some() {
            bail!("--merge joins results directories and runs nothing: drop --set");
        }
        let out = args.out.clone().unwrap_or_else(|| "out/experiment".into());
        std::fs::create_dir_all(&out).with_context(|| format!("creating {}", out.display()))?;
        let mut results = merge::merge(&args, &out)?;
        sort_runs(&mut results.runs);
        return write_outputs(&out, &mut results);
    }
    let plan = match &args.set {
        Some(name) => set::plan_of_set(&args, name)?,
        None => Plan::of_args(&args)?,
    };
    let camera_config = args
        .camera_config
        .clone()
        .unwrap_or_else(|| "launch/config/camera.toml".into());
    let camera = CameraModel::load(&camera_config)?;
    let root = std::env::current_dir()?;
    let mut worlds = Vec::new();
    for s in &plan.worlds {
        worlds.extend(expand_world(s, &root)?);
    }
    let strategies: Vec<(String, ExplorerConfig)> = plan
        .strategies
        .iter()
        .map(|s| strategy_of(s))
        .collect::<Result<_>>()?;
    let jobs = run::jobs_of(&worlds, &strategies, &plan)?;
    for dir in std::iter::once("maps").chain(args.trace.then_some("traces")) {
        let d = plan.out.join(dir);
        std::fs::create_dir_all(&d).with_context(|| format!("creating {}", d.display()))?;
    }
    let threads = args
        .jobs
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    let command = command_line();
    let provenance_start = (commit(), now_utc());
    eprintln!(
        "vtm-experiment: {} runs ({}) on {threads} threads, results in {}{}",
        jobs.len(),
        shape(&plan, worlds.len(), strategies.len()),
        plan.out.display(),
        plan.set.as_ref().map_or(String::new(), |s| format!(
            " (set {}, {})",
            s.set.name,
            s.set.counts_as().name()
        ))
    );
    let wall = Instant::now();
    let mut runs = run::run_all(&jobs, &camera, &plan, &args, threads)?;
    sort_runs(&mut runs);
    let mut results = Results {
        format: RESULTS_FORMAT.into(),
        provenance: Provenance {
            commit: provenance_start.0,
            started: provenance_start.1,
            command,
            jobs: threads,
            wall_time_s: wall.elapsed().as_secs_f64(),
        },
        set: plan.set.as_ref().map(set::record),
        runs,
        calibration: None,
    };
    write_outputs(&plan.out, &mut results)?;
    if let Some(s) = &plan.set {
        set::record_in_registry(s, &plan.out);
    }
    Ok(())
}

/// What multiplies to the number of runs, e.g. `4 worlds x 2 strategies x
/// 10 seeds`, and `x N looks` when there are several.
fn shape(plan: &Plan, worlds: usize, strategies: usize) -> String {
    let looks = match plan.looks.len() {
        1 => String::new(),
        n => format!(" x {n} looks"),
    };
    format!(
        "{worlds} worlds x {strategies} strategies x {} seeds{looks}",
        plan.seeds
    )
}

/// Runs in the order of the results files: by size, world, strategy,
/// seed and look.
fn sort_runs(runs: &mut [RunResult]) {
    fn key(r: &RunResult) -> (usize, &str, &str, u64, (u8, u64, &str)) {
        let look = look_key(&r.appearance);
        (r.crossings, &r.world, &r.strategy, r.seed, look)
    }
    runs.sort_by(|a, b| key(a).cmp(&key(b)));
}

/// `results.json` (with the calibration, and the yardsticks of runs that
/// lack them), `results.md`, the plots and the table on stdout.
fn write_outputs(out: &Path, results: &mut Results) -> Result<()> {
    bounds::fill(&mut results.runs, &std::env::current_dir()?);
    results.calibration = Some(calibrate(&results.runs));
    write(
        &out.join("results.json"),
        &serde_json::to_string_pretty(&results)?,
    )?;
    write(&out.join("results.md"), &results_markdown(results))?;
    let rows = summarise(&results.runs);
    for p in Plot::ALL {
        write(&out.join(p.file()), &plot_svg(&rows, p)?)?;
    }
    print!("{}", table_markdown(&rows));
    let failures = results.runs.iter().filter(|r| r.failed()).count();
    println!(
        "{} runs, {failures} failed, {:.0} s wall time; {}/results.md, results.json, maps/, traversals.svg, failures.svg, time.svg",
        results.runs.len(),
        results.provenance.wall_time_s,
        out.display()
    );
    Ok(())
}

#[cfg(test)]
mod tests;
