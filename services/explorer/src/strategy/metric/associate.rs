//! Association of an arrival with a known vertex: within the drift gate,
//! exits matched, and dead ends seen short of a crossing.

use super::MetricMap;
use crate::model::{Slot, SlotId, VertexId};
use crate::strategy::{dist, vec2, Leg, Report};
use vtm_geom::geometry::{azimuth_diff_deg, bearing_deg};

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

/// Beyond the drift gate an arrival may still be a known vertex that the
/// map holds loosely to the vertex the leg left: round a long loop not
/// closed yet, dead reckoning drifts with every leg between the two, not
/// with the last leg alone (a generated web of rings came back to a
/// crossing 14.5 m from where it was mapped over a 17.4 m leg, issue 30,
/// and the rest of the run went on a copy of the map). The wide gate adds
/// `loop_drift_frac` of the two vertices' resistance in the pose graph
/// ([`Graph::resistance_from`](crate::model::Graph)), up to this many
/// metres in all; crossings look alike, so it takes every exit matched
/// within `precision_deg`, the way in an exit not driven yet, at least
/// this many ways, and one such vertex only
/// ([`MetricMap::associate_wide`]).
const WIDE_MAX_M: f64 = 15.0;
const WIDE_MIN_WAYS: usize = 3;

impl MetricMap<'_> {
    /// The known vertex an arrival at `est` is, if any: within the drift
    /// gate, exits matching up to two (a dropped and a phantom exit; three
    /// within [`CLOSE_GATE_FRAC`] of the gate), the nearest in gate units
    /// with a penalty per mismatched exit. The base, when vision did not
    /// see its blob, only with every exit matched (vision misses the blob
    /// now and then, and a generated lattice then mapped the base twice,
    /// 1.1 m apart: `docs/experiments.md`, "The base unseen").
    pub(super) fn associate(
        &self,
        u: VertexId,
        est: [f64; 2],
        exits: &[f64],
        entry: Option<f64>,
        travelled: f64,
    ) -> Option<VertexId> {
        let gate = self.cfg.r_min_m + self.cfg.drift_frac * travelled;
        let seen: Vec<f64> = exits.iter().copied().chain(entry).collect();
        let mut best: Option<(f64, VertexId)> = None;
        for w in self.g.alive() {
            let d = dist(self.g[w].pos, est);
            if w == u || d >= gate {
                continue;
            }
            let mism = if self.dead_end_short_of(w, est, &seen) {
                1
            } else {
                self.assign(w, &seen, None).1
            };
            let allowed = if d < CLOSE_GATE_FRAC * gate { 3 } else { 2 };
            // The base unseen (vision missed its blob): with every exit as
            // it has them.
            if mism > allowed || (self.g[w].base && mism > 0) {
                continue;
            }
            let score = d / gate + 0.25 * mism as f64;
            if best.is_none_or(|(b, _)| score < b) {
                best = Some((score, w));
            }
        }
        best.map(|(_, w)| w)
    }

    /// The one known vertex within the wide gate ([`WIDE_MAX_M`]) of an
    /// arrival at `est` from `u` that nothing in the drift gate explains:
    /// every exit of the report (`seen`, the way in last when `has_entry`)
    /// matched one to one, the way in an exit of it not driven yet. `None`
    /// when none or more than one fits. With the vertex, how far beyond the
    /// drift gate the arrival was.
    pub(super) fn associate_wide(
        &self,
        u: VertexId,
        est: [f64; 2],
        seen: &[f64],
        has_entry: bool,
        travelled: f64,
    ) -> Option<(VertexId, f64)> {
        if seen.len() < WIDE_MIN_WAYS || !has_entry || self.cfg.loop_drift_frac <= 0.0 {
            return None;
        }
        let gate = self.cfg.r_min_m + self.cfg.drift_frac * travelled;
        let held = self.g.resistance_from(u);
        // Every vertex beyond the drift gate whose exits all fit, with its
        // distance, its wide gate and whether every exit is within
        // `precision_deg` of the report's.
        let fits: Vec<(VertexId, f64, f64, bool)> = (self.g.alive())
            .filter(|&w| w != u && !self.g[w].base)
            .filter_map(|w| {
                let d = dist(self.g[w].pos, est);
                if d < gate || d >= WIDE_MAX_M {
                    return None;
                }
                let (of, mism) = self.assign(w, seen, None);
                let way_in = of.last().copied().flatten();
                let open = way_in.is_some_and(|k| self.g[w].slots[k].to.is_none());
                // Not held at all (no measured leg between them): no wider.
                let wide = if held[w].is_finite() {
                    (gate + self.cfg.loop_drift_frac * held[w]).min(WIDE_MAX_M)
                } else {
                    gate
                };
                let tight = of.iter().zip(seen).all(|(k, a)| {
                    k.is_some_and(|k| {
                        let b = self.g[w].slots[k].azimuth_deg;
                        azimuth_diff_deg(*a, b).abs() < self.cfg.precision_deg
                    })
                });
                (mism == 0 && open).then_some((w, d, wide, tight))
            })
            .collect();
        // The nearest within its wide gate, its exits tight, no other that
        // fits as near.
        let &(w, off, wide, _) = (fits.iter())
            .filter(|&&(_, d, wide, tight)| tight && d < wide)
            .min_by(|a, b| a.1.total_cmp(&b.1))?;
        if fits.iter().any(|&(x, d, ..)| x != w && d < wide) {
            return None;
        }
        tracing::info!(
            vertex = w.index(),
            off_m = off,
            gate_m = gate,
            held_m = held[w],
            "an arrival beyond the drift gate fits a vertex the map holds loosely: closing the loop"
        );
        Some((w, off - gate))
    }

    /// Logs (at debug level) why an arrival at `est` from `u` became a new
    /// vertex: the known vertices near it, how far off, their gates and
    /// how their exits fit.
    /// `seen` the report's azimuths, the way in last.
    pub(super) fn explain_new(&self, u: VertexId, est: [f64; 2], seen: &[f64], travelled: f64) {
        if !tracing::enabled!(tracing::Level::DEBUG) {
            return;
        }
        let gate = self.cfg.r_min_m + self.cfg.drift_frac * travelled;
        let held = self.g.resistance_from(u);
        let mut near: Vec<(f64, VertexId)> = (self.g.alive())
            .map(|w| (dist(self.g[w].pos, est), w))
            .collect();
        near.sort_by(|a, b| a.0.total_cmp(&b.0));
        for &(d, w) in near.iter().take_while(|n| n.0 < 1.5 * WIDE_MAX_M) {
            let (of, mism) = self.assign(w, seen, None);
            let open = of
                .last()
                .copied()
                .flatten()
                .map(|k| self.g[w].slots[k].to.is_none());
            tracing::debug!(
                from = u.index(),
                vertex = w.index(),
                off_m = d,
                gate_m = gate,
                held_m = held[w],
                mism,
                way_in_open = ?open,
                "a new vertex: a known vertex near it"
            );
        }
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
    pub(super) fn short_of_crossing(
        &mut self,
        leg: Leg,
        r: &Report,
        travelled: f64,
    ) -> Option<(VertexId, [f64; 2])> {
        let (Some(en), [], false) = (r.entry, r.exits, r.base_seen) else {
            return None;
        };
        let u = self.g.find(leg.from);
        let up = self.g[u].pos;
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
        let mut best: Option<(f64, VertexId, Option<SlotId>, f64)> = None;
        for w in self.g.alive() {
            let Some((d, k, az)) = self.short_of(w, (u, ku), est, en, gate) else {
                continue;
            };
            if best.is_none_or(|(bd, ..)| d < bd) {
                best = Some((d, w, k, az));
            }
        }
        let (_, w, k, az) = best?;
        let k = k.unwrap_or_else(|| {
            tracing::info!(
                vertex = w.index(),
                azimuth = az,
                "a dead end short of a crossing along an exit refuted there: the exit is back"
            );
            self.g.unrefute(w, az, self.cfg.precision_deg);
            self.g[w].slots.push(Slot::new(az))
        });
        self.link(u, ku, w, Some(k), None);
        let pw = self.g[w].pos;
        Some((w, [est[0] - pw[0], est[1] - pw[1]]))
    }

    /// Whether a dead end reported at `est` with the way in `en`, on a leg
    /// that left `u` by `ku`, may be the known crossing `w` seen short of
    /// it ([`Self::short_of_crossing`], `gate` the drift gate): how far it
    /// is from `w`, and the slot of `w` it came along (or, `None`, the
    /// azimuth of the exit of `w` refuted that it came along).
    fn short_of(
        &self,
        w: VertexId,
        (u, ku): (VertexId, SlotId),
        est: [f64; 2],
        en: f64,
        gate: f64,
    ) -> Option<(f64, Option<SlotId>, f64)> {
        let (vw, up) = (&self.g[w], self.g[u].pos);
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
            return None;
        }
        let (to_est, to_u) = (bearing_deg(pw, vec2(est)), bearing_deg(pw, pu));
        // The way back to `u`: a slot of `w`, or an exit of `w` refuted
        // (vision, sent there, did not find it; the dead end came
        // along it).
        let (k, az, to) = match self.only_slot_toward(w, to_u) {
            Some(k) => (Some(k), vw.slots[k].azimuth_deg, vw.slots[k].to),
            None => (None, self.refuted_toward(w, to_u)?, None),
        };
        let fits = to.is_none_or(|t| self.g.find(t) == u)
            && self.g[u].slots[ku].to.is_none_or(|t| self.g.find(t) == w)
            && azimuth_diff_deg(az, en).abs() < self.cfg.match_tol_deg
            && azimuth_diff_deg(az, to_est).abs() < self.cfg.geometry_tol_deg;
        let toward_w = self.only_slot_toward(u, bearing_deg(pu, pw));
        (fits && toward_w == Some(ku)).then_some((d, k, az))
    }

    /// Whether `w` is a dead end seen once that a crossing reported at
    /// `est` with the azimuths `seen` explains: vision lost the path a few
    /// metres before the crossing and reported a dead end there (seen on a
    /// generated lattice, issue 13: 4.3 m before a five-exit crossing,
    /// which was later mapped a second time). The crossing has an exit
    /// like the dead end's one, pointing at the vertex `x` the dead end
    /// leads to, and `x` has no other exit toward the crossing (else the
    /// dead end may be a path of its own).
    pub(super) fn dead_end_short_of(&self, w: VertexId, est: [f64; 2], seen: &[f64]) -> bool {
        let vw = &self.g[w];
        if vw.base || vw.reports != 1 || vw.slots.len() != 1 || seen.len() < 3 {
            return false;
        }
        let Some(x) = vw.slots[SlotId::FIRST].to.map(|t| self.g.find(t)) else {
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
        let px = vec2(self.g[x].pos);
        if azimuth_diff_deg(seen[i], bearing_deg(vec2(est), px)).abs() >= tol {
            return false;
        }
        self.only_slot_toward(x, bearing_deg(px, vec2(est)))
            .and_then(|k| self.g[x].slots[k].to)
            .is_some_and(|t| self.g.find(t) == w)
    }

    /// An exit of `x` refuted toward the bearing `b` (the nearest within
    /// the geometry tolerance) when no slot of `x` may lead that way: every
    /// slot off by more than the matching tolerance and by `precision_deg`
    /// more than it.
    fn refuted_toward(&self, x: VertexId, b: f64) -> Option<f64> {
        let off = |a: f64| azimuth_diff_deg(a, b).abs();
        let a = self.g[x]
            .refuted
            .iter()
            .copied()
            .min_by(|p, q| off(*p).total_cmp(&off(*q)))?;
        self.alone_toward(off(a), self.g[x].slots.iter().map(|s| off(s.azimuth_deg)))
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
    fn only_slot_toward(&self, x: VertexId, b: f64) -> Option<SlotId> {
        let slots = &self.g[x].slots;
        let off = |k: SlotId| azimuth_diff_deg(slots[k].azimuth_deg, b).abs();
        let k = slots.ids().min_by(|&i, &j| off(i).total_cmp(&off(j)))?;
        let others = slots.ids().filter(|&j| j != k).map(off);
        self.alone_toward(off(k), others).then_some(k)
    }
}
