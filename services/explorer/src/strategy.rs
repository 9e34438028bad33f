//! The exploration strategies: the [`Strategy`] trait over the shared graph
//! model ([`Graph`]), its two implementations ([`Paper`], the published
//! method, and [`Metric`], the `default` strategy), each with its own
//! configuration, and [`ExplorerConfig`], which picks one.
//!
//! The [`Explorer`](crate::Explorer) owns the walk every strategy shares
//! (where the robot is, the decision it owes, exits reported unavailable,
//! the bounds on repeated reports, the terminal condition) and asks its
//! strategy where an arrival is in the map and which exit to take.

pub mod metric;
pub mod paper;

pub use metric::{ExitOrder, Metric, MetricConfig};
pub use paper::{Paper, PaperConfig};

use crate::model::{Graph, SlotId, VertexId};
use crate::{ExplorerError, ExplorerErrorKind};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// Which exploration strategy to run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum StrategyKind {
    /// Košnar, Krajník, Přeučil: exactly as published ([`Paper`]).
    Paper,
    /// Odometry-checked placement plus the paper's greedy search ([`Metric`]).
    Default,
}

impl std::str::FromStr for StrategyKind {
    type Err = ExplorerError;
    fn from_str(s: &str) -> Result<Self, ExplorerError> {
        match s {
            "paper" => Ok(StrategyKind::Paper),
            "default" => Ok(StrategyKind::Default),
            _ => Err(ExplorerError::new(
                ExplorerErrorKind::Config,
                format!("unknown strategy {s:?}: use \"paper\" or \"default\""),
            )),
        }
    }
}

/// The strategy to run and its tunables.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum ExplorerConfig {
    Paper(PaperConfig),
    Default(MetricConfig),
}

impl ExplorerConfig {
    /// The strategy `kind` with its default tunables.
    pub fn new(kind: StrategyKind) -> Self {
        match kind {
            StrategyKind::Paper => ExplorerConfig::Paper(PaperConfig::default()),
            StrategyKind::Default => ExplorerConfig::Default(MetricConfig::default()),
        }
    }

    pub fn strategy(&self) -> StrategyKind {
        match self {
            ExplorerConfig::Paper(_) => StrategyKind::Paper,
            ExplorerConfig::Default(_) => StrategyKind::Default,
        }
    }
}

/// Where the robot is going: the exit it left by.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Leg {
    pub from: VertexId,
    pub azimuth_deg: f64,
    /// Odometry when leaving `from`.
    pub odom_m: [f64; 2],
    /// Metres accumulated over pass-through reports on this leg.
    pub length_m: f64,
    /// Time of the report the leg left `from` after (0: unknown, as in a
    /// state saved before it was recorded).
    #[serde(default)]
    pub time_ns: u64,
}

/// A crossing report as the strategies see it: azimuths finite and wrapped,
/// odometry finite.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Report<'a> {
    pub seq: u64,
    /// Exits seen, not including the way in.
    pub exits: &'a [f64],
    /// The way in, seen from the crossing.
    pub entry: Option<f64>,
    pub odom_m: [f64; 2],
    pub base_seen: bool,
    pub time_ns: u64,
    /// Made while vision could not see well ([`crate::CrossingObs::uncertain`]).
    pub uncertain: bool,
}

/// A report driven through as a possible spurious crossing, kept until the
/// next report (see [`ErrorModel::pass_through`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PassThrough {
    pub seq: u64,
    pub entry_deg: f64,
    pub odom_m: [f64; 2],
    pub time_ns: u64,
}

/// Where [`Strategy::arrive`] put an arrival.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Placed {
    /// The vertex the robot is at.
    pub vertex: VertexId,
    /// Whether the arrival merged vertices into the base (the paper's merging phase).
    pub base_merge: bool,
    /// A dead end reported short of the known crossing `vertex` (vision
    /// lost the path before it): the robot is this far from it
    /// (`[east, north]` metres), not at it, and its only way on is back
    /// the way it came.
    pub short_of_m: Option<[f64; 2]>,
}

/// One exploration strategy over the shared [`Graph`]: what every
/// strategy does for real. The explorer places the first crossing itself
/// (a new vertex with the exits seen) and asks the strategy for everything
/// else; a strategy with a model of vision's errors adds [`ErrorModel`].
pub trait Strategy {
    /// The strategy and its tunables.
    fn config(&self) -> ExplorerConfig;
    /// Azimuth precision: two exits are of the same type within it (degrees).
    fn precision_deg(&self) -> f64;

    /// Places an arrival at the end of `leg` (`travelled_m` metres long)
    /// in `g`; returns the vertex the robot is at.
    fn arrive(&mut self, g: &mut Graph, leg: Leg, r: &Report, travelled_m: f64) -> Placed;

    /// Which of the unexplored slots `open` of `at` to take; the robot
    /// arrived by the way in `entry_deg` (the azimuth back along it), and
    /// the base was last seen `since_base_s` seconds ago.
    fn choose(
        &self,
        g: &Graph,
        rng: &mut ChaCha8Rng,
        at: VertexId,
        open: &[SlotId],
        entry_deg: Option<f64>,
        since_base_s: f64,
    ) -> SlotId;
}

/// What a strategy with a model of vision's errors adds to [`Strategy`]
/// ([`Metric`]; [`Paper`] takes every report as true and has none): the
/// walk asks for these through [`AnyStrategy::errors`], and a strategy
/// without them does nothing there.
pub trait ErrorModel {
    /// A report to drive through without changing the map: the exit to
    /// take, with `leg` extended by the metres since `at_odom`. `None`:
    /// the report is placed.
    fn pass_through(&mut self, leg: &mut Leg, at_odom: [f64; 2], r: &Report) -> Option<f64>;

    /// Vision reported the exit of a pass-through unavailable: the report
    /// to place instead, if report `seq` was one. Forgets any other.
    fn take_pass_through(&mut self, seq: u64) -> Option<PassThrough>;

    /// A report is being placed: any pass-through before it was not one.
    fn forget_pass_through(&mut self);

    /// No vertex with an unexplored exit is reachable from `at`: another
    /// goal to drive to before completing (first slot, goal), if any.
    fn verify_route(&self, g: &Graph, at: VertexId) -> Option<(SlotId, VertexId)>;

    /// The probability, under the model, that the map has every exit of
    /// every vertex it found.
    fn confidence(&self, g: &Graph) -> f64;

    /// What the map's evidence leaves in doubt: (vertex, why) for every
    /// vertex whose identity or exits rest on evidence that contradicts
    /// itself. Shown in the map ([`vtm_geom::map::MapVertex::doubt`]).
    fn doubts(&self, g: &Graph) -> Vec<(VertexId, String)>;

    /// The exploration completes: a last tidy of the map.
    fn finish(&self, g: &mut Graph);

    /// Unexplored exits remain but none is reachable from `at`: the slot to
    /// take instead. `None`: the last exit is repeated.
    fn unreachable_exit(&self, g: &Graph, rng: &mut ChaCha8Rng, at: VertexId) -> Option<SlotId>;
}

/// The strategy an [`Explorer`](crate::Explorer) runs, serialised with its state.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub enum AnyStrategy {
    Paper(Paper),
    Default(Metric),
}

impl AnyStrategy {
    pub fn new(cfg: ExplorerConfig) -> Self {
        match cfg {
            ExplorerConfig::Paper(c) => AnyStrategy::Paper(Paper::new(c)),
            ExplorerConfig::Default(c) => AnyStrategy::Default(Metric::new(c)),
        }
    }

    pub fn get(&self) -> &dyn Strategy {
        match self {
            AnyStrategy::Paper(s) => s,
            AnyStrategy::Default(s) => s,
        }
    }

    pub fn get_mut(&mut self) -> &mut dyn Strategy {
        match self {
            AnyStrategy::Paper(s) => s,
            AnyStrategy::Default(s) => s,
        }
    }

    /// The strategy's model of vision's errors, if it has one.
    pub fn errors(&self) -> Option<&dyn ErrorModel> {
        match self {
            AnyStrategy::Paper(_) => None,
            AnyStrategy::Default(s) => Some(s),
        }
    }

    pub fn errors_mut(&mut self) -> Option<&mut dyn ErrorModel> {
        match self {
            AnyStrategy::Paper(_) => None,
            AnyStrategy::Default(s) => Some(s),
        }
    }
}

/// A uniform random choice among `open`.
pub(crate) fn uniform<T: Copy>(rng: &mut ChaCha8Rng, open: &[T]) -> T {
    open[rng.gen_range(0..open.len())]
}

pub(crate) fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt()
}

pub(crate) fn vec2(p: [f64; 2]) -> nalgebra::Vector2<f64> {
    nalgebra::Vector2::new(p[0], p[1])
}
