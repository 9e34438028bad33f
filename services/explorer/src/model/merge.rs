//! The paper's merge (Algorithms 2 and 3), optionally checked.

use super::{nearest, Graph, MergeCheck, MergeConflict, Slot, Slots, Vertex, VertexId};
use vtm_geom::geometry::{azimuth_diff_deg, wrap_deg};

impl Graph {
    /// Merges `a` and `b`, then repeatedly merges vertices reached from one
    /// vertex by exits of the same type (Algorithms 2 and 3 of the paper).
    /// With `check`, every merged pair must pass `Graph::compatible` against
    /// `snapshot` (the map before this merge); on the first failure the
    /// merge is abandoned and `Err` returned, leaving `self` partly merged —
    /// run it on a clone to test a hypothesis. Returns the position residual
    /// of the worst pair relative to its gate (0 without check).
    pub fn merge(
        &mut self,
        a: VertexId,
        b: VertexId,
        check: Option<(&MergeCheck, &Graph)>,
        precision_deg: f64,
    ) -> Result<f64, MergeConflict> {
        let mut work = vec![(a, b)];
        let mut worst: f64 = 0.0;
        while let Some((x, y)) = work.pop() {
            let (x, y) = (self.find(x), self.find(y));
            if x == y {
                continue;
            }
            if let Some((c, snap)) = check {
                worst = worst.max(self.compatible(x, y, c, snap)?);
            }
            let (keep, gone) = if self[y].base || (!self[x].base && y < x) {
                (y, x)
            } else {
                (x, y)
            };
            self.absorb(keep, gone, precision_deg, &mut work);
            if check.is_some() && self[keep].slots.iter().any(|s| s.to == Some(keep)) {
                return Err(MergeConflict); // a path to itself: the world has none
            }
            if self.base == Some(gone) {
                self.base = Some(keep);
            }
        }
        Ok(worst)
    }

    /// Makes `gone` part of `keep` (Algorithm 2's step): every edge into
    /// `gone` leads to `keep`, the positions are averaged by weight, the
    /// refutations kept, and the slots fused by type (`precision_deg`);
    /// two explored slots of one type queue their targets in `work`.
    fn absorb(
        &mut self,
        keep: VertexId,
        gone: VertexId,
        precision_deg: f64,
        work: &mut Vec<(VertexId, VertexId)>,
    ) {
        let dead = Vertex {
            alive: false,
            weight: 0.0,
            ..Vertex::new([0.0; 2], false)
        };
        let g = std::mem::replace(&mut self[gone], dead);
        self.fwd[gone.index()] = keep;
        // Redirect every edge into `gone`.
        for v in &mut self.v {
            for s in &mut v.slots {
                if s.to == Some(gone) {
                    s.to = Some(keep);
                }
            }
        }
        let k = &mut self[keep];
        let w = k.weight + g.weight;
        if !k.base {
            for i in 0..2 {
                k.pos[i] = (k.pos[i] * k.weight + g.pos[i] * g.weight) / w;
            }
        }
        k.weight = w;
        k.reports += g.reports;
        k.uncertain += g.uncertain;
        k.loop_unconfirmed_m = k.loop_unconfirmed_m.or(g.loop_unconfirmed_m);
        k.refuted.extend(g.refuted);
        k.refuted_from.extend(g.refuted_from);
        k.refuted_seen.extend(g.refuted_seen);
        for mut s in g.slots {
            if s.to == Some(gone) {
                s.to = Some(keep);
            }
            fuse_slot(&mut self[keep].slots, s, precision_deg, work);
        }
        // Slots of the same type within the kept vertex (Algorithm 2's loop).
        let slots = std::mem::take(&mut self[keep].slots);
        for s in slots {
            fuse_slot(&mut self[keep].slots, s, precision_deg, work);
        }
    }

    /// Whether `x` and `y` may be one place: neither is the base, positions
    /// within the drift gate, exit signatures equal up to `max_slot_mismatch`.
    /// Returns the position residual over the gate (`< 1`).
    fn compatible(
        &self,
        x: VertexId,
        y: VertexId,
        c: &MergeCheck,
        snap: &Graph,
    ) -> Result<f64, MergeConflict> {
        let (vx, vy) = (&self[x], &self[y]);
        if vx.base || vy.base {
            return Err(MergeConflict);
        }
        let d = ((vx.pos[0] - vy.pos[0]).powi(2) + (vx.pos[1] - vy.pos[1]).powi(2)).sqrt();
        let (sx, sy) = (snap.find(x), snap.find(y));
        let md = if snap.contains(sx) && snap.contains(sy) {
            snap.distance_m(sx, sy).unwrap_or(200.0)
        } else {
            200.0
        };
        let gate = c.r_min_m + c.drift_frac * md;
        if d > gate {
            return Err(MergeConflict);
        }
        let mut used = vec![false; vy.slots.len()];
        let mut mismatch = 0;
        for s in &vx.slots {
            match nearest_unused(vy.slots.as_slice(), &used, s.azimuth_deg, c.precision_deg) {
                Some(k) => used[k] = true,
                None => mismatch += 1,
            }
        }
        mismatch += used.iter().filter(|u| !**u).count();
        if mismatch > c.max_slot_mismatch {
            return Err(MergeConflict);
        }
        Ok(d / gate + 0.25 * mismatch as f64)
    }
}

fn nearest_unused(slots: &[Slot], used: &[bool], az: f64, tol: f64) -> Option<usize> {
    let mut best: Option<(f64, usize)> = None;
    for (k, s) in slots.iter().enumerate() {
        let d = azimuth_diff_deg(s.azimuth_deg, az).abs();
        if !used[k] && d < tol && best.is_none_or(|(bd, _)| d < bd) {
            best = Some((d, k));
        }
    }
    best.map(|(_, k)| k)
}

/// Adds `s` to `slots`, fusing it with a slot of the same type; two
/// explored targets of one type are queued for merging.
fn fuse_slot(slots: &mut Slots, s: Slot, tol: f64, work: &mut Vec<(VertexId, VertexId)>) {
    match nearest(slots, s.azimuth_deg, tol) {
        Some(k) => {
            let t = &mut slots[k];
            t.spread_with(&s);
            let (n1, n2) = (t.seen.max(1) as f64, s.seen.max(1) as f64);
            t.azimuth_deg = wrap_deg(
                t.azimuth_deg + azimuth_diff_deg(s.azimuth_deg, t.azimuth_deg) * n2 / (n1 + n2),
            );
            t.seen += s.seen;
            if t.length_m.is_none() {
                t.length_m = s.length_m;
            }
            match (t.to, s.to) {
                (None, q) => t.to = q,
                (Some(p), Some(q)) if p != q => work.push((p, q)),
                _ => {}
            }
        }
        None => {
            slots.push(s);
        }
    }
}
