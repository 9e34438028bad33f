//! The `default` strategy ([`Metric`]): the paper's greedy search over a
//! metric-topological map.
//!
//! Arrivals are placed by odometry and compass: the nearest known vertex
//! within a drift gate (`r_min_m + drift_frac` x leg metres) whose exits
//! match the report up to two (one dropped, one phantom; matched one to one
//! within `match_tol_deg`, the most pairs and then the least squared error,
//! as a crossing seen from another side shows its exits elsewhere when its
//! paths curve), else a new vertex; the base is the base when vision sees
//! it. A dead end seen once that a crossing found later explains (vision
//! lost the path a few metres short of it) becomes that crossing, and a
//! dead end reported short of a known crossing, out along its exit back to
//! the crossing left, is that crossing (the edge is linked and the robot
//! drives back; on the straight way between the two up to 9 m short, past
//! the drift gate). A leg that arrives far off the unexplored exit it was
//! sent to and along another one left by that other one. Along a
//! known edge the way in is that edge's slot, whatever its azimuth (a
//! crossing first reported short of its centre shows its exits tens of
//! degrees off; the way in is measured where the path ends). No merge is ever irrevocable-by-cascade
//! (the paper's recursive merge is not used).
//!
//! The leg is then linked, checked against the map geometry: a leg that
//! passed known crossings unreported (missed crossing) is linked through
//! them when their exits point along it; a vertex found later between the
//! two ends of an edge splits it (the crossing was missed when the edge was
//! recorded), and so does a new crossing a leg along a known edge finds
//! before its end, its exits pointing back and on, however the path bends
//! there (the part on keeps the rest of the edge's measured displacement);
//! a leg whose exits do not point at each other is left
//! unexplored once and driven again. Straight-through degree-2 reports are
//! driven on as possible spurious crossings ([`Strategy::pass_through`]),
//! and placed as real ones if the way on is unavailable. Repeated visits
//! vote exits in; exits vision cannot find are refuted (and tried again
//! when reported from another way in, see [`Graph::observe_slot`]); slots split by
//! azimuth noise are fused, and so are two exits of one side that lead to
//! the same vertex (a phantom exit beside a real one, driven along it).
//! Unexplored exits the map cannot reach (a leg left unlinked) are looked
//! for by driving on at random. A link made through a missed crossing by
//! the exit nearest the leg's bearing is a guess (`Slot::through`): a
//! measured leg from elsewhere that enters by that exit undoes it.
//!
//! Of the unexplored exits of the crossing it is at, the robot takes one
//! at random, or optionally the sharpest turn first ([`ExitOrder`]).
//!
//! Every linked leg keeps its measured displacement, and after each arrival
//! the vertex positions are refit to all of them ([`Graph::relax`], a pose
//! graph over the map): a loop closure corrects the drift of the whole
//! loop, not only of its last vertex. The map says what it is not sure of
//! ([`Strategy::doubts`]: a driven exit seen once in three reports or more,
//! a leg linked against the map, an edge the relaxed map does not fit) and
//! how likely it is to have every exit ([`Strategy::confidence`]).
//! Verification before completing: `verify_long_legs` (on) drives again
//! every edge driven once that is much longer than the median edge (a
//! crossing driven through unreported joins two edges into one); optional,
//! `verify_once_seen` revisits once-seen two-exit crossings,
//! `verify_confidence` the least-reported vertices until the confidence
//! reaches it.

use super::{dist, vec2, ExplorerConfig, Leg, PassThrough, Placed, Report, Strategy};
use crate::model::{Graph, Slot};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use vtm_geom::geometry::{azimuth_diff_deg, bearing_deg, wrap_deg};

/// A leg arriving farther than this off the unexplored exit it was sent
/// to (degrees, the bearing from the crossing left to the arrival) may
/// have left by another exit ([`MetricMap::departed_by`]).
const DEPARTED_OFF_DEG: f64 = 30.0;
/// ... when another unexplored exit points within this of the arrival,
const DEPARTED_FIT_DEG: f64 = 10.0;
/// ... next to the one it was sent to and within this of it (degrees).
const DEPARTED_NEIGHBOUR_DEG: f64 = 60.0;

/// An arrival this close to a known vertex (a fraction of the drift gate)
/// is associated with it even with three exits unpaired
/// ([`MetricMap::associate`]): a crossing seen from another side shows a
/// curved path's exit tens of degrees off, beyond the matching tolerance
/// (seen on a generated lattice, issue 13: 192 and 230 degrees for one
/// exit, 0.8 m apart, and the crossing mapped twice).
const CLOSE_GATE_FRAC: f64 = 0.3;

/// A dead end reported on the straight way from the crossing left to a
/// known crossing (within this of its bearing, degrees) may be that
/// crossing seen short of it ([`MetricMap::short_of_crossing`]) up to
/// this fraction of the way between them, and at most this many metres,
/// even beyond the drift gate: vision lost the path 7.4 m before a
/// five-exit crossing, half way along a 16 m edge of a generated lattice
/// (issue 13), and 7-8 m before three-exit crossings of a generated tree;
/// most of the early dead ends seen were 4.3-4.7 m short.
const SHORT_ALONG_DEG: f64 = 15.0;
const SHORT_LINE_FRAC: f64 = 0.6;
const SHORT_MAX_M: f64 = 9.0;

/// Tunables of the [`Metric`] (`default`) strategy.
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
    /// through unreported ([`Graph::missed_found`]); 0 always.
    pub verify_long_legs_after: u32,
    /// After every arrival, refit the vertex positions to the measured leg
    /// displacements ([`Graph::relax`]), so that loop closures correct the
    /// drift of the whole loop.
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

/// The `default` strategy (see the module documentation).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Metric {
    cfg: MetricConfig,
    /// The straight-through report driven on, until the next report.
    passed: Option<PassThrough>,
}

impl Metric {
    pub fn new(cfg: MetricConfig) -> Self {
        Metric { cfg, passed: None }
    }
}

impl Metric {
    /// The edges to drive again before completing (`verify_long_legs`):
    /// driven once, between two vertices that are not dead ends, longer
    /// than `verify_long_legs` times the median edge. As (vertex, slot).
    fn long_legs(&self, g: &Graph) -> Vec<(usize, usize)> {
        let mut edges = Vec::new();
        for v in g.alive() {
            for (k, s) in g.v[v].slots.iter().enumerate() {
                let Some(t) = s.to.map(|t| g.find(t)) else {
                    continue;
                };
                if t == v {
                    continue;
                }
                let len = s.delta_m.map(|d| d[0].hypot(d[1])).or(s.length_m);
                if let Some(len) = len {
                    edges.push((v, k, t, len));
                }
            }
        }
        if edges.is_empty() {
            return Vec::new();
        }
        let mut lens: Vec<f64> = edges.iter().map(|e| e.3).collect();
        lens.sort_by(f64::total_cmp);
        let median = lens[lens.len() / 2];
        edges
            .into_iter()
            .filter(|&(v, k, t, len)| {
                g.v[v].slots[k].traversals == 1
                    && g.v[v].slots.len() > 1
                    && g.v[t].slots.len() > 1
                    && len > self.cfg.verify_long_legs * median
            })
            .map(|(v, k, ..)| (v, k))
            .collect()
    }
}

impl Strategy for Metric {
    fn config(&self) -> ExplorerConfig {
        ExplorerConfig::Default(self.cfg)
    }

    fn precision_deg(&self) -> f64 {
        self.cfg.precision_deg
    }

    /// By [`MetricConfig::exit_order`].
    fn choose(
        &self,
        g: &Graph,
        rng: &mut ChaCha8Rng,
        at: usize,
        open: &[usize],
        entry_deg: Option<f64>,
        _since_base_s: f64,
    ) -> usize {
        let az = |k: usize| g.v[at].slots[k].azimuth_deg;
        // How sharp a turn from straight on (degrees; 180 back the way in).
        let turn = |k: usize| entry_deg.map_or(0.0, |en| azimuth_diff_deg(az(k), en + 180.0).abs());
        let score: Box<dyn Fn(usize) -> f64> = match self.cfg.exit_order {
            ExitOrder::Random => return super::uniform(rng, open),
            ExitOrder::SharpestTurn if entry_deg.is_none() => return super::uniform(rng, open),
            ExitOrder::SharpestTurn => Box::new(turn),
            ExitOrder::TurnAndOutward => {
                let (here, first) = (g.v[at].pos, g.v[g.find(0)].pos);
                // How far the exit points away from the first crossing
                // (degrees; 180 straight away, 0 at the first crossing).
                let outward = move |k: usize| {
                    if dist(here, first) < 1.0 {
                        return 0.0;
                    }
                    azimuth_diff_deg(az(k), bearing_deg(vec2(here), vec2(first))).abs()
                };
                Box::new(move |k| {
                    TURN_OUTWARD_WEIGHT * outward(k) + (1.0 - TURN_OUTWARD_WEIGHT) * turn(k)
                })
            }
        };
        let best = open.iter().map(|&k| score(k)).fold(f64::MIN, f64::max);
        let first: Vec<usize> = open
            .iter()
            .copied()
            .filter(|&k| score(k) >= best - 1e-9)
            .collect();
        super::uniform(rng, &first)
    }

    /// A straight-through degree-2 report is a possible spurious crossing:
    /// drive on without changing the map.
    fn pass_through(&mut self, leg: &mut Leg, at_odom: [f64; 2], r: &Report) -> Option<f64> {
        if r.base_seen {
            return None;
        }
        let (Some(en), [only]) = (r.entry, r.exits) else {
            return None;
        };
        if azimuth_diff_deg(*only, en + 180.0).abs() >= self.cfg.straight_tol_deg {
            return None;
        }
        leg.length_m += dist(r.odom_m, at_odom);
        self.passed = Some(PassThrough {
            seq: r.seq,
            entry_deg: en,
            odom_m: r.odom_m,
            time_ns: r.time_ns,
        });
        Some(*only)
    }

    fn take_pass_through(&mut self, seq: u64) -> Option<PassThrough> {
        self.passed.take().filter(|p| p.seq == seq)
    }

    fn forget_pass_through(&mut self) {
        self.passed = None;
    }

    fn arrive(&mut self, g: &mut Graph, leg: Leg, r: &Report, travelled_m: f64) -> Placed {
        let mut m = MetricMap { g, cfg: &self.cfg };
        if let Some((w, short_of_m)) = m.short_of_crossing(leg, r, travelled_m) {
            return Placed {
                vertex: w,
                base_merge: false,
                short_of_m: Some(short_of_m),
            };
        }
        Placed {
            vertex: m.arrive(leg, r, travelled_m),
            base_merge: false,
            short_of_m: None,
        }
    }

    /// Verification before completion: a vertex reported only once with at
    /// most two exits may hide an exit vision dropped.
    /// With `verify_confidence`, while the map's confidence is below it: a
    /// vertex with the fewest reports (every report of it lowers the
    /// chance that it hides an exit by the factor `report_error_p`).
    fn verify_route(&self, g: &Graph, at: usize) -> Option<(usize, usize)> {
        if self.cfg.verify_once_seen {
            let r = g.route_to(at, |x| {
                g.v[x].alive && g.v[x].reports == 1 && g.v[x].slots.len() == 2
            });
            if r.is_some() {
                return r;
            }
        }
        if self.cfg.verify_long_legs > 0.0 && g.missed_found >= self.cfg.verify_long_legs_after {
            let long = self.long_legs(g);
            if let Some(&(_, k)) = long.iter().find(|(v, _)| *v == at) {
                return Some((k, g.find(g.v[at].slots[k].to.unwrap_or(at))));
            }
            let r = g.route_to(at, |x| long.iter().any(|(v, _)| *v == x));
            if r.is_some() {
                return r;
            }
        }
        if self
            .confidence(g)
            .is_none_or(|c| c >= self.cfg.verify_confidence)
        {
            return None;
        }
        let fewest = g
            .alive()
            .filter(|&x| x != at)
            .map(|x| g.v[x].reports)
            .min()?;
        g.route_to(at, |x| g.v[x].alive && g.v[x].reports == fewest)
    }

    fn confidence(&self, g: &Graph) -> Option<f64> {
        let p = self.cfg.report_error_p.clamp(0.0, 1.0);
        Some(
            g.alive()
                .map(|v| 1.0 - p.powi(g.v[v].reports.max(1) as i32))
                .product(),
        )
    }

    /// The map's own contradictions: an explored exit seen in only one of
    /// at least three reports of its crossing (a phantom exit vision made
    /// once, driven and linked to wherever the robot went), a leg linked
    /// one way after it twice contradicted the map, and an edge whose
    /// measured displacement the relaxed map is farther from than the
    /// drift gate (a loop closed at the wrong vertex, or not closed).
    fn doubts(&self, g: &Graph) -> Vec<(usize, String)> {
        let mut out = Vec::new();
        for v in g.alive() {
            let vx = &g.v[v];
            for s in &vx.slots {
                let Some(t) = s.to.map(|t| g.find(t)) else {
                    continue;
                };
                if s.seen <= 1 && vx.reports >= 3 {
                    out.push((
                        v,
                        format!(
                            "exit at {:.0} deg driven but seen in 1 of {} reports",
                            s.azimuth_deg, vx.reports
                        ),
                    ));
                }
                if s.suspect >= 2 {
                    out.push((
                        v,
                        format!(
                            "exit at {:.0} deg linked after {} legs that did not fit the map",
                            s.azimuth_deg, s.suspect
                        ),
                    ));
                }
                if let Some(d) = s.delta_m {
                    let (p, q) = (vx.pos, g.v[t].pos);
                    let r = ((q[0] - p[0] - d[0]).powi(2) + (q[1] - p[1] - d[1]).powi(2)).sqrt();
                    let gate = self.cfg.r_min_m + self.cfg.drift_frac * d[0].hypot(d[1]);
                    if r > gate {
                        out.push((
                            v,
                            format!(
                                "edge at {:.0} deg: the map is {r:.1} m off the measured leg (gate {gate:.1} m)",
                                s.azimuth_deg
                            ),
                        ));
                    }
                }
            }
        }
        out
    }

    /// Unexplored exits the map cannot reach (a leg left unlinked): drive
    /// on at random until the map connects them.
    fn unreachable_exit(&self, g: &Graph, rng: &mut ChaCha8Rng, at: usize) -> Option<usize> {
        let n = g.v[at].slots.len();
        (n > 0).then(|| rng.gen_range(0..n))
    }
}

/// The map as the `default` strategy reads and links it.
struct MetricMap<'a> {
    g: &'a mut Graph,
    cfg: &'a MetricConfig,
}

impl MetricMap<'_> {
    /// Places an arrival by odometry and compass (the nearest vertex within
    /// the drift gate whose exits fit, else a new vertex) and links the leg
    /// it ended, checked against the map geometry.
    fn arrive(&mut self, leg: Leg, r: &Report, travelled: f64) -> usize {
        let (exits, entry, odom, base_seen) = (r.exits, r.entry, r.odom_m, r.base_seen);
        let tol = self.cfg.precision_deg;
        let u = self.g.find(leg.from);
        let up = self.g.v[u].pos;
        let est = [
            up[0] + odom[0] - leg.odom_m[0],
            up[1] + odom[1] - leg.odom_m[1],
        ];
        let ku = self.slot_or_add(u, leg.azimuth_deg);
        let ku = self.departed_by(u, ku, est);
        let base = self.g.base.map(|b| self.g.find(b));
        let expected = self.expected(u, ku, est, travelled);
        let v = match (base_seen, base) {
            (true, Some(b)) => b,
            (true, None) => self.g.add_vertex(est, true),
            (false, _) => {
                match expected.or_else(|| self.associate(u, est, exits, entry, travelled)) {
                    Some(w) => w,
                    None => self.g.add_vertex(est, false),
                }
            }
        };
        let fresh = self.g.v[v].reports == 0;
        let seen: Vec<f64> = exits.iter().copied().chain(entry).collect();
        if !fresh && !base_seen && self.dead_end_short_of(v, est, &seen) {
            // The dead end was this crossing, seen short of it: the crossing
            // is where it is now, and the leg to the dead end measured a
            // shorter way than the edge (forget it for the relaxation).
            self.g.v[v].pos = est;
            self.g.v[v].weight = 1.0;
            let x = self.g.find(self.g.v[v].slots[0].to.unwrap_or(v));
            self.g.v[v].slots[0].delta_m = None;
            self.g.v[v].slots[0].delta_n = 0;
            for k in 0..self.g.v[x].slots.len() {
                if self.g.v[x].slots[k].to.map(|t| self.g.find(t)) == Some(v) {
                    let s = &mut self.g.v[x].slots[k];
                    (s.delta_m, s.delta_n) = (None, 0);
                }
            }
        }
        // The report's azimuths (exits, then the way in) matched one to one
        // with the known slots, within the matching tolerance: a crossing
        // seen from another side shows its exits at other azimuths when its
        // paths curve (seen: 25 degrees apart on a generated garden).
        // Along a known edge the way in is that edge's slot here, whatever
        // its azimuth: a crossing first reported short of its centre shows
        // its exits tens of degrees off (seen: 35), and the way in, seen
        // along the path driven, is measured where the path ends.
        let back = match (entry, expected == Some(v)) {
            (Some(en), true) => self.back_slot(v, u, en),
            _ => None,
        };
        let matched = match back {
            Some(kb) => {
                let mut m = self.assign(v, exits, Some(kb)).0;
                m.push(Some(kb));
                m
            }
            None => self.assign(v, &seen, None).0,
        };
        let mut kv = None;
        for (i, (&a, m)) in seen.iter().zip(matched).enumerate() {
            let k = match m {
                Some(k) => {
                    self.g.v[v].slots[k].observe(a);
                    Some(k)
                }
                None => self.g.observe_slot(v, a, tol, entry),
            };
            if i == exits.len() {
                kv = Some(k.unwrap_or_else(|| self.slot_or_add(v, a)));
            }
        }
        let vx = &mut self.g.v[v];
        vx.reports += 1;
        if !fresh && !vx.base {
            let w = vx.weight.min(4.0);
            for (p, e) in vx.pos.iter_mut().zip(est) {
                *p = (*p * w + e) / (w + 1.0);
            }
            vx.weight += 1.0;
        }
        let measured = [odom[0] - leg.odom_m[0], odom[1] - leg.odom_m[1]];
        if fresh && !base_seen {
            if let Some(kv) = kv {
                self.found_on_edge(u, ku, v, kv, measured);
            }
        }
        let driven = self.g.v[u].slots[ku].traversals;
        self.connect(u, ku, v, kv, measured);
        if self.g.v[u].slots[ku].traversals == driven {
            // Driven out by it even when the leg was not linked (so that
            // an edge driven again to verify it is not driven for ever).
            self.g.v[u].slots[ku].traversals += 1;
        }
        self.split_through(v);
        self.dedupe_slots(v);
        self.dedupe_slots(u);
        if self.cfg.relax {
            let anchor = self.g.base.unwrap_or(0);
            self.g.relax(self.g.find(anchor));
        }
        v
    }

    /// The slot the leg really left `u` by: the one decided, unless it
    /// was unexplored and the arrival at `est` lies more than
    /// [`DEPARTED_OFF_DEG`] off it while an unexplored slot of `u` next to
    /// it (within [`DEPARTED_NEIGHBOUR_DEG`], none between them) points
    /// within [`DEPARTED_FIT_DEG`] of it. Vision, sent to one of
    /// two neighbouring exits, followed the other (seen on a held-out
    /// generated lattice, issue 13: sent to 311 degrees, it drove the path
    /// at 275 and arrived 274 degrees from the crossing left; the edge was
    /// linked to the exit at 311 and the map was wrong).
    fn departed_by(&self, u: usize, ku: usize, est: [f64; 2]) -> usize {
        let vu = &self.g.v[u];
        if vu.slots[ku].to.is_some() || dist(vu.pos, est) < self.cfg.r_min_m {
            return ku;
        }
        let b = bearing_deg(vec2(vu.pos), vec2(est));
        let off = |k: usize| azimuth_diff_deg(vu.slots[k].azimuth_deg, b).abs();
        if off(ku) <= DEPARTED_OFF_DEG {
            return ku;
        }
        // Vision confuses neighbouring exits only: no slot between them.
        let from_ku =
            |k: usize| azimuth_diff_deg(vu.slots[k].azimuth_deg, vu.slots[ku].azimuth_deg).abs();
        let neighbour = |k: usize| {
            let (lo, hi) = (vu.slots[ku].azimuth_deg, vu.slots[k].azimuth_deg);
            let d = azimuth_diff_deg(hi, lo);
            (0..vu.slots.len()).all(|j| {
                let dj = azimuth_diff_deg(vu.slots[j].azimuth_deg, lo);
                j == k || j == ku || dj.signum() != d.signum() || dj.abs() > d.abs()
            })
        };
        (0..vu.slots.len())
            .filter(|&k| k != ku && vu.slots[k].to.is_none() && off(k) < DEPARTED_FIT_DEG)
            .filter(|&k| from_ku(k) < DEPARTED_NEIGHBOUR_DEG && neighbour(k))
            .min_by(|&a, &b| off(a).total_cmp(&off(b)))
            .unwrap_or(ku)
    }

    /// Fuses slots of `v` of one type (azimuth noise can open a second slot
    /// for an exit before the first one's mean settles) unless they lead
    /// to different vertices.
    fn dedupe_slots(&mut self, v: usize) {
        let tol = self.cfg.precision_deg;
        loop {
            let slots = &self.g.v[v].slots;
            let mut pair = None;
            'find: for i in 0..slots.len() {
                for j in i + 1..slots.len() {
                    let (a, b) = (&slots[i], &slots[j]);
                    let (same_to, both_to) = match (a.to, b.to) {
                        (Some(x), Some(y)) => {
                            let same = self.g.find(x) == self.g.find(y);
                            (same, same)
                        }
                        _ => (true, false),
                    };
                    let diff = azimuth_diff_deg(a.azimuth_deg, b.azimuth_deg).abs();
                    // Two exits of one side leading to one vertex: a phantom
                    // exit vision saw once beside a real one, driven along it.
                    let wide = both_to && diff < self.cfg.geometry_tol_deg;
                    if same_to && diff < tol || wide {
                        pair = Some((i, j, wide));
                        break 'find;
                    }
                }
            }
            let Some((i, j, wide)) = pair else { return };
            let b = self.g.v[v].slots.remove(j);
            let a = &mut self.g.v[v].slots[i];
            let (na, nb) = (a.seen.max(1) as f64, b.seen.max(1) as f64);
            a.azimuth_deg = if wide {
                // Not one exit seen with noise: keep the better-seen one.
                if nb > na {
                    b.azimuth_deg
                } else {
                    a.azimuth_deg
                }
            } else {
                wrap_deg(
                    a.azimuth_deg + azimuth_diff_deg(b.azimuth_deg, a.azimuth_deg) * nb / (na + nb),
                )
            };
            a.seen += b.seen;
            a.to = a.to.or(b.to);
            a.length_m = a.length_m.or(b.length_m);
            if a.delta_m.is_none() {
                (a.delta_m, a.delta_n) = (b.delta_m, b.delta_n);
            }
            a.suspect = a.suspect.max(b.suspect);
            a.traversals += b.traversals;
        }
    }

    /// The slot of `v` of the type of `az`, added when there is none (an
    /// exit the robot drove through is real even if it was refuted before).
    fn slot_or_add(&mut self, v: usize, az: f64) -> usize {
        let tol = self.cfg.precision_deg;
        if let Some(k) = self.g.slot_near(v, az, tol) {
            return k;
        }
        self.g.unrefute(v, az, tol);
        self.g.v[v].slots.push(Slot::new(az));
        self.g.v[v].slots.len() - 1
    }

    /// The vertex a known edge leads to, when the leg drove along it and
    /// the arrival is where that vertex is (within the drift gate): it is
    /// that vertex, whatever exits vision reported this time. Without this,
    /// one bad report made a duplicate that the map then routed to for
    /// ever (seen in the real pipeline after a vision restart: a crossing
    /// reported once with two of its three exits fused into one).
    fn expected(&self, u: usize, ku: usize, est: [f64; 2], travelled: f64) -> Option<usize> {
        let t = self.g.find(self.g.v[u].slots[ku].to?);
        let gate = self.cfg.r_min_m + self.cfg.drift_frac * travelled;
        (t != u && !self.g.v[t].base && dist(self.g.v[t].pos, est) < gate).then_some(t)
    }

    /// The known vertex an arrival at `est` is, if any: within the drift
    /// gate, exits matching up to two (a dropped and a phantom exit; three
    /// within [`CLOSE_GATE_FRAC`] of the gate), the nearest in gate units
    /// with a penalty per mismatched exit.
    fn associate(
        &self,
        u: usize,
        est: [f64; 2],
        exits: &[f64],
        entry: Option<f64>,
        travelled: f64,
    ) -> Option<usize> {
        let gate = self.cfg.r_min_m + self.cfg.drift_frac * travelled;
        let seen: Vec<f64> = exits.iter().copied().chain(entry).collect();
        let mut best: Option<(f64, usize)> = None;
        for w in self.g.alive() {
            if w == u || self.g.v[w].base {
                continue;
            }
            let d = dist(self.g.v[w].pos, est);
            if d >= gate {
                continue;
            }
            let mism = if self.dead_end_short_of(w, est, &seen) {
                1
            } else {
                self.assign(w, &seen, None).1
            };
            let allowed = if d < CLOSE_GATE_FRAC * gate { 3 } else { 2 };
            if mism > allowed {
                continue;
            }
            let score = d / gate + 0.25 * mism as f64;
            if best.is_none_or(|(b, _)| score < b) {
                best = Some((score, w));
            }
        }
        best.map(|(_, w)| w)
    }

    /// The mirror of [`Self::dead_end_short_of`]: a dead end reported
    /// where the map has no vertex, within the drift gate of a known
    /// crossing `w`, out along an exit of `w` like its way in that points
    /// back at the vertex the leg left (unexplored, or already leading
    /// there), which has no other exit toward `w`. Vision lost the path a
    /// few metres short of `w` (seen on a held-out generated lattice,
    /// issue 13: 4.7 m before a five-exit crossing, which became a 41st
    /// vertex). The leg is linked to that exit of `w` (without its
    /// measured displacement, which is short of the edge). Returns `w`
    /// and how far the robot is from it; `None` when the report is placed
    /// as usual.
    fn short_of_crossing(
        &mut self,
        leg: Leg,
        r: &Report,
        travelled: f64,
    ) -> Option<(usize, [f64; 2])> {
        let (Some(en), [], false) = (r.entry, r.exits, r.base_seen) else {
            return None;
        };
        let u = self.g.find(leg.from);
        let up = self.g.v[u].pos;
        let est = [
            up[0] + r.odom_m[0] - leg.odom_m[0],
            up[1] + r.odom_m[1] - leg.odom_m[1],
        ];
        let ku = self
            .g
            .slot_near(u, leg.azimuth_deg, self.cfg.precision_deg)?;
        if self.expected(u, ku, est, travelled).is_some()
            || self.associate(u, est, &[], Some(en), travelled).is_some()
        {
            return None;
        }
        let gate = self.cfg.r_min_m + self.cfg.drift_frac * travelled;
        let tol = self.cfg.geometry_tol_deg;
        let mut best: Option<(f64, usize, Option<usize>, f64)> = None;
        for w in self.g.alive() {
            let vw = &self.g.v[w];
            let d = dist(vw.pos, est);
            let (pw, pu) = (vec2(vw.pos), vec2(up));
            // On the straight way from `u` to `w` the dead end may be
            // farther short of `w` than the drift gate.
            let line = dist(up, vw.pos);
            let along = dist(up, est) < line
                && azimuth_diff_deg(bearing_deg(pu, vec2(est)), bearing_deg(pu, pw)).abs()
                    < SHORT_ALONG_DEG;
            let reach = if along {
                gate.max((SHORT_LINE_FRAC * line).min(SHORT_MAX_M))
            } else {
                gate
            };
            if w == u || vw.base || vw.reports == 0 || vw.slots.len() < 3 || d >= reach {
                continue;
            }
            let (to_est, to_u) = (bearing_deg(pw, vec2(est)), bearing_deg(pw, pu));
            // The way back to `u`: a slot of `w`, or an exit of `w` refuted
            // (vision, sent there, did not find it; the dead end came
            // along it).
            let (k, az, to) = match self.only_slot_toward(w, to_u) {
                Some(k) => (Some(k), vw.slots[k].azimuth_deg, vw.slots[k].to),
                None => match self.refuted_toward(w, to_u) {
                    Some(a) => (None, a, None),
                    None => continue,
                },
            };
            let fits = to.is_none_or(|t| self.g.find(t) == u)
                && self.g.v[u].slots[ku].to.is_none_or(|t| self.g.find(t) == w)
                && azimuth_diff_deg(az, en).abs() < self.cfg.match_tol_deg
                && azimuth_diff_deg(az, to_est).abs() < tol;
            let toward_w = self.only_slot_toward(u, bearing_deg(pu, pw));
            if fits && toward_w == Some(ku) && best.is_none_or(|(bd, ..)| d < bd) {
                best = Some((d, w, k, az));
            }
        }
        let (_, w, k, az) = best?;
        let k = k.unwrap_or_else(|| {
            tracing::info!(
                vertex = w,
                azimuth = az,
                "a dead end short of a crossing along an exit refuted there: the exit is back"
            );
            self.g.unrefute(w, az, self.cfg.precision_deg);
            self.g.v[w].slots.push(Slot::new(az));
            self.g.v[w].slots.len() - 1
        });
        self.link(u, ku, w, Some(k), None);
        let pw = self.g.v[w].pos;
        Some((w, [est[0] - pw[0], est[1] - pw[1]]))
    }

    /// Whether `w` is a dead end seen once that a crossing reported at
    /// `est` with the azimuths `seen` explains: vision lost the path a few
    /// metres before the crossing and reported a dead end there (seen on a
    /// generated lattice, issue 13: 4.3 m before a five-exit crossing,
    /// which was later mapped a second time). The crossing has an exit
    /// like the dead end's one, pointing at the vertex `x` the dead end
    /// leads to, and `x` has no other exit toward the crossing (else the
    /// dead end may be a path of its own).
    fn dead_end_short_of(&self, w: usize, est: [f64; 2], seen: &[f64]) -> bool {
        let vw = &self.g.v[w];
        if vw.base || vw.reports != 1 || vw.slots.len() != 1 || seen.len() < 3 {
            return false;
        }
        let Some(x) = vw.slots[0].to.map(|t| self.g.find(t)) else {
            return false;
        };
        if x == w {
            return false;
        }
        let (of, _) = self.assign(w, seen, None);
        let Some(i) = of.iter().position(|m| m.is_some()) else {
            return false;
        };
        let tol = self.cfg.geometry_tol_deg;
        let px = vec2(self.g.v[x].pos);
        if azimuth_diff_deg(seen[i], bearing_deg(vec2(est), px)).abs() >= tol {
            return false;
        }
        self.only_slot_toward(x, bearing_deg(px, vec2(est)))
            .and_then(|k| self.g.v[x].slots[k].to)
            .is_some_and(|t| self.g.find(t) == w)
    }

    /// An exit of `x` refuted toward the bearing `b` (the nearest within
    /// the geometry tolerance) when no slot of `x` may lead that way: every
    /// slot off by more than the matching tolerance and by `precision_deg`
    /// more than it.
    fn refuted_toward(&self, x: usize, b: f64) -> Option<f64> {
        let off = |a: f64| azimuth_diff_deg(a, b).abs();
        let a = self.g.v[x]
            .refuted
            .iter()
            .copied()
            .min_by(|p, q| off(*p).total_cmp(&off(*q)))?;
        self.alone_toward(off(a), self.g.v[x].slots.iter().map(|s| off(s.azimuth_deg)))
            .then_some(a)
    }

    /// Whether a way `off_k` degrees off a bearing is the only one that
    /// way, the others `others` degrees off it: within the geometry
    /// tolerance, every other beyond the matching tolerance and
    /// `precision_deg` farther off than it.
    fn alone_toward(&self, off_k: f64, mut others: impl Iterator<Item = f64>) -> bool {
        let clear = self.cfg.match_tol_deg.max(off_k + self.cfg.precision_deg);
        off_k < self.cfg.geometry_tol_deg && others.all(|o| o >= clear)
    }

    /// The one slot of `x` that may lead toward the bearing `b`: the
    /// nearest to it within the geometry tolerance, when every other slot
    /// is off by more than the matching tolerance and by `precision_deg`
    /// more than that one (else either may be the path that way). Exits 60
    /// degrees apart, as on a lattice, leave the next one 35-40 off when
    /// one points straight: inside the geometry tolerance, yet not a
    /// second way.
    fn only_slot_toward(&self, x: usize, b: f64) -> Option<usize> {
        let off: Vec<f64> = self.g.v[x]
            .slots
            .iter()
            .map(|s| azimuth_diff_deg(s.azimuth_deg, b).abs())
            .collect();
        let k = (0..off.len()).min_by(|&i, &j| off[i].total_cmp(&off[j]))?;
        let others = (0..off.len()).filter(|&j| j != k).map(|j| off[j]);
        self.alone_toward(off[k], others).then_some(k)
    }

    /// Matches the azimuths `seen` of a report one to one with the slots
    /// of `w` (but slot `except`, if any) within `match_tol_deg`: the most
    /// pairs, and among those the least sum of squared azimuth differences
    /// (exhaustive; a crossing has a handful of exits). Returns the slot of
    /// each azimuth (`None`: left unmatched) and the mismatch, azimuths
    /// without a slot plus slots without an azimuth. Nearest pairs first
    /// was not enough: slots at 143/168/213 degrees and a report of 143/185
    /// paired 185 with 168 and opened a sixth exit (seen on a generated
    /// lattice, issue 13).
    fn assign(&self, w: usize, seen: &[f64], except: Option<usize>) -> (Vec<Option<usize>>, usize) {
        let idx: Vec<usize> = (0..self.g.v[w].slots.len())
            .filter(|&k| Some(k) != except)
            .collect();
        let slots: Vec<f64> = idx
            .iter()
            .map(|&k| self.g.v[w].slots[k].azimuth_deg)
            .collect();
        let of: Vec<Option<usize>> = match_one_to_one(seen, &slots, self.cfg.match_tol_deg)
            .into_iter()
            .map(|m| m.map(|i| idx[i]))
            .collect();
        let matched = of.iter().flatten().count();
        (of, seen.len() + slots.len() - 2 * matched)
    }

    /// The slot of `v` leading back to `u` that a way in at `entry_deg`
    /// came through: the nearest to it within the geometry tolerance (two
    /// paths may join the same pair of crossings).
    fn back_slot(&self, v: usize, u: usize, entry_deg: f64) -> Option<usize> {
        let u = self.g.find(u);
        self.g.v[v]
            .slots
            .iter()
            .enumerate()
            .filter(|(_, s)| s.to.map(|t| self.g.find(t)) == Some(u))
            .map(|(k, s)| (azimuth_diff_deg(s.azimuth_deg, entry_deg).abs(), k))
            .filter(|(d, _)| *d < self.cfg.geometry_tol_deg)
            .min_by(|a, b| a.0.total_cmp(&b.0))
            .map(|(_, k)| k)
    }

    /// How far `x` is off the straight way from `a` to `b` (metres of detour).
    fn detour(&self, a: usize, x: usize, b: usize) -> f64 {
        let (pa, px, pb) = (self.g.v[a].pos, self.g.v[x].pos, self.g.v[b].pos);
        dist(pa, px) + dist(px, pb) - dist(pa, pb)
    }

    /// Whether `x` lies between `a` and `b` (a crossing driven through).
    fn between(&self, a: usize, x: usize, b: usize) -> bool {
        let (pa, px, pb) = (self.g.v[a].pos, self.g.v[x].pos, self.g.v[b].pos);
        let dab = dist(pa, pb);
        let near = 0.2 * dab;
        dist(pa, px) > near
            && dist(px, pb) > near
            && self.detour(a, x, b) < self.cfg.r_min_m * 0.4 + 0.12 * dab
    }

    /// The slot of `x` pointing toward `y`: the one already leading there,
    /// else the free one nearest the bearing within the geometry tolerance.
    fn slot_toward(&self, x: usize, y: usize) -> Option<usize> {
        let slots = &self.g.v[x].slots;
        if let Some(k) = slots
            .iter()
            .position(|s| s.to.map(|t| self.g.find(t)) == Some(y))
        {
            return Some(k);
        }
        let b = bearing_deg(vec2(self.g.v[x].pos), vec2(self.g.v[y].pos));
        let mut best: Option<(f64, usize)> = None;
        for (k, s) in slots.iter().enumerate() {
            let d = azimuth_diff_deg(s.azimuth_deg, b).abs();
            if s.to.is_none() && d < self.cfg.geometry_tol_deg && best.is_none_or(|(bd, _)| d < bd)
            {
                best = Some((d, k));
            }
        }
        best.map(|(_, k)| k)
    }

    /// Whether slot `k` of `x` may lead straight to `y`.
    fn points_at(&self, x: usize, k: usize, y: usize) -> bool {
        let b = bearing_deg(vec2(self.g.v[x].pos), vec2(self.g.v[y].pos));
        azimuth_diff_deg(self.g.v[x].slots[k].azimuth_deg, b).abs() < self.cfg.geometry_tol_deg
    }

    /// Links the leg that left `u` by slot `ku` and entered `v` by slot
    /// `kv`, through the known vertices it must have passed unreported.
    /// A leg whose geometry does not fit a direct path is left unlinked
    /// the first time (the exit stays unexplored and is driven again).
    fn connect(&mut self, u: usize, ku: usize, v: usize, kv: Option<usize>, measured: [f64; 2]) {
        if u == v {
            return;
        }
        let mut via: Vec<usize> = self
            .g
            .alive()
            .filter(|&x| x != u && x != v && self.between(u, x, v))
            .filter(|&x| {
                let (a, b) = (self.slot_toward(x, u), self.slot_toward(x, v));
                a.is_some()
                    && b.is_some()
                    && a != b
                    && self.points_at(u, ku, x)
                    && kv.is_none_or(|k| self.points_at(v, k, x))
            })
            .collect();
        via.sort_by(|&a, &b| {
            let pu = self.g.v[u].pos;
            dist(pu, self.g.v[a].pos).total_cmp(&dist(pu, self.g.v[b].pos))
        });
        self.g.missed_found += via.len() as u32;
        let mut nodes = vec![u];
        nodes.extend(via);
        nodes.push(v);
        let last = nodes.len() - 1;
        for i in 0..last {
            let (p, q) = (nodes[i], nodes[i + 1]);
            let kp = if i == 0 {
                Some(ku)
            } else {
                self.slot_toward(p, q)
            };
            let kq = if i + 1 == last {
                kv
            } else {
                self.slot_toward(q, p)
            };
            let Some(kp) = kp else { continue };
            let fits = self.points_at(p, kp, q) && kq.is_none_or(|k| self.points_at(q, k, p));
            if last == 1 && !fits && self.g.v[p].slots[kp].to.is_none() {
                let s = &mut self.g.v[p].slots[kp];
                s.suspect += 1;
                if s.suspect < 2 {
                    continue;
                }
            }
            self.link(p, kp, q, kq, (last == 1).then_some(measured));
        }
    }

    /// Sets `p.kp -> q` and `q.kq -> p` unless either already leads
    /// elsewhere. When only `q.kq` does (the leg contradicts the map: one
    /// of its ends was placed wrongly), `p.kp` stays unexplored and is
    /// driven again once; the second contradiction records it one way, so
    /// that no exit is driven for ever (before: runs that never ended).
    fn link(
        &mut self,
        p: usize,
        kp: usize,
        q: usize,
        kq: Option<usize>,
        measured: Option<[f64; 2]>,
    ) {
        fn free(g: &Graph, x: usize, k: usize, y: usize) -> bool {
            g.v[x].slots[k].to.is_none_or(|t| g.find(t) == y)
        }
        if !free(self.g, p, kp, q) {
            return;
        }
        if let Some(k) = kq.filter(|&k| !free(self.g, q, k, p)) {
            self.unguess(p, kp, q, k, measured.is_some());
        }
        let len = dist(self.g.v[p].pos, self.g.v[q].pos);
        if kq.is_some_and(|k| !free(self.g, q, k, p)) {
            let s = &mut self.g.v[p].slots[kp];
            s.suspect += 1;
            if s.suspect >= 2 {
                s.to = Some(q);
                s.length_m.get_or_insert(len);
            }
            return;
        }
        let s = &mut self.g.v[p].slots[kp];
        s.to = Some(q);
        s.traversals += 1;
        s.through = measured.is_none() && s.delta_n == 0;
        s.length_m.get_or_insert(len);
        if let Some(d) = measured {
            s.measure(d);
        }
        if let Some(k) = kq {
            let s = &mut self.g.v[q].slots[k];
            s.to = Some(p);
            s.traversals += 1;
            s.through = measured.is_none() && s.delta_n == 0;
            s.length_m.get_or_insert(len);
            if let Some(d) = measured {
                s.measure([-d[0], -d[1]]);
            }
        }
    }

    /// A leg driven from `p` by slot `kp` entered `q` by slot `kq`, which
    /// leads elsewhere only by an inferred link (`Slot::through`): a leg
    /// that passed a known crossing unreported is linked through it by the
    /// exits nearest its bearing, and vision may have shown two exits as
    /// one there (seen on a generated network with 2% missed crossings,
    /// issue 13: the inference took an exit 36 degrees off, and the next
    /// leg in by that exit from another crossing made a false closure).
    /// When this leg was measured and points along both slots, the inferred
    /// link is undone at both of its ends (the other end's exit is driven
    /// again) and `q.kq` is free for the leg.
    fn unguess(&mut self, p: usize, kp: usize, q: usize, kq: usize, measured: bool) {
        let s = &self.g.v[q].slots[kq];
        if !measured || !s.through || !self.points_at(p, kp, q) || !self.points_at(q, kq, p) {
            return;
        }
        let Some(t) = s.to.map(|t| self.g.find(t)) else {
            return;
        };
        self.g.v[q].slots[kq].unlink();
        for j in 0..self.g.v[t].slots.len() {
            let st = &self.g.v[t].slots[j];
            if st.through && st.to.map(|x| self.g.find(x)) == Some(q) {
                self.g.v[t].slots[j].unlink();
            }
        }
    }

    /// A leg driven out along a known edge `u.ku -> t` arrived at a new
    /// crossing `v` nearer than `t`, entering by a slot `kv` that points
    /// back at `u`, with a free slot pointing on at `t`, where `t`'s end of
    /// the edge points back at `v`: the edge was recorded by a leg that
    /// drove through `v` unreported. The edge is split: `u.ku` is left free
    /// for this leg and `v` is linked on to `t` (an inferred link, undone
    /// by a measured leg that contradicts it). [`Self::split_through`]
    /// does this for a vertex that lies near the straight line between the
    /// two ends; this one also holds where the path bends at `v` (seen on a
    /// generated tree with 2% missed crossings, issue 13: a corridor
    /// crossing bending 80 degrees was driven through unreported, found
    /// 5.4 m off the straight line by the next leg along the edge, and left
    /// unlinked; the map split into two parts and the run never ended).
    fn found_on_edge(&mut self, u: usize, ku: usize, v: usize, kv: usize, measured: [f64; 2]) {
        let Some(t) = self.g.v[u].slots[ku].to.map(|t| self.g.find(t)) else {
            return;
        };
        let (pu, pv, pt) = (self.g.v[u].pos, self.g.v[v].pos, self.g.v[t].pos);
        if t == u || t == v || dist(pu, pv) >= dist(pu, pt) || !self.points_at(v, kv, u) {
            return;
        }
        let Some(kt) = (0..self.g.v[t].slots.len()).find(|&k| {
            self.g.v[t].slots[k].to.map(|x| self.g.find(x)) == Some(u) && self.points_at(t, k, v)
        }) else {
            return;
        };
        let Some(kvt) = self.slot_toward(v, t).filter(|&k| k != kv) else {
            return;
        };
        let whole = self.g.v[u].slots[ku].delta_m;
        self.g.missed_found += 1;
        self.g.v[u].slots[ku].unlink();
        self.g.v[t].slots[kt].unlink();
        self.link(v, kvt, t, Some(kt), None);
        if let Some(d) = whole {
            // The rest of the edge's measured displacement is `v`'s part of
            // it: the loop the edge closed stays closed for the relaxation
            // (without it the loop opened, the relaxation moved the vertex
            // the robot was at by 5 m, and the next arrival was placed at
            // the wrong neighbour: seen on a generated ring-60).
            let rest = [d[0] - measured[0], d[1] - measured[1]];
            self.g.v[v].slots[kvt].measure(rest);
            self.g.v[t].slots[kt].measure([-rest[0], -rest[1]]);
        }
    }

    /// A vertex `x` found between the two ends of a known edge splits it:
    /// vision drove through `x` unreported when that edge was recorded.
    fn split_through(&mut self, x: usize) {
        for _ in 0..4 {
            let mut found = None;
            'search: for a in self.g.alive() {
                if a == x {
                    continue;
                }
                for (ka, s) in self.g.v[a].slots.iter().enumerate() {
                    let Some(b) = s.to.map(|t| self.g.find(t)) else {
                        continue;
                    };
                    if b == x || b == a || !self.between(a, x, b) || !self.points_at(a, ka, x) {
                        continue;
                    }
                    let (Some(ka2), Some(kb2)) = (self.slot_toward(x, a), self.slot_toward(x, b))
                    else {
                        continue;
                    };
                    if ka2 == kb2
                        || self.g.v[x].slots[ka2].to.is_some()
                        || self.g.v[x].slots[kb2].to.is_some()
                    {
                        continue;
                    }
                    let Some(kb) = self.g.v[b]
                        .slots
                        .iter()
                        .position(|s| s.to.map(|t| self.g.find(t)) == Some(a))
                    else {
                        continue;
                    };
                    if !self.points_at(b, kb, x) {
                        continue;
                    }
                    found = Some((a, ka, b, kb, ka2, kb2));
                    break 'search;
                }
            }
            let Some((a, ka, b, kb, xa, xb)) = found else {
                return;
            };
            self.g.missed_found += 1;
            self.g.v[a].slots[ka].unlink();
            self.g.v[b].slots[kb].unlink();
            self.link(a, ka, x, Some(xa), None);
            self.link(x, xb, b, Some(kb), None);
        }
    }
}

/// The best one-to-one matching of azimuths `a` to azimuths `b` within
/// `tol` degrees: the most pairs, then the least sum of squared
/// differences. Exhaustive branch and bound; beyond 9 azimuths on a side
/// (no crossing has so many) it falls back to nearest pairs first.
fn match_one_to_one(a: &[f64], b: &[f64], tol: f64) -> Vec<Option<usize>> {
    let cost: Vec<Vec<Option<f64>>> = a
        .iter()
        .map(|x| {
            b.iter()
                .map(|y| {
                    let d = azimuth_diff_deg(*x, *y).abs();
                    (d < tol).then_some(d * d)
                })
                .collect()
        })
        .collect();
    if a.len() > 9 || b.len() > 9 {
        let mut pairs: Vec<(f64, usize, usize)> = Vec::new();
        for (i, row) in cost.iter().enumerate() {
            for (k, c) in row.iter().enumerate() {
                if let Some(c) = c {
                    pairs.push((*c, i, k));
                }
            }
        }
        pairs.sort_by(|x, y| x.0.total_cmp(&y.0));
        let mut of = vec![None; a.len()];
        let mut used = vec![false; b.len()];
        for (_, i, k) in pairs {
            if of[i].is_none() && !used[k] {
                of[i] = Some(k);
                used[k] = true;
            }
        }
        return of;
    }
    struct Search<'c> {
        cost: &'c [Vec<Option<f64>>],
        cur: Vec<Option<usize>>,
        used: Vec<bool>,
        best: (usize, f64),
        best_of: Vec<Option<usize>>,
    }
    impl Search<'_> {
        fn go(&mut self, i: usize, n: usize, c: f64) {
            let left = self.cost.len() - i;
            // Bound: even matching every remaining azimuth does not win.
            if n + left < self.best.0 || (n + left == self.best.0 && c >= self.best.1) {
                return;
            }
            if i == self.cost.len() {
                self.best = (n, c);
                self.best_of.clone_from(&self.cur);
                return;
            }
            for k in 0..self.used.len() {
                if let (Some(ck), false) = (self.cost[i][k], self.used[k]) {
                    self.used[k] = true;
                    self.cur[i] = Some(k);
                    self.go(i + 1, n + 1, c + ck);
                    self.used[k] = false;
                    self.cur[i] = None;
                }
            }
            self.go(i + 1, n, c);
        }
    }
    let mut s = Search {
        cost: &cost,
        cur: vec![None; a.len()],
        used: vec![false; b.len()],
        best: (0, f64::INFINITY),
        best_of: vec![None; a.len()],
    };
    s.go(0, 0, 0.0);
    s.best_of
}

#[cfg(test)]
mod tests {
    use super::*;

    fn vertex(g: &mut Graph, pos: [f64; 2], slots: &[(f64, Option<usize>)]) -> usize {
        g.test_vertex(pos, slots, 1)
    }

    fn leg(from: usize, azimuth_deg: f64, odom_m: [f64; 2]) -> Leg {
        Leg {
            from,
            azimuth_deg,
            odom_m,
            length_m: 0.0,
        }
    }

    fn report<'a>(seq: u64, exits: &'a [f64], entry: Option<f64>, odom_m: [f64; 2]) -> Report<'a> {
        Report {
            seq,
            exits,
            entry,
            odom_m,
            base_seen: false,
            time_ns: 0,
        }
    }

    /// Recorded from the real vision on a generated garden (issue 13,
    /// `gen-garden-20-s1`, reports 18 and 21): one crossing reported from
    /// its west side as 95, 167, 338 and the way in 269 degrees, then from
    /// the east side as 2, 142, 263 and the way in 97, 0.4 m apart — its
    /// paths curve, so two exits moved by 25 degrees. It is the same
    /// vertex (before: a second vertex, the map wrong), and its exits stay
    /// four.
    #[test]
    fn a_crossing_seen_from_its_other_side_is_the_same_vertex() {
        let mut g = Graph::default();
        let c3 = vertex(
            &mut g,
            [43.5, 2.7],
            &[(95.0, None), (167.0, None), (338.0, None), (269.0, Some(1))],
        );
        let c12 = vertex(
            &mut g,
            [29.9, 4.3],
            &[(111.0, Some(c3)), (268.0, None), (224.0, None)],
        );
        let c2 = vertex(&mut g, [56.0, 1.6], &[(275.0, None), (213.0, None)]);
        assert_eq!((c3, c12), (0, 1));
        let mut m = Metric::new(MetricConfig::default());
        let leg = leg(c2, 275.0, [56.0, 1.6]);
        let r = report(21, &[2.0, 142.0, 263.0], Some(97.0), [43.9, 2.9]);
        let placed = m.arrive(&mut g, leg, &r, 12.2);
        assert_eq!(placed.vertex, c3, "{g:#?}");
        assert_eq!(g.v[c3].slots.len(), 4, "{:#?}", g.v[c3].slots);
        let east = g.slot_near(c3, 97.0, 20.0).expect("the way in");
        assert_eq!(g.v[c3].slots[east].to, Some(c2));
        assert_eq!(g.v[c2].slots[0].to, Some(c3));
    }

    /// Recorded from the real vision on a generated lattice (issue 13,
    /// `gen-lattice-50-s4` seed 2 with the exits ordered by turn and
    /// outward, reports 104 and 112): a crossing reported from the west as
    /// 79, 192 and the way in 272, then from the east, 0.8 m from it, as
    /// 155, 230, 277 and the way in 79. One of its exits showed 38 degrees
    /// apart (its path curves), beyond the matching tolerance: three
    /// azimuths unpaired. So close, it is the same vertex (before: a second
    /// vertex, never merged, and the map wrong); 2.6 m away (beyond 0.3 of
    /// the drift gate, 1.9 m) it is not.
    #[test]
    fn a_crossing_reported_very_close_is_the_same_vertex_with_three_exits_unpaired() {
        for farther in [false, true] {
            let mut g = Graph::default();
            let west = vertex(&mut g, [63.0, 4.3], &[(88.0, Some(1)), (275.0, None)]);
            let c = vertex(
                &mut g,
                [78.9, 4.2],
                &[(79.0, None), (192.0, Some(2)), (272.0, Some(west))],
            );
            vertex(
                &mut g,
                [71.7, -8.1],
                &[(33.0, Some(c)), (81.0, None), (278.0, None)],
            );
            let east = vertex(&mut g, [92.9, 5.2], &[(266.0, None), (210.0, None)]);
            let mut m = Metric::new(MetricConfig::default());
            let at = if farther { [81.2, 5.5] } else { [79.7, 4.2] };
            let r = report(112, &[155.0, 230.0, 277.0], Some(79.0), at);
            let placed = m.arrive(&mut g, leg(east, 266.0, [92.9, 5.2]), &r, 13.3);
            if farther {
                assert_eq!(placed.vertex, 4, "{g:#?}");
                continue;
            }
            assert_eq!(placed.vertex, c, "{g:#?}");
            assert_eq!(g.v[c].slots[0].to, Some(east), "{:#?}", g.v[c].slots);
            assert_eq!(g.v[east].slots[0].to, Some(c), "{:#?}", g.v[east].slots);
            assert_eq!(g.v[c].slots[2].to, Some(west), "{:#?}", g.v[c].slots);
        }
    }

    /// Recorded from the real vision on a held-out generated lattice
    /// (issue 13, `gen-lattice-40-s5` seed 1, reports 6 and 7): sent to
    /// the exit at 311 degrees of a crossing with exits at 30, 275 and 311
    /// (the last one truly at 328), vision followed the path at 275 and
    /// arrived 15 m due west. The leg left by the exit at 275: linking it
    /// to the one at 311 made an edge to the wrong crossing.
    #[test]
    fn a_leg_that_left_by_the_neighbouring_exit_is_linked_to_it() {
        let mut g = Graph::default();
        let back = vertex(&mut g, [-9.0, -0.5], &[(36.0, Some(1))]);
        let u = vertex(
            &mut g,
            [-1.6, 12.1],
            &[
                (30.0, None),
                (275.0, None),
                (311.0, None),
                (212.0, Some(back)),
            ],
        );
        let mut m = Metric::new(MetricConfig::default());
        let leg = leg(u, 311.0, [-1.6, 12.12]);
        let r = report(
            8,
            &[36.1, 152.6, 203.9, 263.5, 333.6],
            Some(95.6),
            [-16.71, 13.52],
        );
        let v = m.arrive(&mut g, leg, &r, 15.2).vertex;
        assert!(v > u, "a new vertex");
        let to = |az: f64| g.v[u].slots[g.slot_near(u, az, 5.0).unwrap()].to;
        assert_eq!(
            (to(275.0), to(311.0)),
            (Some(v), None),
            "{:#?}",
            g.v[u].slots
        );
    }

    /// Recorded from the real vision on a held-out generated lattice
    /// (issue 13, `gen-lattice-50-s5` seed 1, reports 96, 97, 113 and 114
    /// of its trace): crossing A (true exits near 217, 269, 319 degrees)
    /// was reported 2.1 m short of its centre as 78, 181, 358 and the way
    /// in 273; the robot drove out "at 181" and reached B, whose way in
    /// (35) says the path leaves A at about 215. Later the robot drove
    /// that edge back from B and saw the way in at A at 217. The edge's
    /// slot at A moves toward it (before: 217 was 35.4 degrees from 181,
    /// outside the matching tolerance, became a second slot to B that was
    /// fused away, and the map kept the edge 35 degrees off, asserted).
    #[test]
    fn the_way_in_along_a_known_edge_corrects_that_edge_at_its_end() {
        let mut g = Graph::default();
        let a = vertex(
            &mut g,
            [47.9, 34.0],
            &[(77.7, None), (181.4, Some(1)), (272.8, None), (358.1, None)],
        );
        let b = vertex(
            &mut g,
            [41.0, 21.4],
            &[(149.9, None), (212.7, None), (269.3, None), (35.1, Some(a))],
        );
        let mut m = Metric::new(MetricConfig::default());
        let leg = leg(b, 36.5, [41.1, 21.2]);
        let r = report(114, &[268.9, 319.3], Some(216.8), [49.9, 33.6]);
        let placed = m.arrive(&mut g, leg, &r, 13.0);
        assert_eq!(placed.vertex, a, "{g:#?}");
        let to_b: Vec<f64> = g.v[a]
            .slots
            .iter()
            .filter(|s| s.to == Some(b))
            .map(|s| s.azimuth_deg)
            .collect();
        assert_eq!(to_b.len(), 1, "{:#?}", g.v[a].slots);
        // Within the scorer's tolerance (20 degrees) of the true exit.
        assert!(
            azimuth_diff_deg(to_b[0], 217.0).abs() < 20.0,
            "the edge to B leaves A at {:.1}",
            to_b[0]
        );
    }

    /// Recorded from the real vision on a generated lattice (issue 13,
    /// `gen-lattice-40-s4` seed 2, reports 29 and 35 of its trace): one
    /// five-exit crossing (true exits near 24, 88, 147, 213, 271 degrees)
    /// reported as 26, 86, 168, 213 and the way in 274, then from another
    /// side as 30, 143, 185, 265 and the way in 91. All five are the same
    /// exits; nearest pairs first matched 185 with 168, left 143 and 213
    /// alone and gave the crossing a sixth exit.
    #[test]
    fn exits_are_matched_as_a_whole_not_nearest_pair_first() {
        let slots = [26.0, 86.0, 168.0, 213.0, 274.0];
        let seen = [30.0, 143.0, 185.0, 265.0, 91.0];
        let of = match_one_to_one(&seen, &slots, MetricConfig::default().match_tol_deg);
        assert_eq!(of, vec![Some(0), Some(2), Some(3), Some(4), Some(1)]);
        // Nothing within the tolerance, nothing matched; wrap-around works.
        assert_eq!(match_one_to_one(&[90.0], &[180.0], 35.0), vec![None]);
        assert_eq!(
            match_one_to_one(&[355.0, 10.0], &[5.0], 35.0),
            vec![None, Some(0)]
        );
        assert_eq!(
            match_one_to_one(&[], &[5.0], 35.0),
            Vec::<Option<usize>>::new()
        );
    }

    /// Recorded from the real vision on a generated lattice (issue 13,
    /// `gen-lattice-30-s4` seed 3, reports 2, 3 and 10 of its trace): from
    /// crossing A (exits 30, 153, 270, 304, the way in 211) the robot drove
    /// out at 153 degrees and vision reported a dead end 4.3 m before
    /// crossing B (the way in 333). Later B was reached from the west and
    /// reported with its five exits (22, 87, 216, 326, the way in 267). B
    /// is the dead end's vertex, not a second one (before: two vertices for
    /// B, the map wrong and asserted). When A has a second exit toward B,
    /// the dead end may be a path of its own and stays.
    #[test]
    fn a_dead_end_seen_short_of_a_crossing_is_that_crossing() {
        for second_exit in [false, true] {
            let mut g = Graph::default();
            let mut a_slots = vec![
                (30.0, None),
                (153.0, Some(1)),
                (270.0, None),
                (304.0, None),
                (211.0, None),
            ];
            if second_exit {
                a_slots.push((175.0, None));
            }
            let a = vertex(&mut g, [-4.0, 33.6], &a_slots);
            let dead = vertex(&mut g, [1.4, 24.7], &[(333.0, Some(a))]);
            let west = vertex(
                &mut g,
                [-12.3, 20.9],
                &[(28.0, None), (82.0, None), (143.0, None), (219.0, None)],
            );
            let mut m = Metric::new(MetricConfig::default());
            let leg = leg(west, 82.0, [-12.3, 20.9]);
            let r = report(10, &[22.0, 87.0, 216.0, 326.0], Some(267.0), [3.1, 20.8]);
            let placed = m.arrive(&mut g, leg, &r, 15.4);
            if second_exit {
                assert_ne!(placed.vertex, dead, "{g:#?}");
                continue;
            }
            assert_eq!(placed.vertex, dead, "{g:#?}");
            let b = &g.v[dead];
            assert_eq!(b.slots.len(), 5, "{:#?}", b.slots);
            assert!(dist(b.pos, [3.1, 20.8]) < 1.0, "{:?}", b.pos);
            let north = g.slot_near(dead, 326.0, 20.0).expect("the exit to A");
            assert_eq!(g.v[dead].slots[north].to, Some(a));
            assert_eq!(g.v[a].slots[1].to, Some(dead));
            let back = g.slot_near(dead, 267.0, 20.0).expect("the way in");
            assert_eq!(g.v[dead].slots[back].to, Some(west));
        }
    }

    /// Recorded from the real vision on a generated lattice (issue 13,
    /// `gen-lattice-50-s4` seed 3 with the sharpest turn first, reports 62
    /// and 85-86): from crossing A (exits 33, 92, 146, 328, the way in 211)
    /// the robot drove out at 328 toward crossing B (16 m on, five exits,
    /// 161 unexplored and pointing back at A) and vision reported a dead end
    /// (the way in 139) half way, 7.9 m short of B by odometry, beyond the
    /// drift gate (5.8 m). It is B, seen short of it (before: a vertex of
    /// its own, a loop left open and the map wrong). A dead end 9.5 m short
    /// of B stays a vertex of its own.
    #[test]
    fn a_dead_end_half_way_along_the_way_to_a_known_crossing_is_that_crossing() {
        for too_far in [false, true] {
            let mut g = Graph::default();
            let a = vertex(
                &mut g,
                [63.0, -48.1],
                &[
                    (33.0, None),
                    (92.0, None),
                    (146.0, None),
                    (328.0, None),
                    (211.0, None),
                ],
            );
            let b = vertex(
                &mut g,
                [55.8, -33.7],
                &[
                    (93.0, None),
                    (161.0, None),
                    (212.0, None),
                    (321.0, None),
                    (273.0, None),
                ],
            );
            let mut m = Metric::new(MetricConfig::default());
            let at = if too_far {
                [59.5, -42.5]
            } else {
                [58.8, -41.0]
            };
            let r = report(86, &[], Some(139.0), at);
            let placed = m.arrive(&mut g, leg(a, 328.0, [63.0, -48.1]), &r, 8.2);
            if too_far {
                assert_eq!(placed.vertex, 2, "{g:#?}");
                assert_eq!(g.v[b].slots[1].to, None, "{:#?}", g.v[b].slots);
                continue;
            }
            assert_eq!(placed.vertex, b, "{g:#?}");
            assert!(placed.short_of_m.is_some());
            assert_eq!(g.v[a].slots[3].to, Some(b), "{:#?}", g.v[a].slots);
            assert_eq!(g.v[b].slots[1].to, Some(a), "{:#?}", g.v[b].slots);
        }
    }

    /// Built from the reports of a generated lattice (issue 13,
    /// `gen-lattice-40-s4` seed 1, reports 89-90, a trial exit order): from
    /// crossing A (exits reported at 27, 90, 149, 276, 345) the robot drove
    /// out at 27 toward crossing B (14.7 m on, five exits, 201 unexplored
    /// and pointing back at A) and vision reported a dead end 4 m short of
    /// B. An exit of A 37 degrees off the bearing to B, inside the geometry
    /// tolerance, is not a second way there; one within the matching
    /// tolerance still is. (In that run A's exit had a mean of 334 degrees,
    /// outside the tolerance anyway, and the map went wrong because B's
    /// exit toward A had been refuted: the test after next.)
    #[test]
    fn a_dead_end_short_of_a_crossing_beside_an_exit_that_points_past_it_is_that_crossing() {
        for second_way in [false, true] {
            let mut g = Graph::default();
            let a_slots = [
                27.0,
                90.0,
                149.0,
                276.0,
                if second_way { 352.0 } else { 345.0 },
            ];
            let a_slots: Vec<(f64, Option<usize>)> = a_slots.iter().map(|&z| (z, None)).collect();
            let a = vertex(&mut g, [50.5, 17.6], &a_slots);
            let b = vertex(
                &mut g,
                [56.0, 31.3],
                &[
                    (33.0, None),
                    (88.0, None),
                    (201.0, None),
                    (273.0, None),
                    (338.0, None),
                ],
            );
            let mut m = Metric::new(MetricConfig::default());
            let r = report(90, &[], Some(203.0), [54.7, 27.5]);
            let placed = m.arrive(&mut g, leg(a, 27.0, [50.5, 17.6]), &r, 10.8);
            if second_way {
                assert_eq!(placed.vertex, 2, "{g:#?}");
                continue;
            }
            assert_eq!(placed.vertex, b, "{g:#?}");
            assert!(placed.short_of_m.is_some());
            assert_eq!(g.v[a].slots[0].to, Some(b), "{:#?}", g.v[a].slots);
            assert_eq!(g.v[b].slots[2].to, Some(a), "{:#?}", g.v[b].slots);
        }
    }

    /// Recorded from the real vision on a generated lattice (issue 13,
    /// `gen-lattice-40-s4` seed 1 with the exits ordered by turn and
    /// outward, report 90): crossing B's exit at 201 degrees, toward A, was
    /// refuted (vision, sent there, did not find it). Later, from A by its
    /// exit at 25, vision reported a dead end 3.5 m short of B, its way in
    /// at 203. The dead end is B and the exit is back (before: a 41st
    /// vertex, the map wrong). Without the refuted exit the dead end stays
    /// a vertex of its own.
    #[test]
    fn a_dead_end_short_of_a_crossing_along_an_exit_refuted_there_is_that_crossing() {
        for refuted in [true, false] {
            let mut g = Graph::default();
            let a = vertex(
                &mut g,
                [47.92, 16.76],
                &[
                    (25.0, None),
                    (91.0, Some(2)),
                    (150.0, None),
                    (334.0, Some(3)),
                    (275.0, Some(2)),
                ],
            );
            let b = vertex(
                &mut g,
                [53.8, 29.79],
                &[
                    (32.0, Some(2)),
                    (273.0, Some(3)),
                    (336.0, Some(3)),
                    (88.0, Some(2)),
                ],
            );
            vertex(&mut g, [0.0, 100.0], &[(180.0, None)]);
            vertex(&mut g, [100.0, 0.0], &[(270.0, None)]);
            if refuted {
                g.v[b].refuted.push(201.0);
            }
            let mut m = Metric::new(MetricConfig::default());
            let r = report(91, &[], Some(203.3), [54.75, 27.49]);
            let placed = m.arrive(&mut g, leg(a, 25.1, [50.51, 17.59]), &r, 10.8);
            if !refuted {
                assert_eq!(placed.vertex, 4, "{g:#?}");
                continue;
            }
            assert_eq!(placed.vertex, b, "{g:#?}");
            assert!(placed.short_of_m.is_some());
            let back = g.slot_near(b, 201.0, 1.0).expect("the exit is back");
            assert_eq!(g.v[b].slots[back].to, Some(a), "{:#?}", g.v[b].slots);
            assert_eq!(g.v[a].slots[0].to, Some(b), "{:#?}", g.v[a].slots);
            assert!(g.v[b].refuted.is_empty(), "{:?}", g.v[b].refuted);
        }
    }

    /// A ring of five crossings whose fifth edge is twice as long as the
    /// others (a crossing between them driven through unreported), every
    /// edge driven once: before completing, the long edge is driven again —
    /// from anywhere, the route leads to one of its ends, and there the
    /// exit to take is that edge. Driven twice, it is left alone.
    #[test]
    fn a_long_edge_driven_once_is_driven_again_before_completing() {
        let mut g = Graph::default();
        let pos = [
            [0.0, 0.0],
            [10.0, 0.0],
            [15.0, 9.0],
            [5.0, 16.0],
            [-5.0, 9.0],
        ];
        let n = pos.len();
        for p in pos {
            g.add_vertex(p, false);
        }
        for i in 0..n {
            let j = (i + 1) % n;
            let len = if j == 0 { 22.0 } else { 10.0 };
            for (a, b) in [(i, j), (j, i)] {
                let mut s = Slot::new(bearing_deg(vec2(pos[a]), vec2(pos[b])));
                s.to = Some(b);
                s.length_m = Some(len);
                s.traversals = 1;
                g.v[a].slots.push(s);
            }
            g.v[i].reports = 1;
        }
        let m = Metric::new(MetricConfig::default());
        let long = m.long_legs(&g);
        assert_eq!(long.len(), 2, "{long:?}");
        let (k, to) = m.verify_route(&g, 0).expect("drive the long edge");
        assert_eq!((g.v[0].slots[k].to, to), (Some(4), 4));
        let (k, _) = m.verify_route(&g, 2).expect("toward the long edge");
        assert!(matches!(g.v[2].slots[k].to, Some(1) | Some(3)));
        for v in [0, 4] {
            for s in &mut g.v[v].slots {
                s.traversals = 2;
            }
        }
        assert_eq!(m.verify_route(&g, 2), None);
        let off = Metric::new(MetricConfig {
            verify_long_legs: 0.0,
            ..MetricConfig::default()
        });
        for s in &mut g.v[0].slots {
            s.traversals = 1;
        }
        assert_eq!(off.verify_route(&g, 2), None);
        // Gated by evidence: not before the map found a missed crossing.
        let gated = Metric::new(MetricConfig {
            verify_long_legs_after: 1,
            ..MetricConfig::default()
        });
        assert_eq!(gated.verify_route(&g, 2), None);
        g.missed_found = 1;
        assert!(gated.verify_route(&g, 2).is_some());
    }

    /// A phantom exit vision reported once beside a real one (recorded on a
    /// generated lattice: slots at 33.8 and 72.5 degrees both led to the
    /// same neighbour), driven along the real path: the two slots are one.
    #[test]
    fn two_exits_of_one_side_to_the_same_vertex_are_fused() {
        let mut g = Graph::default();
        let a = vertex(
            &mut g,
            [0.0, 0.0],
            &[(33.8, Some(1)), (72.5, Some(1)), (200.0, None)],
        );
        g.v[a].slots[0].seen = 4;
        let b = vertex(&mut g, [8.0, 12.0], &[(214.0, Some(a))]);
        let cfg = MetricConfig::default();
        MetricMap {
            g: &mut g,
            cfg: &cfg,
        }
        .dedupe_slots(a);
        assert_eq!(g.v[a].slots.len(), 2, "{:#?}", g.v[a].slots);
        assert!(
            (g.v[a].slots[0].azimuth_deg - 33.8).abs() < 1e-9,
            "the better-seen azimuth"
        );
        assert_eq!(g.v[a].slots[0].to, Some(b));
    }

    /// A leg that passed a known crossing unreported is linked through it,
    /// and the map counts the missed crossing (the evidence that gates
    /// `verify_long_legs_after`).
    #[test]
    fn a_leg_through_a_known_crossing_is_linked_through_it_and_counted() {
        let mut g = Graph::default();
        let a = vertex(&mut g, [0.0, 0.0], &[(90.0, None)]);
        let x = vertex(
            &mut g,
            [15.0, 0.0],
            &[(270.0, None), (90.0, None), (0.0, Some(2))],
        );
        let c = vertex(&mut g, [15.0, 15.0], &[(180.0, Some(x))]);
        let mut m = Metric::new(MetricConfig {
            relax: false,
            ..MetricConfig::default()
        });
        let r = report(9, &[90.0], Some(270.0), [30.0, 0.0]);
        let b = m.arrive(&mut g, leg(a, 90.0, [0.0, 0.0]), &r, 30.0).vertex;
        assert!(![a, x, c].contains(&b), "a new vertex: {g:#?}");
        let to = |v: usize, az: f64| g.v[v].slots[g.slot_near(v, az, 15.0).unwrap()].to;
        assert_eq!(to(a, 90.0), Some(x), "{:#?}", g.v[a].slots);
        assert_eq!(to(x, 90.0), Some(b), "{:#?}", g.v[x].slots);
        assert_eq!(to(b, 270.0), Some(x), "{:#?}", g.v[b].slots);
        assert_eq!(g.missed_found, 1);
    }

    /// Recorded from the real vision on a generated network with 2% missed
    /// crossings (issue 13, `gen-random-20-s4` seed 2, reports 14, 19 and
    /// 36): crossing C (true exits 85, 137, 267, 338) was first reported
    /// with 116, 341 and the way in 270 (two exits seen as one). Later a
    /// leg from D drove through C unreported and was linked through it by
    /// C's exit nearest its bearing, 116. Then a leg from E arrived at C by
    /// 137: that exit is E's, measured, and pointing both ways; the guess
    /// is undone at both ends (before: E's leg was refused, linked one way
    /// after the second try, and the map made a false closure).
    #[test]
    fn a_through_link_a_measured_leg_contradicts_is_undone() {
        let mut g = Graph::default();
        let b = vertex(&mut g, [43.9, 8.9], &[(88.0, Some(1))]);
        let c = vertex(
            &mut g,
            [57.9, 10.0],
            &[(116.0, Some(2)), (341.0, None), (270.0, Some(b))],
        );
        let d = vertex(
            &mut g,
            [75.3, 12.0],
            &[(211.0, Some(3)), (262.0, Some(c)), (328.0, None)],
        );
        let e = vertex(&mut g, [66.8, 0.0], &[(319.0, None), (35.0, Some(d))]);
        assert_eq!((b, c, d, e), (0, 1, 2, 3));
        g.v[c].slots[0].through = true;
        g.v[d].slots[1].through = true;
        let mut m = Metric::new(MetricConfig::default());
        let leg = leg(e, 319.0, [66.8, 0.0]);
        let r = report(36, &[85.0, 267.0, 338.0], Some(137.0), [58.0, 9.3]);
        let placed = m.arrive(&mut g, leg, &r, 13.0);
        assert_eq!(placed.vertex, c, "{g:#?}");
        let to = |v: usize, az: f64| g.v[v].slots[g.slot_near(v, az, 15.0).unwrap()].to;
        assert_eq!(to(c, 137.0), Some(e), "{:#?}", g.v[c].slots);
        assert_eq!(to(e, 319.0), Some(c), "{:#?}", g.v[e].slots);
        assert_eq!(to(d, 262.0), None, "the guess undone: {:#?}", g.v[d].slots);
        assert_eq!(to(c, 85.0), None, "{:#?}", g.v[c].slots);
        // A link that was measured is not a guess: the same leg is refused.
        let mut g2 = Graph::default();
        let b = vertex(&mut g2, [43.9, 8.9], &[(88.0, Some(1))]);
        vertex(
            &mut g2,
            [57.9, 10.0],
            &[(116.0, Some(2)), (341.0, None), (270.0, Some(b))],
        );
        vertex(
            &mut g2,
            [75.3, 12.0],
            &[(211.0, Some(3)), (262.0, Some(1)), (328.0, None)],
        );
        vertex(&mut g2, [66.8, 0.0], &[(319.0, None), (35.0, Some(2))]);
        m.arrive(&mut g2, leg, &r, 13.0);
        assert_eq!(g2.v[2].slots[1].to, Some(1), "{:#?}", g2.v[2].slots);
        assert_eq!(
            g2.v[3].slots[0].to, None,
            "driven again: {:#?}",
            g2.v[3].slots
        );
    }

    /// Recorded from the real vision on a generated tree with 2% missed
    /// crossings (issue 13, `gen-tree-50-s4` seed 2, reports 18-31): the
    /// leg from A (exits 172, 330, 75) by 330 drove through a corridor
    /// crossing X unreported and was linked to B (exits 151, 80) 21.8 m
    /// away. The next leg from B along that edge found X 13.5 m on, its
    /// way in (262) pointing back at B and its other exit (161) on at A,
    /// 5.4 m off the straight line from A to B (the path bends 80 degrees
    /// at X). The edge is split at X (before: the leg was left unlinked,
    /// the map fell into two parts and the run never ended).
    #[test]
    fn a_crossing_found_along_a_known_edge_splits_it_where_the_path_bends() {
        // A and B, the edge between them recorded by the leg through X.
        let edge = || {
            let mut g = Graph::default();
            let a = vertex(
                &mut g,
                [16.7, -53.3],
                &[(172.0, None), (330.0, Some(1)), (75.0, None)],
            );
            let b = vertex(&mut g, [-2.4, -42.9], &[(151.0, None), (80.0, Some(0))]);
            (g, a, b)
        };
        let (mut g, a, b) = edge();
        g.v[a].slots[1].measure([-19.1, 10.4]);
        g.v[b].slots[1].measure([19.1, -10.4]);
        let mut m = Metric::new(MetricConfig {
            relax: false,
            ..MetricConfig::default()
        });
        let r = report(31, &[161.0], Some(262.0), [10.8, -40.9]);
        let x = m
            .arrive(&mut g, leg(b, 80.0, [-2.4, -42.9]), &r, 13.6)
            .vertex;
        assert_eq!(x, 2, "a new vertex: {g:#?}");
        let to = |g: &Graph, v: usize, az: f64| g.v[v].slots[g.slot_near(v, az, 15.0).unwrap()].to;
        assert_eq!(to(&g, b, 80.0), Some(x), "{:#?}", g.v[b].slots);
        assert_eq!(to(&g, x, 262.0), Some(b), "{:#?}", g.v[x].slots);
        assert_eq!(to(&g, x, 161.0), Some(a), "{:#?}", g.v[x].slots);
        assert_eq!(to(&g, a, 330.0), Some(x), "{:#?}", g.v[a].slots);
        assert_eq!(g.missed_found, 1, "X was driven through unreported");
        // The link on to A is inferred, not measured: a measured leg that
        // contradicts it undoes it.
        let on = &g.v[x].slots[g.slot_near(x, 161.0, 15.0).unwrap()];
        assert!(on.through, "{on:?}");
        // It carries the rest of the edge's measured displacement, so that
        // the loops the edge closed stay closed.
        let d = on.delta_m.expect("the rest of the edge");
        assert!(
            (d[0] - 5.9).abs() < 1e-9 && (d[1] + 12.4).abs() < 1e-9,
            "{d:?}"
        );
        // A new crossing whose other exit does not lead on toward A (64
        // degrees off the bearing) is not on the edge: the edge stays.
        let (mut g, a, b) = edge();
        let r = report(31, &[100.0], Some(262.0), [10.8, -33.0]);
        let x = m
            .arrive(&mut g, leg(b, 80.0, [-2.4, -42.9]), &r, 13.6)
            .vertex;
        assert_eq!(to(&g, a, 330.0), Some(b), "{:#?}", g.v[a].slots);
        assert_eq!(to(&g, x, 100.0), None, "{:#?}", g.v[x].slots);
        assert_eq!(g.missed_found, 0);
    }

    /// `sharpest_turn` takes the unexplored exit farthest from straight on
    /// (the way in counts 180 degrees), whatever the seed; `random` takes
    /// each of them for some seed.
    #[test]
    fn the_sharpest_turn_is_taken_first() {
        use rand::SeedableRng;
        let mut g = Graph::default();
        let back = vertex(&mut g, [0.0, -15.0], &[(0.0, Some(1))]);
        let at = vertex(
            &mut g,
            [0.0, 0.0],
            &[
                (180.0, Some(back)),
                (10.0, None),
                (95.0, None),
                (300.0, None),
            ],
        );
        let open = g.unexplored(at);
        assert_eq!(open, vec![1, 2, 3]);
        let pick = |order: ExitOrder, entry: Option<f64>, seed: u64| {
            let m = Metric::new(MetricConfig {
                exit_order: order,
                ..MetricConfig::default()
            });
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            m.choose(&g, &mut rng, at, &open, entry, 0.0)
        };
        for seed in 0..20 {
            assert_eq!(pick(ExitOrder::SharpestTurn, Some(180.0), seed), 2);
        }
        let mut seen: Vec<usize> = (0..40)
            .map(|seed| pick(ExitOrder::Random, Some(180.0), seed))
            .collect();
        seen.sort_unstable();
        seen.dedup();
        assert_eq!(seen, vec![1, 2, 3]);
        // The way in still unexplored (the first crossing) comes first.
        let sharpest = Metric::new(MetricConfig {
            exit_order: ExitOrder::SharpestTurn,
            ..MetricConfig::default()
        });
        let first = vertex(
            &mut g,
            [50.0, 0.0],
            &[(90.0, None), (200.0, None), (270.0, None)],
        );
        let open = g.unexplored(first);
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let k = sharpest.choose(&g, &mut rng, first, &open, Some(270.0), 0.0);
        assert_eq!(g.v[first].slots[k].azimuth_deg, 270.0);
    }

    /// Turn and outward: of two exits turning equally sharply, the one
    /// pointing away from the first crossing first; a gentler turn
    /// pointing away loses to both.
    #[test]
    fn turning_alike_the_exit_pointing_away_from_the_first_crossing_is_taken_first() {
        use rand::SeedableRng;
        let mut g = Graph::default();
        let first = vertex(&mut g, [0.0, 0.0], &[(0.0, None)]);
        let east = vertex(&mut g, [15.0, 20.0], &[(270.0, None)]);
        let at = vertex(
            &mut g,
            [0.0, 20.0],
            &[
                (90.0, Some(east)),
                (0.0, None),
                (180.0, None),
                (300.0, None),
            ],
        );
        assert_eq!(first, 0);
        let open = g.unexplored(at);
        assert_eq!(open, vec![1, 2, 3]);
        let m = Metric::new(MetricConfig {
            exit_order: ExitOrder::TurnAndOutward,
            ..MetricConfig::default()
        });
        for seed in 0..20 {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            // Came in from the east: north and south both turn 90 degrees.
            assert_eq!(m.choose(&g, &mut rng, at, &open, Some(90.0), 0.0), 1);
        }
    }
}
