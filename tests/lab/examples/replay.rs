//! Replays `vtm-experiment --trace` traces through the explorer alone.
//! A run's inputs (`NAME.inputs.json` beside the trace `NAME.json`: every
//! report the explorer got, in order, exit-unavailable answers and
//! injected errors included) go to a fresh explorer (the default
//! strategy) with the run's seed, through the same service shell and
//! payload conversions as in the run (`vtm_lab::stepped::replay_input`).
//! The vertex it is at after each is compared with the one the run
//! recorded. The explorer's decisions are a function of its inputs. So a
//! changed explorer that places every input as recorded would have driven
//! the same run, with the same traversals and the same map. This checks
//! an explorer change against recorded runs without running vision again.
//! It checks up to the first difference only: after it, the replayed
//! explorer would have sent the robot elsewhere.
//!
//! Traces written before the inputs were recorded hold only the crossing
//! reports vision made. They are replayed from those, which is exact only
//! for a run without exit-unavailable answers and injected errors: the
//! line says "reports only".
//!
//! `cargo run --release -p vtm-lab --example replay -- [--exit-order ORDER] TRACE.json...`
//! (the seed is the last number of the file name, as `vtm-experiment`
//! names traces; `ORDER` as `MetricConfig::exit_order`, e.g.
//! `turn_and_outward`). Exits with 1 when a run differs.

use std::path::Path;

use anyhow::{anyhow, bail, Context, Result};
use vtm_explorer::service::ServiceState;
use vtm_explorer::{CrossingObs, ExitOrder, Explorer, ExplorerConfig, MetricConfig, VertexId};
use vtm_lab::stepped::{inputs_file, replay_input, ExplorerInput, ReportCheck};

fn main() -> Result<()> {
    let mut args: Vec<String> = std::env::args().skip(1).collect();
    let mut cfg = MetricConfig::default();
    if let Some(i) = args.iter().position(|a| a == "--exit-order") {
        let order = args
            .get(i + 1)
            .ok_or_else(|| anyhow!("--exit-order needs a value, e.g. turn_and_outward"))?;
        cfg.exit_order = serde_json::from_value::<ExitOrder>(order.as_str().into())
            .map_err(|e| anyhow!("--exit-order {order}: {e}"))?;
        args.drain(i..i + 2);
    }
    // A trace's inputs are read beside it (`traces/*.json` lists both).
    args.retain(|a| !a.ends_with(".inputs.json"));
    if args.is_empty() {
        bail!(
            "usage: replay [--exit-order ORDER] TRACE.json... (vtm-experiment --trace writes them)"
        );
    }
    let mut differ = 0;
    for file in &args {
        let (n, first, what) = replay(Path::new(file), cfg)?;
        match first {
            None => println!("{file}: same ({n} {what})"),
            Some((i, recorded, replayed)) => {
                differ += 1;
                let (recorded, replayed) =
                    (recorded.map(VertexId::index), replayed.map(VertexId::index));
                println!(
                    "{file}: first difference at {i} of {n} {what}: recorded vertex {recorded:?}, replayed {replayed:?}"
                );
            }
        }
    }
    println!(
        "{} of {} runs replay the same",
        args.len() - differ,
        args.len()
    );
    std::process::exit(i32::from(differ > 0));
}

type Difference = (usize, Option<VertexId>, Option<VertexId>);

/// The number of inputs, the first one placed differently (if any) and
/// what was replayed.
fn replay(file: &Path, cfg: MetricConfig) -> Result<(usize, Option<Difference>, &'static str)> {
    let seed: u64 = file
        .file_stem()
        .and_then(|s| s.to_str())
        .and_then(|s| s.rsplit('-').next())
        .and_then(|s| s.parse().ok())
        .ok_or_else(|| {
            anyhow!(
                "{}: no seed at the end of the file name (WORLD-STRATEGY-SEED.json)",
                file.display()
            )
        })?;
    let mut explorer = Explorer::new(ExplorerConfig::Default(cfg), seed);
    let inputs = inputs_file(file);
    if inputs.exists() {
        let text = std::fs::read_to_string(&inputs)
            .with_context(|| format!("reading {}", inputs.display()))?;
        let inputs: Vec<ExplorerInput> = serde_json::from_str(&text)
            .with_context(|| format!("{}: not a vtm-experiment trace's inputs", file.display()))?;
        let mut shell = ServiceState::new("replay", &explorer)
            .map_err(|e| anyhow!("a fresh explorer's state: {e}"))?;
        for (i, input) in inputs.iter().enumerate() {
            replay_input(&mut explorer, &mut shell, input);
            if explorer.at_vertex() != input.vertex {
                let d = (i, input.vertex, explorer.at_vertex());
                return Ok((inputs.len(), Some(d), "inputs"));
            }
        }
        return Ok((inputs.len(), None, "inputs"));
    }
    let text =
        std::fs::read_to_string(file).with_context(|| format!("reading {}", file.display()))?;
    let reports: Vec<ReportCheck> = serde_json::from_str(&text)
        .with_context(|| format!("{}: not a vtm-experiment trace", file.display()))?;
    for (i, r) in reports.iter().enumerate() {
        explorer.on_crossing(&CrossingObs {
            seq: i as u64 + 1,
            exits_deg: r.exits_deg.clone(),
            entry_deg: r.entry_deg,
            base_seen: r.base_seen,
            odom_m: r.odom_m,
            time_ns: (r.time_s * 1e9) as u64,
        });
        if explorer.at_vertex() != r.vertex {
            let d = (i, r.vertex, explorer.at_vertex());
            return Ok((reports.len(), Some(d), "reports only"));
        }
    }
    Ok((reports.len(), None, "reports only"))
}
