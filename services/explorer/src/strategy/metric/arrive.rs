//! An arrival placed and its leg linked ([`MetricMap::arrive`]), in steps.

use super::MetricMap;
use crate::model::{SlotId, VertexId};
use crate::strategy::{dist, vec2, Leg, Report};
use vtm_geom::geometry::{azimuth_diff_deg, bearing_deg};

/// A leg arriving farther than this off the unexplored exit it was sent
/// to (degrees, the bearing from the crossing left to the arrival) may
/// have left by another exit ([`MetricMap::departed_by`]).
const DEPARTED_OFF_DEG: f64 = 30.0;
/// ... when another unexplored exit points within this of the arrival,
const DEPARTED_FIT_DEG: f64 = 10.0;
/// ... next to the one it was sent to and within this of it (degrees).
const DEPARTED_NEIGHBOUR_DEG: f64 = 60.0;

impl MetricMap<'_> {
    /// Places an arrival by odometry and compass (the nearest vertex within
    /// the drift gate whose exits fit, else a new vertex) and links the leg
    /// it ended, checked against the map geometry.
    pub(super) fn arrive(&mut self, leg: Leg, r: &Report, travelled: f64) -> VertexId {
        let (exits, entry, odom, base_seen) = (r.exits, r.entry, r.odom_m, r.base_seen);
        let u = self.g.find(leg.from);
        let up = self.g[u].pos;
        let est = [
            up[0] + odom[0] - leg.odom_m[0],
            up[1] + odom[1] - leg.odom_m[1],
        ];
        let ku = self.slot_or_add(u, leg.azimuth_deg);
        let ku = self.departed_by(u, ku, est);
        self.passed_dead_end(u, ku, r, est);
        let expected = self.expected(u, ku, est, travelled);
        let v = self.place_arrival(u, est, r, expected, travelled);
        let fresh = self.g[v].reports == 0;
        let seen: Vec<f64> = exits.iter().copied().chain(entry).collect();
        if !fresh && !base_seen && self.dead_end_short_of(v, est, &seen) {
            self.move_dead_end(v, est);
        }
        let kv = self.observe_report(v, u, r, &seen, expected == Some(v));
        self.count_report(v, fresh, est);
        let measured = [odom[0] - leg.odom_m[0], odom[1] - leg.odom_m[1]];
        if fresh && !base_seen {
            if let Some(kv) = kv {
                self.found_on_edge(u, ku, v, kv, measured);
            }
        }
        let duration_s = (leg.time_ns > 0 && r.time_ns > leg.time_ns)
            .then(|| (r.time_ns - leg.time_ns) as f64 * 1e-9);
        self.link_leg(u, ku, v, kv, measured, duration_s);
        v
    }

    /// The vertex an arrival at `est` (from `u`) is: the base when vision
    /// sees it, else the vertex `expected` along a known edge, else a known
    /// vertex whose exits fit ([`Self::associate`]), else a new vertex.
    fn place_arrival(
        &mut self,
        u: VertexId,
        est: [f64; 2],
        r: &Report,
        expected: Option<VertexId>,
        travelled: f64,
    ) -> VertexId {
        let (exits, entry, base_seen) = (r.exits, r.entry, r.base_seen);
        let base = self.g.base.map(|b| self.g.find(b));
        match (base_seen, base) {
            (true, Some(b)) => b,
            (true, None) => self.g.add_vertex(est, true),
            (false, _) => {
                if let Some(w) =
                    expected.or_else(|| self.associate(u, est, exits, entry, travelled))
                {
                    // Within the gate: a loop closed beyond it here holds.
                    self.g[w].loop_unconfirmed_m = None;
                    return w;
                }
                let seen: Vec<f64> = exits.iter().copied().chain(entry).collect();
                if let Some((w, beyond_m)) =
                    self.associate_wide(u, est, &seen, entry.is_some(), travelled)
                {
                    self.g[w].loop_unconfirmed_m = Some(beyond_m);
                    return w;
                }
                self.explain_new(u, est, &seen, travelled);
                self.g.add_vertex(est, false)
            }
        }
    }

    /// The dead end `v` was a crossing seen short of it, now reported at
    /// `est` ([`Self::dead_end_short_of`]).
    fn move_dead_end(&mut self, v: VertexId, est: [f64; 2]) {
        // The dead end was this crossing, seen short of it: the crossing
        // is where it is now, and the leg to the dead end measured a
        // shorter way than the edge (forget it for the relaxation).
        self.g[v].pos = est;
        self.g[v].weight = 1.0;
        let only = SlotId::FIRST;
        let x = self.g.find(self.g[v].slots[only].to.unwrap_or(v));
        self.g[v].slots[only].delta_m = None;
        self.g[v].slots[only].delta_n = 0;
        for k in self.g[x].slots.ids() {
            if self.g[x].slots[k].to.map(|t| self.g.find(t)) == Some(v) {
                let s = &mut self.g[x].slots[k];
                (s.delta_m, s.delta_n) = (None, 0);
            }
        }
    }

    /// Observes the report's azimuths `seen` (its exits, then the way in)
    /// at `v`, reached from `u` (`along_edge`: by the known edge that leads
    /// there); returns the slot of `v` the robot came in by, if any.
    fn observe_report(
        &mut self,
        v: VertexId,
        u: VertexId,
        r: &Report,
        seen: &[f64],
        along_edge: bool,
    ) -> Option<SlotId> {
        let (exits, entry) = (r.exits, r.entry);
        let tol = self.cfg.precision_deg;
        // The report's azimuths (exits, then the way in) matched one to one
        // with the known slots, within the matching tolerance: a crossing
        // seen from another side shows its exits at other azimuths when its
        // paths curve (seen: 25 degrees apart on a generated garden).
        // Along a known edge the way in is that edge's slot here, whatever
        // its azimuth: a crossing first reported short of its centre shows
        // its exits tens of degrees off (seen: 35), and the way in, seen
        // along the path driven, is measured where the path ends.
        let back = match (entry, along_edge) {
            (Some(en), true) => self.back_slot(v, u, en),
            _ => None,
        };
        let matched = match back {
            Some(kb) => {
                let mut m = self.assign(v, exits, Some(kb)).0;
                m.push(Some(kb));
                m
            }
            None => self.assign(v, seen, None).0,
        };
        let mut kv = None;
        for (i, (&a, m)) in seen.iter().zip(matched).enumerate() {
            let k = match m {
                Some(k) => {
                    self.g[v].slots[k].observe(a);
                    Some(k)
                }
                None => self.g.observe_slot(v, a, tol, entry),
            };
            if i == exits.len() {
                kv = Some(k.unwrap_or_else(|| self.slot_or_add(v, a)));
            }
        }
        kv
    }

    /// Counts a report of `v` at `est`: a known vertex moves toward it.
    fn count_report(&mut self, v: VertexId, fresh: bool, est: [f64; 2]) {
        let vx = &mut self.g[v];
        vx.reports += 1;
        if !fresh && !vx.base {
            let w = vx.weight.min(4.0);
            for (p, e) in vx.pos.iter_mut().zip(est) {
                *p = (*p * w + e) / (w + 1.0);
            }
            vx.weight += 1.0;
        }
    }

    /// Links the leg from `u.ku` to `v.kv` (its `measured` displacement,
    /// driven in `duration_s`), splits the edges `v` lies on, fuses slots
    /// and refits the vertex positions to every leg
    /// ([`Graph::relax`](crate::model::Graph::relax), the pose-graph fit).
    fn link_leg(
        &mut self,
        u: VertexId,
        ku: SlotId,
        v: VertexId,
        kv: Option<SlotId>,
        measured: [f64; 2],
        duration_s: Option<f64>,
    ) {
        let driven = self.g[u].slots[ku].traversals;
        self.connect(u, ku, v, kv, measured, duration_s);
        if self.g[u].slots[ku].traversals == driven {
            // Driven out by it even when the leg was not linked (so that
            // an edge driven again to verify it is not driven for ever).
            self.g[u].slots[ku].traversals += 1;
        }
        self.split_through(v);
        self.dedupe_slots(v);
        self.dedupe_slots(u);
        self.splice_straight(Some(v));
        if self.cfg.relax {
            let anchor = self.g.base.unwrap_or(VertexId::FIRST);
            self.g.relax(self.g.find(anchor));
        }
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
    fn departed_by(&self, u: VertexId, ku: SlotId, est: [f64; 2]) -> SlotId {
        let vu = &self.g[u];
        if vu.slots[ku].to.is_some() || dist(vu.pos, est) < self.cfg.r_min_m {
            return ku;
        }
        let b = bearing_deg(vec2(vu.pos), vec2(est));
        let off = |k: SlotId| azimuth_diff_deg(vu.slots[k].azimuth_deg, b).abs();
        if off(ku) <= DEPARTED_OFF_DEG {
            return ku;
        }
        // Vision confuses neighbouring exits only: no slot between them.
        let from_ku =
            |k: SlotId| azimuth_diff_deg(vu.slots[k].azimuth_deg, vu.slots[ku].azimuth_deg).abs();
        let neighbour = |k: SlotId| {
            let (lo, hi) = (vu.slots[ku].azimuth_deg, vu.slots[k].azimuth_deg);
            let d = azimuth_diff_deg(hi, lo);
            vu.slots.ids().all(|j| {
                let dj = azimuth_diff_deg(vu.slots[j].azimuth_deg, lo);
                j == k || j == ku || dj.signum() != d.signum() || dj.abs() > d.abs()
            })
        };
        (vu.slots.ids())
            .filter(|&k| k != ku && vu.slots[k].to.is_none() && off(k) < DEPARTED_FIT_DEG)
            .filter(|&k| from_ku(k) < DEPARTED_NEIGHBOUR_DEG && neighbour(k))
            .min_by(|&a, &b| off(a).total_cmp(&off(b)))
            .unwrap_or(ku)
    }

    /// The vertex a known edge leads to, when the leg drove along it and
    /// the arrival is where that vertex is (within the drift gate): it is
    /// that vertex, whatever exits vision reported this time. Without this,
    /// one bad report made a duplicate that the map then routed to for
    /// ever (seen in the real pipeline after a vision restart: a crossing
    /// reported once with two of its three exits fused into one).
    pub(super) fn expected(
        &self,
        u: VertexId,
        ku: SlotId,
        est: [f64; 2],
        travelled: f64,
    ) -> Option<VertexId> {
        let t = self.g.find(self.g[u].slots[ku].to?);
        let gate = self.cfg.r_min_m + self.cfg.drift_frac * travelled;
        (t != u && !self.g[t].base && dist(self.g[t].pos, est) < gate).then_some(t)
    }
}
