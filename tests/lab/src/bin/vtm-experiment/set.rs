//! `--set NAME`: a registered run set (`docs/evaluation/sets.toml`), run
//! exactly as registered, refused when the protocol says it may not run
//! (`vtm_lab::protocol::check_runnable`), and recorded in the registry
//! after it ran.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use vtm_lab::experiment::SetRecord;
use vtm_lab::protocol::{check_runnable, mark_run, run_lines, Checkout, Registry, RunSet};

use crate::{errors_of, git, Args, Plan};

/// The registered set a plan runs, and where its registry is.
pub(crate) struct SetRun {
    pub set: RunSet,
    pub registry: PathBuf,
}

/// The options a set fixes, given on the command line anyway.
fn conflicts(a: &Args) -> Vec<&'static str> {
    let given = [
        (!a.worlds.is_empty(), "WORLDS"),
        (a.seeds.is_some(), "--seeds"),
        (a.first_seed.is_some(), "--first-seed"),
        (a.strategies.is_some(), "--strategies"),
        (a.errors.is_some(), "--errors"),
        (a.miss.is_some(), "--miss"),
        (a.spurious.is_some(), "--false"),
        (a.azimuth_sigma.is_some(), "--azimuth-sigma"),
        (a.wrong_count.is_some(), "--wrong-count"),
        (a.appearance.is_some(), "--appearance"),
        (a.max_sim_s.is_some(), "--max-sim-s"),
        (a.camera_config.is_some(), "--camera-config"),
        (!a.merge.is_empty(), "--merge"),
    ];
    given.into_iter().filter(|g| g.0).map(|g| g.1).collect()
}

/// What git says about the checkout, for `set`, with results in `out`.
fn checkout(set: &RunSet, out: &Path) -> Checkout {
    let head = git(&["rev-parse", "--short", "HEAD"]);
    let clean =
        git(&["status", "--porcelain", "--untracked-files=no"]).is_some_and(|s| s.is_empty());
    let descends = std::process::Command::new("git")
        .args(["merge-base", "--is-ancestor", &set.fixed_at, "HEAD"])
        .status()
        .is_ok_and(|s| s.success());
    Checkout {
        head,
        clean,
        descends_from_fixed: descends,
        built: env!("VTM_BUILD_COMMIT").to_string(),
        results_exist: out.join("results.json").exists(),
    }
}

/// The plan of `--set NAME`: the set's worlds, seeds, strategies, errors,
/// camera looks and time limit; results in `--out`, or `docs/experiments/NAME`.
pub(crate) fn plan_of_set(a: &Args, name: &str) -> Result<Plan> {
    let extra = conflicts(a);
    if !extra.is_empty() {
        bail!(
            "--set {name} runs the set exactly as registered in {}: drop {} (or register another set)",
            a.registry.display(),
            extra.join(", ")
        );
    }
    let file = a.registry.display().to_string();
    let text = std::fs::read_to_string(&a.registry)
        .with_context(|| format!("reading {file} (--registry)"))?;
    let registry = Registry::parse(&text, &file)?;
    registry.validate(&file)?;
    let set = registry.get(name, &file)?.clone();
    let out = a
        .out
        .clone()
        .unwrap_or_else(|| Path::new("docs/experiments").join(&set.name));
    check_runnable(&set, &checkout(&set, &out))?;
    let (lo, hi) = set.run_seeds().context("the registry was validated")?;
    let errors = errors_of(
        &set.errors,
        set.miss,
        set.spurious,
        set.azimuth_sigma,
        set.wrong_count,
    )
    .with_context(|| format!("{file}: set {name}"))?;
    let looks = set.looks().with_context(|| format!("{file}: set {name}"))?;
    Ok(Plan {
        worlds: set.worlds.clone(),
        first_seed: lo,
        seeds: hi - lo + 1,
        strategies: set.strategies.clone(),
        errors,
        looks,
        max_sim_s: set.max_sim_s,
        out,
        set: Some(SetRun {
            set,
            registry: a.registry.clone(),
        }),
    })
}

/// What `results.json` records of the set.
pub(crate) fn record(run: &SetRun) -> SetRecord {
    SetRecord {
        name: run.set.name.clone(),
        kind: run.set.counts_as(),
        fixed_at: run.set.fixed_at.clone(),
        code_commit: env!("VTM_BUILD_COMMIT").to_string(),
    }
}

/// After the run: the registry records it (results directory and commit;
/// `fixed` becomes `run`), or the lines to write are printed.
pub(crate) fn record_in_registry(run: &SetRun, out: &Path) {
    let results = out.display().to_string();
    let commit = env!("VTM_BUILD_COMMIT");
    let file = run.registry.display().to_string();
    let updated = std::fs::read_to_string(&run.registry)
        .map_err(anyhow::Error::from)
        .and_then(|t| Ok(mark_run(&t, &file, &run.set.name, &results, commit)?))
        .and_then(|t| Ok(std::fs::write(&run.registry, t)?));
    match updated {
        Ok(()) => println!(
            "{file}: set {} recorded as run at {commit} (results {results}); commit the registry with the results",
            run.set.name
        ),
        Err(e) => println!(
            "{file}: could not record set {} ({e:#}); write these lines into its [[set]] table:\n{}",
            run.set.name,
            run_lines(&run.set, &results, commit)
        ),
    }
}
