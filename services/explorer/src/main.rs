//! `vtm-explorer`: owns the topological map.
//!
//! Reads `vision/crossing`, answers on `explorer/decision`. After every update
//! the whole state is written atomically (write, fsync, rename) before the
//! decision is published, so a killed explorer resumes with the same map and
//! re-sends the decision it owed. The last decision is re-published
//! periodically so a restarted vision still gets it. Outputs (`map.json` in
//! `vtm-map/1`, `map.dot`, `map.svg`, `summary.txt`) are rewritten on every
//! update and on completion. The explorer never sees the world it explores:
//! whether a simulated run's map is correct is for `vtm-score`. Exit status:
//! 0 complete; 4 the exploration was given up (the same crossing reported
//! again and again with nothing new).
//!
//! This file only wires: deduplication and the loop's policy are
//! `vtm_explorer::service`, the files `vtm_explorer::store`.

use std::path::PathBuf;
use std::time::Duration;

use anyhow::Result;
use clap::Parser;
use tracing::info;

use vtm_explorer::output::Elapsed;
use vtm_explorer::service::{Ending, Policy, Service};
use vtm_explorer::{store, StrategyKind};
use vtm_runtime::clock::{monotonic_ns, LaunchClock};
use vtm_runtime::ports::{Publisher, Subscriber};
use vtm_runtime::runtime::{create_node, init_logging, run_dir, EventLoop, Flow, Shutdown, Wake};
use vtm_shared::topics::{CROSSING, DECISION};

/// The vtm topological explorer.
#[derive(Debug, Parser)]
#[command(name = "vtm-explorer", version, about)]
struct Args {
    /// Where the map (map.json, map.dot, map.svg) and summary.txt go.
    #[arg(long, default_value = "out")]
    out: PathBuf,
    /// State file; default `$VTM_RUN_DIR/explorer-state.json`. An existing one
    /// of the same `--run` is resumed; one of another run is set aside.
    #[arg(long)]
    state: Option<PathBuf>,
    /// The run the state belongs to: `robot` (the default) or, in
    /// simulation, `sim:<world file>:<seed>`. A state file of another run is
    /// never resumed: it is moved to `<state>.other-run` and the exploration
    /// starts afresh.
    #[arg(long, default_value = "robot")]
    run: String,
    /// Start afresh even if a state file exists (it is overwritten).
    #[arg(long)]
    fresh: bool,
    /// Exploration strategy: `default` or `paper`.
    #[arg(long, default_value = "default")]
    strategy: String,
    /// Seed of the explorer's random choices.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Optional TOML file overriding the strategy's tunables (the fields of
    /// `PaperConfig` or `MetricConfig`).
    #[arg(long)]
    config: Option<PathBuf>,
    /// Exit with status 0 once the exploration is complete (simulation runs).
    #[arg(long)]
    exit_on_complete: bool,
    /// Re-publish the owed decision this often (ms of real time).
    #[arg(long, default_value_t = 200)]
    resend_ms: u64,
}

fn main() -> Result<()> {
    init_logging();
    let args = Args::parse();
    let shutdown = Shutdown::install()?;
    let clock = LaunchClock::from_env()?;
    let resend = Duration::from_millis(args.resend_ms.max(20));
    let (mut svc, state_path) = open_service(&args, &clock, resend)?;

    let node = create_node("vtm-explorer")?;
    let crossings = Subscriber::new(&node, &CROSSING)?;
    let decisions = Publisher::new(&node, &DECISION)?;
    let started = monotonic_ns();
    let times = || elapsed(&clock, started);
    info!(state = %state_path.display(), progress = %svc.explorer.progress(), "explorer ready");

    let ev = EventLoop::new(vec![crossings.listener()], resend);
    let mut ending = None;
    ev.run::<anyhow::Error>(&shutdown, |wake| {
        let mut reports = Vec::new();
        crossings.drain(|d| reports.push(*d))?;
        for d in reports {
            if let Some(rec) = svc.on_report(&d)? {
                store::save(&state_path, &svc.state)?;
                decisions.send(&rec.to_payload(clock.now_ns()))?;
                svc.sent(monotonic_ns());
                store::write_outputs(&args.out, &svc.explorer, times())?;
                info!(progress = %svc.explorer.progress(), "crossing {} handled", d.seq);
                vtm_runtime::runtime::status(&svc.explorer.progress().to_string());
            }
        }
        if let Some(rec) = svc.resend_due(monotonic_ns(), wake == Wake::Tick) {
            decisions.send(&rec.to_payload(clock.now_ns()))?;
        }
        if let Some(end) = svc.ending(monotonic_ns()) {
            println!(
                "{}",
                store::write_outputs(&args.out, &svc.explorer, times())?
            );
            ending = Some(end);
            return Ok(Flow::Stop);
        }
        Ok(Flow::Continue)
    })?;
    if let Some(Ending::GivenUp(why)) = ending {
        eprintln!("vtm-explorer: exploration given up: {why}");
        std::process::exit(4);
    }
    info!("explorer stopped");
    Ok(())
}

/// The service over the state file `--state` (or a new state), with the
/// configured strategy, resending every `resend`; and the state file.
fn open_service(args: &Args, clock: &LaunchClock, resend: Duration) -> Result<(Service, PathBuf)> {
    let strategy: StrategyKind = args.strategy.parse()?;
    let cfg = store::load_config(strategy, args.config.as_deref())?;
    let state_path = args
        .state
        .clone()
        .unwrap_or_else(|| run_dir().join("explorer-state.json"));
    store::prepare_dirs(&args.out, &state_path)?;
    let st = store::load_or_new(&state_path, args.fresh, &args.run, cfg, args.seed)?;
    let policy = Policy {
        resend_ns: resend.as_nanos() as u64,
        linger_ns: clock.real_duration(Duration::from_secs(2)).as_nanos() as u64,
        exit_on_complete: args.exit_on_complete,
    };
    Ok((Service::new(st, policy)?, state_path))
}

/// Time since the launch began (or since this process started, without a launcher).
fn elapsed(clock: &LaunchClock, started_mono_ns: u64) -> Elapsed {
    let origin = if clock.epoch_ns() > 0 {
        clock.epoch_ns()
    } else {
        started_mono_ns
    };
    let now = monotonic_ns();
    Elapsed {
        wall_s: now.saturating_sub(origin) as f64 * 1e-9,
        sim_s: clock.at(now).saturating_sub(clock.at(origin)) as f64 * 1e-9,
    }
}
