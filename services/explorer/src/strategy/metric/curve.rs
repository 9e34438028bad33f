//! A leg whose exits do not point at each other: a path that curves (round
//! a bed, a lollipop's loop) or a crossing driven through unreported where
//! the path turns. The leg's duration tells them apart: through a missed
//! crossing the robot drives two straight paths, out along the exit it left
//! by to where that line meets the line in along the exit it arrived by,
//! and on; a curve between the same two exits cuts inside that corner.

use super::MetricMap;
use crate::model::{SlotId, VertexId};
use crate::strategy::vec2;
use nalgebra::Vector2;
use vtm_geom::geometry::{azimuth_diff_deg, bearing_deg};

/// Fitted legs whose pace is kept (the latest ones).
const PACE_LEGS: usize = 31;
/// Fitted legs needed before a pace is trusted.
const PACE_MIN_LEGS: usize = 2;
/// A curved leg is accepted when its length (its duration at the median
/// pace) is at most this share of the way from its chord to the corner's
/// two straight paths: a corner driven through measures the whole way, a
/// path round a bed cuts well inside it.
const CURVE_SHARE: f64 = 0.5;
/// ... and at least this share of the way from its chord to the arc that
/// leaves and arrives as the leg did: shorter, the leg drove nearly
/// straight, and an exit pointing far off it was measured wrong (or the
/// leg ended elsewhere than at the vertex it was placed at).
const ARC_SHARE: f64 = 0.5;

/// The way through the corner a leg would have turned at, had it driven
/// straight out from its start along `out_deg` and straight in to the
/// `chord` away end along `in_deg` (the azimuth of the end's exit, seen
/// from it): the two straight lengths' sum, `None` when the two lines do
/// not meet ahead of both ends (no single corner joins them).
fn corner_length(out_deg: f64, chord: [f64; 2], in_deg: f64) -> Option<f64> {
    let unit = |az: f64| {
        let r = az.to_radians();
        [r.sin(), r.cos()]
    };
    let (d1, d2) = (unit(out_deg), unit(in_deg));
    // t * d1 = chord + s * d2.
    let det = d2[0] * d1[1] - d1[0] * d2[1];
    if det.abs() < 1e-9 {
        return None;
    }
    let t = (d2[0] * chord[1] - d2[1] * chord[0]) / det;
    let s = (d1[0] * chord[1] - d1[1] * chord[0]) / det;
    (t > 0.0 && s > 0.0).then_some(t + s)
}

/// How many times its chord a circular arc is that leaves off it by
/// `out_off_deg` and arrives off it by `in_off_deg` (their mean, up to 170
/// degrees: one arc of that half-angle; an S of two such arcs is as long).
fn arc_stretch(out_off_deg: f64, in_off_deg: f64) -> f64 {
    let half = ((out_off_deg.abs() + in_off_deg.abs()) / 2.0)
        .min(170.0)
        .to_radians();
    if half < 1e-6 {
        return 1.0;
    }
    half / half.sin()
}

/// The median of `xs` (not empty).
fn median(xs: &[f64]) -> f64 {
    let mut v = xs.to_vec();
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

impl MetricMap<'_> {
    /// Whether the leg from `p.kp` into `q.kq`, whose exits do not point
    /// at each other, is left unlinked (its exit unexplored, to be driven
    /// again): not when it is a curved path ([`Self::curved_fits`]), nor
    /// after the second leg by `p.kp` that does not fit (then linked with a
    /// doubt: [`ErrorModel::doubts`](crate::strategy::ErrorModel::doubts)).
    pub(super) fn refuse_unfit(
        &mut self,
        p: VertexId,
        kp: SlotId,
        q: VertexId,
        kq: Option<SlotId>,
        measured: [f64; 2],
        duration_s: Option<f64>,
    ) -> bool {
        if self.curved_fits((p, kp), (q, kq), measured, duration_s) {
            return false;
        }
        let s = &mut self.g[p].slots[kp];
        s.suspect += 1;
        s.suspect < 2
    }

    /// Records the pace of a leg that fitted a direct path: its duration
    /// over its measured displacement (legs shorter than twice `r_min_m`
    /// are left out, their turn at the start weighs too much).
    pub(super) fn record_pace(&mut self, measured: [f64; 2], duration_s: Option<f64>) {
        let chord = measured[0].hypot(measured[1]);
        let Some(t) = duration_s.filter(|&t| t > 0.0 && chord >= 2.0 * self.cfg.r_min_m) else {
            return;
        };
        let pace = &mut self.g.pace_s_per_m;
        pace.push(t / chord);
        if pace.len() > PACE_LEGS {
            pace.remove(0);
        }
    }

    /// The length of the leg that left `u` by slot `ku` and entered `v` by
    /// slot `kv`, `measured` apart in `duration_s` (at the median pace of
    /// the legs that fitted), and the least and most a curved path between
    /// those two exits measures: [`ARC_SHARE`] of the way from the chord to
    /// the arc, [`CURVE_SHARE`] of the way to the corner. `None` without a
    /// pace or a way in, when that way in leads elsewhere or is one that
    /// `v` never showed before (an arrival at a look-alike crossing enters
    /// where the crossing it was taken for has no exit), and when `v` is
    /// new (a leg through a missed crossing on paths that bow measures less
    /// than the corner; one that ends at a crossing known from elsewhere
    /// is rarer).
    fn curve_bounds(
        &self,
        (u, ku): (VertexId, SlotId),
        (v, kv): (VertexId, Option<SlotId>),
        measured: [f64; 2],
        duration_s: Option<f64>,
    ) -> Option<[f64; 3]> {
        let (kv, t) = (kv?, duration_s?);
        let sv = &self.g[v].slots[kv];
        let chord = measured[0].hypot(measured[1]);
        if sv.to.is_some()
            || self.g[v].reports < 2
            || sv.seen < 2
            || self.g.pace_s_per_m.len() < PACE_MIN_LEGS
            || chord < self.cfg.r_min_m
        {
            return None;
        }
        let length = t / median(&self.g.pace_s_per_m);
        let (out_deg, in_deg) = (self.g[u].slots[ku].azimuth_deg, sv.azimuth_deg);
        let b = bearing_deg(Vector2::zeros(), vec2(measured));
        let arc = arc_stretch(
            azimuth_diff_deg(out_deg, b),
            azimuth_diff_deg(in_deg, b + 180.0),
        );
        let least = chord * (1.0 + ARC_SHARE * (arc - 1.0));
        let most = corner_length(out_deg, measured, in_deg).map_or(f64::INFINITY, |corner| {
            chord + CURVE_SHARE * (corner - chord)
        });
        Some([length, least, most])
    }

    /// Whether the leg from `u.ku` into `v.kv` is a curved path between
    /// those two exits: long enough for the arc they make and well inside
    /// the corner a crossing driven through would make
    /// ([`Self::curve_bounds`]).
    pub(super) fn curved_fits(
        &self,
        u: (VertexId, SlotId),
        v: (VertexId, Option<SlotId>),
        measured: [f64; 2],
        duration_s: Option<f64>,
    ) -> bool {
        self.curve_bounds(u, v, measured, duration_s)
            .is_some_and(|[length, least, most]| least <= length && length <= most)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_corner_of_a_square_is_its_two_sides() {
        // Out east, in from the north end's south: the corner is 10 + 10.
        let c = corner_length(90.0, [10.0, 10.0], 180.0).unwrap();
        assert!((c - 20.0).abs() < 1e-9, "{c}");
        // An S: the lines meet behind one end.
        assert_eq!(corner_length(45.0, [0.0, 20.0], 225.0), None);
        // Parallel lines never meet.
        assert_eq!(corner_length(0.0, [5.0, 20.0], 0.0), None);
    }
}
