//! Replays `vtm-experiment --trace` traces through the explorer alone.
//! Every crossing report of a run, in order, goes to a fresh explorer (the
//! default strategy) with the run's seed. The vertex it places each report at is compared with
//! the one the run recorded. The explorer's decisions are a function of
//! the reports it gets. So a changed explorer that places every report as
//! recorded would have driven the same run, with the same traversals and
//! the same map. This checks an explorer change against recorded runs
//! without running vision again. It checks up to the first difference
//! only: after it, the replayed explorer would have sent the robot
//! elsewhere.
//!
//! Limits: a trace holds the crossing reports. It does not hold vision's
//! exit-unavailable answers or injected errors. A run with either may show
//! a difference the real run would not: run that one again.
//!
//! `cargo run --release -p vtm-tests --example replay -- [--exit-order ORDER] TRACE.json...`
//! (the seed is the last number of the file name, as `vtm-experiment`
//! names traces; `ORDER` as `MetricConfig::exit_order`, e.g.
//! `turn_and_outward`). Exits with 1 when a run differs.

use std::path::Path;

use anyhow::{anyhow, bail, Context, Result};
use vtm_explorer::{CrossingObs, ExitOrder, Explorer, ExplorerConfig, MetricConfig};
use vtm_tests::stepped::ReportCheck;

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
    if args.is_empty() {
        bail!(
            "usage: replay [--exit-order ORDER] TRACE.json... (vtm-experiment --trace writes them)"
        );
    }
    let mut differ = 0;
    for file in &args {
        let (n, first) = replay(Path::new(file), cfg)?;
        match first {
            None => println!("{file}: same ({n} reports)"),
            Some((i, recorded, replayed)) => {
                differ += 1;
                println!(
                    "{file}: first difference at report {i} of {n}: recorded vertex {recorded:?}, replayed {replayed:?}"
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

type Difference = (usize, Option<usize>, Option<usize>);

/// The number of reports and the first one placed differently, if any.
fn replay(file: &Path, cfg: MetricConfig) -> Result<(usize, Option<Difference>)> {
    let text =
        std::fs::read_to_string(file).with_context(|| format!("reading {}", file.display()))?;
    let reports: Vec<ReportCheck> = serde_json::from_str(&text)
        .with_context(|| format!("{}: not a vtm-experiment trace", file.display()))?;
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
            return Ok((reports.len(), Some((i, r.vertex, explorer.at_vertex()))));
        }
    }
    Ok((reports.len(), None))
}
