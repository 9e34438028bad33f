//! Vertices the map found to be no crossing: a spurious report (vision
//! saw side exits that are not there) leaves, once its side exits are
//! refuted, a vertex with two exits straight through, which the map
//! contract never makes a vertex (`vtm_geom::contract`): it is spliced
//! out of the edge it lies on.

use super::MetricMap;
use vtm_geom::geometry::azimuth_diff_deg;

impl MetricMap<'_> {
    /// Splices out every vertex but `keep` (the one the robot is at) that
    /// is not the base, has exactly two exits, both explored to other
    /// vertices, turning by less than `straight_tol_deg` from straight on:
    /// its two neighbours are linked to each other, the measured
    /// displacements and lengths added.
    pub(super) fn splice_straight(&mut self, keep: usize) {
        for x in self.g.alive().collect::<Vec<_>>() {
            if x != keep && self.g.v[x].alive {
                self.splice(x);
            }
        }
    }

    /// Splices out `x` when it is a straight pass (see
    /// [`Self::splice_straight`]); `true` when it was.
    fn splice(&mut self, x: usize) -> bool {
        let vx = &self.g.v[x];
        let [s0, s1] = &vx.slots[..] else {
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
            let s = &mut self.g.v[p].slots[kp];
            s.to = Some(q);
            s.length_m = len.or(s.length_m);
            (s.delta_m, s.delta_n) = if d.is_some() {
                (d, n.max(1))
            } else {
                (None, 0)
            };
            s.through = s0.through || s1.through;
            s.suspect = s.suspect.max(s0.suspect).max(s1.suspect);
        }
        tracing::info!(
            vertex = x,
            a,
            b,
            "a vertex straight through with no side exit: spliced out"
        );
        let vx = &mut self.g.v[x];
        vx.alive = false;
        vx.slots.clear();
        true
    }

    /// The one slot of `p` leading to `x`, if exactly one does.
    fn only_link(&self, p: usize, x: usize) -> Option<usize> {
        let mut it = (0..self.g.v[p].slots.len())
            .filter(|&k| self.g.v[p].slots[k].to.map(|t| self.g.find(t)) == Some(x));
        let k = it.next()?;
        it.next().is_none().then_some(k)
    }
}
