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
//! a leg whose exits do not point at each other is linked when its
//! duration, at the pace of the legs that fitted, makes it a path that
//! curves between a known crossing's exits (shorter than the corner a
//! crossing driven through would make), else left unexplored once and
//! driven again (`curve`). Straight-through degree-2 reports are
//! driven on as possible spurious crossings ([`ErrorModel::pass_through`]),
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
//! ([`ErrorModel::doubts`]: a driven exit seen once in three reports or more,
//! a leg linked against the map, an edge the relaxed map does not fit) and
//! how likely it is to have every exit ([`ErrorModel::confidence`]).
//! Verification before completing: `verify_long_legs` (on) drives again
//! every edge driven once that is much longer than the median edge (a
//! crossing driven through unreported joins two edges into one),
//! `verify_dead_ends` (on) the short dead ends seen once (and every one once a
//! spurious report was found, or always with `verify_every_dead_end`:
//! vision can turn back at a crossing it did not resolve); optional,
//! `verify_once_seen` revisits once-seen two-exit crossings,
//! `verify_confidence` the least-reported vertices until the confidence
//! reaches it.

mod arrive;
mod associate;
mod back;
mod config;
mod copy;
mod curve;
mod exits;
mod link;
mod spurious;

/// Whether the reports placed at `vx` are enough and all agree
/// ([`MetricConfig::uncertain_agreeing_reports`]).
fn reports_agree(cfg: &MetricConfig, vx: &crate::model::Vertex) -> bool {
    let n = cfg.uncertain_agreeing_reports;
    n > 0
        && vx.reports >= n
        && vx.refuted.is_empty()
        && vx
            .slots
            .iter()
            .all(|s| s.seen == vx.reports && s.spread_deg <= 0.5 * cfg.precision_deg)
}

#[cfg(test)]
mod tests;
mod verify;

pub use config::{ExitOrder, MetricConfig, TURN_OUTWARD_WEIGHT};

use super::{dist, vec2, ErrorModel, ExplorerConfig, Leg, PassThrough, Placed, Report, Strategy};
use crate::model::{BackCheck, Graph, Slot, SlotId, VertexId};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use vtm_geom::geometry::{azimuth_diff_deg, bearing_deg};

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
        at: VertexId,
        open: &[SlotId],
        entry_deg: Option<f64>,
        _since_base_s: f64,
    ) -> SlotId {
        let az = |k: SlotId| g[at].slots[k].azimuth_deg;
        // How sharp a turn from straight on (degrees; 180 back the way in).
        let turn =
            |k: SlotId| entry_deg.map_or(0.0, |en| azimuth_diff_deg(az(k), en + 180.0).abs());
        let score: Box<dyn Fn(SlotId) -> f64> = match self.cfg.exit_order {
            ExitOrder::Random => return super::uniform(rng, open),
            ExitOrder::SharpestTurn if entry_deg.is_none() => return super::uniform(rng, open),
            ExitOrder::SharpestTurn => Box::new(turn),
            ExitOrder::TurnAndOutward => {
                let (here, first) = (g[at].pos, g[g.find(VertexId::FIRST)].pos);
                // How far the exit points away from the first crossing
                // (degrees; 180 straight away, 0 at the first crossing).
                let outward = move |k: SlotId| {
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
        let first: Vec<SlotId> = open
            .iter()
            .copied()
            .filter(|&k| score(k) >= best - 1e-9)
            .collect();
        super::uniform(rng, &first)
    }

    fn arrive(&mut self, g: &mut Graph, leg: Leg, r: &Report, travelled_m: f64) -> Placed {
        let mut m = MetricMap { g, cfg: &self.cfg };
        let back = m.back_leg(&leg, r);
        let short = m.end_on_known_edge(leg, r, travelled_m);
        let short = short.or_else(|| m.short_of_crossing(leg, r, travelled_m));
        let (vertex, short_of_m) = match short {
            Some((w, short_of_m)) => (w, Some(short_of_m)),
            None => (m.arrive(leg, r, travelled_m), None),
        };
        if let Some(b) = back {
            m.check_back(b, vertex);
        }
        // The leg joined both ends: either may now show a copy.
        let vertex = m.close_copy(vertex, travelled_m);
        m.close_copy(leg.from, travelled_m);
        let vertex = m.g.find(vertex);
        Placed {
            vertex,
            base_merge: false,
            short_of_m,
        }
    }
}

impl ErrorModel for Metric {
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

    /// Verification before completion: a vertex reported only once with at
    /// most two exits may hide an exit vision dropped.
    /// With `verify_confidence`, while the map's confidence is below it: a
    /// vertex with the fewest reports (every report of it lowers the
    /// chance that it hides an exit by the factor `report_error_p`).
    fn verify_route(&self, g: &Graph, at: VertexId) -> Option<(SlotId, VertexId)> {
        if self.cfg.verify_once_seen {
            let r = g.route_to(at, |x| {
                g[x].alive && g[x].reports == 1 && g[x].slots.len() == 2
            });
            if r.is_some() {
                return r;
            }
        }
        if self.cfg.verify_long_legs > 0.0 && g.missed_found >= self.cfg.verify_long_legs_after {
            let r = drive_or_route(g, at, &self.long_legs(g));
            if r.is_some() {
                return r;
            }
        }
        if self.cfg.verify_dead_ends {
            let short = self.short_dead_ends(g);
            let r = if g.spurious_found > 0 || self.cfg.verify_every_dead_end {
                g.route_to(at, |x| once_seen_dead_end(g, x))
            } else {
                g.route_to(at, |x| short.contains(&x))
            };
            if r.is_some() {
                return r;
            }
        }
        if self.cfg.verify_unfit_links {
            let r = drive_or_route(g, at, &self.unfit_links_back(g));
            if r.is_some() {
                return r;
            }
        }
        if self.confidence(g) >= self.cfg.verify_confidence {
            return None;
        }
        let fewest = g.alive().filter(|&x| x != at).map(|x| g[x].reports).min()?;
        g.route_to(at, |x| g[x].alive && g[x].reports == fewest)
    }

    /// The product over vertices of `1 - p^reports` (no exit unseen),
    /// times `1 - p` per dead end seen once (vision may have turned back
    /// at an end that is not there), halved per vertex in doubt.
    fn confidence(&self, g: &Graph) -> f64 {
        let p = self.cfg.report_error_p.clamp(0.0, 1.0);
        let exits: f64 = g
            .alive()
            .map(|v| 1.0 - p.powi(g[v].reports.max(1) as i32))
            .product();
        let ends = (1.0 - p).powi(g.alive().filter(|&x| once_seen_dead_end(g, x)).count() as i32);
        let mut doubted: Vec<VertexId> = self.doubts(g).iter().map(|d| g.find(d.0)).collect();
        doubted.dedup();
        exits * ends * 0.5f64.powi(doubted.len() as i32)
    }

    /// The map's own contradictions: an explored exit seen in only one of
    /// at least three reports of its crossing (a phantom exit vision made
    /// once, driven and linked to wherever the robot went), a leg linked
    /// one way after it twice contradicted the map, and an edge whose
    /// measured displacement the relaxed map is farther from than the
    /// drift gate (a loop closed at the wrong vertex, or not closed); and an
    /// exit seen in two reports or more that vision could not find when sent
    /// there (refuted); and a vertex placed or observed by a report vision
    /// made while it could not see well (`Report::uncertain`).
    fn doubts(&self, g: &Graph) -> Vec<(VertexId, String)> {
        let mut out = Vec::new();
        for v in g.alive() {
            let vx = &g[v];
            if vx.uncertain > 0 && !reports_agree(&self.cfg, vx) {
                out.push((
                    v,
                    format!(
                        "placed or seen by {} report(s) made when vision could not see well",
                        vx.uncertain
                    ),
                ));
            }
            if let Some(m) = vx.loop_unconfirmed_m {
                out.push((
                    v,
                    format!("a loop closed here {m:.1} m beyond the drift gate, not seen again"),
                ));
            }
            if self.cfg.doubt_once_seen_dead_ends && once_seen_dead_end(g, v) {
                out.push((v, "dead end seen in one report".to_string()));
            }
            for [a, n] in &vx.refuted_seen {
                if *n >= 2.0 {
                    out.push((
                        v,
                        format!(
                            "exit at {a:.0} deg seen in {n:.0} reports, not found when sent there"
                        ),
                    ));
                }
            }
            for s in &vx.slots {
                out.extend(self.slot_doubts(g, v, s).into_iter().map(|why| (v, why)));
            }
        }
        out
    }

    /// Splices out the vertices found straight through, the one the robot
    /// is at too ([`MetricMap::splice_straight`]).
    fn finish(&self, g: &mut Graph) {
        MetricMap { g, cfg: &self.cfg }.splice_straight(None);
    }

    /// Unexplored exits the map cannot reach (a leg left unlinked): drive
    /// on at random until the map connects them.
    fn unreachable_exit(&self, g: &Graph, rng: &mut ChaCha8Rng, at: VertexId) -> Option<SlotId> {
        let n = g[at].slots.len();
        (n > 0)
            .then(|| rng.gen_range(0..n))
            .and_then(|k| g[at].slots.ids().nth(k))
    }
}

impl Metric {
    /// What the evidence leaves in doubt about the exit `s` of `v` (see
    /// [`ErrorModel::doubts`]).
    fn slot_doubts(&self, g: &Graph, v: VertexId, s: &Slot) -> Vec<String> {
        let mut out = Vec::new();
        let spread = self.cfg.doubt_spread_deg;
        if spread > 0.0 && s.spread_deg > spread {
            out.push(format!(
                "exit at {:.0} deg seen {:.0} deg apart in {} sightings",
                s.azimuth_deg, s.spread_deg, s.seen
            ));
        }
        let Some(t) = s.to.map(|t| g.find(t)) else {
            return out;
        };
        if s.seen <= 1 && g[v].reports >= 3 {
            out.push(format!(
                "exit at {:.0} deg driven but seen in 1 of {} reports",
                s.azimuth_deg, g[v].reports
            ));
        }
        if s.suspect >= 2 && s.back != BackCheck::Confirmed {
            let back = match s.back {
                BackCheck::Refuted => ", not confirmed driven back",
                _ => "",
            };
            out.push(format!(
                "exit at {:.0} deg linked after {} legs that did not fit the map{back}",
                s.azimuth_deg, s.suspect
            ));
        }
        if let Some(d) = s.delta_m {
            let (p, q) = (g[v].pos, g[t].pos);
            let r = ((q[0] - p[0] - d[0]).powi(2) + (q[1] - p[1] - d[1]).powi(2)).sqrt();
            let gate = self.cfg.r_min_m + self.cfg.drift_frac * d[0].hypot(d[1]);
            if r > gate {
                out.push(format!(
                    "edge at {:.0} deg: the map is {r:.1} m off the measured leg (gate {gate:.1} m)",
                    s.azimuth_deg
                ));
            }
        }
        out
    }
}

/// The first step toward driving one of the explored exits `legs` (as
/// (vertex, slot)) again: that exit when the robot is `at` its vertex,
/// else the way to the nearest such vertex.
fn drive_or_route(
    g: &Graph,
    at: VertexId,
    legs: &[(VertexId, SlotId)],
) -> Option<(SlotId, VertexId)> {
    if let Some(&(_, k)) = legs.iter().find(|(v, _)| *v == at) {
        return Some((k, g.find(g[at].slots[k].to.unwrap_or(at))));
    }
    g.route_to(at, |x| legs.iter().any(|(v, _)| *v == x))
}

/// Whether `x` is a dead end (not the base) reported only once.
fn once_seen_dead_end(g: &Graph, x: VertexId) -> bool {
    let v = &g[x];
    v.alive && !v.base && v.reports == 1 && v.slots.len() == 1
}

/// The map as the `default` strategy reads and links it.
struct MetricMap<'a> {
    g: &'a mut Graph,
    cfg: &'a MetricConfig,
}
