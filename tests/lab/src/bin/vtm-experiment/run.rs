//! The runs: one job per world, strategy, seed and camera look, run on a
//! pool of workers, longest first.

use std::io::IsTerminal;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};

use anyhow::{Context, Result};
use indicatif::{ProgressBar, ProgressStyle};
use vtm_explorer::{ExplorerConfig, StrategyKind};
use vtm_lab::bounds;
use vtm_lab::experiment::{RunResult, WorldEntry, OWN_LOOK};
use vtm_lab::stepped::{run, RunConfig};
use vtm_world::{CameraModel, World};

use crate::{Args, Plan};

/// One run to do.
pub(crate) struct Job<'a> {
    world: &'a WorldEntry,
    /// The look's name ([`vtm_world::world::Look::name`]).
    pub(crate) look: String,
    /// The world as the run renders it: under the look.
    pub(crate) seen: Arc<World>,
    explorer: ExplorerConfig,
    strategy_name: String,
    seed: u64,
    /// The greedy bound and the oracle on the world (`vtm_lab::bounds`).
    bounds: (Option<f64>, Option<u64>),
}

/// Runs one job: its map (and trace) written into the plan's results
/// directory, its result returned.
pub(crate) fn run_one(
    job: &Job,
    camera: &CameraModel,
    plan: &Plan,
    trace: bool,
) -> Result<RunResult> {
    let errors = plan.errors;
    let mut cfg = RunConfig::new(StrategyKind::Default, job.seed);
    cfg.explorer = job.explorer;
    cfg.max_sim_s = plan.max_sim_s;
    cfg.errors = errors;
    let out = run(&job.seen, camera, &cfg);
    let map_file = format!("maps/{}.json", job.file_stem());
    let text = serde_json::to_string_pretty(&out.map).context("serialising a map")?;
    let path = plan.out.join(&map_file);
    std::fs::write(&path, text).with_context(|| format!("writing {}", path.display()))?;
    if trace {
        let file = plan.out.join(format!("traces/{}.json", job.file_stem()));
        let text = serde_json::to_string(&out.reports).context("serialising a trace")?;
        std::fs::write(&file, text).with_context(|| format!("writing {}", file.display()))?;
        let file = vtm_lab::stepped::inputs_file(&file);
        let text = serde_json::to_string(&out.inputs).context("serialising a trace's inputs")?;
        std::fs::write(&file, text).with_context(|| format!("writing {}", file.display()))?;
    }
    let w = &job.world.world;
    let (greedy, oracle) = job.bounds;
    Ok(RunResult {
        world: job.world.name.clone(),
        group: job.world.group.clone(),
        source: job.world.source.clone(),
        crossings: w.crossings.len(),
        paths: w.paths.len(),
        strategy: job.strategy_name.clone(),
        seed: job.seed,
        errors,
        appearance: job.look.clone(),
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
        greedy_traversals: greedy,
        oracle_traversals: oracle,
    })
}

impl Job<'_> {
    /// Its map's and trace's file name without extension:
    /// `WORLD-STRATEGY-SEED`, and `-LOOK` under a look not the world's own.
    fn file_stem(&self) -> String {
        let stem = format!("{}-{}-{}", self.world.name, self.strategy_name, self.seed);
        if self.look == OWN_LOOK {
            stem
        } else {
            format!("{stem}-{}", self.look)
        }
    }
}

fn line(r: &RunResult) -> String {
    format!(
        "{} {} seed {}{}: {} traversals, {:.0} s simulated in {:.1} s, {}{}",
        r.world,
        r.strategy,
        r.seed,
        if r.appearance == OWN_LOOK {
            String::new()
        } else {
            format!(" look {}", r.appearance)
        },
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

/// Every run of the plan, longest first (so the last runs to finish are
/// short ones), with the yardsticks of each world computed once and each
/// world drawn under each look once (a look that cannot be drawn on a
/// world, e.g. a file's shadow caster on one of its paths, is an error
/// before anything runs).
pub(crate) fn jobs_of<'a>(
    worlds: &'a [WorldEntry],
    strategies: &[(String, ExplorerConfig)],
    plan: &Plan,
) -> Result<Vec<Job<'a>>> {
    let mut jobs: Vec<Job> = Vec::new();
    for w in worlds {
        let bounds = bounds::of_world(&w.world);
        for look in &plan.looks {
            let seen =
                Arc::new(look.apply(&w.world).with_context(|| {
                    format!("--appearance {}: world {}", look.name(), w.source)
                })?);
            for (name, explorer) in strategies {
                for seed in plan.first_seed..plan.first_seed + plan.seeds {
                    jobs.push(Job {
                        world: w,
                        look: look.name(),
                        seen: seen.clone(),
                        explorer: *explorer,
                        strategy_name: name.clone(),
                        seed,
                        bounds,
                    });
                }
            }
        }
    }
    jobs.sort_by_key(|j| {
        let paper = matches!(j.explorer, ExplorerConfig::Paper(_));
        let cost = j.world.world.paths.len() * if paper { 4 } else { 1 };
        std::cmp::Reverse(cost)
    });
    Ok(jobs)
}

/// Runs the jobs on `threads` workers with a progress bar; the first
/// error ends the experiment.
pub(crate) fn run_all(
    jobs: &[Job],
    camera: &CameraModel,
    plan: &Plan,
    args: &Args,
    threads: usize,
) -> Result<Vec<RunResult>> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .context("starting the worker threads")?;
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
                let r = run_one(j, camera, plan, args.trace);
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
    bar.finish_and_clear();
    done.into_inner()
        .expect("no thread panicked holding it")
        .into_iter()
        .collect()
}
