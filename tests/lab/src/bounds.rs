//! The traversals of a run beside two yardsticks on the same world: the
//! greedy bound ([`crate::greedy`]: a greedy explorer that recognises every
//! crossing, with the default strategy's exit order) and the oracle
//! ([`crate::oracle`]: the fewest any explorer could need).
//!
//! Main entry points: [`of_world`] (both, for one world), [`fill`] (the
//! runs of a results file that lack them, their worlds loaded again from
//! their `source`) and [`bounds_markdown`] (the side-by-side table of
//! `results.md`, per kind of world and strategy).

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

use vtm_explorer::MetricConfig;
use vtm_world::score::GroundTruth;
use vtm_world::World;

use crate::experiment::{expand_world, RunResult};
use crate::graphsim::start_of;
use crate::greedy::greedy_mean;
use crate::oracle::covering_walk;

/// Seeds the greedy bound is averaged over (its exit order is random).
pub const GREEDY_SEEDS: u64 = 16;

/// The graph the yardsticks walk: the ground truth the scorer judges maps
/// against ([`vtm_world::score::score`]), so that the bound counts the
/// crossings a correct map has.
pub fn scorer_truth(world: &World) -> GroundTruth {
    GroundTruth::from_world(world)
}

/// Both yardsticks for one world, in crossings traversed (the first
/// arrival included): the greedy bound (mean over [`GREEDY_SEEDS`]) and
/// the oracle; `None` where a path cannot be reached from the start.
pub fn of_world(world: &World) -> (Option<f64>, Option<u64>) {
    let truth = scorer_truth(world);
    let start = start_of(world);
    let order = MetricConfig::default().exit_order;
    let greedy = greedy_mean(&truth, start, order, GREEDY_SEEDS);
    let oracle = covering_walk(&truth, start.toward).map(|w| 1 + w);
    (greedy, oracle)
}

/// Gives every run without the yardsticks those of its world, loaded
/// again from its `source` relative to `root` (a world that no longer
/// loads keeps none: the table shows a dash).
pub fn fill(runs: &mut [RunResult], root: &Path) {
    let mut of_source: BTreeMap<String, (Option<f64>, Option<u64>)> = BTreeMap::new();
    for r in runs.iter_mut() {
        if r.greedy_traversals.is_some() && r.oracle_traversals.is_some() {
            continue;
        }
        let b = of_source.entry(r.source.clone()).or_insert_with(|| {
            // A file is named relative to the directory the run started in,
            // the repository root for the shipped worlds.
            let at_root = root.join(&r.source);
            let spec = if !r.source.starts_with("gen:") && at_root.exists() {
                at_root.display().to_string()
            } else {
                r.source.clone()
            };
            expand_world(&spec, root)
                .ok()
                .and_then(|w| w.into_iter().next())
                .map_or((None, None), |w| of_world(&w.world))
        });
        r.greedy_traversals = r.greedy_traversals.or(b.0);
        r.oracle_traversals = r.oracle_traversals.or(b.1);
    }
}

/// The kind of a run's world: a generated world's kind, else its group.
fn kind_of(r: &RunResult) -> &str {
    if r.source.starts_with("gen:") {
        r.group.split('-').next().unwrap_or(&r.group)
    } else {
        &r.group
    }
}

#[derive(Default)]
struct Sum {
    runs: usize,
    paths: f64,
    ours: f64,
    greedy: f64,
    oracle: f64,
}

impl Sum {
    fn add(&mut self, r: &RunResult, g: f64, o: u64) {
        let m = r.paths as f64;
        self.runs += 1;
        self.paths += m;
        self.ours += r.crossings_traversed as f64 / m;
        self.greedy += g / m;
        self.oracle += o as f64 / m;
    }

    fn row(&self, s: &mut String, kind: &str, strategy: &str) {
        let n = self.runs as f64;
        let _ = writeln!(
            s,
            "| {kind} | {strategy} | {} | {:.1} | {:.2} | {:.2} | {:.3} | {:.2} | {:.2} |",
            self.runs,
            self.paths / n,
            self.ours / n,
            self.greedy / n,
            self.ours / self.greedy,
            self.oracle / n,
            self.ours / self.oracle,
        );
    }
}

/// The side-by-side section of `results.md`: per kind and strategy, the
/// mean crossings traversed per path of the runs, of the greedy bound and
/// of the oracle on the same worlds, and the ratios of the means.
pub fn bounds_markdown(runs: &[RunResult]) -> String {
    let mut by: BTreeMap<(String, String), Sum> = BTreeMap::new();
    let mut all: BTreeMap<String, Sum> = BTreeMap::new();
    let mut missing = 0;
    for r in runs {
        let (Some(g), Some(o)) = (r.greedy_traversals, r.oracle_traversals) else {
            missing += 1;
            continue;
        };
        by.entry((kind_of(r).to_string(), r.strategy.clone()))
            .or_default()
            .add(r, g, o);
        all.entry(r.strategy.clone()).or_default().add(r, g, o);
    }
    let mut s = String::from("\n## Traversals beside the greedy bound\n\n");
    if by.is_empty() {
        s.push_str("No run has the bounds (its world did not load again).\n");
        return s;
    }
    s.push_str(
        "| kind | strategy | runs | paths m | traversed per path | greedy bound per path | ratio | oracle per path | ratio to oracle |\n\
         |---|---|---|---|---|---|---|---|---|\n",
    );
    for ((kind, strategy), sum) in &by {
        sum.row(&mut s, kind, strategy);
    }
    for (strategy, sum) in &all {
        sum.row(&mut s, "all", strategy);
    }
    let _ = writeln!(
        s,
        "\nEvery run, correct or not. Greedy bound: an explorer that recognises every crossing \
         (perfect localisation), takes an unexplored exit by the default strategy's exit order, \
         else drives to the nearest crossing with one (fewest paths, then metres), on the ground \
         truth the scorer uses; mean of {GREEDY_SEEDS} seeds. Oracle: the shortest walk driving \
         every path (`vtm_lab::oracle`). Both count the first arrival, as the runs do; ratios \
         are of the per-path means.{}",
        if missing > 0 {
            format!(" {missing} runs without the bounds are left out.")
        } else {
            String::new()
        }
    );
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_shipped_world_has_both_bounds_and_the_greedy_is_not_below_the_oracle() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
        let w = expand_world("minimal", &root).unwrap().remove(0);
        let (g, o) = of_world(&w.world);
        let (g, o) = (g.unwrap(), o.unwrap());
        assert!(g >= o as f64, "greedy {g} below the oracle {o}");
        assert!(o as usize > w.world.paths.len(), "{o}");
    }

    fn run(source: &str, group: &str, strategy: &str, t: u64, g: f64, o: u64) -> RunResult {
        let mut r = crate::experiment::tests::result(group, 10, strategy, 1, true);
        r.source = source.into();
        r.paths = 10;
        r.crossings_traversed = t;
        r.greedy_traversals = Some(g);
        r.oracle_traversals = Some(o);
        r
    }

    #[test]
    fn the_table_puts_the_runs_beside_the_bounds_per_kind() {
        let runs = vec![
            run("gen:grid:10:1", "grid-10", "default", 16, 15.0, 12),
            run("gen:grid:20:1", "grid-20", "default", 18, 15.0, 12),
            run("gen:ring:10:1", "ring-10", "default", 20, 20.0, 20),
            run("worlds/minimal.toml", "minimal", "default", 10, 10.0, 10),
        ];
        let md = bounds_markdown(&runs);
        // grid: per path 1.6 and 1.8 (mean 1.7) beside 1.5: 1.133.
        assert!(
            md.contains("| grid | default | 2 | 10.0 | 1.70 | 1.50 | 1.133 | 1.20 | 1.42 |"),
            "{md}"
        );
        assert!(
            md.contains("| ring | default | 1 | 10.0 | 2.00 | 2.00 | 1.000 |"),
            "{md}"
        );
        assert!(md.contains("| minimal | default | 1 |"), "{md}");
        // all: (1.6 + 1.8 + 2.0 + 1.0) / 4 = 1.6 beside (1.5 + 1.5 + 2 + 1) / 4 = 1.5.
        assert!(
            md.contains("| all | default | 4 | 10.0 | 1.60 | 1.50 | 1.067 |"),
            "{md}"
        );
        let mut none = runs.clone();
        none[0].greedy_traversals = None;
        assert!(bounds_markdown(&none).contains("1 runs without the bounds are left out"));
    }

    #[test]
    fn fill_loads_the_world_again_once_and_keeps_what_a_run_has() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
        let mut runs = vec![
            run("worlds/minimal.toml", "minimal", "default", 10, 0.0, 0),
            run("worlds/minimal.toml", "minimal", "paper", 10, 0.0, 0),
            run("worlds/nowhere.toml", "nowhere", "default", 10, 0.0, 0),
            run("worlds/minimal.toml", "minimal", "default", 10, 7.5, 9),
        ];
        for r in &mut runs[..3] {
            r.greedy_traversals = None;
            r.oracle_traversals = None;
        }
        fill(&mut runs, &root);
        let w = expand_world("minimal", &root).unwrap().remove(0);
        let (g, o) = of_world(&w.world);
        assert_eq!(
            (runs[0].greedy_traversals, runs[0].oracle_traversals),
            (g, o)
        );
        assert_eq!(runs[1].greedy_traversals, g);
        assert_eq!(
            (runs[2].greedy_traversals, runs[2].oracle_traversals),
            (None, None)
        );
        assert_eq!(
            (runs[3].greedy_traversals, runs[3].oracle_traversals),
            (Some(7.5), Some(9))
        );
    }
}
