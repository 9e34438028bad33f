//! The reproduction harness behind `vtm-experiment` (`launch/vtm
//! experiment`): which worlds, strategies, seeds, vision errors and camera
//! looks to run, one result per run, and what is made of the results — the
//! table laid out like the paper's Table 1 with the paper's row beside ours,
//! and the plots
//! (traversals per path, failures and exploration time against map size).
//! Everything here is plain data and text; the binary runs the stepped
//! pipeline ([`crate::stepped`]) in parallel and writes the files. The
//! Markdown is in its module `markdown`, the plots in `plot`.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use anyhow::{anyhow, bail, Context, Result};
use serde::{Deserialize, Serialize};
use vtm_world::World;
use vtm_worldgen::{generate_with, parse_kinds_spec};

use crate::calibration::Calibration;
use crate::graphsim::VisionErrors;
use crate::inject::InjectedCounts;
use crate::protocol::SetKind;

mod markdown;
mod plot;
pub use markdown::{results_markdown, table_markdown};
pub use plot::{plot_svg, Plot};

/// One row of the paper's Table 1 (Košnar et al., simulation results:
/// 10 runs per map in MobileSim, the published method).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PaperRow {
    pub world: &'static str,
    pub crossings: usize,
    pub traversed: f64,
    pub failures: u32,
    pub time_s: f64,
}

/// The paper's Table 1.
pub const PAPER_TABLE_1: [PaperRow; 4] = [
    PaperRow {
        world: "minimal",
        crossings: 4,
        traversed: 11.0,
        failures: 0,
        time_s: 365.0,
    },
    PaperRow {
        world: "small",
        crossings: 5,
        traversed: 14.0,
        failures: 0,
        time_s: 418.0,
    },
    PaperRow {
        world: "middle",
        crossings: 8,
        traversed: 28.0,
        failures: 2,
        time_s: 922.0,
    },
    PaperRow {
        world: "large",
        crossings: 14,
        traversed: 63.2,
        failures: 4,
        time_s: 2283.0,
    },
];

/// The shipped worlds, by the names `--worlds` accepts.
pub const SHIPPED: [&str; 6] = ["minimal", "small", "middle", "large", "rosarium", "default"];
/// The four maps of the paper's Table 1.
pub const TABLE_1: [&str; 4] = ["minimal", "small", "middle", "large"];

/// A world to run: a file, or one drawn by `vtm-worldgen`.
#[derive(Debug, Clone)]
pub struct WorldEntry {
    /// What the results call it: the world's name.
    pub name: String,
    /// Rows of the table group worlds: the shipped name, or `KIND-N` for
    /// generated worlds of one kind and size.
    pub group: String,
    /// Where it came from: a path, or `gen:KIND:N:SEED`.
    pub source: String,
    pub world: World,
}

/// Expands one world argument, relative to the repository root `root`:
/// a shipped name (`large`), `table1` (the paper's four), `shipped` (all
/// six), a file path, or generated worlds `gen:KINDS:SIZES:SEEDS` (kinds a
/// comma list, `all` or `every`, optionally `@garden` for the garden
/// variety; sizes a comma list of crossing counts; seeds `3` for 1-3 or
/// `A-B`), e.g. `gen:all:10,20,40:1-3` or `gen:every@garden:10,40:7-8`.
pub fn expand_world(arg: &str, root: &Path) -> Result<Vec<WorldEntry>> {
    let shipped = |name: &str| -> Result<WorldEntry> {
        let rel = format!("worlds/{name}.toml");
        let mut w = load_file(&root.join(&rel), Some(name))?;
        w.source = rel;
        Ok(w)
    };
    match arg {
        "table1" => return TABLE_1.iter().map(|n| shipped(n)).collect(),
        "shipped" => return SHIPPED.iter().map(|n| shipped(n)).collect(),
        n if SHIPPED.contains(&n) => return Ok(vec![shipped(n)?]),
        _ => {}
    }
    if let Some(spec) = arg.strip_prefix("gen:") {
        return expand_generated(spec);
    }
    let path = PathBuf::from(arg);
    if !path.exists() {
        bail!(
            "world {arg:?}: no such file, and not one of {}, table1, shipped or gen:KINDS:SIZES:SEEDS",
            SHIPPED.join(", ")
        );
    }
    Ok(vec![load_file(&path, None)?])
}

fn load_file(path: &Path, group: Option<&str>) -> Result<WorldEntry> {
    let world = World::load(path).with_context(|| format!("loading {}", path.display()))?;
    Ok(WorldEntry {
        name: world.name.clone(),
        group: group.map_or_else(|| world.name.clone(), str::to_string),
        source: path.display().to_string(),
        world,
    })
}

fn expand_generated(spec: &str) -> Result<Vec<WorldEntry>> {
    let parts: Vec<&str> = spec.split(':').collect();
    let [kinds, sizes, seeds] = parts[..] else {
        bail!("gen:{spec}: expected gen:KINDS:SIZES:SEEDS, e.g. gen:all:10,20:1-3");
    };
    let (kinds, variety) = parse_kinds_spec(kinds).map_err(|e| anyhow!("gen:{spec}: {e}"))?;
    let sizes: Vec<usize> = sizes
        .split(',')
        .map(|s| {
            s.parse()
                .map_err(|_| anyhow!("gen:{spec}: size {s:?} is not a number of crossings"))
        })
        .collect::<Result<_>>()?;
    let (lo, hi) = parse_range(seeds).ok_or_else(|| {
        anyhow!("gen:{spec}: seeds {seeds:?} is neither a count (3) nor a range (1-3)")
    })?;
    let mut out = Vec::new();
    for kind in kinds {
        for &n in &sizes {
            for seed in lo..=hi {
                let g = generate_with(kind, n, seed, variety)
                    .map_err(|e| anyhow!("gen:{spec}: {e}"))?;
                let v = variety.spec_suffix();
                out.push(WorldEntry {
                    name: g.world.name.clone(),
                    group: format!("{}{v}-{n}", kind.name()),
                    source: format!("gen:{}{v}:{n}:{seed}", kind.name()),
                    world: g.world,
                });
            }
        }
    }
    Ok(out)
}

/// `3` → 1..=3, `4-6` → 4..=6.
pub fn parse_range(s: &str) -> Option<(u64, u64)> {
    match s.split_once('-') {
        Some((a, b)) => {
            let (a, b) = (a.parse().ok()?, b.parse().ok()?);
            (a <= b).then_some((a, b))
        }
        None => {
            let n: u64 = s.parse().ok()?;
            (n >= 1).then_some((1, n))
        }
    }
}

/// The result of one run, as `results.json` holds it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunResult {
    pub world: String,
    pub group: String,
    pub source: String,
    pub crossings: usize,
    pub paths: usize,
    pub strategy: String,
    pub seed: u64,
    pub errors: VisionErrors,
    /// The camera look the run was rendered under
    /// ([`vtm_world::world::Look`]): `none` (the world's own look; not
    /// written, so results without looks read as `none`), `random:SEED`,
    /// or the stem of an appearance file.
    #[serde(default = "own_look", skip_serializing_if = "is_own_look")]
    pub appearance: String,
    /// The explorer ended the exploration and did not give it up.
    pub complete: bool,
    /// Why the explorer gave up, when it did (then `complete` is false).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub given_up: Option<String>,
    pub map_correct: bool,
    pub crossings_traversed: u64,
    pub exploration_time_s: f64,
    pub wall_time_s: f64,
    pub frames: u64,
    /// The map, relative to the results directory.
    pub map_file: String,
    /// Why the map is not correct (empty when it is).
    pub reasons: Vec<String>,
    pub injected: InjectedCounts,
    /// Vision's own reports whose exit count differed from the world's or
    /// made more than 3 m from the crossing.
    pub reports_off: usize,
    pub reports: usize,
    /// Vertices the explorer marked with a doubt (`MapVertex::doubt`).
    #[serde(default)]
    pub doubted_vertices: usize,
    /// The map's confidence (`TopoMap::confidence`), when the strategy has one.
    #[serde(default)]
    pub confidence: Option<f64>,
    /// Crossings the greedy bound traverses on this world
    /// ([`crate::bounds`]; absent in results written before it).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub greedy_traversals: Option<f64>,
    /// Crossings the oracle traverses on this world ([`crate::oracle`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub oracle_traversals: Option<u64>,
}

/// The name of the look `none` (the world's own).
pub const OWN_LOOK: &str = "none";

fn own_look() -> String {
    OWN_LOOK.into()
}

pub(crate) fn is_own_look(s: &str) -> bool {
    s == OWN_LOOK
}

/// Orders look names as a list names them: `none`, then `random:SEED` by
/// seed, then files by name.
pub fn look_key(name: &str) -> (u8, u64, &str) {
    if name == OWN_LOOK {
        return (0, 0, "");
    }
    match name.strip_prefix("random:").map(str::parse::<u64>) {
        Some(Ok(seed)) => (1, seed, ""),
        _ => (2, 0, name),
    }
}

impl RunResult {
    /// A failed run: incomplete, or complete with a wrong map.
    pub fn failed(&self) -> bool {
        !(self.complete && self.map_correct)
    }

    /// A wrong map the explorer asserted: complete, no vertex doubted.
    pub fn asserted_wrong(&self) -> bool {
        self.complete && !self.map_correct && self.doubted_vertices == 0
    }
}

/// What a results file holds besides the runs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Provenance {
    /// `git describe`-like commit of the tree run (with `-dirty` when it
    /// had changes).
    pub commit: String,
    /// UTC date and time the batch started.
    pub started: String,
    /// The command line.
    pub command: String,
    pub jobs: usize,
    pub wall_time_s: f64,
}

/// The registered run set a results file ran (`vtm-experiment --set`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SetRecord {
    pub name: String,
    /// What its figures count as: `tuning` or `evaluation`.
    pub kind: SetKind,
    /// The commit the set was fixed at.
    pub fixed_at: String,
    /// The code commit that ran it.
    pub code_commit: String,
}

/// `results.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Results {
    pub format: String,
    pub provenance: Provenance,
    /// The registered set run, when it was one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub set: Option<SetRecord>,
    pub runs: Vec<RunResult>,
    /// Confidence and flags against the verdicts ([`crate::calibration`]),
    /// written with the results.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub calibration: Option<Calibration>,
}

/// Format name of `results.json`.
pub const RESULTS_FORMAT: &str = "vtm-experiment/1";

/// One line of the table: a group of worlds under one strategy.
#[derive(Debug, Clone, PartialEq)]
pub struct Row {
    pub group: String,
    pub crossings: usize,
    /// Mean number of paths over the group's worlds.
    pub paths: f64,
    pub strategy: String,
    /// The camera look ([`RunResult::appearance`]).
    pub appearance: String,
    pub runs: usize,
    pub worlds: usize,
    pub traversed: f64,
    pub traversed_per_path: f64,
    pub failures: usize,
    /// Of the failures: complete maps that are wrong (the rest incomplete).
    pub wrong: usize,
    /// Of the wrong maps: those without a doubted vertex.
    pub asserted: usize,
    pub time_s: f64,
}

/// Groups the runs by world group, strategy and look, in map size order.
pub fn summarise(runs: &[RunResult]) -> Vec<Row> {
    type Key = (String, String, String);
    let mut order: Vec<Key> = Vec::new();
    let mut groups: BTreeMap<Key, Vec<&RunResult>> = BTreeMap::new();
    for r in runs {
        let key = (r.group.clone(), r.strategy.clone(), r.appearance.clone());
        if !groups.contains_key(&key) {
            order.push(key.clone());
        }
        groups.entry(key).or_default().push(r);
    }
    order.sort_by(|a, b| {
        let n = |k: &Key| groups[k][0].crossings;
        (n(a), &a.0, &a.1, look_key(&a.2)).cmp(&(n(b), &b.0, &b.1, look_key(&b.2)))
    });
    order
        .into_iter()
        .map(|key| {
            let rs = &groups[&key];
            let n = rs.len() as f64;
            let mean = |f: &dyn Fn(&RunResult) -> f64| rs.iter().map(|r| f(r)).sum::<f64>() / n;
            let mut worlds: Vec<&str> = rs.iter().map(|r| r.world.as_str()).collect();
            worlds.sort_unstable();
            worlds.dedup();
            Row {
                group: key.0,
                crossings: rs[0].crossings,
                paths: mean(&|r| r.paths as f64),
                strategy: key.1,
                appearance: key.2,
                runs: rs.len(),
                worlds: worlds.len(),
                traversed: mean(&|r| r.crossings_traversed as f64),
                traversed_per_path: mean(&|r| r.crossings_traversed as f64 / r.paths as f64),
                failures: rs.iter().filter(|r| r.failed()).count(),
                wrong: rs.iter().filter(|r| r.complete && !r.map_correct).count(),
                asserted: rs.iter().filter(|r| r.asserted_wrong()).count(),
                time_s: mean(&|r| r.exploration_time_s),
            }
        })
        .collect()
}

#[cfg(test)]
pub(crate) mod tests;
