//! The ids of the explorer's map: a vertex ([`VertexId`]) and an exit slot
//! of one vertex ([`SlotId`]). Both are serialised as the bare numbers
//! they stand for, so a state or map written with them reads as before.

use super::{Graph, Vertex};
use serde::{Deserialize, Serialize};
use std::ops::{Index, IndexMut};

/// A vertex of the explorer's map: its place in the [`Graph`], for good (a
/// vertex merged into another stays, dead, forwarding to it: see
/// [`Graph::find`]). Not the id of the vertex in the `vtm-map/1` output,
/// which numbers the live vertices densely ([`Graph::to_map`]).
#[derive(Copy, Clone, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(transparent)]
pub struct VertexId(usize);

impl VertexId {
    /// The first vertex a map adds: the first crossing reported.
    pub const FIRST: VertexId = VertexId(0);

    /// The number the id is saved and logged as.
    pub fn index(self) -> usize {
        self.0
    }
}

/// Tests name vertices by number, also before they are added.
#[cfg(test)]
impl From<usize> for VertexId {
    fn from(i: usize) -> Self {
        VertexId(i)
    }
}

impl Graph {
    /// The id the next vertex added gets.
    pub(super) fn next_id(&self) -> VertexId {
        VertexId(self.v.len())
    }

    /// Every vertex of the map, alive or merged, in order of id.
    pub fn ids(&self) -> impl Iterator<Item = VertexId> {
        (0..self.v.len()).map(VertexId)
    }

    /// Whether `id` names a vertex of this map (alive or merged).
    pub fn contains(&self, id: VertexId) -> bool {
        id.0 < self.v.len()
    }

    /// Whether every id the map holds names one of its vertices (a state
    /// file read back is checked with it).
    pub fn ids_consistent(&self) -> bool {
        let ok = |id: &VertexId| self.contains(*id);
        self.fwd.len() == self.v.len()
            && self.fwd.iter().all(ok)
            && self.base.as_ref().is_none_or(ok)
            && (self.v.iter()).all(|v| v.slots.iter().all(|s| s.to.as_ref().is_none_or(ok)))
    }
}

impl Index<VertexId> for Graph {
    type Output = Vertex;
    fn index(&self, id: VertexId) -> &Vertex {
        &self.v[id.0]
    }
}

impl IndexMut<VertexId> for Graph {
    fn index_mut(&mut self, id: VertexId) -> &mut Vertex {
        &mut self.v[id.0]
    }
}

/// Per-vertex values of one computation over the map (the route search's
/// best paths, the relaxation's rows, the output's dense numbering).
pub(super) struct PerVertex<T>(Vec<T>);

impl<T: Clone> PerVertex<T> {
    /// `x` for every vertex of `g`.
    pub(super) fn new(g: &Graph, x: T) -> Self {
        PerVertex(vec![x; g.v.len()])
    }
}

impl<T> Index<VertexId> for PerVertex<T> {
    type Output = T;
    fn index(&self, id: VertexId) -> &T {
        &self.0[id.0]
    }
}

impl<T> IndexMut<VertexId> for PerVertex<T> {
    fn index_mut(&mut self, id: VertexId) -> &mut T {
        &mut self.0[id.0]
    }
}
