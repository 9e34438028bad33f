//! A link made against the map geometry (after two legs that did not fit
//! it), checked by driving it back from its other end: a leg that turned
//! through a crossing vision missed, or arrived at a look-alike, is seldom
//! repeated the other way (vision's misses depend on the way in).

use super::{Metric, MetricMap};
use crate::model::{BackCheck, Graph, SlotId, VertexId};
use crate::strategy::{Leg, Report};
use vtm_geom::geometry::azimuth_diff_deg;

/// The slot of `t` linked to `u` against the map geometry and not checked
/// yet: a leg from `u` along that link drives it back.
fn unchecked_toward(g: &Graph, t: VertexId, u: VertexId) -> Option<SlotId> {
    let u = g.find(u);
    g[t].slots.position(|s| {
        s.suspect >= 2 && s.back == BackCheck::Unchecked && s.to.is_some_and(|x| g.find(x) == u)
    })
}

/// A leg driven back along a link made against the geometry, before its
/// arrival is placed: the link's far end `t`, and whether the report fits
/// it (see [`MetricMap::check_back`]).
#[derive(Debug, Clone, Copy)]
pub(super) struct BackLeg {
    t: VertexId,
    u: VertexId,
    fits: bool,
}

impl MetricMap<'_> {
    /// Whether `leg` drives back along a link `t -> leg.from` made against
    /// the map geometry, and if so whether the report `r` fits `t`: its
    /// way in within `precision_deg` of the link's exit there, its exits
    /// matched one to one with `t`'s other exits.
    pub(super) fn back_leg(&self, leg: &Leg, r: &Report) -> Option<BackLeg> {
        let u = self.g.find(leg.from);
        let ku = self
            .g
            .slot_near(u, leg.azimuth_deg, self.cfg.precision_deg)?;
        let t = self.g.find(self.g[u].slots[ku].to?);
        let kt = unchecked_toward(self.g, t, u)?;
        let tol = self.cfg.precision_deg;
        let off = |k: SlotId| {
            r.entry
                .map(|en| azimuth_diff_deg(en, self.g[t].slots[k].azimuth_deg).abs())
        };
        // Two paths between `u` and `t`: a way in nearer another one's
        // exit drove that other path.
        let other = (self.g[t].slots.ids())
            .filter(|&k| k != kt && self.g[t].slots[k].to.is_some_and(|x| self.g.find(x) == u));
        if other.into_iter().any(|k| off(k) < off(kt)) {
            return None;
        }
        let entered = off(kt).is_some_and(|d| d < tol);
        let fits = entered && !r.exits.is_empty() && self.assign(t, r.exits, Some(kt)).1 == 0;
        Some(BackLeg { t, u, fits })
    }

    /// Records what the leg `b` driven back found, its arrival placed at
    /// `v`: the link is confirmed when the leg arrived at its far end by
    /// it and the report fitted, else refuted (it stays in doubt).
    pub(super) fn check_back(&mut self, b: BackLeg, v: VertexId) {
        let t = self.g.find(b.t);
        let Some(kt) = unchecked_toward(self.g, t, b.u) else {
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
    /// the far end of each link made against the map geometry, not
    /// checked yet, back along it. As (vertex, slot).
    pub(super) fn unfit_links_back(&self, g: &Graph) -> Vec<(VertexId, SlotId)> {
        let mut out = Vec::new();
        for q in g.alive() {
            for (k, s) in g[q].slots.enumerate() {
                let Some(t) = s.to.map(|t| g.find(t)) else {
                    continue;
                };
                if t != q && unchecked_toward(g, t, q).is_some() {
                    out.push((q, k));
                }
            }
        }
        out
    }
}
