//! `--merge DIR...`: joins earlier results directories into `--out`.

use std::path::Path;

use anyhow::{bail, Context, Result};
use vtm_lab::experiment::{Provenance, Results, RunResult, SetRecord, RESULTS_FORMAT};

use crate::{command_line, Args};

/// The runs of every directory, later ones replacing earlier
/// ones, with their maps and traces copied into `--out`.
pub(crate) fn merge(args: &Args, out_dir: &Path) -> Result<Results> {
    if !args.worlds.is_empty() {
        bail!("--merge joins results directories and runs nothing: give no worlds");
    }
    let out = std::fs::canonicalize(out_dir).ok();
    let mut runs: Vec<RunResult> = Vec::new();
    let mut commits: Vec<String> = Vec::new();
    let mut started: Option<String> = None;
    // The set, when every directory ran the same one.
    let mut sets: Vec<Option<SetRecord>> = Vec::new();
    let (mut jobs, mut wall_time_s) = (0, 0.0);
    for dir in &args.merge {
        if out.is_some() && std::fs::canonicalize(dir).ok() == out {
            bail!(
                "--merge {}: it is the --out directory; merge into another one",
                dir.display()
            );
        }
        let file = dir.join("results.json");
        let text = std::fs::read_to_string(&file).with_context(|| {
            format!(
                "reading {} (--merge takes results directories)",
                file.display()
            )
        })?;
        let res: Results =
            serde_json::from_str(&text).with_context(|| format!("parsing {}", file.display()))?;
        if res.format != RESULTS_FORMAT {
            bail!(
                "{}: format {:?}, this vtm-experiment reads {RESULTS_FORMAT:?}",
                file.display(),
                res.format
            );
        }
        sets.push(res.set.clone());
        let p = &res.provenance;
        if !commits.contains(&p.commit) {
            commits.push(p.commit.clone());
        }
        if started.as_ref().is_none_or(|s| p.started < *s) {
            started = Some(p.started.clone());
        }
        jobs = jobs.max(p.jobs);
        wall_time_s += p.wall_time_s;
        for r in res.runs {
            let trace = r.map_file.replacen("maps/", "traces/", 1);
            let inputs = vtm_lab::stepped::inputs_file(Path::new(&trace));
            let inputs = inputs.to_string_lossy();
            for rel in [r.map_file.as_str(), trace.as_str(), &inputs] {
                let (from, to) = (dir.join(rel), out_dir.join(rel));
                if rel == r.map_file || from.exists() {
                    if let Some(parent) = to.parent() {
                        std::fs::create_dir_all(parent)
                            .with_context(|| format!("creating {}", parent.display()))?;
                    }
                    std::fs::copy(&from, &to).with_context(|| {
                        format!("copying {} to {}", from.display(), to.display())
                    })?;
                }
            }
            runs.retain(|o| {
                (&o.world, &o.strategy, o.seed, o.errors, &o.appearance)
                    != (&r.world, &r.strategy, r.seed, r.errors, &r.appearance)
            });
            runs.push(r);
        }
    }
    Ok(Results {
        format: RESULTS_FORMAT.into(),
        provenance: Provenance {
            commit: commits.join("+"),
            started: started.unwrap_or_else(|| "unknown".into()),
            command: command_line(),
            jobs,
            wall_time_s,
        },
        set: sets
            .first()
            .cloned()
            .flatten()
            .filter(|s| sets.iter().all(|o| o.as_ref() == Some(s))),
        runs,
        calibration: None,
    })
}
