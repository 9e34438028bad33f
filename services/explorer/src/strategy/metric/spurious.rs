//! Vertices the map found to be no crossing: a spurious report (vision
//! saw side exits that are not there) leaves, once its side exits are
//! refuted, a vertex with two exits straight through, which the map
//! contract never makes a vertex (`vtm_geom::contract`): it is spliced
//! out of the edge it lies on. A dead end reported on an edge already
//! driven through is spurious (the robot turned back on the edge), and so
//! is a dead end seen once that a later leg drives past.

use super::MetricMap;
use crate::model::{SlotId, VertexId};
use crate::strategy::{dist, vec2, Leg, Report};
use vtm_geom::geometry::{azimuth_diff_deg, bearing_deg};

/// A dead end on a known edge lies on the straight way along it: its
/// bearing from the crossing left within this of the edge's (degrees).
const ALONG_DEG: f64 = 20.0;

impl MetricMap<'_> {
    /// Splices out every vertex but `keep` (the one the robot is at) that
    /// is not the base, has exactly two exits, both explored to other
    /// vertices, turning by less than `straight_tol_deg` from straight on:
    /// its two neighbours are linked to each other, the measured
    /// displacements and lengths added.
    pub(super) fn splice_straight(&mut self, keep: Option<VertexId>) {
        for x in self.g.alive().collect::<Vec<_>>() {
            if Some(x) != keep && self.g[x].alive {
                self.splice(x);
            }
        }
    }

    /// Splices out `x` when it is a straight pass (see
    /// [`Self::splice_straight`]); `true` when it was.
    fn splice(&mut self, x: VertexId) -> bool {
        let vx = &self.g[x];
        let [s0, s1] = vx.slots.as_slice() else {
            return false;
        };
        let turn = 180.0 - azimuth_diff_deg(s0.azimuth_deg, s1.azimuth_deg).abs();
        if vx.base || turn >= self.cfg.straight_tol_deg {
            return false;
        }
        let (Some(a), Some(b)) = (s0.to.map(|t| self.g.find(t)), s1.to.map(|t| self.g.find(t)))
        else {
            return false;
        };
        if a == x || b == x || a == b {
            return false;
        }
        let (Some(ka), Some(kb)) = (self.only_link(a, x), self.only_link(b, x)) else {
            return false;
        };
        let (s0, s1) = (s0.clone(), s1.clone());
        let sum = |p: Option<[f64; 2]>, q: Option<[f64; 2]>| Some([p?[0] + q?[0], p?[1] + q?[1]]);
        let len = s0.length_m.zip(s1.length_m).map(|(p, q)| p + q);
        // a -> x is the reverse of x's slot s0; x -> b is s1.
        let rev = |d: Option<[f64; 2]>| d.map(|d| [-d[0], -d[1]]);
        let ab = sum(rev(s0.delta_m), s1.delta_m);
        for (p, kp, q, d, n) in [
            (a, ka, b, ab, s0.delta_n.min(s1.delta_n)),
            (b, kb, a, rev(ab), s0.delta_n.min(s1.delta_n)),
        ] {
            let s = &mut self.g[p].slots[kp];
            s.to = Some(q);
            s.length_m = len.or(s.length_m);
            (s.delta_m, s.delta_n) = if d.is_some() {
                (d, n.max(1))
            } else {
                (None, 0)
            };
            s.through = s0.through || s1.through;
            s.suspect = s.suspect.max(s0.suspect).max(s1.suspect);
            s.back = s.back.fuse(s0.back).fuse(s1.back);
        }
        tracing::info!(
            vertex = x.index(),
            a = a.index(),
            b = b.index(),
            "a vertex straight through with no side exit: spliced out"
        );
        self.g.spurious_found += 1;
        self.g.remove(x);
        true
    }

    /// The one slot of `p` leading to `x`, if exactly one does.
    fn only_link(&self, p: VertexId, x: VertexId) -> Option<SlotId> {
        let mut it = (self.g[p].slots.ids())
            .filter(|&k| self.g[p].slots[k].to.map(|t| self.g.find(t)) == Some(x));
        let k = it.next()?;
        it.next().is_none().then_some(k)
    }
}

impl MetricMap<'_> {
    /// A dead end reported on a leg along an edge already driven through
    /// (`u.ku` leads to `t`), farther than the drift gate from `t`: vision
    /// saw an end that is not there and turned back. The robot is on the
    /// edge heading back to `u`, as if short of `t` on its way to `u`:
    /// `t` and the robot's offset from it, the map unchanged.
    pub(super) fn end_on_known_edge(
        &mut self,
        leg: Leg,
        r: &Report,
        travelled: f64,
    ) -> Option<(VertexId, [f64; 2])> {
        let ([], Some(_), false) = (r.exits, r.entry, r.base_seen) else {
            return None;
        };
        let u = self.g.find(leg.from);
        let ku = self
            .g
            .slot_near(u, leg.azimuth_deg, self.cfg.precision_deg)?;
        let su = &self.g[u].slots[ku];
        let t = self.g.find(su.to?);
        // Driven and measured, and the only way out of `u` that way.
        let tol = self.cfg.match_tol_deg;
        let alone = self.g[u]
            .slots
            .enumerate()
            .all(|(k, s)| k == ku || azimuth_diff_deg(s.azimuth_deg, leg.azimuth_deg).abs() >= tol);
        if su.delta_n == 0 || su.through || !alone {
            return None;
        }
        let up = self.g[u].pos;
        let est = [
            up[0] + r.odom_m[0] - leg.odom_m[0],
            up[1] + r.odom_m[1] - leg.odom_m[1],
        ];
        let gate = self.cfg.r_min_m + self.cfg.drift_frac * travelled;
        let pt = self.g[t].pos;
        let (pu, pe, ptv) = (vec2(up), vec2(est), vec2(pt));
        let along = dist(up, est) < dist(up, pt)
            && azimuth_diff_deg(bearing_deg(pu, pe), bearing_deg(pu, ptv)).abs() < ALONG_DEG;
        if t == u || self.g[t].slots.len() < 2 || dist(pt, est) < gate || !along {
            return None;
        }
        tracing::info!(
            vertex = t.index(),
            "a dead end reported on an edge driven through: spurious"
        );
        self.g.spurious_found += 1;
        Some((t, [est[0] - pt[0], est[1] - pt[1]]))
    }

    /// A leg by `u.ku`, which leads to a dead end `d` seen once, arrived
    /// at a crossing (exits reported) or farther from `u` than `d` is by
    /// the drift gate: the dead end was spurious (vision turned back
    /// mid-path). `d` is removed and `u.ku` is free for this leg.
    pub(super) fn passed_dead_end(&mut self, u: VertexId, ku: SlotId, r: &Report, est: [f64; 2]) {
        let Some(d) = self.g[u].slots[ku].to.map(|t| self.g.find(t)) else {
            return;
        };
        let vd = &self.g[d];
        if d == u || vd.base || vd.reports != 1 || vd.slots.len() != 1 || r.base_seen {
            return;
        }
        let up = self.g[u].pos;
        let gate = self.cfg.r_min_m;
        if r.exits.is_empty() && dist(up, est) < dist(up, vd.pos) + gate {
            return;
        }
        tracing::info!(
            vertex = d.index(),
            "a dead end seen once driven past: spurious"
        );
        self.g.spurious_found += 1;
        self.g[u].slots[ku].unlink();
        self.g.remove(d);
    }
}
