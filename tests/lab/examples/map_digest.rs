//! Digests of the final maps, to show a refactor changed no behaviour: the
//! stepped pipeline (real vision) and the graph simulator, each on the six
//! shipped worlds (`worlds/*.toml`) with run seeds 1-3 and the default
//! strategy. One line per run: pipeline, world, seed, the SHA-256 of the
//! final map's JSON (`serde_json::to_string` of the `vtm-map/1` value,
//! its field order fixed by the type), traversals; then the SHA-256 of
//! all those lines.
//!
//! `cargo run --release -p vtm-lab --example map_digest [-- --max-sim-s S] [--worlds-dir DIR]`
//!
//! `--max-sim-s` bounds each stepped run's simulated time (default 3600 s,
//! the stepped pipeline's own); the graph simulator runs with typical
//! vision errors and odometry drift (`VisionErrors::TYPICAL`,
//! `OdomDrift::TYPICAL`). Runs go in parallel (rayon); the lines are
//! printed in a fixed order.
//!
//! `--worlds-dir DIR` adds a tuning set: every `*.toml` in DIR, sorted by
//! file name, run in the stepped pipeline only with run seed 1 (one line
//! each, named by the file's stem, in the same format). Their lines come
//! after the `all` line (which covers the shipped worlds only, as without
//! the flag), then `tuning` and the SHA-256 of the tuning lines. A file
//! the loader refuses is not run: its line reads `skip NAME: ERROR` and
//! counts in the `tuning` digest.

use std::path::{Path, PathBuf};

use rayon::prelude::*;
use sha2::{Digest, Sha256};
use vtm_explorer::{ExplorerConfig, StrategyKind};
use vtm_lab::graphsim::{self, OdomDrift, SimConfig, VisionErrors};
use vtm_lab::stepped::{self, RunConfig};
use vtm_world::map::TopoMap;
use vtm_world::score::GroundTruth;
use vtm_world::{CameraModel, World};

const WORLDS: [&str; 6] = ["minimal", "small", "middle", "large", "rosarium", "default"];
const SEEDS: [u64; 3] = [1, 2, 3];

fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

fn map_digest(map: &TopoMap) -> String {
    let json = serde_json::to_string(map).expect("a map serialises");
    hex(&Sha256::digest(json.as_bytes()))
}

/// One run's line.
fn run_line(pipeline: &str, name: &str, world: &World, seed: u64, max_sim_s: f64) -> String {
    let (map, traversals) = match pipeline {
        "stepped" => {
            let mut cfg = RunConfig::new(StrategyKind::Default, seed);
            cfg.max_sim_s = max_sim_s;
            let out = stepped::run(world, &CameraModel::default(), &cfg);
            (out.map, out.traversals)
        }
        _ => {
            let truth = GroundTruth::from_world(world);
            let sim = SimConfig::new(VisionErrors::TYPICAL, OdomDrift::TYPICAL);
            let cfg = ExplorerConfig::new(StrategyKind::Default);
            let r = graphsim::run(&truth, graphsim::start_of(world), cfg, seed, &sim);
            (r.map, r.traversals)
        }
    };
    format!(
        "{pipeline:<8} {name:<9} seed {seed} map {} traversals {traversals}",
        map_digest(&map)
    )
}

/// A tuning world: its file's stem and what the loader made of the file.
type Loaded = (String, Result<World, String>);

/// The tuning set's worlds: every `*.toml` in `dir`, sorted by file name.
fn tuning_worlds(dir: &Path) -> Result<Vec<Loaded>, std::io::Error> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)?
        .map(|e| e.map(|e| e.path()))
        .collect::<Result<_, _>>()?;
    files.retain(|p| p.extension().is_some_and(|e| e == "toml"));
    files.sort_by(|a, b| a.file_name().cmp(&b.file_name()));
    Ok(files
        .iter()
        .map(|p| {
            let stem = p
                .file_stem()
                .map_or_else(String::new, |s| s.to_string_lossy().into());
            (stem, World::load(p).map_err(|e| e.to_string()))
        })
        .collect())
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let mut max_sim_s = 3600.0;
    let mut worlds_dir: Option<PathBuf> = None;
    while let Some(a) = args.next() {
        match a.as_str() {
            "--max-sim-s" => {
                max_sim_s = args.next().ok_or("--max-sim-s needs a value")?.parse()?;
            }
            "--worlds-dir" => {
                worlds_dir = Some(args.next().ok_or("--worlds-dir needs a value")?.into());
            }
            other => return Err(format!("unknown argument {other}").into()),
        }
    }
    let dir = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../../worlds"));
    let mut worlds: Vec<(String, World)> = Vec::new();
    for n in WORLDS {
        worlds.push((n.to_string(), World::load(&dir.join(format!("{n}.toml")))?));
    }
    let shipped = worlds.len();
    let mut skipped: Vec<(usize, String)> = Vec::new();
    if let Some(d) = &worlds_dir {
        for (name, w) in tuning_worlds(d)? {
            match w {
                Ok(w) => worlds.push((name, w)),
                Err(e) => skipped.push((worlds.len(), format!("skip {name}: {e}"))),
            }
        }
    }
    let jobs: Vec<(&str, usize, u64)> = ["stepped", "graphsim"]
        .into_iter()
        .flat_map(|p| (0..shipped).flat_map(move |w| SEEDS.map(|s| (p, w, s))))
        .chain((shipped..worlds.len()).map(|w| ("stepped", w, 1)))
        .collect();
    let lines: Vec<String> = jobs
        .par_iter()
        .map(|&(p, w, s)| run_line(p, &worlds[w].0, &worlds[w].1, s, max_sim_s))
        .collect();
    let (shipped_lines, tuning_lines) = lines.split_at(2 * shipped * SEEDS.len());
    let mut all = Sha256::new();
    println!("max_sim_s {max_sim_s}");
    for l in shipped_lines {
        println!("{l}");
        all.update(l.as_bytes());
        all.update(b"\n");
    }
    println!("all {}", hex(&all.finalize()));
    if let Some(d) = &worlds_dir {
        // The tuning lines in file-name order, a refused file's skip line
        // where its run would have been.
        let mut ordered: Vec<&str> = tuning_lines.iter().map(String::as_str).collect();
        for (at, l) in skipped.iter().rev() {
            ordered.insert(at - shipped, l);
        }
        let mut tuning = Sha256::new();
        println!("worlds_dir {}", d.display());
        for l in ordered {
            println!("{l}");
            tuning.update(l.as_bytes());
            tuning.update(b"\n");
        }
        println!("tuning {}", hex(&tuning.finalize()));
    }
    Ok(())
}
