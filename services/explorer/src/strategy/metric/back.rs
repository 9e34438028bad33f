//! A link made against the map geometry (after two legs that did not fit
//! it), checked by driving it back from its other end: a leg that turned
//! through a crossing vision missed, or arrived at a look-alike, is seldom
//! repeated the other way (vision's misses depend on the way in).

use super::{vec2, Metric, MetricMap};
use crate::model::{BackCheck, Graph, SlotId, VertexId};
use crate::strategy::{Leg, Report};
use vtm_geom::geometry::{azimuth_diff_deg, bearing_deg};

/// The slots of `t` linked to `u` against the map geometry and not
/// checked yet: a leg from `u` along such a link drives it back.
fn unchecked_toward(g: &Graph, t: VertexId, u: VertexId) -> Vec<SlotId> {
    let u = g.find(u);
    (g[t].slots.ids())
        .filter(|&k| {
            let s = &g[t].slots[k];
            s.suspect >= 2 && s.back == BackCheck::Unchecked && s.to.is_some_and(|x| g.find(x) == u)
        })
        .collect()
}

/// A leg driven back along a link made against the geometry, before its
/// arrival is placed: the link's far end `t` and its exit there (by
/// azimuth: slots may be fused or renumbered by the arrival), and whether
/// the report fits it (see [`MetricMap::check_back`]).
#[derive(Debug, Clone, Copy)]
pub(super) struct BackLeg {
    t: VertexId,
    u: VertexId,
    azimuth_deg: f64,
    fits: bool,
}

/// The exit of `q` to drive back along a link `t -> q` made against the
/// geometry: of `q`'s exits toward `t`, the one furthest off the straight
/// bearing. With two paths between one pair, the link made against the
/// geometry is the one that does not run straight, and its end at `q`
/// leaves off the bearing too.
fn back_slot(g: &Graph, q: VertexId, t: VertexId) -> Option<SlotId> {
    let b = bearing_deg(vec2(g[q].pos), vec2(g[t].pos));
    let off = |k: &SlotId| azimuth_diff_deg(g[q].slots[*k].azimuth_deg, b).abs();
    (g[q].slots.ids())
        .filter(|&k| g[q].slots[k].to.is_some_and(|x| g.find(x) == t))
        .max_by(|a, b| off(a).total_cmp(&off(b)))
}

impl MetricMap<'_> {
    /// Whether `leg` drives back along a link `t -> leg.from` made against
    /// the map geometry, and if so whether the report `r` fits `t`: its
    /// way in within `precision_deg` of the link's exit there and nearer
    /// it than any other exit of `t` leading to `leg.from`, its exits
    /// matched one to one with `t`'s other exits. With two paths between
    /// one pair, a leg that arrives nearer the other path's exit drove
    /// that path and checks nothing, unless it left by the exit
    /// [`back_slot`] chooses: a leg driven to check the link checks it
    /// once, whatever it finds, so that no link is driven back for ever.
    pub(super) fn back_leg(&self, leg: &Leg, r: &Report) -> Option<BackLeg> {
        let u = self.g.find(leg.from);
        let ku = (self.g).slot_near(u, leg.azimuth_deg, self.cfg.precision_deg)?;
        let t = self.g.find(self.g[u].slots[ku].to?);
        let slots = &self.g[t].slots;
        let off = |k: SlotId| {
            r.entry.map_or(f64::INFINITY, |en| {
                azimuth_diff_deg(en, slots[k].azimuth_deg).abs()
            })
        };
        let kt = unchecked_toward(self.g, t, u)
            .into_iter()
            .min_by(|&a, &b| off(a).total_cmp(&off(b)))?;
        let nearest = (slots.ids())
            .filter(|&k| slots[k].to.is_some_and(|x| self.g.find(x) == u))
            .all(|k| off(k) >= off(kt));
        if !nearest && back_slot(self.g, u, t) != Some(ku) {
            return None;
        }
        let entered = nearest && off(kt) < self.cfg.precision_deg;
        let fits = entered && !r.exits.is_empty() && self.assign(t, r.exits, Some(kt)).1 == 0;
        Some(BackLeg {
            t,
            u,
            azimuth_deg: slots[kt].azimuth_deg,
            fits,
        })
    }

    /// Records what the leg `b` driven back found, its arrival placed at
    /// `v`: the link is confirmed when the leg arrived at its far end by
    /// it and the report fitted, else refuted (it stays in doubt).
    pub(super) fn check_back(&mut self, b: BackLeg, v: VertexId) {
        let t = self.g.find(b.t);
        let az =
            |k: &SlotId| azimuth_diff_deg(self.g[t].slots[*k].azimuth_deg, b.azimuth_deg).abs();
        let Some(kt) = unchecked_toward(self.g, t, b.u)
            .into_iter()
            .min_by(|x, y| az(x).total_cmp(&az(y)))
        else {
            return;
        };
        let ok = b.fits && self.g.find(v) == t;
        tracing::info!(
            vertex = t.index(),
            from = self.g.find(b.u).index(),
            confirmed = ok,
            "a link made against the map geometry, driven back"
        );
        self.g[t].slots[kt].back = if ok {
            BackCheck::Confirmed
        } else {
            BackCheck::Refuted
        };
    }
}

impl Metric {
    /// The legs to drive before completing (`verify_unfit_links`): from
    /// the far end `q` of each link made against the map geometry, not
    /// checked yet, back along it ([`back_slot`]). As (vertex, slot).
    pub(super) fn unfit_links_back(&self, g: &Graph) -> Vec<(VertexId, SlotId)> {
        let mut out = Vec::new();
        for q in g.alive() {
            let mut far: Vec<VertexId> = (g[q].slots.iter())
                .filter_map(|s| s.to.map(|t| g.find(t)))
                .filter(|&t| t != q && !unchecked_toward(g, t, q).is_empty())
                .collect();
            far.sort();
            far.dedup();
            out.extend(
                far.into_iter()
                    .filter_map(|t| back_slot(g, q, t).map(|k| (q, k))),
            );
        }
        out
    }
}
