//! Traversals against the fewest any explorer could need. For every run of
//! one or more `vtm-experiment` results files, the world is loaded again
//! from the run's `source` (a shipped file or `gen:KIND:N:SEED`, which the
//! generator redraws identically) and its covering walk computed
//! ([`vtm_lab::oracle::covering_walk`]): an oracle knowing the map
//! reaches the first crossing, then drives every path once and some twice.
//! Prints per kind (generated worlds) or world (shipped ones) the paths m,
//! the oracle's and the runs' crossings traversed per path, and their ratio.
//!
//! `cargo run --release -p vtm-lab --example coverage -- RESULTS.json...`

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use anyhow::{anyhow, Context, Result};
use vtm_lab::experiment::{expand_world, Results};
use vtm_lab::oracle::covering_walk;
use vtm_world::score::GroundTruth;

#[derive(Default)]
struct Sum {
    runs: u64,
    paths: f64,
    oracle_per_path: f64,
    ours_per_path: f64,
    ratio: f64,
}

fn main() -> Result<()> {
    let files: Vec<PathBuf> = std::env::args().skip(1).map(PathBuf::from).collect();
    if files.is_empty() {
        return Err(anyhow!(
            "usage: coverage RESULTS.json... (the results.json of vtm-experiment runs)"
        ));
    }
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    for file in files {
        let text = std::fs::read_to_string(&file)
            .with_context(|| format!("reading {}", file.display()))?;
        let res: Results =
            serde_json::from_str(&text).with_context(|| format!("parsing {}", file.display()))?;
        let mut oracle_of: BTreeMap<String, u64> = BTreeMap::new();
        let mut by: BTreeMap<(String, String), Sum> = BTreeMap::new();
        for r in &res.runs {
            if !oracle_of.contains_key(&r.source) {
                let w = expand_world(&r.source, &root)
                    .with_context(|| format!("{}: world {}", file.display(), r.source))?
                    .into_iter()
                    .next()
                    .ok_or_else(|| anyhow!("{}: no world", r.source))?
                    .world;
                let truth = GroundTruth::from_world(&w);
                let walk = covering_walk(&truth, vtm_lab::graphsim::start_of(&w).toward)
                    .ok_or_else(|| anyhow!("{}: a path is not reachable", r.source))?;
                // Reaching the first crossing is a traversal too.
                oracle_of.insert(r.source.clone(), 1 + walk);
            }
            let oracle = oracle_of[&r.source] as f64;
            let kind = if r.source.starts_with("gen:") {
                r.group.split('-').next().unwrap_or(&r.group).to_string()
            } else {
                r.group.clone()
            };
            let s = by.entry((r.strategy.clone(), kind)).or_default();
            let m = r.paths as f64;
            s.runs += 1;
            s.paths += m;
            s.oracle_per_path += oracle / m;
            s.ours_per_path += r.crossings_traversed as f64 / m;
            s.ratio += r.crossings_traversed as f64 / oracle;
        }
        println!("{}", file.display());
        println!("| strategy | worlds | runs | paths m (mean) | oracle per path | traversed per path | traversed / oracle |");
        println!("|---|---|---|---|---|---|---|");
        let mut all: BTreeMap<String, Sum> = BTreeMap::new();
        for ((strategy, kind), s) in &by {
            row(strategy, kind, s);
            let a = all.entry(strategy.clone()).or_default();
            a.runs += s.runs;
            a.paths += s.paths;
            a.oracle_per_path += s.oracle_per_path;
            a.ours_per_path += s.ours_per_path;
            a.ratio += s.ratio;
        }
        for (strategy, s) in &all {
            row(strategy, "all", s);
        }
    }
    Ok(())
}

fn row(strategy: &str, kind: &str, s: &Sum) {
    let n = s.runs as f64;
    println!(
        "| {strategy} | {kind} | {} | {:.1} | {:.2} | {:.2} | {:.2} |",
        s.runs,
        s.paths / n,
        s.oracle_per_path / n,
        s.ours_per_path / n,
        s.ratio / n
    );
}
