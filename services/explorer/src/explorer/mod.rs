//! The explorer: the walk every strategy shares over the [`Graph`] — where
//! the robot is, the decision it owes, the exits vision reported
//! unavailable, the bounds on repeated reports, the terminal condition —
//! driving one [`Strategy`].

use crate::model::{Graph, VertexId};
use crate::strategy::{dist, AnyStrategy, ExplorerConfig, Leg, Report, Strategy};
use crate::{CrossingObs, Decision, ExplorerError, ExplorerErrorKind, Progress};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use vtm_geom::geometry::{azimuth_diff_deg, wrap_deg};
use vtm_geom::map::TopoMap;

#[cfg(test)]
mod dead_end_tests;
#[cfg(test)]
mod uncertain_tests;
mod walk;

/// Version tag of [`Explorer::to_state_json`] (2: the strategy and its
/// configuration apart from the walk).
pub const STATE_FORMAT: &str = "vtm-explorer-state/2";

/// Consecutive reports at one place with nothing new before the run is given up.
pub const MAX_REPEATS: u32 = 6;
/// The only way out of a crossing reported unavailable is tried again at most this often.
pub const MAX_ONLY_WAY_RETRIES: usize = 2;
/// Decisions in a row that head for an unexplored exit elsewhere (a route,
/// or a random drive when none is reachable) without ever arriving at one:
/// after `ROUTE_LEGS_PER_VERTEX` per known vertex plus `ROUTE_LEGS_MIN` the
/// map no longer matches the paths driven and the run ends with a failure
/// (before: runs that routed for ever, 2000 reports in the graph simulator).
pub const ROUTE_LEGS_PER_VERTEX: u32 = 4;
pub const ROUTE_LEGS_MIN: u32 = 20;
/// Reports in a row that add no explored exit to the map (the most it
/// ever had) before the run is given up: `STALE_MIN` plus
/// `STALE_PER_VERTEX` per known vertex. Vision errors can keep an
/// exploration busy for ever (spurious crossings opening exits that lead
/// nowhere, a crossing mapped twice routed between): before this bound,
/// runs in generated worlds with every shape of error reached the graph
/// simulator's limit of reports.
pub const STALE_MIN: u32 = 40;
pub const STALE_PER_VERTEX: u32 = 4;
/// Reports in all before the run is given up: `BUDGET_MIN` plus
/// `BUDGET_PER_VERTEX` per known vertex (several times what an
/// exploration without errors takes; errors that keep adding vertices
/// that do not exist grow the map, and the budget with it, more slowly
/// than the reports they take).
pub const BUDGET_MIN: u64 = 60;
pub const BUDGET_PER_VERTEX: u64 = 8;
/// A report this close (dead-reckoned, m) to the crossing just left, with
/// its exits, is that crossing reported twice.
pub const REPEAT_MAX_M: f64 = 3.0;
/// Arrivals closer than this to the previous one (dead-reckoned, m) are "the same place".
pub const SAME_PLACE_M: f64 = 0.5;

/// The explorer: its strategy and the walk (the map, the robot's place in
/// it, the seeded RNG and the decision it owes). Serialisable as a whole
/// (see [`Explorer::to_state_json`]).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Explorer {
    format: String,
    strategy: AnyStrategy,
    walk: Walk,
}

/// What every strategy shares: the map and the robot's place in it.
#[derive(Debug, Clone, Serialize, Deserialize)]
struct Walk {
    g: Graph,
    rng: ChaCha8Rng,
    /// Current vertex (after the last arrival).
    at: Option<VertexId>,
    /// Odometry at the current vertex.
    at_odom: [f64; 2],
    leg: Option<Leg>,
    last: Option<(u64, Decision)>,
    traversals: u64,
    first_time_ns: Option<u64>,
    last_time_ns: u64,
    last_base_ns: Option<u64>,
    complete: bool,
    /// Loop closures taken and base merges.
    closures: u64,
    base_merges: u64,
    /// Exits vision reported unavailable at the current crossing since it
    /// arrived there (none of them is answered again, but the only way out).
    unavailable: Vec<f64>,
    /// Consecutive reports at the same place: unavailable exits at the
    /// current crossing, or arrivals within [`SAME_PLACE_M`] of the last.
    repeats: u32,
    /// Why the exploration was given up (see [`Explorer::failure`]).
    failed: Option<String>,
    /// Decisions in a row that head elsewhere for an unexplored exit (see
    /// [`ROUTE_LEGS_PER_VERTEX`]).
    #[serde(default)]
    routing: u32,
    /// The way in of the report that placed the robot at `at` (refutations
    /// made there record it, see [`Graph::refute`]).
    #[serde(default)]
    at_entry: Option<f64>,
    /// The robot is at a dead end short of `at` (see [`crate::strategy::Placed::short_of_m`]):
    /// the way back is its only way out.
    #[serde(default)]
    short_of: bool,
    /// The most explored exits the map ever had, and the reports since it
    /// last grew (see [`STALE_MIN`]).
    #[serde(default)]
    explored_max: u32,
    #[serde(default)]
    stale: u32,
    /// The vertex the robot was at when the run was given up (its doubt
    /// in the map says why).
    #[serde(default)]
    failed_at: Option<VertexId>,
}

impl Explorer {
    pub fn new(cfg: ExplorerConfig, seed: u64) -> Self {
        Explorer {
            format: STATE_FORMAT.to_string(),
            strategy: AnyStrategy::new(cfg),
            walk: Walk {
                g: Graph::default(),
                rng: ChaCha8Rng::seed_from_u64(seed),
                at: None,
                at_odom: [0.0; 2],
                leg: None,
                last: None,
                traversals: 0,
                first_time_ns: None,
                last_time_ns: 0,
                last_base_ns: None,
                complete: false,
                closures: 0,
                base_merges: 0,
                unavailable: Vec::new(),
                repeats: 0,
                failed: None,
                routing: 0,
                at_entry: None,
                short_of: false,
                explored_max: 0,
                stale: 0,
                failed_at: None,
            },
        }
    }

    /// Set when the exploration was given up: the same crossing reported
    /// again and again with nothing new (a livelock between vision and the
    /// explorer). The decision then is `Complete`; the map is what it was.
    pub fn failure(&self) -> Option<&str> {
        self.walk.failed.as_deref()
    }

    /// The strategy and its tunables.
    pub fn config(&self) -> ExplorerConfig {
        self.strategy.get().config()
    }

    /// The current map in `vtm-map/1` form. Not `complete` when the
    /// exploration was given up ([`Explorer::failure`]): exits may be left
    /// unexplored; nor when it ended without ever seeing the base: every
    /// world has one, so vision missed it, and the map cannot say which
    /// vertex is the base.
    pub fn map(&self) -> TopoMap {
        let errors = self.strategy.errors();
        let g = &self.walk.g;
        let complete = self.walk.complete && self.walk.failed.is_none() && g.base.is_some();
        let mut doubts = errors.map_or_else(Vec::new, |e| e.doubts(g));
        if let (Some(why), Some(v)) = (&self.walk.failed, self.walk.failed_at) {
            doubts.push((v, format!("exploration given up here: {why}")));
        }
        let mut map = g.to_map(complete, &doubts);
        map.confidence = errors.map(|e| e.confidence(g));
        map
    }

    /// The vertex the robot is at (the explorer's internal id, as in its
    /// state; for diagnosis), if any.
    pub fn at_vertex(&self) -> Option<VertexId> {
        self.walk.at.map(|a| self.walk.g.find(a))
    }

    /// The decision owed for the last crossing, if any.
    pub fn last_decision(&self) -> Option<Decision> {
        self.walk.last.map(|(_, d)| d)
    }

    pub fn progress(&self) -> Progress {
        let w = &self.walk;
        Progress {
            vertices: w.g.alive().count(),
            unexplored_exits: w.g.total_unexplored(),
            traversals: w.traversals,
            elapsed_ns: w
                .last_time_ns
                .saturating_sub(w.first_time_ns.unwrap_or(w.last_time_ns)),
            complete: w.complete,
            closures: w.closures,
            base_merges: w.base_merges,
        }
    }

    /// The whole state as JSON (strategy, map, position, RNG state, owed decision).
    pub fn to_state_json(&self) -> Result<String, ExplorerError> {
        serde_json::to_string(self).map_err(|e| {
            ExplorerError::new(
                ExplorerErrorKind::State,
                format!("cannot serialise the explorer state: {e}"),
            )
        })
    }

    /// Restores a state written by [`Explorer::to_state_json`].
    pub fn from_state_json(text: &str) -> Result<Self, ExplorerError> {
        let e: Explorer = serde_json::from_str(text).map_err(|e| {
            ExplorerError::new(
                ExplorerErrorKind::State,
                format!(
                    "explorer state does not parse at line {} column {}: {e}; delete the state file to start afresh",
                    e.line(),
                    e.column()
                ),
            )
        })?;
        if e.format != STATE_FORMAT {
            return Err(ExplorerError::new(
                ExplorerErrorKind::State,
                format!(
                    "explorer state has format {:?}, expected {STATE_FORMAT:?}",
                    e.format
                ),
            ));
        }
        let (w, g) = (&e.walk, &e.walk.g);
        let bad = !g.ids_consistent()
            || w.at.is_some_and(|a| !g.contains(a))
            || w.failed_at.is_some_and(|a| !g.contains(a))
            || w.leg.is_some_and(|l| !g.contains(l.from));
        if bad {
            return Err(ExplorerError::new(
                ExplorerErrorKind::State,
                "explorer state refers to vertices that do not exist; delete the state file to start afresh",
            ));
        }
        Ok(e)
    }

    /// A crossing was reached. Repeated `seq` values return the decision
    /// already made (the shell re-sends until acknowledged).
    pub fn on_crossing(&mut self, obs: &CrossingObs) -> Decision {
        self.walk.on_crossing(&mut self.strategy, obs)
    }

    /// Vision could not find the exit it was sent to at crossing `seq`: the
    /// exit is removed and a new decision made for the same crossing.
    pub fn on_exit_unavailable(&mut self, seq: u64, azimuth_deg: f64) -> Decision {
        self.walk
            .on_exit_unavailable(&mut self.strategy, seq, azimuth_deg)
    }
}
