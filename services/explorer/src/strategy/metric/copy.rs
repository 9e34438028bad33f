//! A part of the map built a second time, shifted, closed onto the first
//! ([`MetricMap::close_copy`]).
//!
//! Round a long loop, dead reckoning can drift farther than any gate that
//! crossings looking alike allow (a generated ring of 32 crossings came
//! back to its first crossing 14.6 m from where it was mapped, after
//! 340 m of legs, and the rest of the run went on a copy of the map,
//! every crossing of the copy shifted by the same 14.6 m). One crossing
//! cannot tell the copy from a look-alike; several joined by the same
//! paths, all shifted alike, can.

use std::collections::HashMap;

use super::MetricMap;
use crate::model::VertexId;
use crate::strategy::dist;
use vtm_geom::geometry::azimuth_diff_deg;

/// The pairs' shifts agree within this (metres): one drift moved the copy.
const COPY_SHIFT_TOL_M: f64 = 4.0;
/// The shift is at most `r_min_m` plus this fraction of the metres of
/// measured legs between the copy and the original (their resistance in
/// the pose graph), and at most [`COPY_MAX_M`].
const COPY_DRIFT_FRAC: f64 = 0.06;
const COPY_MAX_M: f64 = 30.0;
/// The copy's exits lie on the original's, turned by at most this on
/// average (degrees): the compass does not drift, while round a ring a
/// look-alike's exits are turned by the ring's curvature.
const COPY_TURN_TOL_DEG: f64 = 4.0;

impl MetricMap<'_> {
    /// When `v` (just arrived at) and the vertices joined to it by
    /// explored exits are a shifted copy of older vertices, merges the
    /// copy onto them and returns the vertex `v` now is; else `v`.
    ///
    /// A copy: at least `copy_min_pairs` of copied vertices and of
    /// explored exits of a copy and its original leading to one vertex;
    /// every copied vertex's exits matched one to one within
    /// `precision_deg` to its original's, turned by at most
    /// [`COPY_TURN_TOL_DEG`] on average; joined as their originals are (an
    /// explored exit of the copy and the matching one of the original lead
    /// to a copy and its original, or to one vertex, or one is
    /// unexplored); no vertex both a copy and an original; all shifted
    /// alike (within [`COPY_SHIFT_TOL_M`]), beyond the drift gate and by no
    /// more than the drift the legs between them allow; and no other
    /// vertex an original so. The merged vertex is doubted as a loop
    /// closed beyond the gate until an arrival comes to it within the gate.
    pub(super) fn close_copy(&mut self, v: VertexId, travelled: f64) -> VertexId {
        let min_pairs = self.cfg.copy_min_pairs as usize;
        let v = self.g.find(v);
        if min_pairs == 0 || self.g[v].base {
            return v;
        }
        let found: Vec<(VertexId, Copy)> = (self.g.alive())
            .filter(|&w| w != v && !self.g[w].base)
            .filter_map(|w| self.copy_of(v, w).map(|c| (w, c)))
            .filter(|(_, c)| c.evidence() >= min_pairs)
            .collect();
        let [(w, copy)] = &found[..] else {
            return v;
        };
        let pairs = &copy.pairs;
        let shift = mean_shift(self, pairs);
        let gate = self.cfg.r_min_m + self.cfg.drift_frac * travelled;
        let held = self.g.resistance_from(v)[*w];
        // A copy no measured leg joins to the original (its first leg was
        // left unlinked) is placed by dead reckoning alone: its shift says
        // nothing of the drift, and its joins are the evidence.
        let bound = if held.is_finite() {
            (self.cfg.r_min_m + COPY_DRIFT_FRAC * held).min(COPY_MAX_M)
        } else {
            COPY_MAX_M
        };
        let off = shift[0].hypot(shift[1]);
        if off > bound || off < gate {
            return v;
        }
        tracing::info!(
            vertex = w.index(),
            copied = pairs.len(),
            shift_m = off,
            held_m = held,
            "a shifted copy of the map: merged onto it, closing the loop"
        );
        let tol = self.cfg.precision_deg;
        for &(young, old) in pairs {
            // Unchecked: the pairs were checked above, and the merge
            // follows the same joins.
            let _ = self.g.merge(old, young, None, tol);
        }
        let kept = self.g.find(*w);
        self.g[kept].loop_unconfirmed_m = Some((off - gate).max(0.0));
        if self.cfg.relax {
            let anchor = self.g.base.unwrap_or(VertexId::FIRST);
            self.g.relax(self.g.find(anchor));
        }
        self.g.find(v)
    }

    /// The pairs (copy, original) when `young` is a copy of `old`, walked
    /// along explored exits; `None` when anything disagrees.
    fn copy_of(&self, young: VertexId, old: VertexId) -> Option<Copy> {
        let mut twin: HashMap<VertexId, VertexId> = HashMap::new();
        let mut taken: HashMap<VertexId, VertexId> = HashMap::new();
        let mut pairs = Vec::new();
        let mut shared = 0;
        let mut turns = Vec::new();
        let mut work = vec![(young, old)];
        while let Some((y, o)) = work.pop() {
            if twin.get(&y) == Some(&o) {
                continue;
            }
            if y == o || twin.contains_key(&y) || taken.contains_key(&o) {
                return None;
            }
            if twin.contains_key(&o) || taken.contains_key(&y) || self.g[o].base {
                return None;
            }
            let (of, t) = self.tight_turns(y, o)?;
            turns.extend(t);
            if let Some(&(y0, o0)) = pairs.first() {
                let s0 = shift_of(self, y0, o0);
                let s = shift_of(self, y, o);
                if dist(s, s0) > COPY_SHIFT_TOL_M {
                    return None;
                }
            }
            twin.insert(y, o);
            taken.insert(o, y);
            pairs.push((y, o));
            for (ky, ko) in self.g[y].slots.ids().zip(of) {
                let ty = self.g[y].slots[ky].to.map(|t| self.g.find(t));
                let to = self.g[o].slots[ko].to.map(|t| self.g.find(t));
                match (ty, to) {
                    (Some(ty), Some(to)) if ty == to => shared += 1,
                    (Some(ty), Some(to)) => work.push((ty, to)),
                    _ => {}
                }
            }
        }
        let mean_turn = turns.iter().sum::<f64>() / turns.len().max(1) as f64;
        (mean_turn.abs() <= COPY_TURN_TOL_DEG).then_some(Copy { pairs, shared })
    }

    /// The slot of `o` each slot of `y` matches, one to one within
    /// `precision_deg`, when every slot of both is matched, with each
    /// match's signed azimuth difference (the copy's less the original's).
    fn tight_turns(
        &self,
        y: VertexId,
        o: VertexId,
    ) -> Option<(Vec<crate::model::SlotId>, Vec<f64>)> {
        let seen: Vec<f64> = self.g[y].slots.iter().map(|s| s.azimuth_deg).collect();
        let (of, mism) = self.assign(o, &seen, None);
        if mism != 0 {
            return None;
        }
        let of: Vec<_> = of.into_iter().collect::<Option<_>>()?;
        let turns: Vec<f64> = (seen.iter().zip(&of))
            .map(|(a, &k)| azimuth_diff_deg(*a, self.g[o].slots[k].azimuth_deg))
            .collect();
        let tight = turns.iter().all(|t| t.abs() < self.cfg.precision_deg);
        tight.then_some((of, turns))
    }
}

/// A copy found by [`MetricMap::copy_of`].
struct Copy {
    /// (copy, original), the vertex arrived at first.
    pairs: Vec<(VertexId, VertexId)>,
    /// Explored exits of a copy and its original that lead to one vertex.
    shared: usize,
}

impl Copy {
    /// The evidence: vertices copied and exits joined to the same vertex.
    fn evidence(&self) -> usize {
        self.pairs.len() + self.shared
    }
}

/// Where `o` lies from `y` (metres, east and north).
fn shift_of(m: &MetricMap<'_>, y: VertexId, o: VertexId) -> [f64; 2] {
    let (py, po) = (m.g[y].pos, m.g[o].pos);
    [po[0] - py[0], po[1] - py[1]]
}

fn mean_shift(m: &MetricMap<'_>, pairs: &[(VertexId, VertexId)]) -> [f64; 2] {
    let n = pairs.len().max(1) as f64;
    let sum = pairs.iter().fold([0.0, 0.0], |acc, &(y, o)| {
        let s = shift_of(m, y, o);
        [acc[0] + s[0], acc[1] + s[1]]
    });
    [sum[0] / n, sum[1] / n]
}
