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
//! `cargo run --release -p vtm-lab --example replay -- [--config FILE] [--exit-order ORDER] TRACE.json...`
//! (`VTM_DOUBTS=1`: after a whole run replayed the same, its map's doubts,
//! and what is wrong with it if it is not a valid `vtm-map/1`)
//! (`FILE` a TOML file of `MetricConfig` fields, absent ones the default,
//! as the explorer's `--config` takes)
//! (the seed is the last number of the file name, before the look's name
//! if any, as `vtm-experiment` names traces; `ORDER` as
//! `MetricConfig::exit_order`, e.g. `turn_and_outward`). Exits with 1 when
//! a run differs.
//!
//! At the first difference it says whether the replayed vertex is right by
//! the trace's ground truth: the crossing the report was made at against
//! the crossing the trace first placed that vertex at. A change to how
//! arrivals are placed is so checked on recorded runs without running the
//! rest of them (up to that difference the decisions were the same).
//! With `VTM_LOG` set (e.g. `VTM_LOG=debug`) the explorer's log is printed,
//! each input's lines after a line naming it.

use std::path::Path;

use anyhow::{anyhow, bail, Context, Result};
use vtm_explorer::service::ServiceState;
use vtm_explorer::{CrossingObs, ExitOrder, Explorer, ExplorerConfig, MetricConfig, VertexId};
use vtm_lab::stepped::{inputs_file, replay_input, ExplorerInput, ReportCheck};

fn main() -> Result<()> {
    if std::env::var_os("VTM_LOG").is_some() {
        vtm_runtime::runtime::init_logging();
    }
    let mut args: Vec<String> = std::env::args().skip(1).collect();
    let mut cfg = MetricConfig::default();
    if let Some(i) = args.iter().position(|a| a == "--config") {
        let file = args
            .get(i + 1)
            .ok_or_else(|| anyhow!("--config needs a file: a TOML file of MetricConfig fields"))?;
        let text = std::fs::read_to_string(file).with_context(|| format!("reading {file}"))?;
        cfg = toml::from_str(&text).map_err(|e| anyhow!("{file}: not a MetricConfig: {e}"))?;
        args.drain(i..i + 2);
    }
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
            "usage: replay [--config FILE] [--exit-order ORDER] TRACE.json... (vtm-experiment --trace writes them)"
        );
    }
    let mut differ = 0;
    for file in &args {
        let (n, first, what) = replay(Path::new(file), cfg)?;
        match first {
            None => println!("{file}: same ({n} {what})"),
            Some((i, recorded, replayed)) => {
                differ += 1;
                let verdict = truth_of(Path::new(file), i, replayed)?;
                let (recorded, replayed) =
                    (recorded.map(VertexId::index), replayed.map(VertexId::index));
                println!(
                    "{file}: first difference at {i} of {n} {what}: recorded vertex {recorded:?}, replayed {replayed:?}; {verdict}"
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
        // WORLD-STRATEGY-SEED, or WORLD-STRATEGY-SEED-LOOK under a look.
        .and_then(|s| s.rsplit('-').find_map(|x| x.parse().ok()))
        .ok_or_else(|| {
            anyhow!(
                "{}: no seed in the file name (WORLD-STRATEGY-SEED.json or WORLD-STRATEGY-SEED-LOOK.json)",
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
            if std::env::var_os("VTM_LOG").is_some() {
                eprintln!("-- input {i}");
            }
            replay_input(&mut explorer, &mut shell, input);
            if explorer.at_vertex() != input.vertex {
                let d = (i, input.vertex, explorer.at_vertex());
                return Ok((inputs.len(), Some(d), "inputs"));
            }
        }
        if std::env::var_os("VTM_DOUBTS").is_some() {
            let map = explorer.map();
            if let Ok(out) = std::env::var("VTM_MAP_OUT") {
                std::fs::write(&out, serde_json::to_string_pretty(&map)?)?;
            }
            if let Err(e) = map.validate() {
                println!("{}: the map is invalid: {e}", file.display());
            }
            for v in map.vertices.iter().filter(|v| v.doubt.is_some()) {
                println!(
                    "{}: doubt at vertex {}: {}",
                    file.display(),
                    v.id,
                    v.doubt.as_deref().unwrap_or("")
                );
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
            uncertain: false,
        });
        if explorer.at_vertex() != r.vertex {
            let d = (i, r.vertex, explorer.at_vertex());
            return Ok((reports.len(), Some(d), "reports only"));
        }
    }
    Ok((reports.len(), None, "reports only"))
}

/// Whether the vertex replayed at input `i` of the run traced in `file` is
/// the crossing the report was made at: the trace's reports name the true
/// crossing of each and the vertex it was placed at, so a vertex is the
/// crossing of the first report placed there.
fn truth_of(file: &Path, i: usize, replayed: Option<VertexId>) -> Result<String> {
    let text =
        std::fs::read_to_string(file).with_context(|| format!("reading {}", file.display()))?;
    let reports: Vec<ReportCheck> = serde_json::from_str(&text)
        .with_context(|| format!("{}: not a vtm-experiment trace", file.display()))?;
    let inputs = inputs_file(file);
    let at_s = if inputs.exists() {
        let text = std::fs::read_to_string(&inputs)
            .with_context(|| format!("reading {}", inputs.display()))?;
        let inputs: Vec<ExplorerInput> = serde_json::from_str(&text)
            .with_context(|| format!("{}: not a trace's inputs", inputs.display()))?;
        inputs.get(i).map(|x| x.now_ns as f64 * 1e-9)
    } else {
        reports.get(i).map(|r| r.time_s)
    };
    // The report the input carried: the nearest in time, within a second.
    let report = at_s.and_then(|t| {
        (reports.iter())
            .min_by(|a, b| (a.time_s - t).abs().total_cmp(&(b.time_s - t).abs()))
            .filter(|r| (r.time_s - t).abs() < 1.0)
    });
    let (Some(report), Some(v)) = (report, replayed) else {
        return Ok("no report or vertex to check".to_string());
    };
    let Some(first) = reports.iter().find(|r| r.vertex == Some(v)) else {
        return Ok(format!(
            "a new vertex at crossing #{} (no report of the trace placed one there)",
            report.crossing
        ));
    };
    let right = if first.crossing == report.crossing {
        "right"
    } else {
        "WRONG"
    };
    Ok(format!(
        "{right}: at crossing #{}, the vertex first placed at crossing #{}",
        report.crossing, first.crossing
    ))
}
