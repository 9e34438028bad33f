//! The tunables of the [`Metric`](super::Metric) strategy.

use serde::{Deserialize, Serialize};

/// Tunables of the [`Metric`](super::Metric) (`default`) strategy.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MetricConfig {
    /// Azimuth precision: two exits are of the same type within it (degrees).
    pub precision_deg: f64,
    /// An arrival is a known vertex when its odometric estimate is within
    /// `r_min_m + drift_frac * (metres of the leg)`.
    pub r_min_m: f64,
    pub drift_frac: f64,
    /// A report's exits match a vertex's slots one to one within this
    /// (degrees; wider than `precision_deg`, as a crossing seen from
    /// another side can show its exits elsewhere when its paths curve).
    pub match_tol_deg: f64,
    /// A degree-2 report whose exits are within this of straight on is
    /// treated as a spurious crossing.
    pub straight_tol_deg: f64,
    /// An exit leads straight to a vertex when its azimuth is within this
    /// of the bearing between their estimated positions.
    pub geometry_tol_deg: f64,
    /// Before completing, revisit every crossing reported only once with
    /// two exits (vision may have dropped a third one that leads to a
    /// branch reachable only through it). Costs up to 0.7 m on the shipped worlds.
    pub verify_once_seen: bool,
    /// Probability that one crossing report misses an exit (vision's rate:
    /// 2.2% of reports had a wrong exit count on generated worlds, issue
    /// 13). The map's confidence is the probability, under this model,
    /// that no vertex has an exit no report showed: the product over
    /// vertices of `1 - p^reports`.
    pub report_error_p: f64,
    /// Before completing, revisit the least-reported vertices (nearest
    /// first) while the map's confidence is below this; 0 never.
    pub verify_confidence: f64,
    /// Before completing, drive again every edge driven only once that is
    /// longer than this many times the median edge (a crossing driven
    /// through unreported makes one edge of two: seen on generated rings
    /// with 2% missed crossings, issue 13, where the crossing and the dead
    /// end behind it were lost from a complete map); 0 never.
    pub verify_long_legs: f64,
    /// ... once the map has found at least this many crossings driven
    /// through unreported
    /// ([`Graph::missed_found`](crate::model::Graph::missed_found)); 0
    /// always.
    pub verify_long_legs_after: u32,
    /// After every arrival, refit the vertex positions to the measured leg
    /// displacements ([`Graph::relax`](crate::model::Graph::relax)), so
    /// that loop closures correct the drift of the whole loop.
    pub relax: bool,
    /// Which unexplored exit of the crossing the robot is at it takes
    /// first ([`ExitOrder`]).
    pub exit_order: ExitOrder,
}

/// The order in which the unexplored exits of one crossing are taken.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ExitOrder {
    /// Uniformly at random, as the paper's greedy search (the default).
    Random,
    /// The sharpest turn from straight on first (the way in itself, where
    /// it is still unexplored, counts as 180 degrees), ties at random: side
    /// branches before the way on, so that fewer exits are left behind to
    /// come back for. On rings with a dead-end spoke at every crossing the
    /// walk is the oracle's (every ring path once, every spoke twice;
    /// random order drives the ring again for the spokes it left). Not the
    /// default, because it verifies less: measured in the graph simulator
    /// on generated worlds (seeds 1-6, 10-60 crossings, drift only) it cuts
    /// traversals per path from 1.61 to 1.56 (rings 1.87 to 1.54), but
    /// costs on the shipped worlds (1.36 to 1.45; `default` 10.5 to 12, its
    /// dead ends lie nearly straight on), raises the wrong maps with the
    /// typical vision errors (19 to 28 of 216) and the asserted ones with
    /// missed crossings (3 to 7: ring edges driven once leave a missed
    /// crossing to `verify_long_legs` alone); with real vision on world
    /// seed 4 its 12 largest runs (lattices and grids of 40 and 50) left
    /// one loop unclosed (lattice-50 seed 3, 51 vertices) where random
    /// order had none.
    SharpestTurn,
    /// The exit that turns sharpest and points farthest away from the
    /// first crossing first, the two angles weighted 3 to 1
    /// ([`TURN_OUTWARD_WEIGHT`]), ties at random: side branches before the
    /// way on, and the map grown outward, leaving the exits that point
    /// back toward explored ground to be closed from their other side.
    /// Not the default: in the graph simulator (generated worlds, seeds
    /// 1-6, 10-60 crossings, 648 runs, over the correct maps) it drives
    /// 1.54 traversals per path against 1.61 at random with drift only (5
    /// wrong maps against 17), but gives more wrong maps with the typical
    /// vision errors (81 against 63) and with missed crossings (79 against
    /// 62). With real vision on world seed 4 (90 runs, as the issue 13
    /// set) it is 0 of 90 wrong and 1.58 per path against 1.61: rings 1.85
    /// to 1.58, but gardens 1.65 to 1.72, grids 1.28 to 1.32 and trees 1.89
    /// to 1.92 (the simulator's gains there do not carry over). Its first
    /// real-vision runs found the two lattice faults fixed by
    /// `CLOSE_GATE_FRAC` and `refuted_toward`. With long legs verified only
    /// after a missed crossing as well (`verify_long_legs_after = 1`; the
    /// `orders` example: 1.508 per path in the graph simulator, drift
    /// only), real vision on world seed 4 gives 1.546 per path (the
    /// correct runs' totals 1.502) against 1.608 (1.562), rings 1.59 and
    /// random networks 1.50, but 1 of 90 maps wrong (random-40 seed 3:
    /// vision lost the path 5.3 m out along an exit of a four-exit
    /// crossing, and that exit, which leads to another crossing, ended at
    /// a dead-end vertex of its own), where the default has none
    /// (`docs/experiments/generated-turnout-adapt/`).
    TurnAndOutward,
}

/// The weight of pointing away from the first crossing against turning
/// sharply in [`ExitOrder::TurnAndOutward`].
pub const TURN_OUTWARD_WEIGHT: f64 = 0.25;

impl Default for MetricConfig {
    fn default() -> Self {
        MetricConfig {
            precision_deg: 20.0,
            r_min_m: 5.0,
            drift_frac: 0.10,
            match_tol_deg: 35.0,
            straight_tol_deg: 30.0,
            geometry_tol_deg: 40.0,
            verify_once_seen: false,
            report_error_p: 0.02,
            verify_confidence: 0.0,
            verify_long_legs: 1.7,
            verify_long_legs_after: 0,
            relax: true,
            exit_order: ExitOrder::Random,
        }
    }
}
