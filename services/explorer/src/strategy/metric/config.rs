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
    /// Beyond that drift gate, an arrival whose every exit matches one
    /// known vertex and no other is that vertex (a long loop closed) within
    /// `loop_drift_frac` times the metres of measured legs that hold the
    /// two ends of the leg together (their resistance in the pose graph);
    /// 0 never. The vertex is doubted until an arrival comes to it within
    /// the drift gate (crossings look alike, and a closure beyond the gate
    /// rests on the exits alone). Tuned and made the default:
    /// `docs/experiments.md`, "Loops closed beyond the drift gate" and
    /// "Loops closed by default".
    pub loop_drift_frac: f64,
    /// A part of the map built a second time, shifted by a drift no gate
    /// allows, is merged onto the first when at least this many of its
    /// vertices, joined as their originals are, are shifted alike, and the
    /// merged vertex is doubted as a loop closed beyond the gate
    /// (`MetricMap::close_copy`); 0 never. What it changes:
    /// `docs/experiments.md`, "A shifted copy of the map closed onto it".
    pub copy_min_pairs: u32,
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
    /// branch reachable only through it). Its cost:
    /// `docs/history.md`, "The explorer's options".
    pub verify_once_seen: bool,
    /// Probability that one crossing report misses an exit (the default is
    /// vision's rate on generated worlds: `docs/history.md`,
    /// "The explorer's options"). The map's confidence is the probability,
    /// under this model, that no vertex has an exit no report showed: the
    /// product over vertices of `1 - p^reports`.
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
    /// Before completing, drive again to every dead end seen once whose
    /// edge is short (under 0.6 of the median edge), and once the map has
    /// found a spurious report
    /// ([`Graph::spurious_found`](crate::model::Graph::spurious_found))
    /// to every dead end seen once: vision may have turned back mid-path
    /// at an end that is not there.
    pub verify_dead_ends: bool,
    /// With `verify_dead_ends`: drive again to every dead end seen once,
    /// whatever its edge's length and before any spurious report is found
    /// (one report is the only evidence that the path ends there: vision
    /// can turn back at a crossing whose exits it did not see, issue 30).
    /// Its cost and the alternative: `docs/experiments.md`, "A crossing
    /// reported as a dead end".
    pub verify_every_dead_end: bool,
    /// Before completing, drive back along every link made after two legs
    /// that did not fit the map geometry, from its other end: arriving by
    /// the link's exit at a crossing that shows the map's exits confirms
    /// it (no doubt); arriving otherwise leaves the doubt
    /// ([`Slot::back`](crate::model::Slot::back)). What it changes:
    /// `docs/experiments.md`, "Links made against the geometry, driven
    /// back".
    pub verify_unfit_links: bool,
    /// Mark every dead end seen once in the finished map with a doubt
    /// (flagged rather than asserted on one report; off: it flags nearly
    /// every map of a world with dead ends, the same page).
    pub doubt_once_seen_dead_ends: bool,
    /// Mark a vertex with a doubt when the sightings of one of its exits
    /// disagree by more than this, degrees ([`Slot::spread_deg`](crate::model::Slot::spread_deg)):
    /// their mean, the map's azimuth, may then be off by more than a map
    /// may be. 0 (the default): never. Off because it flags many more
    /// correct maps than it catches wrong ones in the graph simulator; what
    /// it catches and costs: `docs/experiments.md`, "Exits seen far apart".
    pub doubt_spread_deg: f64,
    /// A vertex placed or seen by reports made when vision could not see
    /// well (`Report::uncertain`) is not doubted once at least this many
    /// reports are placed there and all agree: each saw every exit the
    /// vertex has, none was refuted, and no exit's sightings lie farther
    /// apart than half of `precision_deg` (two poor views from different
    /// ways in that measured the same crossing). 0: always doubted. What
    /// it changes: `docs/experiments.md`, "A crossing whose disc no frame
    /// found; uncertain reports that agree".
    pub uncertain_agreeing_reports: u32,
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
    /// come back for. Not the default: it verifies less
    /// (`docs/history.md`, "The explorer's options").
    SharpestTurn,
    /// The exit that turns sharpest and points farthest away from the
    /// first crossing first, the two angles weighted 3 to 1
    /// ([`TURN_OUTWARD_WEIGHT`]), ties at random: side branches before the
    /// way on, and the map grown outward, leaving the exits that point
    /// back toward explored ground to be closed from their other side. Not
    /// the default (`docs/history.md`, "The explorer's
    /// options"; `docs/experiments/generated-turnout-adapt/results.md`).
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
            loop_drift_frac: 0.01,
            copy_min_pairs: 4,
            match_tol_deg: 35.0,
            straight_tol_deg: 30.0,
            geometry_tol_deg: 40.0,
            verify_once_seen: false,
            report_error_p: 0.02,
            verify_confidence: 0.0,
            verify_long_legs: 1.7,
            verify_long_legs_after: 0,
            verify_dead_ends: true,
            verify_every_dead_end: false,
            verify_unfit_links: true,
            doubt_once_seen_dead_ends: false,
            doubt_spread_deg: 0.0,
            uncertain_agreeing_reports: 2,
            relax: true,
            exit_order: ExitOrder::Random,
        }
    }
}
