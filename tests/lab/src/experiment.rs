//! The reproduction harness behind `vtm-experiment` (`launch/vtm
//! experiment`): which worlds, strategies, seeds and vision errors to run,
//! one result per run, and what is made of the results — the table laid out
//! like the paper's Table 1 with the paper's row beside ours, and the plots
//! (traversals per path, failures and exploration time against map size).
//! Everything here is plain data and text; the binary runs the stepped
//! pipeline ([`crate::stepped`]) in parallel and writes the files.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{anyhow, bail, Context, Result};
use plotters::prelude::*;
use serde::{Deserialize, Serialize};
use vtm_world::World;
use vtm_worldgen::{generate_with, parse_kinds_spec};

use crate::bounds::bounds_markdown;
use crate::calibration::{calibration_markdown, Calibration};
use crate::graphsim::VisionErrors;
use crate::inject::InjectedCounts;
use crate::protocol::SetKind;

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

/// Groups the runs by world group and strategy, in the order first seen.
pub fn summarise(runs: &[RunResult]) -> Vec<Row> {
    let mut order: Vec<(String, String)> = Vec::new();
    let mut groups: BTreeMap<(String, String), Vec<&RunResult>> = BTreeMap::new();
    for r in runs {
        let key = (r.group.clone(), r.strategy.clone());
        if !groups.contains_key(&key) {
            order.push(key.clone());
        }
        groups.entry(key).or_default().push(r);
    }
    order.sort_by_key(|(g, s)| {
        let n = groups[&(g.clone(), s.clone())][0].crossings;
        (n, g.clone(), s.clone())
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

fn paper_row(group: &str) -> Option<&'static PaperRow> {
    PAPER_TABLE_1.iter().find(|p| p.world == group)
}

/// The table in Markdown, laid out like the paper's Table 1 (map size,
/// crossings traversed, failures, exploration time), one row per world
/// group and strategy, with the paper's published row beside the shipped
/// worlds it names.
pub fn table_markdown(rows: &[Row]) -> String {
    let mut s = String::new();
    s.push_str(
        "| map (crossings) | paths m | strategy | runs | crossings traversed | per path | failures (wrong maps) | wrong and asserted | exploration time (s) | paper: traversed, failures, time (s) |\n\
         |---|---|---|---|---|---|---|---|---|---|\n",
    );
    for r in rows {
        let paper = paper_row(&r.group).map_or("".to_string(), |p| {
            format!("{}, {}, {}", p.traversed, p.failures, p.time_s)
        });
        let worlds = if r.worlds > 1 {
            format!(" ({} worlds)", r.worlds)
        } else {
            String::new()
        };
        let _ = writeln!(
            s,
            "| {} ({}){worlds} | {:.1} | {} | {} | {:.1} | {:.2} | {} ({}) | {} | {:.0} | {paper} |",
            r.group,
            r.crossings,
            r.paths,
            r.strategy,
            r.runs,
            r.traversed,
            r.traversed_per_path,
            r.failures,
            r.wrong,
            r.asserted,
            r.time_s
        );
    }
    s
}

/// `results.md`: provenance, the table, the failed runs and the plots.
pub fn results_markdown(res: &Results) -> String {
    let p = &res.provenance;
    let rows = summarise(&res.runs);
    let mut s = String::new();
    let _ = writeln!(s, "# Exploration with real vision: results\n");
    if let Some(set) = &res.set {
        let _ = writeln!(
            s,
            "Run set `{}` ({} set, fixed at `{}`, registered in `docs/evaluation/sets.toml`), code at commit `{}`.\n",
            set.name,
            set.kind.name(),
            set.fixed_at,
            set.code_commit
        );
    } else {
        let _ = writeln!(
            s,
            "No registered run set: tuning figures (`docs/evaluation.md`).\n"
        );
    }
    let _ = writeln!(
        s,
        "Commit `{}`, started {}, {} runs on {} threads in {:.0} s wall time.\n\n```sh\n{}\n```\n",
        p.commit,
        p.started,
        res.runs.len(),
        p.jobs,
        p.wall_time_s,
        p.command
    );
    s.push_str(&table_markdown(&rows));
    let e: Vec<&VisionErrors> = {
        let mut v: Vec<&VisionErrors> = res.runs.iter().map(|r| &r.errors).collect();
        v.dedup();
        v
    };
    if let [e] = e[..] {
        if *e != VisionErrors::NONE {
            let _ = writeln!(
                s,
                "\nInjected on top of real vision: azimuth noise {} deg, {}% missed crossings, {}% spurious crossings per path, {}% wrong exit counts.",
                e.azimuth_sigma_deg,
                e.miss_p * 100.0,
                e.spurious_p * 100.0,
                e.wrong_count_p * 100.0
            );
        }
    }
    s.push_str(
        "\nCrossings traversed: crossing reports answered, mean over the runs; per path: as a multiple of m. \
         A failure is a run that ended without a complete map, or with a map the scorer finds wrong for the world \
         (in brackets); wrong and asserted: complete, wrong, and no vertex marked with a doubt (the explorer \
         did not say so). Exploration time is simulated seconds. The paper's row: Košnar et al., Table 1 \
         (10 runs per map, MobileSim, its published method).\n",
    );
    let calibration = res
        .calibration
        .clone()
        .unwrap_or_else(|| crate::calibration::calibrate(&res.runs));
    s.push_str(&calibration_markdown(&calibration));
    s.push_str(&bounds_markdown(&res.runs));
    let failed: Vec<&RunResult> = res.runs.iter().filter(|r| r.failed()).collect();
    if !failed.is_empty() {
        s.push_str("\n## Failed runs\n\n");
        for r in failed {
            let _ = writeln!(
                s,
                "- {} {} seed {}: {}{}, {} traversals, {:.0} s; {} (map `{}`)",
                r.world,
                r.strategy,
                r.seed,
                if r.complete { "complete" } else { "incomplete" },
                if r.doubted_vertices > 0 {
                    format!(", {} vertices doubted", r.doubted_vertices)
                } else {
                    String::new()
                },
                r.crossings_traversed,
                r.exploration_time_s,
                r.reasons.join("; "),
                r.map_file
            );
        }
    }
    s.push_str(
        "\n## Plots\n\n![traversals per path](traversals.svg)\n![failures](failures.svg)\n![exploration time](time.svg)\n",
    );
    s
}

/// Which plot.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Plot {
    /// Crossings traversed per path against map size.
    TraversalsPerPath,
    /// Failed runs (%) against map size.
    Failures,
    /// Exploration time against map size.
    Time,
}

impl Plot {
    pub const ALL: [Plot; 3] = [Plot::TraversalsPerPath, Plot::Failures, Plot::Time];

    /// The file name in the results directory.
    pub fn file(self) -> &'static str {
        match self {
            Plot::TraversalsPerPath => "traversals.svg",
            Plot::Failures => "failures.svg",
            Plot::Time => "time.svg",
        }
    }

    fn caption(self) -> &'static str {
        match self {
            Plot::TraversalsPerPath => "crossings traversed per path",
            Plot::Failures => "failed runs (%)",
            Plot::Time => "exploration time (s, simulated)",
        }
    }

    fn value(self, r: &Row) -> f64 {
        match self {
            Plot::TraversalsPerPath => r.traversed_per_path,
            Plot::Failures => 100.0 * r.failures as f64 / r.runs as f64,
            Plot::Time => r.time_s,
        }
    }

    fn paper_value(self, p: &PaperRow, paths: f64) -> f64 {
        match self {
            Plot::TraversalsPerPath => p.traversed / paths,
            Plot::Failures => 10.0 * p.failures as f64,
            Plot::Time => p.time_s,
        }
    }
}

/// Points of one series: map size (crossings) → mean of the rows there.
fn series(rows: &[Row], strategy: &str, plot: Plot) -> Vec<(f64, f64)> {
    let mut by_n: BTreeMap<usize, (f64, f64)> = BTreeMap::new();
    for r in rows.iter().filter(|r| r.strategy == strategy) {
        let e = by_n.entry(r.crossings).or_default();
        e.0 += plot.value(r) * r.runs as f64;
        e.1 += r.runs as f64;
    }
    by_n.into_iter()
        .map(|(n, (v, w))| (n as f64, v / w))
        .collect()
}

/// One plot as SVG text: a line per strategy, and the paper's Table 1
/// where its maps were run.
pub fn plot_svg(rows: &[Row], plot: Plot) -> Result<String> {
    let mut strategies: Vec<&str> = rows.iter().map(|r| r.strategy.as_str()).collect();
    strategies.sort_unstable();
    strategies.dedup();
    let mut all: Vec<(String, Vec<(f64, f64)>)> = strategies
        .iter()
        .map(|s| (format!("vtm, {s} strategy"), series(rows, s, plot)))
        .collect();
    let paper: Vec<(f64, f64)> = PAPER_TABLE_1
        .iter()
        .filter_map(|p| {
            let r = rows.iter().find(|r| r.group == p.world)?;
            Some((p.crossings as f64, plot.paper_value(p, r.paths)))
        })
        .collect();
    if !paper.is_empty() {
        all.push(("paper's Table 1".to_string(), paper));
    }
    let x_max = all
        .iter()
        .flat_map(|(_, v)| v.iter().map(|p| p.0))
        .fold(1.0, f64::max);
    let y_max = all
        .iter()
        .flat_map(|(_, v)| v.iter().map(|p| p.1))
        .fold(1.0, f64::max);
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (720, 440)).into_drawing_area();
        root.fill(&WHITE).map_err(plot_err)?;
        let mut chart = ChartBuilder::on(&root)
            .caption(plot.caption(), ("sans-serif", 20))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(56)
            .build_cartesian_2d(0.0..x_max * 1.08, 0.0..y_max * 1.12)
            .map_err(plot_err)?;
        chart
            .configure_mesh()
            .x_desc("map size (crossings)")
            .y_desc(plot.caption())
            .draw()
            .map_err(plot_err)?;
        for (i, (name, pts)) in all.iter().enumerate() {
            let color = Palette99::pick(i).to_rgba();
            chart
                .draw_series(LineSeries::new(pts.iter().copied(), color.stroke_width(2)))
                .map_err(plot_err)?
                .label(name.as_str())
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], color));
            chart
                .draw_series(pts.iter().map(|p| Circle::new(*p, 4, color.filled())))
                .map_err(plot_err)?;
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperLeft)
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .draw()
            .map_err(plot_err)?;
        root.present().map_err(plot_err)?;
    }
    Ok(svg)
}

fn plot_err<E: std::fmt::Display>(e: E) -> anyhow::Error {
    anyhow!("drawing a plot: {e}")
}

#[cfg(test)]
pub(crate) mod tests;
