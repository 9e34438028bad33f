//! The pose-graph fit of the vertex positions to every leg's measured
//! displacement ([`Graph::relax`]).

use super::{Graph, PerVertex, VertexId};

impl Graph {
    /// Pose-graph relaxation: moves every live vertex to the least-squares
    /// fit of the measured edge displacements
    /// ([`Slot::delta_m`](super::Slot::delta_m), each
    /// weighted by the inverse of its length, as dead reckoning's variance
    /// grows with distance), `anchor` held where it is and every other
    /// vertex tied weakly to where it was (so a part the measurements do
    /// not connect stays put). A loop closure thus spreads the drift it
    /// reveals over the loop instead of leaving it at the closing vertex.
    pub fn relax(&mut self, anchor: VertexId) {
        let live: Vec<VertexId> = self.alive().collect();
        let n = live.len();
        if n < 2 {
            return;
        }
        let mut ix = PerVertex::new(self, usize::MAX);
        for (i, &v) in live.iter().enumerate() {
            ix[v] = i;
        }
        let mut a = nalgebra::DMatrix::<f64>::zeros(n, n);
        let mut b = nalgebra::DMatrix::<f64>::zeros(n, 2);
        for (i, &v) in live.iter().enumerate() {
            let prior = if v == anchor { 1e4 } else { 1e-6 };
            a[(i, i)] += prior;
            b[(i, 0)] += prior * self[v].pos[0];
            b[(i, 1)] += prior * self[v].pos[1];
            for s in &self[v].slots {
                let (Some(t), Some(d)) = (s.to, s.delta_m) else {
                    continue;
                };
                let j = ix[self.find(t)];
                if j == usize::MAX || j == i {
                    continue;
                }
                // x_j - x_i = d, weight w (each direction of an edge counts once).
                let w = 1.0 / (d[0].hypot(d[1])).max(1.0);
                a[(i, i)] += w;
                a[(j, j)] += w;
                a[(i, j)] -= w;
                a[(j, i)] -= w;
                for k in 0..2 {
                    b[(i, k)] -= w * d[k];
                    b[(j, k)] += w * d[k];
                }
            }
        }
        let Some(ch) = a.cholesky() else { return };
        let x = ch.solve(&b);
        for (i, &v) in live.iter().enumerate() {
            if x[(i, 0)].is_finite() && x[(i, 1)].is_finite() {
                self[v].pos = [x[(i, 0)], x[(i, 1)]];
            }
        }
    }
}
