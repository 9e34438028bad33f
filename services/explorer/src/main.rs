//! `vtm-explorer`: owns the topological map.
//!
//! Reads `vision/crossing`, answers on `explorer/decision`. After every update
//! the whole state is written atomically (write, fsync, rename) before the
//! decision is published, so a killed explorer resumes with the same map and
//! re-sends the decision it owed. The last decision is re-published
//! periodically so a restarted vision still gets it. Outputs (`map.json` in
//! `vtm-map/1`, `map.dot`, `map.svg`, `summary.txt`) are rewritten on every
//! update and on completion.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use anyhow::{bail, Context, Result};
use clap::Parser;
use serde::{Deserialize, Serialize};
use tracing::{info, warn};

use vtm_explorer::{
    to_dot, to_svg, write_atomic, CrossingObs, Decision, Explorer, ExplorerConfig, StrategyKind,
};
use vtm_shared::clock::{monotonic_ns, LaunchClock};
use vtm_shared::payloads::{crossing_flags, decision_kind, CrossingDescription, ExitDecision};
use vtm_shared::ports::{Publisher, Subscriber};
use vtm_shared::runtime::{create_node, init_logging, run_dir, EventLoop, Flow, Shutdown, Wake};
use vtm_shared::topics::{CROSSING, DECISION};

/// The vtm topological explorer.
#[derive(Debug, Parser)]
#[command(name = "vtm-explorer", version, about)]
struct Args {
    /// Where the map (map.json, map.dot, map.svg) and summary.txt go.
    #[arg(long, default_value = "out")]
    out: PathBuf,
    /// State file; default `$VTM_RUN_DIR/explorer-state.json`. An existing one is resumed.
    #[arg(long)]
    state: Option<PathBuf>,
    /// Start afresh even if a state file exists (it is overwritten).
    #[arg(long)]
    fresh: bool,
    /// Exploration strategy: `default` or `paper`.
    #[arg(long, default_value = "default")]
    strategy: String,
    /// Seed of the explorer's random choices.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Optional TOML file overriding the strategy's tunables (ExplorerConfig fields).
    #[arg(long)]
    config: Option<PathBuf>,
    /// Exit with status 0 once the exploration is complete (simulation runs).
    #[arg(long)]
    exit_on_complete: bool,
    /// World file, in simulation: the final map is scored against it and the
    /// process exits with status 3 when the map is wrong.
    #[arg(long)]
    world: Option<PathBuf>,
    /// Re-publish the owed decision this often (ms of real time).
    #[arg(long, default_value_t = 200)]
    resend_ms: u64,
}

/// What the shell persists beside the library's state.
#[derive(Debug, Clone, Serialize, Deserialize)]
struct ShellState {
    format: String,
    /// The (vision session, seq) of the last report handled.
    last_key: Option<(u64, u64)>,
    /// The library's sequence number of the last real crossing.
    lib_seq: u64,
    /// The decision owed for `last_key`, as published.
    owed: Option<DecisionRecord>,
    explorer: String,
}

#[derive(Debug, Clone, Copy, Serialize, Deserialize)]
struct DecisionRecord {
    crossing_seq: u64,
    vision_session: u64,
    kind: u32,
    azimuth_deg: f64,
}

const SHELL_FORMAT: &str = "vtm-explorer-shell/1";

fn main() -> Result<()> {
    init_logging();
    let args = Args::parse();
    let shutdown = Shutdown::install().map_err(anyhow::Error::msg)?;
    let clock = LaunchClock::from_env().map_err(anyhow::Error::msg)?;
    let strategy: StrategyKind = args.strategy.parse()?;
    let mut cfg = ExplorerConfig::new(strategy);
    if let Some(path) = &args.config {
        cfg = vtm_shared::config::load_toml(path)?;
        cfg.strategy = strategy;
    }
    let world = match &args.world {
        Some(p) => Some(vtm_world::World::load(p).context("loading --world for scoring")?),
        None => None,
    };
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating the output directory {}", args.out.display()))?;
    let state_path = args
        .state
        .clone()
        .unwrap_or_else(|| run_dir().join("explorer-state.json"));
    if let Some(d) = state_path.parent() {
        std::fs::create_dir_all(d)
            .with_context(|| format!("creating the state directory {}", d.display()))?;
    }
    let mut st = load_or_new(&state_path, args.fresh, cfg, args.seed)?;
    let mut explorer = Explorer::from_state_json(&st.explorer)?;

    let node = create_node("vtm-explorer")?;
    let crossings = Subscriber::new(&node, &CROSSING)?;
    let decisions = Publisher::new(&node, &DECISION)?;
    let resend = Duration::from_millis(args.resend_ms.max(20));
    let mut last_sent = Instant::now() - resend;
    let mut completed_at: Option<Instant> = None;
    let started = monotonic_ns();
    info!(state = %state_path.display(), progress = %explorer.progress(), "explorer ready");

    let publish = |rec: &DecisionRecord, now_ns: u64| -> Result<()> {
        decisions.send(&ExitDecision {
            crossing_seq: rec.crossing_seq,
            vision_session: rec.vision_session,
            time_ns: now_ns,
            kind: rec.kind,
            _reserved: 0,
            azimuth_deg: rec.azimuth_deg,
        })?;
        Ok(())
    };

    let ev = EventLoop::new(vec![crossings.listener()], resend);
    let mut failed: Option<anyhow::Error> = None;
    ev.run::<anyhow::Error>(&shutdown, |wake| {
        let mut reports = Vec::new();
        crossings.drain(|d| reports.push(*d))?;
        for d in reports {
            if let Some(rec) = handle(&mut explorer, &mut st, &d)? {
                st.explorer = explorer.to_state_json()?;
                st.owed = Some(rec);
                write_atomic(&state_path, serde_json::to_string(&st)?.as_bytes())?;
                publish(&rec, clock.now_ns())?;
                last_sent = Instant::now();
                write_outputs(&args.out, &explorer, world.as_ref(), &clock, started)?;
                info!(progress = %explorer.progress(), "crossing {} handled", d.seq);
            }
        }
        if wake == Wake::Tick || last_sent.elapsed() >= resend {
            if let Some(rec) = &st.owed {
                publish(rec, clock.now_ns())?;
                last_sent = Instant::now();
            }
        }
        if explorer.progress().complete {
            let t = *completed_at.get_or_insert_with(|| {
                info!(progress = %explorer.progress(), "exploration complete");
                Instant::now()
            });
            // Keep announcing completion a little while so vision hears it.
            if args.exit_on_complete && t.elapsed() >= clock.real_duration(Duration::from_secs(2)) {
                let summary = write_outputs(&args.out, &explorer, world.as_ref(), &clock, started)?;
                println!("{summary}");
                if let Some(w) = &world {
                    let s = vtm_world::score::score(&explorer.map(), w);
                    if !s.correct {
                        failed = Some(anyhow::anyhow!(
                            "the map is wrong for {}: {}",
                            w.name,
                            s.reasons.join("; ")
                        ));
                    }
                }
                return Ok(Flow::Stop);
            }
        }
        Ok(Flow::Continue)
    })?;
    if let Some(e) = failed {
        eprintln!("vtm-explorer: {e:#}");
        std::process::exit(3);
    }
    info!("explorer stopped");
    Ok(())
}

/// Turns one crossing report into a decision, or `None` for a duplicate
/// that is already answered (the owed decision is re-sent on the next tick).
fn handle(
    explorer: &mut Explorer,
    st: &mut ShellState,
    d: &CrossingDescription,
) -> Result<Option<DecisionRecord>> {
    let key = (d.vision_session, d.seq);
    if st.last_key == Some(key) {
        return Ok(None);
    }
    if let Some((session, seq)) = st.last_key {
        if session == d.vision_session && d.seq < seq {
            return Ok(None); // an old report, still in a history buffer
        }
    }
    let bad = |what: &str| -> Result<Option<DecisionRecord>> {
        warn!(seq = d.seq, "ignoring a malformed crossing report: {what}");
        Ok(None)
    };
    if d.exit_count as usize > vtm_shared::payloads::MAX_EXITS {
        return bad("more than 8 exits");
    }
    if d.exits().iter().any(|a| !a.is_finite())
        || !d.entry_azimuth_deg.is_finite()
        || !d.dr_east_m.is_finite()
        || !d.dr_north_m.is_finite()
    {
        return bad("non-finite numbers");
    }
    let decision = if d.flags & crossing_flags::EXIT_UNAVAILABLE != 0 {
        explorer.on_exit_unavailable(st.lib_seq, d.unavailable_azimuth_deg)
    } else {
        st.lib_seq += 1;
        explorer.on_crossing(&CrossingObs {
            seq: st.lib_seq,
            exits_deg: d.exits().to_vec(),
            entry_deg: (d.flags & crossing_flags::HAS_ENTRY != 0).then_some(d.entry_azimuth_deg),
            base_seen: d.flags & crossing_flags::BASE_SEEN != 0,
            odom_m: [d.dr_east_m, d.dr_north_m],
            time_ns: d.time_ns,
        })
    };
    st.last_key = Some(key);
    let (kind, azimuth_deg) = match decision {
        Decision::Exit { azimuth_deg, .. } => (decision_kind::EXIT, azimuth_deg),
        Decision::Complete { .. } => (decision_kind::COMPLETE, 0.0),
    };
    Ok(Some(DecisionRecord {
        crossing_seq: d.seq,
        vision_session: d.vision_session,
        kind,
        azimuth_deg,
    }))
}

fn load_or_new(path: &Path, fresh: bool, cfg: ExplorerConfig, seed: u64) -> Result<ShellState> {
    if !fresh && path.exists() {
        let text = std::fs::read_to_string(path)
            .with_context(|| format!("reading the state file {}", path.display()))?;
        let st: ShellState = serde_json::from_str(&text).with_context(|| {
            format!(
                "the state file {} is unreadable; move it away or start with --fresh",
                path.display()
            )
        })?;
        if st.format != SHELL_FORMAT {
            bail!(
                "{}: state format {:?} is not {SHELL_FORMAT:?}; start with --fresh",
                path.display(),
                st.format
            );
        }
        Explorer::from_state_json(&st.explorer)
            .with_context(|| format!("{}: the explorer state is inconsistent", path.display()))?;
        info!(state = %path.display(), "resuming from the saved state");
        return Ok(st);
    }
    let explorer = Explorer::new(cfg, seed);
    let st = ShellState {
        format: SHELL_FORMAT.to_string(),
        last_key: None,
        lib_seq: 0,
        owed: None,
        explorer: explorer.to_state_json()?,
    };
    write_atomic(path, serde_json::to_string(&st)?.as_bytes())?;
    Ok(st)
}

/// Writes map.json, map.dot, map.svg and summary.txt; returns the summary line.
fn write_outputs(
    out: &Path,
    explorer: &Explorer,
    world: Option<&vtm_world::World>,
    clock: &LaunchClock,
    started_mono_ns: u64,
) -> Result<String> {
    let map = explorer.map();
    write_atomic(&out.join("map.json"), map.to_json_string()?.as_bytes())?;
    write_atomic(&out.join("map.dot"), to_dot(&map).as_bytes())?;
    write_atomic(&out.join("map.svg"), to_svg(&map).as_bytes())?;
    let p = explorer.progress();
    // Time since the launch began (or since this process started, without a launcher).
    let origin = if clock.epoch_ns() > 0 {
        clock.epoch_ns()
    } else {
        started_mono_ns
    };
    let now = monotonic_ns();
    let wall_s = now.saturating_sub(origin) as f64 * 1e-9;
    let sim_s = clock.at(now).saturating_sub(clock.at(origin)) as f64 * 1e-9;
    let mut summary = format!(
        "{}: {} vertices, {} paths explored, {} unexplored exits, {} crossings traversed, simulated time {:.0} s, wall time {:.0} s",
        if p.complete { "exploration complete" } else { "exploration in progress" },
        p.vertices,
        map.edges.iter().filter(|e| e.to.is_some()).count() / 2,
        p.unexplored_exits,
        p.traversals,
        sim_s,
        wall_s,
    );
    if let Some(w) = world {
        let s = vtm_world::score::score(&map, w);
        summary.push_str(&format!(
            ", map {} for world {:?} ({} paths)",
            if s.correct { "correct" } else { "WRONG" },
            w.name,
            w.paths.len()
        ));
    }
    write_atomic(&out.join("summary.txt"), format!("{summary}\n").as_bytes())?;
    Ok(summary)
}
