//! The explorer's internal map: vertices with exit slots, merging
//! (the paper's Algorithms 2 and 3, optionally checked), shortest paths.

use serde::{Deserialize, Serialize};
use vtm_geom::geometry::{azimuth_diff_deg, wrap_deg};
use vtm_geom::map::{MapEdge, MapVertex, TopoMap, MAP_FORMAT};

mod id;
mod merge;
mod relax;
mod route;
#[cfg(test)]
mod tests;

pub(crate) use id::PerVertex;
pub use id::{SlotId, Slots, VertexId};

/// One exit of a vertex.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Slot {
    pub azimuth_deg: f64,
    /// Vertex reached by this exit, `None` while unexplored.
    pub to: Option<VertexId>,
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
    /// The widest disagreement among this exit's sightings, degrees: how
    /// far a sighting lay from the mean of those before it.
    #[serde(default)]
    pub spread_deg: f64,
    /// Default strategy: a link made after legs that did not fit the map
    /// (`suspect` of 2 or more), checked by a leg driven back along it
    /// from its other end.
    #[serde(default)]
    pub back: BackCheck,
}

/// What a leg driven back along a link made against the map geometry
/// found ([`Slot::back`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BackCheck {
    /// Not driven back yet.
    #[default]
    Unchecked,
    /// Driven back, it arrived here by this exit, the crossing showing
    /// the exits the map has.
    Confirmed,
    /// Driven back, it arrived elsewhere or otherwise.
    Refuted,
}

impl BackCheck {
    /// The stronger evidence of two fused slots: a refutation stands.
    pub fn fuse(self, other: BackCheck) -> BackCheck {
        use BackCheck::*;
        match (self, other) {
            (Refuted, _) | (_, Refuted) => Refuted,
            (Confirmed, _) | (_, Confirmed) => Confirmed,
            _ => Unchecked,
        }
    }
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
            spread_deg: 0.0,
            back: BackCheck::Unchecked,
        }
    }

    /// One more sighting of this exit at `az`: the running mean azimuth.
    pub fn observe(&mut self, az: f64) {
        let n = self.seen as f64;
        self.spread_deg = self
            .spread_deg
            .max(azimuth_diff_deg(az, self.azimuth_deg).abs());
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

    /// Takes `other`'s spread as this slot's when wider (the two fused).
    /// How far apart their means lie is no sighting's disagreement: slots
    /// are fused when they turn out to lead to one place.
    pub fn spread_with(&mut self, other: &Slot) {
        self.spread_deg = self.spread_deg.max(other.spread_deg);
    }

    /// Forgets the link and its measurements (the slot is unexplored again).
    pub fn unlink(&mut self) {
        self.to = None;
        self.length_m = None;
        self.delta_m = None;
        self.delta_n = 0;
        self.traversals = 0;
        self.through = false;
        self.back = BackCheck::Unchecked;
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
    pub slots: Slots,
    /// Azimuths of exits vision reported but could not find when sent there.
    pub refuted: Vec<f64>,
    /// `[exit azimuth, way in]` of each refutation made with the way in
    /// known: a refuted exit reported again from another way in is tried
    /// again (see [`Graph::observe_slot`]).
    #[serde(default)]
    pub refuted_from: Vec<[f64; 2]>,
    /// `[exit azimuth, sightings]` of each refuted exit: the reports that
    /// showed it, before its refutation and since. Seen twice or more and
    /// not found when sent there, it is a contradiction the map keeps (a
    /// real exit vision could not enter, or one it made twice).
    #[serde(default)]
    pub refuted_seen: Vec<[f64; 2]>,
    /// Crossing reports placed at this vertex (default strategy).
    #[serde(default)]
    pub reports: u32,
    /// Of those, reports vision made while it could not see well
    /// (`Report::uncertain`): the vertex is doubted.
    #[serde(default)]
    pub uncertain: u32,
    /// Metres beyond the drift gate of the arrival that closed a loop at
    /// this vertex (`MetricConfig::loop_drift_frac`), while no arrival
    /// since has come to it within the gate: the vertex is doubted.
    #[serde(default)]
    pub loop_unconfirmed_m: Option<f64>,
}

impl Vertex {
    /// A live vertex at `pos` with no slots, reported no times yet.
    fn new(pos: [f64; 2], base: bool) -> Self {
        Vertex {
            alive: true,
            base,
            pos,
            weight: 1.0,
            slots: Slots::default(),
            refuted: Vec::new(),
            refuted_from: Vec::new(),
            refuted_seen: Vec::new(),
            reports: 0,
            uncertain: 0,
            loop_unconfirmed_m: None,
        }
    }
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
    /// The vertices, by [`VertexId`] (`graph[id]`).
    v: Vec<Vertex>,
    pub base: Option<VertexId>,
    /// Union-find forwarding of merged vertices (`fwd[i] == i` for live ones).
    fwd: Vec<VertexId>,
    /// Crossings the map found driven through unreported (a leg linked
    /// through a known crossing, an edge split by a crossing found on it):
    /// the evidence that vision misses crossings on this run.
    #[serde(default)]
    pub missed_found: u32,
    /// Spurious reports the map found (a dead end reported on an edge
    /// driven through, a dead end seen once driven past): the evidence
    /// that vision reports what is not there on this run.
    #[serde(default)]
    pub spurious_found: u32,
    /// Default strategy: seconds per metre of the latest legs that fitted
    /// a direct path (report to report over the measured displacement),
    /// oldest first: the pace a curved leg's duration is read against
    /// (`MetricMap::curved_fits`).
    #[serde(default)]
    pub pace_s_per_m: Vec<f64>,
}

impl Graph {
    /// The live vertex `i` is (itself, or the one it was merged into).
    pub fn find(&self, mut i: VertexId) -> VertexId {
        while self.fwd[i.index()] != i {
            i = self.fwd[i.index()];
        }
        i
    }

    /// The live vertices, in order of id.
    pub fn alive(&self) -> impl Iterator<Item = VertexId> + '_ {
        self.ids().filter(|&i| self[i].alive)
    }

    /// Takes vertex `v` (a crossing vision made up) out of the map: it is
    /// no longer alive and has no slots, and every exit of another vertex
    /// that led to it is unexplored again (a link left to it would lead
    /// nowhere).
    pub fn remove(&mut self, v: VertexId) {
        let v = self.find(v);
        let into: Vec<(VertexId, SlotId)> = self
            .alive()
            .flat_map(|u| self[u].slots.ids().map(move |k| (u, k)))
            .filter(|&(u, k)| self[u].slots[k].to.map(|t| self.find(t)) == Some(v))
            .collect();
        for (u, k) in into {
            self[u].slots[k].unlink();
        }
        let vx = &mut self[v];
        vx.alive = false;
        vx.slots.clear();
    }

    pub fn add_vertex(&mut self, pos: [f64; 2], base: bool) -> VertexId {
        let id = self.next_id();
        self.v.push(Vertex::new(pos, base));
        self.fwd.push(id);
        if base && self.base.is_none() {
            self.base = Some(id);
        }
        id
    }

    /// Index of the slot of `v` nearest `az` within `tol`.
    pub fn slot_near(&self, v: VertexId, az: f64, tol: f64) -> Option<SlotId> {
        nearest(&self[v].slots, az, tol)
    }

    fn is_refuted(&self, v: VertexId, az: f64, tol: f64) -> bool {
        self[v]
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
    fn retry_refuted(&self, v: VertexId, az: f64, tol: f64, entry: Option<f64>) -> bool {
        let Some(e) = entry else { return false };
        let mut by = self[v]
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
        v: VertexId,
        az: f64,
        tol: f64,
        entry: Option<f64>,
    ) -> Option<SlotId> {
        if let Some(k) = self.slot_near(v, az, tol) {
            self[v].slots[k].observe(az);
            return Some(k);
        }
        if self.is_refuted(v, az, tol) {
            if !self.retry_refuted(v, az, tol, entry) {
                self.sighted_refuted(v, az, tol, 1);
                return None;
            }
            tracing::info!(
                vertex = v.index(),
                azimuth = az,
                entry,
                "a refuted exit reported from another way in: trying it again"
            );
            let x = &mut self[v];
            x.refuted.retain(|r| azimuth_diff_deg(*r, az).abs() >= tol);
            x.refuted_seen
                .retain(|[r, _]| azimuth_diff_deg(*r, az).abs() >= tol);
        }
        Some(self[v].slots.push(Slot::new(az)))
    }

    /// Removes an exit vision could not find when sent there from the way
    /// in `entry`.
    pub fn refute(&mut self, v: VertexId, az: f64, tol: f64, entry: Option<f64>) {
        let (a, seen) = match self.slot_near(v, az, tol) {
            Some(k) => {
                let s = self[v].slots.remove(k);
                (s.azimuth_deg, s.seen)
            }
            None => (wrap_deg(az), 0),
        };
        self[v].refuted.push(a);
        self.sighted_refuted(v, a, tol, seen);
        if let Some(e) = entry {
            self[v].refuted_from.push([a, wrap_deg(e)]);
        }
    }

    /// Counts `n` more sightings of the refuted exit at `az`.
    fn sighted_refuted(&mut self, v: VertexId, az: f64, tol: f64, n: u32) {
        let x = &mut self[v];
        match (x.refuted_seen.iter_mut()).find(|[r, _]| azimuth_diff_deg(*r, az).abs() < tol) {
            Some(e) => e[1] += f64::from(n),
            None => x.refuted_seen.push([wrap_deg(az), f64::from(n)]),
        }
    }

    /// Forgets that an exit at `az` was refuted (the robot drove it).
    pub fn unrefute(&mut self, v: VertexId, az: f64, tol: f64) {
        let x = &mut self[v];
        x.refuted.retain(|r| azimuth_diff_deg(*r, az).abs() >= tol);
        x.refuted_seen
            .retain(|[r, _]| azimuth_diff_deg(*r, az).abs() >= tol);
        x.refuted_from
            .retain(|[r, _]| azimuth_diff_deg(*r, az).abs() >= tol);
    }

    pub fn unexplored(&self, v: VertexId) -> Vec<SlotId> {
        (self[v].slots.ids())
            .filter(|&k| self[v].slots[k].to.is_none())
            .collect()
    }

    pub fn total_unexplored(&self) -> usize {
        self.alive().map(|v| self.unexplored(v).len()).sum()
    }

    /// The map in `vtm-map/1` form, vertices renumbered densely in order of id.
    /// `doubts` are the strategy's reasons to doubt vertices (see
    /// [`crate::strategy::ErrorModel::doubts`]), joined per vertex.
    pub fn to_map(&self, complete: bool, doubts: &[(VertexId, String)]) -> TopoMap {
        let live: Vec<VertexId> = self.alive().collect();
        let mut id = PerVertex::new(self, u32::MAX);
        for (n, &v) in live.iter().enumerate() {
            id[v] = n as u32;
        }
        let mut edges = Vec::new();
        for &v in &live {
            for s in &self[v].slots {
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
                    position_m: Some(self[v].pos),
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

fn nearest(slots: &Slots, az: f64, tol: f64) -> Option<SlotId> {
    let mut best: Option<(f64, SlotId)> = None;
    for (k, s) in slots.enumerate() {
        let d = azimuth_diff_deg(s.azimuth_deg, az).abs();
        if d < tol && best.is_none_or(|(bd, _)| d < bd) {
            best = Some((d, k));
        }
    }
    best.map(|(_, k)| k)
}

#[cfg(test)]
impl Graph {
    /// A vertex for tests: at `pos`, with slots `(azimuth, vertex it leads
    /// to)` in this order, reported `reports` times.
    pub(crate) fn test_vertex(
        &mut self,
        pos: [f64; 2],
        slots: &[(f64, Option<VertexId>)],
        reports: u32,
    ) -> VertexId {
        let v = self.add_vertex(pos, false);
        for &(a, to) in slots {
            let mut s = Slot::new(a);
            s.to = to;
            self[v].slots.push(s);
        }
        self[v].reports = reports;
        v
    }
}
