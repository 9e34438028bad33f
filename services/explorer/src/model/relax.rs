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

impl Graph {
    /// How far apart the pose graph holds `u` and each vertex, in metres of
    /// measured legs: the effective resistance between them in the network
    /// of measured edges that [`Graph::relax`] fits, each edge's resistance
    /// its length (the inverse of its weight there). Legs in series add up,
    /// legs in parallel (a closed loop) hold the two ends tighter, so the
    /// drift the fitted map may still hold between `u` and a vertex grows
    /// with it. `f64::INFINITY` for a vertex no measured leg connects to
    /// `u`, 0 for `u`.
    pub(crate) fn resistance_from(&self, u: VertexId) -> PerVertex<f64> {
        let u = self.find(u);
        let mut out = PerVertex::new(self, f64::INFINITY);
        out[u] = 0.0;
        let (comp, edges) = self.measured_component(u);
        // The Laplacian grounded at `u` (row and column 0 left out): its
        // inverse's diagonal is each vertex's resistance to `u`.
        let n = comp.len() - 1;
        if n == 0 {
            return out;
        }
        let mut a = nalgebra::DMatrix::<f64>::zeros(n, n);
        for (i, j, w) in edges {
            // Each end's measurement counts half: an edge measured from
            // both ends (as linked legs are) has its length as resistance.
            if i > 0 {
                a[(i - 1, i - 1)] += w / 2.0;
            }
            if j > 0 {
                a[(j - 1, j - 1)] += w / 2.0;
            }
            if i > 0 && j > 0 {
                a[(i - 1, j - 1)] -= w / 2.0;
                a[(j - 1, i - 1)] -= w / 2.0;
            }
        }
        let Some(ch) = a.cholesky() else {
            return out;
        };
        let inv = ch.inverse();
        for (k, &v) in comp.iter().enumerate().skip(1) {
            out[v] = inv[(k - 1, k - 1)].max(0.0);
        }
        out
    }

    /// The vertices measured legs connect to `u` (`u` first), and each
    /// measured end of a leg among them as (index, index, weight), the
    /// weight the inverse of the leg's length as in [`Graph::relax`].
    fn measured_component(&self, u: VertexId) -> (Vec<VertexId>, Vec<(usize, usize, f64)>) {
        let mut comp = vec![u];
        let mut ix = PerVertex::new(self, usize::MAX);
        ix[u] = 0;
        let mut edges = Vec::new();
        let mut next = 0;
        while next < comp.len() {
            let v = comp[next];
            next += 1;
            for s in &self[v].slots {
                let (Some(t), Some(d)) = (s.to, s.delta_m) else {
                    continue;
                };
                let t = self.find(t);
                if t == v || !self[t].alive {
                    continue;
                }
                if ix[t] == usize::MAX {
                    ix[t] = comp.len();
                    comp.push(t);
                }
                edges.push((ix[v], ix[t], 1.0 / d[0].hypot(d[1]).max(1.0)));
            }
        }
        (comp, edges)
    }
}
