//! Verification before completing: the long legs to drive again.

use super::Metric;
use crate::model::{Graph, Slot, SlotId, VertexId};

/// The measured length of an explored slot's edge, if any.
fn edge_len(s: &Slot) -> Option<f64> {
    s.to?;
    s.delta_m.map(|d| d[0].hypot(d[1])).or(s.length_m)
}

/// A dead end seen once whose edge is shorter than this fraction of the
/// median edge is driven to again before completing (a spurious dead end
/// is reported part way along a path).
const SHORT_END_FRAC: f64 = 0.6;

impl Metric {
    /// The dead ends seen once (not the base) whose edge is shorter than
    /// [`SHORT_END_FRAC`] of the median edge.
    pub(super) fn short_dead_ends(&self, g: &Graph) -> Vec<VertexId> {
        let mut lens: Vec<f64> = g
            .alive()
            .flat_map(|v| g[v].slots.iter().filter_map(edge_len))
            .collect();
        if lens.is_empty() {
            return Vec::new();
        }
        lens.sort_by(f64::total_cmp);
        let median = lens[lens.len() / 2];
        g.alive()
            .filter(|&x| super::once_seen_dead_end(g, x))
            .filter(|&x| {
                edge_len(&g[x].slots[SlotId::FIRST]).is_some_and(|l| l < SHORT_END_FRAC * median)
            })
            .collect()
    }

    /// The edges to drive again before completing (`verify_long_legs`):
    /// driven once, between two vertices that are not dead ends, longer
    /// than `verify_long_legs` times the median edge. As (vertex, slot).
    pub(super) fn long_legs(&self, g: &Graph) -> Vec<(VertexId, SlotId)> {
        let mut edges = Vec::new();
        for v in g.alive() {
            for (k, s) in g[v].slots.enumerate() {
                let Some(t) = s.to.map(|t| g.find(t)) else {
                    continue;
                };
                if t == v {
                    continue;
                }
                let len = s.delta_m.map(|d| d[0].hypot(d[1])).or(s.length_m);
                if let Some(len) = len {
                    edges.push((v, k, t, len));
                }
            }
        }
        if edges.is_empty() {
            return Vec::new();
        }
        let mut lens: Vec<f64> = edges.iter().map(|e| e.3).collect();
        lens.sort_by(f64::total_cmp);
        let median = lens[lens.len() / 2];
        edges
            .into_iter()
            .filter(|&(v, k, t, len)| {
                g[v].slots[k].traversals == 1
                    && g[v].slots.len() > 1
                    && g[t].slots.len() > 1
                    && len > self.cfg.verify_long_legs * median
            })
            .map(|(v, k, ..)| (v, k))
            .collect()
    }
}
