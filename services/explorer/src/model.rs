//! The explorer's internal map: vertices with exit slots, merging
//! (the paper's Algorithms 2 and 3, optionally checked), shortest paths.

use serde::{Deserialize, Serialize};
use std::collections::{BinaryHeap, VecDeque};
use vtm_geom::geometry::{azimuth_diff_deg, wrap_deg};
use vtm_geom::map::{MapEdge, MapVertex, TopoMap, MAP_FORMAT};

/// One exit of a vertex.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Slot {
    pub azimuth_deg: f64,
    /// Vertex reached by this exit, `None` while unexplored.
    pub to: Option<usize>,
    pub length_m: Option<f64>,
    /// How many observations (or traversals) support this exit.
    pub seen: u32,
    /// Default strategy: traversals of this exit whose arrival did not fit
    /// the geometry of a direct path (left unlinked, to be driven again).
    #[serde(default)]
    pub suspect: u32,
    /// Default strategy: the mean dead-reckoned displacement `[east,
    /// north]` from this vertex to `to` over `delta_n` traversals (the
    /// pose graph's edge measurement, see [`Graph::relax`]).
    #[serde(default)]
    pub delta_m: Option<[f64; 2]>,
    #[serde(default)]
    pub delta_n: u32,
    /// Default strategy: legs driven out by this exit plus legs linked
    /// into it (an edge driven once has 1 at both ends).
    #[serde(default)]
    pub traversals: u32,
    /// Default strategy: the link is one segment of a leg that passed a
    /// known crossing unreported (a missed crossing, see
    /// `MetricMap::connect`), never driven as a leg between its two ends:
    /// inferred (which exits the leg used at the crossing it passed is the
    /// nearest to its bearing), and undone when a measured leg contradicts it.
    #[serde(default)]
    pub through: bool,
}

impl Slot {
    /// An unexplored slot seen once at `azimuth_deg`.
    pub fn new(azimuth_deg: f64) -> Self {
        Slot {
            azimuth_deg: wrap_deg(azimuth_deg),
            to: None,
            length_m: None,
            seen: 1,
            suspect: 0,
            delta_m: None,
            delta_n: 0,
            traversals: 0,
            through: false,
        }
    }

    /// One more sighting of this exit at `az`: the running mean azimuth.
    pub fn observe(&mut self, az: f64) {
        let n = self.seen as f64;
        self.azimuth_deg =
            wrap_deg(self.azimuth_deg + azimuth_diff_deg(az, self.azimuth_deg) / (n + 1.0));
        self.seen += 1;
    }

    /// Adds one traversal's measured displacement to the mean.
    pub fn measure(&mut self, d: [f64; 2]) {
        let n = self.delta_n as f64;
        let m = self.delta_m.unwrap_or([0.0; 2]);
        self.delta_m = Some([(m[0] * n + d[0]) / (n + 1.0), (m[1] * n + d[1]) / (n + 1.0)]);
        self.delta_n += 1;
    }

    /// Forgets the link and its measurements (the slot is unexplored again).
    pub fn unlink(&mut self) {
        self.to = None;
        self.length_m = None;
        self.delta_m = None;
        self.delta_n = 0;
        self.traversals = 0;
        self.through = false;
    }
}

/// One vertex of the explorer's map.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Vertex {
    pub alive: bool,
    pub base: bool,
    /// Estimated `[east, north]` (odometry frame).
    pub pos: [f64; 2],
    /// Weight of the position estimate (number of fused estimates).
    pub weight: f64,
    pub slots: Vec<Slot>,
    /// Azimuths of exits vision reported but could not find when sent there.
    pub refuted: Vec<f64>,
    /// `[exit azimuth, way in]` of each refutation made with the way in
    /// known: a refuted exit reported again from another way in is tried
    /// again (see [`Graph::observe_slot`]).
    #[serde(default)]
    pub refuted_from: Vec<[f64; 2]>,
    /// Crossing reports placed at this vertex (default strategy).
    #[serde(default)]
    pub reports: u32,
}

/// A checked merge was refused: the two vertices cannot be one place.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct MergeConflict;

/// Tolerances of a checked merge (a loop-closure hypothesis).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct MergeCheck {
    /// Two slots are of the same type when their azimuths differ by less.
    pub precision_deg: f64,
    /// Position gate: `r_min_m + drift_frac * (map distance between the two)`.
    pub r_min_m: f64,
    pub drift_frac: f64,
    /// Exits present at one vertex and not the other that are tolerated.
    pub max_slot_mismatch: usize,
}

/// The explorer's map.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Graph {
    pub v: Vec<Vertex>,
    pub base: Option<usize>,
    /// Union-find forwarding of merged vertices (`fwd[i] == i` for live ones).
    pub fwd: Vec<usize>,
    /// Crossings the map found driven through unreported (a leg linked
    /// through a known crossing, an edge split by a crossing found on it):
    /// the evidence that vision misses crossings on this run.
    #[serde(default)]
    pub missed_found: u32,
}

impl Graph {
    pub fn find(&self, mut i: usize) -> usize {
        while self.fwd[i] != i {
            i = self.fwd[i];
        }
        i
    }

    pub fn alive(&self) -> impl Iterator<Item = usize> + '_ {
        (0..self.v.len()).filter(|&i| self.v[i].alive)
    }

    pub fn add_vertex(&mut self, pos: [f64; 2], base: bool) -> usize {
        let id = self.v.len();
        self.v.push(Vertex {
            alive: true,
            base,
            pos,
            weight: 1.0,
            slots: Vec::new(),
            refuted: Vec::new(),
            refuted_from: Vec::new(),
            reports: 0,
        });
        self.fwd.push(id);
        if base && self.base.is_none() {
            self.base = Some(id);
        }
        id
    }

    /// Index of the slot of `v` nearest `az` within `tol`.
    pub fn slot_near(&self, v: usize, az: f64, tol: f64) -> Option<usize> {
        nearest(&self.v[v].slots, az, tol)
    }

    fn is_refuted(&self, v: usize, az: f64, tol: f64) -> bool {
        self.v[v]
            .refuted
            .iter()
            .any(|r| azimuth_diff_deg(*r, az).abs() < tol)
    }

    /// Whether a refuted exit at `az`, reported again from the way in
    /// `entry`, deserves another try: it was refuted only from other ways in
    /// (each at least `tol` from `entry`). Vision checks an exit after the
    /// turn into it, and a path that bends a few metres out fails that check
    /// from one side and passes it from another (seen on a generated
    /// random-20 world: refuted from 152 degrees, reported again from 95).
    /// Every failed retry adds its way in, so an exit is tried at most once
    /// per way in.
    fn retry_refuted(&self, v: usize, az: f64, tol: f64, entry: Option<f64>) -> bool {
        let Some(e) = entry else { return false };
        let mut by = self.v[v]
            .refuted_from
            .iter()
            .filter(|[a, _]| azimuth_diff_deg(*a, az).abs() < tol)
            .peekable();
        by.peek().is_some() && by.all(|[_, w]| azimuth_diff_deg(*w, e).abs() >= tol)
    }

    /// Adds an observed exit to `v`, fusing it with a slot of the same type.
    /// Returns the slot index, or `None` when the azimuth was refuted before
    /// (and `entry`, the way in of this report, does not earn it a retry).
    pub fn observe_slot(
        &mut self,
        v: usize,
        az: f64,
        tol: f64,
        entry: Option<f64>,
    ) -> Option<usize> {
        if let Some(k) = self.slot_near(v, az, tol) {
            self.v[v].slots[k].observe(az);
            return Some(k);
        }
        if self.is_refuted(v, az, tol) {
            if !self.retry_refuted(v, az, tol, entry) {
                return None;
            }
            tracing::info!(
                vertex = v,
                azimuth = az,
                entry,
                "a refuted exit reported from another way in: trying it again"
            );
            self.v[v]
                .refuted
                .retain(|r| azimuth_diff_deg(*r, az).abs() >= tol);
        }
        self.v[v].slots.push(Slot::new(az));
        Some(self.v[v].slots.len() - 1)
    }

    /// Removes an exit vision could not find when sent there from the way
    /// in `entry`.
    pub fn refute(&mut self, v: usize, az: f64, tol: f64, entry: Option<f64>) {
        let a = match self.slot_near(v, az, tol) {
            Some(k) => self.v[v].slots.remove(k).azimuth_deg,
            None => wrap_deg(az),
        };
        self.v[v].refuted.push(a);
        if let Some(e) = entry {
            self.v[v].refuted_from.push([a, wrap_deg(e)]);
        }
    }

    /// Forgets that an exit at `az` was refuted (the robot drove it).
    pub fn unrefute(&mut self, v: usize, az: f64, tol: f64) {
        let x = &mut self.v[v];
        x.refuted.retain(|r| azimuth_diff_deg(*r, az).abs() >= tol);
        x.refuted_from
            .retain(|[r, _]| azimuth_diff_deg(*r, az).abs() >= tol);
    }

    pub fn unexplored(&self, v: usize) -> Vec<usize> {
        (0..self.v[v].slots.len())
            .filter(|&k| self.v[v].slots[k].to.is_none())
            .collect()
    }

    pub fn total_unexplored(&self) -> usize {
        self.alive().map(|v| self.unexplored(v).len()).sum()
    }

    /// First slot to take from `from` on a shortest path (fewest edges, then
    /// fewest metres) to a vertex satisfying `goal`; `None` if unreachable.
    pub fn route_to(&self, from: usize, goal: impl Fn(usize) -> bool) -> Option<(usize, usize)> {
        // BFS by hops, tracking the first slot; tie broken by length.
        let n = self.v.len();
        let mut best: Vec<Option<(usize, f64, usize)>> = vec![None; n]; // (hops, metres, first slot)
        best[from] = Some((0, 0.0, usize::MAX));
        let mut q = VecDeque::from([from]);
        let mut found: Option<(usize, f64, usize, usize)> = None;
        while let Some(x) = q.pop_front() {
            let (h, m, first) = best[x].unwrap_or((0, 0.0, usize::MAX));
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
            for (k, s) in self.v[x].slots.iter().enumerate() {
                let Some(t) = s.to else { continue };
                let nm = m + s.length_m.unwrap_or(10.0);
                let nf = if x == from { k } else { first };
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
        found.map(|(_, _, first, x)| (first, x))
    }

    /// Map distance in metres between two vertices (Dijkstra), `None` if not connected.
    pub fn distance_m(&self, a: usize, b: usize) -> Option<f64> {
        #[derive(PartialEq)]
        struct Item(f64, usize);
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
        let mut dist = vec![f64::INFINITY; self.v.len()];
        dist[a] = 0.0;
        let mut h = BinaryHeap::from([Item(0.0, a)]);
        while let Some(Item(d, x)) = h.pop() {
            if x == b {
                return Some(d);
            }
            if d > dist[x] {
                continue;
            }
            for s in &self.v[x].slots {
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

    /// Pose-graph relaxation: moves every live vertex to the least-squares
    /// fit of the measured edge displacements ([`Slot::delta_m`], each
    /// weighted by the inverse of its length, as dead reckoning's variance
    /// grows with distance), `anchor` held where it is and every other
    /// vertex tied weakly to where it was (so a part the measurements do
    /// not connect stays put). A loop closure thus spreads the drift it
    /// reveals over the loop instead of leaving it at the closing vertex.
    pub fn relax(&mut self, anchor: usize) {
        let live: Vec<usize> = self.alive().collect();
        let n = live.len();
        if n < 2 {
            return;
        }
        let mut ix = vec![usize::MAX; self.v.len()];
        for (i, &v) in live.iter().enumerate() {
            ix[v] = i;
        }
        let mut a = nalgebra::DMatrix::<f64>::zeros(n, n);
        let mut b = nalgebra::DMatrix::<f64>::zeros(n, 2);
        for (i, &v) in live.iter().enumerate() {
            let prior = if v == anchor { 1e4 } else { 1e-6 };
            a[(i, i)] += prior;
            b[(i, 0)] += prior * self.v[v].pos[0];
            b[(i, 1)] += prior * self.v[v].pos[1];
            for s in &self.v[v].slots {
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
                self.v[v].pos = [x[(i, 0)], x[(i, 1)]];
            }
        }
    }

    /// Merges `a` and `b`, then repeatedly merges vertices reached from one
    /// vertex by exits of the same type (Algorithms 2 and 3 of the paper).
    /// With `check`, every merged pair must pass `Graph::compatible` against
    /// `snapshot` (the map before this merge); on the first failure the
    /// merge is abandoned and `Err` returned, leaving `self` partly merged —
    /// run it on a clone to test a hypothesis. Returns the position residual
    /// of the worst pair relative to its gate (0 without check).
    pub fn merge(
        &mut self,
        a: usize,
        b: usize,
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
            let (keep, gone) = if self.v[y].base || (!self.v[x].base && y < x) {
                (y, x)
            } else {
                (x, y)
            };
            let g = std::mem::replace(
                &mut self.v[gone],
                Vertex {
                    alive: false,
                    base: false,
                    pos: [0.0; 2],
                    weight: 0.0,
                    slots: Vec::new(),
                    refuted: Vec::new(),
                    refuted_from: Vec::new(),
                    reports: 0,
                },
            );
            self.fwd[gone] = keep;
            // Redirect every edge into `gone`.
            for v in &mut self.v {
                for s in &mut v.slots {
                    if s.to == Some(gone) {
                        s.to = Some(keep);
                    }
                }
            }
            let k = &mut self.v[keep];
            let w = k.weight + g.weight;
            if !k.base {
                for i in 0..2 {
                    k.pos[i] = (k.pos[i] * k.weight + g.pos[i] * g.weight) / w;
                }
            }
            k.weight = w;
            k.reports += g.reports;
            k.refuted.extend(g.refuted);
            k.refuted_from.extend(g.refuted_from);
            for mut s in g.slots {
                if s.to == Some(gone) {
                    s.to = Some(keep);
                }
                fuse_slot(&mut self.v[keep].slots, s, precision_deg, &mut work);
            }
            // Slots of the same type within the kept vertex (Algorithm 2's loop).
            let slots = std::mem::take(&mut self.v[keep].slots);
            for s in slots {
                fuse_slot(&mut self.v[keep].slots, s, precision_deg, &mut work);
            }
            if check.is_some() && self.v[keep].slots.iter().any(|s| s.to == Some(keep)) {
                return Err(MergeConflict); // a path to itself: the world has none
            }
            if self.base == Some(gone) {
                self.base = Some(keep);
            }
        }
        Ok(worst)
    }

    /// Whether `x` and `y` may be one place: neither is the base, positions
    /// within the drift gate, exit signatures equal up to `max_slot_mismatch`.
    /// Returns the position residual over the gate (`< 1`).
    fn compatible(
        &self,
        x: usize,
        y: usize,
        c: &MergeCheck,
        snap: &Graph,
    ) -> Result<f64, MergeConflict> {
        let (vx, vy) = (&self.v[x], &self.v[y]);
        if vx.base || vy.base {
            return Err(MergeConflict);
        }
        let d = ((vx.pos[0] - vy.pos[0]).powi(2) + (vx.pos[1] - vy.pos[1]).powi(2)).sqrt();
        let (sx, sy) = (snap.find(x), snap.find(y));
        let md = if sx < snap.v.len() && sy < snap.v.len() {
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
            match nearest_unused(&vy.slots, &used, s.azimuth_deg, c.precision_deg) {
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

    /// The map in `vtm-map/1` form, vertices renumbered densely in order of id.
    /// `doubts` are the strategy's reasons to doubt vertices (see
    /// [`crate::strategy::Strategy::doubts`]), joined per vertex.
    pub fn to_map(&self, complete: bool, doubts: &[(usize, String)]) -> TopoMap {
        let live: Vec<usize> = self.alive().collect();
        let mut id = vec![u32::MAX; self.v.len()];
        for (n, &v) in live.iter().enumerate() {
            id[v] = n as u32;
        }
        let mut edges = Vec::new();
        for &v in &live {
            for s in &self.v[v].slots {
                edges.push(MapEdge {
                    from: id[v],
                    to: s.to.map(|t| id[self.find(t)]),
                    azimuth_deg: wrap_deg(s.azimuth_deg),
                    length_m: s.length_m,
                });
            }
        }
        let base = self.base.map(|b| id[self.find(b)]);
        TopoMap {
            format: MAP_FORMAT.to_string(),
            complete,
            base,
            confidence: None,
            vertices: live
                .iter()
                .map(|&v| MapVertex {
                    id: id[v],
                    base: Some(id[v]) == base,
                    position_m: Some(self.v[v].pos),
                    doubt: {
                        let why: Vec<&str> = doubts
                            .iter()
                            .filter(|(d, _)| self.find(*d) == v)
                            .map(|(_, w)| w.as_str())
                            .collect();
                        (!why.is_empty()).then(|| why.join("; "))
                    },
                })
                .collect(),
            edges,
        }
    }
}

fn nearest(slots: &[Slot], az: f64, tol: f64) -> Option<usize> {
    let mut best: Option<(f64, usize)> = None;
    for (k, s) in slots.iter().enumerate() {
        let d = azimuth_diff_deg(s.azimuth_deg, az).abs();
        if d < tol && best.is_none_or(|(bd, _)| d < bd) {
            best = Some((d, k));
        }
    }
    best.map(|(_, k)| k)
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
fn fuse_slot(slots: &mut Vec<Slot>, s: Slot, tol: f64, work: &mut Vec<(usize, usize)>) {
    match nearest(slots, s.azimuth_deg, tol) {
        Some(k) => {
            let t = &mut slots[k];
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
        None => slots.push(s),
    }
}

#[cfg(test)]
impl Graph {
    /// A vertex for tests: at `pos`, with slots `(azimuth, vertex it leads
    /// to)` in this order, reported `reports` times.
    pub(crate) fn test_vertex(
        &mut self,
        pos: [f64; 2],
        slots: &[(f64, Option<usize>)],
        reports: u32,
    ) -> usize {
        let v = self.add_vertex(pos, false);
        for &(a, to) in slots {
            let mut s = Slot::new(a);
            s.to = to;
            self.v[v].slots.push(s);
        }
        self.v[v].reports = reports;
        v
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A refuted exit is ignored when reported again from the way in it was
    /// refuted from, or with no way in; from another way in it is tried
    /// again, once per way in; driving it forgets the refutations; merged
    /// vertices keep them; a vertex of an older state file (no ways in
    /// recorded) keeps ignoring its refuted exits.
    #[test]
    fn a_refuted_exit_is_tried_again_only_from_another_way_in() {
        let tol = 35.0;
        let mut g = Graph::default();
        let v = g.add_vertex([0.0, 0.0], false);
        for a in [45.0, 152.0, 270.0] {
            g.observe_slot(v, a, tol, None);
        }
        g.refute(v, 53.0, tol, Some(152.0));
        assert_eq!(g.v[v].slots.len(), 2, "the refuted slot is removed");
        assert_eq!(
            g.observe_slot(v, 50.0, tol, Some(160.0)),
            None,
            "same way in"
        );
        assert_eq!(g.observe_slot(v, 50.0, tol, None), None, "no way in");
        let k = g.observe_slot(v, 46.5, tol, Some(95.0));
        assert!(k.is_some(), "another way in: tried again");
        assert!(g.v[v].refuted.is_empty());
        // The retry fails too: each way in now has had its try.
        g.refute(v, 46.5, tol, Some(95.0));
        assert_eq!(g.observe_slot(v, 46.0, tol, Some(152.0)), None);
        assert_eq!(g.observe_slot(v, 46.0, tol, Some(100.0)), None);
        assert!(g.observe_slot(v, 46.0, tol, Some(270.0)).is_some());
        // Driving the exit forgets its refutations.
        g.refute(v, 46.0, tol, Some(270.0));
        g.unrefute(v, 40.0, tol);
        assert!(g.v[v].refuted.is_empty() && g.v[v].refuted_from.is_empty());
        // A merge keeps the refutations of both vertices.
        g.refute(v, 45.0, tol, Some(152.0));
        let w = g.add_vertex([1.0, 0.0], false);
        g.refute(w, 200.0, tol, Some(10.0));
        g.merge(v, w, None, tol).unwrap();
        let k = g.find(v);
        assert_eq!(g.v[k].refuted.len(), 2);
        assert_eq!(g.v[k].refuted_from.len(), 2);
        assert_eq!(g.observe_slot(k, 200.0, tol, Some(20.0)), None);
        // A state written before the ways in were recorded.
        let mut old = serde_json::to_value(&g.v[k]).unwrap();
        old.as_object_mut().unwrap().remove("refuted_from");
        let mut h = Graph::default();
        h.add_vertex([0.0, 0.0], false);
        h.v[0] = serde_json::from_value(old).unwrap();
        assert!(h.v[0].refuted_from.is_empty());
        assert_eq!(h.observe_slot(0, 45.0, tol, Some(95.0)), None);
    }

    /// A map saved before missed crossings were counted loads with none
    /// counted (restart means resume across the upgrade).
    #[test]
    fn a_map_saved_before_missed_crossings_were_counted_loads() {
        let mut g = Graph::default();
        g.add_vertex([0.0, 0.0], true);
        g.missed_found = 2;
        let mut old = serde_json::to_value(&g).unwrap();
        old.as_object_mut().unwrap().remove("missed_found");
        let h: Graph = serde_json::from_value(old).unwrap();
        assert_eq!(h.missed_found, 0);
        assert_eq!(h.v, g.v);
        let back: Graph = serde_json::from_str(&serde_json::to_string(&g).unwrap()).unwrap();
        assert_eq!(back, g);
    }

    /// A square loop of 20 m sides driven with dead reckoning's errors
    /// (per leg: scale 3%, -2%, 4%, -3%; heading +3, -2, +4, -1 degrees),
    /// the positions placed leg after leg as the explorer places them,
    /// then closed back at the start: after relaxation the vertex that
    /// closes the loop (the worst, by dead reckoning) and the mean error
    /// against the true square are smaller, and the closing gap is gone
    /// from the last edge (spread over the loop).
    #[test]
    fn relaxation_spreads_the_drift_a_loop_closure_reveals() {
        let truth = [[0.0, 0.0], [20.0, 0.0], [20.0, 20.0], [0.0, 20.0]];
        let scale = [1.03, 0.98, 1.04, 0.97];
        let turn = [3.0f64, -2.0, 4.0, -1.0];
        let mut g = Graph::default();
        let mut pos = [0.0, 0.0];
        let mut measured = Vec::new();
        for i in 0..4 {
            let (a, b) = (truth[i], truth[(i + 1) % 4]);
            let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
            let t = turn[i].to_radians();
            let d = [
                scale[i] * (dx * t.cos() - dy * t.sin()),
                scale[i] * (dx * t.sin() + dy * t.cos()),
            ];
            measured.push(d);
            g.add_vertex(pos, i == 0);
            pos = [pos[0] + d[0], pos[1] + d[1]];
        }
        for (i, &d) in measured.iter().enumerate() {
            let j = (i + 1) % 4;
            let mut s = Slot::new(0.0);
            s.to = Some(j);
            s.length_m = Some(20.0);
            s.measure(d);
            g.v[i].slots.push(s);
            let mut back = Slot::new(180.0);
            back.to = Some(i);
            back.length_m = Some(20.0);
            back.measure([-d[0], -d[1]]);
            g.v[j].slots.push(back);
        }
        let err = |g: &Graph, i: usize| {
            let p = g.v[i].pos;
            (p[0] - truth[i][0]).hypot(p[1] - truth[i][1])
        };
        let gap = |g: &Graph| {
            let (p, q) = (g.v[3].pos, g.v[0].pos);
            (q[0] - p[0] - measured[3][0]).hypot(q[1] - p[1] - measured[3][1])
        };
        let before: Vec<f64> = (0..4).map(|i| err(&g, i)).collect();
        let gap_before = gap(&g);
        g.relax(0);
        let after: Vec<f64> = (0..4).map(|i| err(&g, i)).collect();
        assert!(
            g.v[0].pos[0].hypot(g.v[0].pos[1]) < 1e-3,
            "the anchor stays"
        );
        assert!(
            after[3] < before[3],
            "closing vertex {:.2} m off after, {:.2} m before",
            after[3],
            before[3]
        );
        let mean = |e: &[f64]| e.iter().sum::<f64>() / e.len() as f64;
        assert!(mean(&after) < mean(&before), "{after:?} vs {before:?}");
        assert!(
            gap(&g) < 0.3 * gap_before,
            "gap {:.2} vs {gap_before:.2}",
            gap(&g)
        );
    }

    /// A vertex no measured edge reaches stays where it is.
    #[test]
    fn relaxation_leaves_unconnected_vertices_in_place() {
        let mut g = Graph::default();
        g.add_vertex([0.0, 0.0], true);
        g.add_vertex([10.0, 0.0], false);
        g.add_vertex([50.0, 50.0], false);
        let mut s = Slot::new(90.0);
        s.to = Some(1);
        s.measure([12.0, 0.0]);
        g.v[0].slots.push(s);
        g.relax(0);
        assert!((g.v[1].pos[0] - 12.0).abs() < 1e-3, "{:?}", g.v[1].pos);
        assert!(g.v[0].pos[0].abs() < 1e-3, "{:?}", g.v[0].pos);
        assert!((g.v[2].pos[0] - 50.0).abs() < 1e-9 && (g.v[2].pos[1] - 50.0).abs() < 1e-9);
    }
}
