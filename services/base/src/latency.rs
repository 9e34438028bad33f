//! Frame-to-wheel latency: per-command samples, a bounded recorder, and the
//! per-hop summary (p50/p99/max) `vtm-base --latency-out` writes.
//!
//! A sample follows one frame: captured (camera) -> taken by vision ->
//! vision done, steering published -> steering received by vtm-base ->
//! the ARCOS bytes carrying it written to the port (when any did: see
//! [`crate::carry`]). Every stamp is on the launch clock, which every
//! process of a launch reads from `CLOCK_MONOTONIC`, so differences across
//! processes are valid.
//!
//! Percentiles are nearest-rank: the p-th of n sorted values is the one at
//! rank ceil(p/100 * n) (1-based).

use crate::carry::{Outcome, Resolved};
use serde::{Deserialize, Serialize};
use std::collections::VecDeque;

/// The format tag of a latency file.
pub const FORMAT: &str = "vtm-latency/1";

/// One frame's way to the wheel, launch-clock nanoseconds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Sample {
    pub frame_seq: u64,
    pub capture_ns: u64,
    pub vision_received_ns: u64,
    pub vision_done_ns: u64,
    pub base_received_ns: u64,
    /// When the ARCOS bytes carrying it were written; `None` when no bytes
    /// did (the command was unchanged, or a newer steering replaced it).
    pub written_ns: Option<u64>,
}

impl Sample {
    /// The sample of a resolved steering message (`written_ns` when its
    /// bytes were written); `None` for steering that answers no frame.
    pub fn of(r: &Resolved, written_ns: Option<u64>) -> Option<Sample> {
        let s = r.stamps;
        (s.frame_seq != 0).then_some(Sample {
            frame_seq: s.frame_seq,
            capture_ns: s.capture_ns,
            vision_received_ns: s.vision_received_ns,
            vision_done_ns: s.vision_done_ns,
            base_received_ns: s.base_received_ns,
            written_ns: written_ns.filter(|_| r.outcome == Outcome::Written),
        })
    }
}

/// A hop: its name and its duration in a sample (if the sample has it).
pub struct Hop {
    pub name: &'static str,
    pub of: fn(&Sample) -> Option<u64>,
}

fn span(from: u64, to: u64) -> Option<u64> {
    Some(to.saturating_sub(from))
}

/// The hops, then the two totals the issue bounds.
pub const HOPS: [Hop; 6] = [
    Hop {
        name: "capture -> vision received",
        of: |s| span(s.capture_ns, s.vision_received_ns),
    },
    Hop {
        name: "vision received -> vision done (published)",
        of: |s| span(s.vision_received_ns, s.vision_done_ns),
    },
    Hop {
        name: "published -> base received",
        of: |s| span(s.vision_done_ns, s.base_received_ns),
    },
    Hop {
        name: "base received -> ARCOS written",
        of: |s| s.written_ns.map(|w| w.saturating_sub(s.base_received_ns)),
    },
    Hop {
        name: "total: capture -> steering published",
        of: |s| span(s.capture_ns, s.vision_done_ns),
    },
    Hop {
        name: "total: capture -> ARCOS written",
        of: |s| s.written_ns.map(|w| w.saturating_sub(s.capture_ns)),
    },
];

/// The nearest-rank `p`-th percentile (0 < p <= 100) of sorted `v`.
pub fn percentile(sorted: &[u64], p: f64) -> Option<u64> {
    let n = sorted.len();
    if n == 0 {
        return None;
    }
    let rank = ((p / 100.0) * n as f64).ceil() as usize;
    Some(sorted[rank.clamp(1, n) - 1])
}

/// One hop's figures, microseconds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct HopSummary {
    pub hop: String,
    pub count: usize,
    pub p50_us: f64,
    pub p99_us: f64,
    pub max_us: f64,
}

/// The summary of a set of samples.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    pub format: String,
    /// Frames sampled (steering answering a frame that reached vtm-base).
    pub frames: usize,
    /// Of them, those whose ARCOS bytes were written.
    pub written: usize,
    /// Samples dropped by the bounded recorder (oldest first).
    pub dropped: u64,
    pub hops: Vec<HopSummary>,
    /// The samples themselves, so that runs can be merged.
    pub samples: Vec<Sample>,
}

const US: f64 = 1e3;

/// The summary of `samples` (`dropped` carried along).
pub fn summarize(samples: Vec<Sample>, dropped: u64) -> Summary {
    let hops = HOPS
        .iter()
        .map(|h| {
            let mut v: Vec<u64> = samples.iter().filter_map(h.of).collect();
            v.sort_unstable();
            let us = |p| percentile(&v, p).map_or(0.0, |x| x as f64 / US);
            HopSummary {
                hop: h.name.to_string(),
                count: v.len(),
                p50_us: us(50.0),
                p99_us: us(99.0),
                max_us: us(100.0),
            }
        })
        .collect();
    Summary {
        format: FORMAT.to_string(),
        frames: samples.len(),
        written: samples.iter().filter(|s| s.written_ns.is_some()).count(),
        dropped,
        hops,
        samples,
    }
}

/// The latest `capacity` samples, in arrival order.
#[derive(Debug)]
pub struct Recorder {
    capacity: usize,
    samples: VecDeque<Sample>,
    dropped: u64,
}

impl Recorder {
    pub fn new(capacity: usize) -> Self {
        Recorder {
            capacity: capacity.max(1),
            samples: VecDeque::new(),
            dropped: 0,
        }
    }

    pub fn push(&mut self, s: Sample) {
        if self.samples.len() == self.capacity {
            self.samples.pop_front();
            self.dropped += 1;
        }
        self.samples.push_back(s);
    }

    pub fn len(&self) -> usize {
        self.samples.len()
    }

    pub fn is_empty(&self) -> bool {
        self.samples.is_empty()
    }

    pub fn summary(&self) -> Summary {
        summarize(self.samples.iter().copied().collect(), self.dropped)
    }
}

/// The per-hop table of `s`, Markdown.
pub fn table(s: &Summary) -> String {
    let mut out = String::from("| hop | samples | p50 (ms) | p99 (ms) | max (ms) |\n");
    out.push_str("|---|---:|---:|---:|---:|\n");
    for h in &s.hops {
        out.push_str(&format!(
            "| {} | {} | {:.3} | {:.3} | {:.3} |\n",
            h.hop,
            h.count,
            h.p50_us / US,
            h.p99_us / US,
            h.max_us / US
        ));
    }
    out
}

#[cfg(test)]
mod tests;
