//! Shortest routes over the map: by edges then metres, and by metres.

use super::{Graph, PerVertex, SlotId, VertexId};
use std::collections::{BinaryHeap, VecDeque};

impl Graph {
    /// First slot to take from `from` on a shortest path (fewest edges, then
    /// fewest metres) to a vertex satisfying `goal`; `None` if unreachable.
    pub fn route_to(
        &self,
        from: VertexId,
        goal: impl Fn(VertexId) -> bool,
    ) -> Option<(SlotId, VertexId)> {
        // BFS by hops, tracking the first slot; tie broken by length.
        // (hops, metres, first slot)
        let mut best: PerVertex<Option<(usize, f64, Option<SlotId>)>> = PerVertex::new(self, None);
        best[from] = Some((0, 0.0, None));
        let mut q = VecDeque::from([from]);
        let mut found: Option<(usize, f64, Option<SlotId>, VertexId)> = None;
        while let Some(x) = q.pop_front() {
            let (h, m, first) = best[x].unwrap_or((0, 0.0, None));
            if let Some((fh, ..)) = found {
                if h > fh {
                    break;
                }
            }
            if x != from && goal(x) {
                if found.is_none_or(|(fh, fm, ..)| h < fh || (h == fh && m < fm)) {
                    found = Some((h, m, first, x));
                }
                continue;
            }
            for (k, s) in self[x].slots.enumerate() {
                let Some(t) = s.to else { continue };
                let nm = m + s.length_m.unwrap_or(10.0);
                let nf = if x == from { Some(k) } else { first };
                match best[t] {
                    None => {
                        best[t] = Some((h + 1, nm, nf));
                        q.push_back(t);
                    }
                    Some((bh, bm, _)) if bh == h + 1 && nm < bm => best[t] = Some((h + 1, nm, nf)),
                    _ => {}
                }
            }
        }
        found.and_then(|(_, _, first, x)| Some((first?, x)))
    }

    /// Map distance in metres between two vertices (Dijkstra), `None` if not connected.
    pub fn distance_m(&self, a: VertexId, b: VertexId) -> Option<f64> {
        #[derive(PartialEq)]
        struct Item(f64, VertexId);
        impl Eq for Item {}
        impl PartialOrd for Item {
            fn partial_cmp(&self, o: &Self) -> Option<std::cmp::Ordering> {
                Some(self.cmp(o))
            }
        }
        impl Ord for Item {
            fn cmp(&self, o: &Self) -> std::cmp::Ordering {
                o.0.total_cmp(&self.0)
            }
        }
        let mut dist = PerVertex::new(self, f64::INFINITY);
        dist[a] = 0.0;
        let mut h = BinaryHeap::from([Item(0.0, a)]);
        while let Some(Item(d, x)) = h.pop() {
            if x == b {
                return Some(d);
            }
            if d > dist[x] {
                continue;
            }
            for s in &self[x].slots {
                if let Some(t) = s.to {
                    let nd = d + s.length_m.unwrap_or(10.0);
                    if nd < dist[t] {
                        dist[t] = nd;
                        h.push(Item(nd, t));
                    }
                }
            }
        }
        None
    }
}
