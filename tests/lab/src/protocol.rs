//! The evaluation protocol (`docs/evaluation.md`): every named run set of
//! `vtm-experiment` is written down in a registry (`docs/evaluation/sets.toml`)
//! as *tuning* or *evaluation*, with its worlds, seeds and settings and the
//! commit it was fixed at. An evaluation set uses world seeds no other set
//! has used and no test pins, runs once from a clean tree at or after the
//! commit it was fixed at, and is then `run`; a change made because of one
//! of its runs makes it `burned`, a tuning set like any other.
//!
//! Main entry points: [`Registry::parse`] and [`Registry::problems`] (the
//! rules a registry must keep), [`check_runnable`] (may this set run now,
//! given the facts of the checkout), [`mark_run`] (the registry's text with
//! a set recorded as run, comments kept) and [`scan`] (world seeds that
//! sources pin). Pure: the caller reads files and asks git.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};
use thiserror::Error;

pub mod scan;
pub use scan::{scan, Pin};

use vtm_world::world::Look;
use vtm_world::WorldError;

use crate::experiment::parse_range;

/// The registry's format name.
pub const REGISTRY_FORMAT: &str = "vtm-sets/1";

/// The registry, relative to the repository root.
pub const REGISTRY_FILE: &str = "docs/evaluation/sets.toml";

/// What a set's figures are for.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SetKind {
    /// Run as often as needed; code may be changed because of it.
    Tuning,
    /// Run once, figures reported as measured.
    Evaluation,
}

/// Where a set is in its life.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SetStatus {
    /// Written down, not run yet.
    Fixed,
    /// Run (an evaluation set: once), figures reported.
    Run,
    /// A change was made because of one of its runs: tuning now.
    Burned,
}

impl SetKind {
    pub fn name(self) -> &'static str {
        match self {
            SetKind::Tuning => "tuning",
            SetKind::Evaluation => "evaluation",
        }
    }
}

impl SetStatus {
    pub fn name(self) -> &'static str {
        match self {
            SetStatus::Fixed => "fixed",
            SetStatus::Run => "run",
            SetStatus::Burned => "burned",
        }
    }
}

/// One registered run set: `vtm-experiment --set NAME` runs exactly this.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunSet {
    pub name: String,
    pub kind: SetKind,
    /// World arguments, as `vtm-experiment` takes them.
    pub worlds: Vec<String>,
    /// Run seeds per world and strategy: a count (`3` for 1-3) or `A-B`.
    pub seeds: String,
    /// `--strategies` entries.
    pub strategies: Vec<String>,
    /// `--errors` name.
    #[serde(default = "none")]
    pub errors: String,
    /// `--miss`, `--false`, `--azimuth-sigma`, `--wrong-count` overrides.
    #[serde(default)]
    pub miss: Option<f64>,
    #[serde(default, rename = "false")]
    pub spurious: Option<f64>,
    #[serde(default)]
    pub azimuth_sigma: Option<f64>,
    #[serde(default)]
    pub wrong_count: Option<f64>,
    /// `--max-sim-s`.
    pub max_sim_s: f64,
    /// `--appearance` entries: camera looks every run is repeated under
    /// (`none`, `random:SEED`, `random:A-B`, appearance files); absent or
    /// empty: `none` alone, the worlds' own looks.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub appearance: Vec<String>,
    /// The commit the set was written down at (its runs are at or after it).
    pub fixed_at: String,
    pub status: SetStatus,
    /// The results directory of its run (status `run` or `burned`).
    #[serde(default)]
    pub results: Option<String>,
    /// The code commit its recorded run ran.
    #[serde(default)]
    pub run_at: Option<String>,
    /// The commits that changed code because of its runs (status `burned`).
    #[serde(default)]
    pub burned_by: Vec<String>,
    #[serde(default)]
    pub note: String,
}

fn none() -> String {
    "none".into()
}

impl RunSet {
    /// What its figures count as now: a burned set is tuning, whatever it
    /// was fixed as.
    pub fn counts_as(&self) -> SetKind {
        match self.status {
            SetStatus::Burned => SetKind::Tuning,
            _ => self.kind,
        }
    }

    /// The run seeds, first and last.
    pub fn run_seeds(&self) -> Option<(u64, u64)> {
        parse_range(&self.seeds)
    }

    /// Its camera looks (`none` alone when it names none); the files are
    /// read only when the worlds are drawn under them.
    pub fn looks(&self) -> Result<Vec<Look>, WorldError> {
        if self.appearance.is_empty() {
            return Ok(vec![Look::Own]);
        }
        Look::parse_entries(self.appearance.iter().map(String::as_str))
    }

    /// The world seeds of its generated worlds, as ranges.
    pub fn world_seeds(&self) -> Vec<(u64, u64)> {
        self.worlds.iter().filter_map(|w| world_seeds(w)).collect()
    }
}

/// The world seeds of a `gen:KINDS:SIZES:SEEDS[:...]` argument (`None`
/// for a shipped world or a file).
pub fn world_seeds(spec: &str) -> Option<(u64, u64)> {
    let rest = spec.strip_prefix("gen:")?;
    parse_range(rest.split(':').nth(2)?)
}

/// `docs/evaluation/sets.toml`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Registry {
    pub format: String,
    #[serde(default, rename = "set")]
    pub sets: Vec<RunSet>,
}

/// Why the registry cannot be read, or a set may not run.
#[derive(Debug, Error, PartialEq)]
pub enum ProtocolError {
    #[error("{file}: {message}")]
    Parse { file: String, message: String },
    #[error("{file}: no set {name:?} (the registered sets: {known})")]
    NoSuchSet {
        file: String,
        name: String,
        known: String,
    },
    #[error("{file}: {}", .problems.join("; "))]
    Invalid { file: String, problems: Vec<String> },
    #[error("evaluation set {name:?} may not run: {why}")]
    Refused { name: String, why: String },
}

impl Registry {
    /// Parses the registry's text (`file` names it in errors).
    pub fn parse(text: &str, file: &str) -> Result<Registry, ProtocolError> {
        let r: Registry = toml::from_str(text).map_err(|e| ProtocolError::Parse {
            file: file.into(),
            message: e.to_string(),
        })?;
        if r.format != REGISTRY_FORMAT {
            return Err(ProtocolError::Parse {
                file: file.into(),
                message: format!("format {:?}, this tool reads {REGISTRY_FORMAT:?}", r.format),
            });
        }
        Ok(r)
    }

    /// The set called `name`.
    pub fn get(&self, name: &str, file: &str) -> Result<&RunSet, ProtocolError> {
        self.sets
            .iter()
            .find(|s| s.name == name)
            .ok_or_else(|| ProtocolError::NoSuchSet {
                file: file.into(),
                name: name.into(),
                known: self
                    .sets
                    .iter()
                    .map(|s| s.name.as_str())
                    .collect::<Vec<_>>()
                    .join(", "),
            })
    }

    /// Every rule the registry breaks (empty when it keeps them all).
    pub fn problems(&self) -> Vec<String> {
        let mut out = Vec::new();
        let mut names: BTreeMap<&str, usize> = BTreeMap::new();
        for s in &self.sets {
            *names.entry(&s.name).or_default() += 1;
            set_problems(s, &mut out);
        }
        for (n, c) in names {
            if c > 1 {
                out.push(format!("set {n:?} is registered {c} times"));
            }
        }
        for e in self.sets.iter().filter(|s| s.kind == SetKind::Evaluation) {
            for other in self.sets.iter().filter(|o| o.name != e.name) {
                for (a, b) in overlaps(&e.world_seeds(), &other.world_seeds()) {
                    out.push(format!(
                        "evaluation set {:?} uses world seeds {a}-{b}, which set {:?} ({}) uses too: \
                         an evaluation set draws worlds no other set has used",
                        e.name,
                        other.name,
                        other.counts_as().name()
                    ));
                }
            }
        }
        out
    }

    /// The rules as one error naming the file.
    pub fn validate(&self, file: &str) -> Result<(), ProtocolError> {
        let problems = self.problems();
        if problems.is_empty() {
            Ok(())
        } else {
            Err(ProtocolError::Invalid {
                file: file.into(),
                problems,
            })
        }
    }

    /// The world seed ranges of the sets that count as evaluation, by set.
    pub fn evaluation_seeds(&self) -> Vec<(&str, (u64, u64))> {
        self.sets
            .iter()
            .filter(|s| s.counts_as() == SetKind::Evaluation)
            .flat_map(|s| {
                s.world_seeds()
                    .into_iter()
                    .map(move |r| (s.name.as_str(), r))
            })
            .collect()
    }
}

/// The ranges common to two lists of ranges.
fn overlaps(a: &[(u64, u64)], b: &[(u64, u64)]) -> Vec<(u64, u64)> {
    let mut out = Vec::new();
    for &(a0, a1) in a {
        for &(b0, b1) in b {
            let (lo, hi) = (a0.max(b0), a1.min(b1));
            if lo <= hi {
                out.push((lo, hi));
            }
        }
    }
    out
}

fn set_problems(s: &RunSet, out: &mut Vec<String>) {
    let n = &s.name;
    let ok_name = !n.is_empty()
        && n.chars()
            .all(|c| c.is_ascii_alphanumeric() || "-_.".contains(c));
    if !ok_name {
        out.push(format!(
            "set {n:?}: a name is letters, digits, '-', '_' and '.'"
        ));
    }
    if s.worlds.is_empty() || s.strategies.is_empty() {
        out.push(format!(
            "set {n:?}: give at least one world and one strategy"
        ));
    }
    if s.run_seeds().is_none() {
        out.push(format!(
            "set {n:?}: seeds {:?} is neither a count (3) nor a range (1-3)",
            s.seeds
        ));
    }
    if let Err(e) = s.looks() {
        out.push(format!("set {n:?}: appearance: {e}"));
    }
    if s.max_sim_s.is_nan() || s.max_sim_s <= 0.0 {
        out.push(format!(
            "set {n:?}: max_sim_s {} is not a positive time",
            s.max_sim_s
        ));
    }
    if !is_commit(&s.fixed_at) {
        out.push(format!(
            "set {n:?}: fixed_at {:?} is not a commit hash",
            s.fixed_at
        ));
    }
    if s.kind == SetKind::Evaluation {
        for w in s.worlds.iter().filter(|w| world_seeds(w).is_none()) {
            out.push(format!(
                "evaluation set {n:?}: world {w:?} is not drawn by the generator \
                 (gen:KINDS:SIZES:SEEDS with seeds no set has used): the repository's worlds are tuned on"
            ));
        }
    }
    match s.status {
        SetStatus::Fixed if s.results.is_some() || s.run_at.is_some() => out.push(format!(
            "set {n:?}: status fixed (not run) but it names results or run_at"
        )),
        SetStatus::Run if s.results.is_none() || s.run_at.is_none() => out.push(format!(
            "set {n:?}: status run needs results (its directory) and run_at (the commit run)"
        )),
        SetStatus::Burned if s.burned_by.is_empty() => out.push(format!(
            "set {n:?}: status burned needs burned_by, the commits changed because of its runs"
        )),
        _ => {}
    }
}

fn is_commit(s: &str) -> bool {
    (7..=40).contains(&s.len()) && s.chars().all(|c| c.is_ascii_hexdigit())
}

/// What the checkout says, as `vtm-experiment` asks git.
#[derive(Debug, Clone, PartialEq)]
pub struct Checkout {
    /// HEAD's short hash, `None` outside a git checkout.
    pub head: Option<String>,
    /// No tracked file differs from HEAD.
    pub clean: bool,
    /// HEAD is the set's `fixed_at` or a descendant of it.
    pub descends_from_fixed: bool,
    /// The commit the binary was built from (`-dirty` when it had changes).
    pub built: String,
    /// The results directory already holds a `results.json`.
    pub results_exist: bool,
}

/// May `set` run now? A tuning set always may; an evaluation set only when
/// it is `fixed`, from a clean checkout at or after its `fixed_at`, with a
/// binary built from that checkout, into a new results directory.
pub fn check_runnable(set: &RunSet, at: &Checkout) -> Result<(), ProtocolError> {
    if set.counts_as() == SetKind::Tuning {
        return Ok(());
    }
    let refuse = |why: String| {
        Err(ProtocolError::Refused {
            name: set.name.clone(),
            why,
        })
    };
    if set.status != SetStatus::Fixed {
        return refuse(format!(
            "its status is {} (run at {}): an evaluation set runs once and its figures are reported \
             as measured; fix a new evaluation set with unused world seeds (docs/evaluation.md)",
            set.status.name(),
            set.run_at.as_deref().unwrap_or("?")
        ));
    }
    let Some(head) = &at.head else {
        return refuse("not in a git checkout: run it from the repository".into());
    };
    if !at.clean {
        return refuse(format!(
            "the checkout at {head} has changes to tracked files (git status): commit or stash \
             them, rebuild, and run again"
        ));
    }
    if !at.descends_from_fixed {
        return refuse(format!(
            "HEAD {head} is neither {} (where the set was fixed) nor a descendant of it: check out \
             a commit that contains it",
            set.fixed_at
        ));
    }
    if at.built != *head {
        return refuse(format!(
            "the binary was built from {} but HEAD is {head}: rebuild it \
             (cargo build --release -p vtm-lab --bin vtm-experiment) and run again",
            at.built
        ));
    }
    if at.results_exist {
        return refuse(
            "its results directory already holds a results.json (a run started before?): an \
             evaluation set runs once; give a new --out, or mark the set run or burned by hand"
                .into(),
        );
    }
    Ok(())
}

/// The registry's `text` with set `name` recorded as run: `results` and
/// `run_at` written, status `fixed` made `run` (a burned set stays
/// burned); comments and layout kept.
pub fn mark_run(
    text: &str,
    file: &str,
    name: &str,
    results: &str,
    commit: &str,
) -> Result<String, ProtocolError> {
    let parse_err = |message: String| ProtocolError::Parse {
        file: file.into(),
        message,
    };
    let mut doc: toml_edit::DocumentMut = text
        .parse()
        .map_err(|e: toml_edit::TomlError| parse_err(e.to_string()))?;
    let sets = doc
        .get_mut("set")
        .and_then(|s| s.as_array_of_tables_mut())
        .ok_or_else(|| parse_err("no [[set]] tables".into()))?;
    let set = sets
        .iter_mut()
        .find(|t| t.get("name").and_then(|n| n.as_str()) == Some(name))
        .ok_or_else(|| ProtocolError::NoSuchSet {
            file: file.into(),
            name: name.into(),
            known: String::new(),
        })?;
    if set.get("status").and_then(|s| s.as_str()) == Some("fixed") {
        set["status"] = toml_edit::value("run");
    }
    set["results"] = toml_edit::value(results);
    set["run_at"] = toml_edit::value(commit);
    Ok(doc.to_string())
}

/// The lines to write into the registry by hand when it cannot be
/// rewritten (printed by `vtm-experiment`).
pub fn run_lines(set: &RunSet, results: &str, commit: &str) -> String {
    let status = match set.status {
        SetStatus::Fixed => SetStatus::Run,
        s => s,
    };
    format!(
        "status = \"{}\"\nresults = \"{results}\"\nrun_at = \"{commit}\"\n",
        status.name()
    )
}

#[cfg(test)]
mod tests;
