//! Exits and slots: a report's azimuths matched one to one with a vertex's
//! slots, slots fused, and the slot pointing toward a vertex.

use super::MetricMap;
use crate::model::{Slot, SlotId, VertexId};
use crate::strategy::vec2;
use vtm_geom::geometry::{azimuth_diff_deg, bearing_deg, wrap_deg};

impl MetricMap<'_> {
    /// Fuses slots of `v` of one type (azimuth noise can open a second slot
    /// for an exit before the first one's mean settles) unless they lead
    /// to different vertices.
    pub(super) fn dedupe_slots(&mut self, v: VertexId) {
        let tol = self.cfg.precision_deg;
        loop {
            let slots = &self.g[v].slots;
            let mut pair = None;
            'find: for (i, a) in slots.enumerate() {
                for (j, b) in slots.enumerate().filter(|&(j, _)| j > i) {
                    let (same_to, both_to) = match (a.to, b.to) {
                        (Some(x), Some(y)) => {
                            let same = self.g.find(x) == self.g.find(y);
                            (same, same && self.ways_back(self.g.find(x), v) < 2)
                        }
                        _ => (true, false),
                    };
                    let diff = azimuth_diff_deg(a.azimuth_deg, b.azimuth_deg).abs();
                    // Two exits of one side leading to one vertex, which one
                    // exit leads back from: a phantom exit vision saw once
                    // beside a real one, driven along it. Two paths between
                    // one pair enter the far end by two exits.
                    let wide = both_to && diff < self.cfg.geometry_tol_deg;
                    if same_to && diff < tol || wide {
                        pair = Some((i, j, wide));
                        break 'find;
                    }
                }
            }
            let Some((i, j, wide)) = pair else { return };
            let b = self.g[v].slots.remove(j);
            let a = &mut self.g[v].slots[i];
            if !wide {
                a.spread_with(&b);
            }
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
            a.back = a.back.fuse(b.back);
            a.traversals += b.traversals;
        }
    }

    /// How many of `x`'s slots lead to `v` (by their vertices' roots).
    fn ways_back(&self, x: VertexId, v: VertexId) -> usize {
        let v = self.g.find(v);
        self.g[x]
            .slots
            .iter()
            .filter(|s| s.to.is_some_and(|t| self.g.find(t) == v))
            .count()
    }

    /// The slot of `v` of the type of `az`, added when there is none (an
    /// exit the robot drove through is real even if it was refuted before).
    pub(super) fn slot_or_add(&mut self, v: VertexId, az: f64) -> SlotId {
        let tol = self.cfg.precision_deg;
        if let Some(k) = self.g.slot_near(v, az, tol) {
            return k;
        }
        self.g.unrefute(v, az, tol);
        self.g[v].slots.push(Slot::new(az))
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
    pub(super) fn assign(
        &self,
        w: VertexId,
        seen: &[f64],
        except: Option<SlotId>,
    ) -> (Vec<Option<SlotId>>, usize) {
        let idx: Vec<SlotId> = (self.g[w].slots.ids())
            .filter(|&k| Some(k) != except)
            .collect();
        let slots: Vec<f64> = idx
            .iter()
            .map(|&k| self.g[w].slots[k].azimuth_deg)
            .collect();
        let of: Vec<Option<SlotId>> = match_one_to_one(seen, &slots, self.cfg.match_tol_deg)
            .into_iter()
            .map(|m| m.map(|i| idx[i]))
            .collect();
        let matched = of.iter().flatten().count();
        (of, seen.len() + slots.len() - 2 * matched)
    }

    /// The slot of `v` leading back to `u` that a way in at `entry_deg`
    /// came through: the nearest to it within the geometry tolerance (two
    /// paths may join the same pair of crossings).
    pub(super) fn back_slot(&self, v: VertexId, u: VertexId, entry_deg: f64) -> Option<SlotId> {
        let u = self.g.find(u);
        self.g[v]
            .slots
            .enumerate()
            .filter(|(_, s)| s.to.map(|t| self.g.find(t)) == Some(u))
            .map(|(k, s)| (azimuth_diff_deg(s.azimuth_deg, entry_deg).abs(), k))
            .filter(|(d, _)| *d < self.cfg.geometry_tol_deg)
            .min_by(|a, b| a.0.total_cmp(&b.0))
            .map(|(_, k)| k)
    }

    /// The slot of `x` pointing toward `y`: the one already leading there,
    /// else the free one nearest the bearing within the geometry tolerance.
    pub(super) fn slot_toward(&self, x: VertexId, y: VertexId) -> Option<SlotId> {
        let slots = &self.g[x].slots;
        if let Some(k) = slots.position(|s| s.to.map(|t| self.g.find(t)) == Some(y)) {
            return Some(k);
        }
        let b = bearing_deg(vec2(self.g[x].pos), vec2(self.g[y].pos));
        let mut best: Option<(f64, SlotId)> = None;
        for (k, s) in slots.enumerate() {
            let d = azimuth_diff_deg(s.azimuth_deg, b).abs();
            if s.to.is_none() && d < self.cfg.geometry_tol_deg && best.is_none_or(|(bd, _)| d < bd)
            {
                best = Some((d, k));
            }
        }
        best.map(|(_, k)| k)
    }

    /// Whether slot `k` of `x` may lead straight to `y`.
    pub(super) fn points_at(&self, x: VertexId, k: SlotId, y: VertexId) -> bool {
        let b = bearing_deg(vec2(self.g[x].pos), vec2(self.g[y].pos));
        azimuth_diff_deg(self.g[x].slots[k].azimuth_deg, b).abs() < self.cfg.geometry_tol_deg
    }
}

/// The best one-to-one matching of azimuths `a` to azimuths `b` within
/// `tol` degrees: the most pairs, then the least sum of squared
/// differences. Exhaustive branch and bound; beyond 9 azimuths on a side
/// (no crossing has so many) it falls back to nearest pairs first.
pub(super) fn match_one_to_one(a: &[f64], b: &[f64], tol: f64) -> Vec<Option<usize>> {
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

/// The branch and bound of [`match_one_to_one`]: `cost[i][k]`, the squared
/// difference of azimuths `i` and `k` when within the tolerance; the
/// matching so far (`cur`, `used`) and the best one found.
struct Search<'c> {
    cost: &'c [Vec<Option<f64>>],
    cur: Vec<Option<usize>>,
    used: Vec<bool>,
    best: (usize, f64),
    best_of: Vec<Option<usize>>,
}

impl Search<'_> {
    /// Matches azimuths `i..` given `n` pairs of cost `c` before them.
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
