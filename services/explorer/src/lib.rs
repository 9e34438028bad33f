//! `vtm-explorer`: topological exploration of a garden path network with one
//! marked crossing (the base).
//!
//! Main type: [`Explorer`]. It is fed one [`CrossingObs`] per crossing arrival
//! (from the `vision/crossing` topic, `vtm.CrossingDescription.v1`) and
//! answers with a [`Decision`] (published on `explorer/decision`,
//! `vtm.ExitDecision.v1`); [`Explorer::on_exit_unavailable`] handles vision
//! reporting that an exit it was sent to is not there. The library is pure
//! but for the shell module [`store`] (the only one that touches files):
//! time comes in the observations, randomness is a seeded `ChaCha8Rng` that
//! is part of the serialisable state. The binary wires the topics to a
//! [`service::Service`], persists its state ([`store::save`], atomically
//! through `vtm_runtime::files::write_atomic`) after every update and writes
//! the outputs ([`store::write_outputs`]: [`Explorer::map`] as `vtm-map/1`,
//! [`to_dot`], [`to_svg`], the [`Progress`] line). The explorer never sees
//! ground truth; whether a simulated run's map is correct is decided after
//! the run by `vtm-score` (crate `vtm-world`).
//!
//! Strategies ([`StrategyKind`], module [`strategy`]), each a type behind
//! the [`strategy::Strategy`] trait over the shared graph model
//! ([`model::Graph`]), with its own configuration ([`ExplorerConfig`]):
//! - `paper` ([`strategy::Paper`]): Košnar, Krajník, Přeučil, "Visual
//!   Topological Mapping", section 2, as published (its documentation says
//!   where the explorer still differs from the paper).
//! - `default` ([`strategy::Metric`]): the same greedy search over a
//!   metric-topological map: arrivals placed by odometry and compass within
//!   a drift gate, exits matched one to one, legs linked checked against
//!   the map geometry, the positions refit to every leg after each arrival
//!   (a pose graph), spurious and missed crossings tolerated; the map says
//!   which vertices it doubts and how confident it is that no exit went
//!   unseen.
//!
//! The walk both share (the robot's place, the owed decision, exits
//! reported unavailable, the bounds on repeated reports, the terminal
//! condition) is [`Explorer`]'s. The service's pure parts are in
//! [`service`] (deduplication of reports, the persisted [`service::ServiceState`],
//! the resend and completion policy); its file I/O is the shell module [`store`].
//!
//! Every retry loop of the walk has a bound and a counter: an arrival
//! repeated at one place ([`explorer::MAX_REPEATS`]), the only way out
//! reported unavailable ([`explorer::MAX_ONLY_WAY_RETRIES`]), decisions in a
//! row that route for an unexplored exit without reaching one
//! ([`explorer::ROUTE_LEGS_PER_VERTEX`]); past it the run ends with
//! [`Explorer::failure`] set, never in an endless loop.
//!
//! How well each strategy explores (the graph simulator and real vision)
//! is measured in `docs/experiments/` (what changed the figures, with the
//! commits: `docs/history.md`).
//!
//! Bounds for comparison (m paths, n crossings): every path must be traversed
//! at least once (m); depth-first search with recognisable crossings traverses
//! each path at most twice (2m); with indistinguishable crossings and one
//! movable marker, Dudek, Jenkin, Milios and Wilkes ("Robotic exploration as
//! graph construction", IEEE T-RA 1991) need O(m n^2) (O(n^3)) moves; with a
//! fixed base as here, the paper's method has no polynomial bound and needs
//! 3-5 m in its Table 1. `tests/lab/examples/compare.rs` measures both
//! strategies with the `vtm_lab::graphsim` simulator.

pub mod explorer;
pub mod model;
pub mod output;
pub mod service;
pub mod store;
pub mod strategy;

pub use explorer::{Explorer, STATE_FORMAT};
pub use model::VertexId;
pub use output::{to_dot, to_svg};
pub use strategy::{ExitOrder, ExplorerConfig, MetricConfig, PaperConfig, StrategyKind};

use serde::{Deserialize, Serialize};
use std::fmt;

/// One crossing arrival, as vision reports it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CrossingObs {
    pub seq: u64,
    /// Exits seen, NOT including the way the robot came in (azimuths, degrees).
    pub exits_deg: Vec<f64>,
    /// Azimuth, seen from this crossing, of the path the robot arrived by.
    /// `None` when unknown (the exit is then not recorded).
    pub entry_deg: Option<f64>,
    pub base_seen: bool,
    /// `[east, north]` from odometry and compass.
    pub odom_m: [f64; 2],
    pub time_ns: u64,
    /// Vision made the report while it could not see well (segmentation
    /// quality low, `crossing_flags::UNCERTAIN`): the vertex it places or
    /// observes is doubted. Absent in older traces: false.
    #[serde(default)]
    pub uncertain: bool,
}

/// The answer for one crossing (one type with vision's).
pub use vtm_geom::Decision;

/// Progress summary; `Display` is the one-line progress report.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Progress {
    pub vertices: usize,
    pub unexplored_exits: usize,
    /// Crossing arrivals reported so far (crossings traversed).
    pub traversals: u64,
    pub elapsed_ns: u64,
    pub complete: bool,
    pub closures: u64,
    pub base_merges: u64,
}

impl fmt::Display for Progress {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "vertices {} | unexplored exits {} | crossings traversed {} | elapsed {:.1} s | closures {} | base merges {}{}",
            self.vertices,
            self.unexplored_exits,
            self.traversals,
            self.elapsed_ns as f64 * 1e-9,
            self.closures,
            self.base_merges,
            if self.complete { " | complete" } else { "" }
        )
    }
}

/// What kind of failure an [`ExplorerError`] is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ExplorerErrorKind {
    /// Reading or writing a file failed.
    Io,
    /// A saved state is unreadable or inconsistent.
    State,
    /// A configuration value is wrong.
    Config,
}

/// An explorer failure: what failed, where, and what to do.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("explorer {kind:?} error: {message}")]
pub struct ExplorerError {
    pub kind: ExplorerErrorKind,
    pub message: String,
}

impl ExplorerError {
    pub fn new(kind: ExplorerErrorKind, message: impl Into<String>) -> Self {
        ExplorerError {
            kind,
            message: message.into(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn progress_is_one_line() {
        let p = Progress {
            vertices: 3,
            unexplored_exits: 2,
            traversals: 7,
            elapsed_ns: 12_500_000_000,
            complete: false,
            closures: 1,
            base_merges: 0,
        };
        let s = p.to_string();
        assert!(!s.contains('\n'));
        assert!(
            s.contains("vertices 3")
                && s.contains("unexplored exits 2")
                && s.contains("crossings traversed 7")
        );
        assert!(s.contains("12.5 s"), "{s}");
    }
}
