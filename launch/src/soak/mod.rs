//! The soak run (`launch/vtm soak`), its pure part: what a sample holds ([`procfs`] parses
//! the `/proc` files), the drift of each series ([`drift`]), the plot ([`svg`]) and the
//! report. The binary `vtm-soak` samples the processes and writes the report; `launch/vtm
//! soak` runs the explorations.
//!
//! A sample is taken every simulated minute (every `60 / time scale` seconds of real time):
//! per service process of the soak's namespace its RSS, threads and open descriptors, and
//! the shared-memory files, both those the services map and every iceoryx2 entry of
//! `/dev/shm`. Drift is computed over the samples after the first exploration ended (the
//! services' first start, their caches and pools filling, is not drift).

pub mod drift;
pub mod procfs;
pub mod svg;

use std::collections::BTreeMap;
use std::fmt::Write;

use serde::{Deserialize, Serialize};

pub use drift::{drift, Drift};
pub use procfs::ProcSample;

/// A soak sample or report input that cannot be read.
#[derive(Debug, thiserror::Error)]
pub enum SoakError {
    #[error("{what}: {why}")]
    Proc { what: String, why: String },
    #[error("{file}:{line}: {why}")]
    Input {
        file: String,
        line: usize,
        why: String,
    },
}

/// One sample of the soak (a line of `samples.jsonl`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Sample {
    /// Simulated hours since the soak began (real time times the time scale).
    pub sim_h: f64,
    /// The exploration running (1 for the first).
    pub exploration: u32,
    /// Per service name (one process each; a service restarting has none for a moment).
    pub services: BTreeMap<String, ProcSample>,
    /// Distinct `/dev/shm` files the services map.
    pub shm_mapped: usize,
    /// iceoryx2 entries in `/dev/shm` (`iox2_*`), of every user of the machine's iceoryx2.
    pub shm_entries: usize,
}

/// How one exploration ended (a line of `verdicts.tsv`: number, exit status, verdict).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Exploration {
    pub number: u32,
    pub exit_status: i32,
    /// The scorer's verdict line, or why there is none.
    pub verdict: String,
}

/// Parses `verdicts.tsv` (`NUMBER<TAB>STATUS<TAB>VERDICT` per line).
pub fn parse_verdicts(text: &str, file: &str) -> Result<Vec<Exploration>, SoakError> {
    let bad = |line: usize, why: &str| SoakError::Input {
        file: file.to_string(),
        line,
        why: why.to_string(),
    };
    let mut out = Vec::new();
    for (i, l) in text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty())
    {
        let mut cols = l.splitn(3, '\t');
        let number = cols.next().and_then(|c| c.trim().parse().ok());
        let status = cols.next().and_then(|c| c.trim().parse().ok());
        let (Some(number), Some(exit_status)) = (number, status) else {
            return Err(bad(i + 1, "not NUMBER<TAB>STATUS<TAB>VERDICT"));
        };
        let verdict = cols.next().unwrap_or("").trim().to_string();
        out.push(Exploration {
            number,
            exit_status,
            verdict,
        });
    }
    Ok(out)
}

/// Parses `samples.jsonl`, one [`Sample`] a line; a torn last line (the sampler stopped
/// mid-write) is left out, any other bad line is an error naming it.
pub fn parse_samples(text: &str, file: &str) -> Result<Vec<Sample>, SoakError> {
    let lines: Vec<&str> = text.lines().collect();
    let mut out = Vec::with_capacity(lines.len());
    for (i, l) in lines.iter().enumerate() {
        match serde_json::from_str(l) {
            Ok(s) => out.push(s),
            Err(_) if i + 1 == lines.len() => {}
            Err(e) => {
                return Err(SoakError::Input {
                    file: file.to_string(),
                    line: i + 1,
                    why: format!("not a soak sample: {e}"),
                })
            }
        }
    }
    Ok(out)
}

/// A measured quantity of a service.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Metric {
    RssMib,
    Fds,
    Threads,
}

impl Metric {
    pub const ALL: [Metric; 3] = [Metric::RssMib, Metric::Fds, Metric::Threads];

    pub fn name(self) -> &'static str {
        match self {
            Metric::RssMib => "RSS (MiB)",
            Metric::Fds => "open fds",
            Metric::Threads => "threads",
        }
    }

    fn of(self, p: &ProcSample) -> f64 {
        match self {
            Metric::RssMib => p.rss_kb as f64 / 1024.0,
            Metric::Fds => p.fds as f64,
            Metric::Threads => p.threads as f64,
        }
    }
}

/// The `(sim_h, value)` series of `metric` for `service`, from exploration `from` on.
pub fn series(samples: &[Sample], service: &str, metric: Metric, from: u32) -> Vec<(f64, f64)> {
    samples
        .iter()
        .filter(|s| s.exploration >= from)
        .filter_map(|s| Some((s.sim_h, metric.of(s.services.get(service)?))))
        .collect()
}

/// The shared-memory series (`mapped` or every entry) from exploration `from` on.
pub fn shm_series(samples: &[Sample], mapped: bool, from: u32) -> Vec<(f64, f64)> {
    samples
        .iter()
        .filter(|s| s.exploration >= from)
        .map(|s| {
            let n = if mapped { s.shm_mapped } else { s.shm_entries };
            (s.sim_h, n as f64)
        })
        .collect()
}

/// Every service name that appears in the samples, sorted.
pub fn service_names(samples: &[Sample]) -> Vec<String> {
    let mut names: Vec<String> = samples
        .iter()
        .flat_map(|s| s.services.keys().cloned())
        .collect();
    names.sort();
    names.dedup();
    names
}

/// The drift from this exploration on: the first one's samples are the warm-up (from 1 when
/// there was only one exploration).
pub fn steady_from(samples: &[Sample]) -> u32 {
    if samples.iter().any(|s| s.exploration >= 2) {
        2
    } else {
        1
    }
}

/// The plot of the report: one panel per metric (a line per service), one for shared memory.
pub fn plot(samples: &[Sample]) -> String {
    let names = service_names(samples);
    let mut panels: Vec<svg::Panel> = Metric::ALL
        .iter()
        .map(|&m| svg::Panel {
            title: m.name().to_string(),
            unit: "per service".into(),
            series: names
                .iter()
                .map(|n| svg::Series {
                    name: n.clone(),
                    points: series(samples, n, m, 1),
                })
                .collect(),
        })
        .collect();
    panels.push(svg::Panel {
        title: "shared-memory files".into(),
        unit: "count".into(),
        series: vec![
            svg::Series {
                name: "mapped by the services".into(),
                points: shm_series(samples, true, 1),
            },
            svg::Series {
                name: "/dev/shm iox2_* entries".into(),
                points: shm_series(samples, false, 1),
            },
        ],
    });
    svg::plot("vtm soak", "simulated h", &panels)
}

/// Tolerances the report judges against.
pub const FLAT_PCT: f64 = 5.0;

/// The Markdown report: the drift table (after the first exploration), the shared memory,
/// and each exploration's verdict. `head` is the text placed first (command, commit, setup).
pub fn report(
    head: &str,
    samples: &[Sample],
    explorations: &[Exploration],
    svg_name: &str,
) -> String {
    let from = steady_from(samples);
    let mut out = String::from("# Soak run\n\n");
    out.push_str(head.trim_end());
    let hours = samples.last().map_or(0.0, |s| s.sim_h);
    let _ = write!(
        out,
        "\n\n{} samples over {hours:.2} simulated hours, {} explorations. Drift is over the \
         samples from exploration {from} on: the Theil-Sen slope, and its change \
         over those samples; \"flat\" means that change is at most {FLAT_PCT}% of the mean. \
         \"Max from mean\" is the farthest single sample, a transient where a sample caught a \
         service restarting after a fault.\n\n![soak]({svg_name})\n\n\
         | service | metric | first | last | mean | drift per hour | change over the soak | \
         max from mean | flat |\n\
         |---|---|---:|---:|---:|---:|---:|---:|---|\n",
        samples.len(),
        explorations.len()
    );
    for name in service_names(samples) {
        for m in Metric::ALL {
            if let Some(d) = drift(&series(samples, &name, m, from)) {
                row(&mut out, &name, m.name(), &d);
            }
        }
    }
    for (mapped, what) in [
        (true, "mapped by the services"),
        (false, "/dev/shm iox2_* entries"),
    ] {
        if let Some(d) = drift(&shm_series(samples, mapped, from)) {
            row(&mut out, "shared memory", what, &d);
        }
    }
    out.push_str("\n## Explorations\n\n| # | exit status | verdict |\n|---:|---:|---|\n");
    for e in explorations {
        let _ = writeln!(
            out,
            "| {} | {} | {} |",
            e.number,
            e.exit_status,
            e.verdict.replace('|', "/")
        );
    }
    let correct = explorations
        .iter()
        .filter(|e| e.verdict.starts_with("map correct"))
        .count();
    let _ = writeln!(
        out,
        "\n{correct} of {} explorations ended with a map the scorer calls correct.",
        explorations.len()
    );
    out
}

fn row(out: &mut String, who: &str, what: &str, d: &Drift) {
    let _ = writeln!(
        out,
        "| {who} | {what} | {:.1} | {:.1} | {:.1} | {:+.2} ({:+.2}%) | {:.1}% | {:.1}% | {} |",
        d.first,
        d.last,
        d.mean,
        d.per_hour,
        d.pct_per_hour,
        d.trend_pct,
        d.max_dev_pct,
        if d.flat_within(FLAT_PCT) { "yes" } else { "no" }
    );
}

#[cfg(test)]
mod tests;
