//! Verification before completing: the long legs to drive again.

use super::Metric;
use crate::model::Graph;

impl Metric {
    /// The edges to drive again before completing (`verify_long_legs`):
    /// driven once, between two vertices that are not dead ends, longer
    /// than `verify_long_legs` times the median edge. As (vertex, slot).
    pub(super) fn long_legs(&self, g: &Graph) -> Vec<(usize, usize)> {
        let mut edges = Vec::new();
        for v in g.alive() {
            for (k, s) in g.v[v].slots.iter().enumerate() {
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
                g.v[v].slots[k].traversals == 1
                    && g.v[v].slots.len() > 1
                    && g.v[t].slots.len() > 1
                    && len > self.cfg.verify_long_legs * median
            })
            .map(|(v, k, ..)| (v, k))
            .collect()
    }
}
