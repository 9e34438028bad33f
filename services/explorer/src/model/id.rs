//! The ids of the explorer's map: a vertex ([`VertexId`]) and an exit slot
//! of one vertex ([`SlotId`]). Both are serialised as the bare numbers
//! they stand for, so a state or map written with them reads as before.

use super::{Graph, Slot, Vertex};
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
pub(crate) struct PerVertex<T>(Vec<T>);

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

/// An exit slot of one vertex: its place among the vertex's [`Slots`], in
/// the order they were found. Removing or fusing a slot of the vertex
/// renumbers the slots after it, so an id is good until the vertex's
/// slots change.
#[derive(Copy, Clone, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(transparent)]
pub struct SlotId(usize);

impl SlotId {
    /// The first slot of a vertex (a dead end's only one).
    pub const FIRST: SlotId = SlotId(0);
}

/// Tests name slots by number.
#[cfg(test)]
impl From<usize> for SlotId {
    fn from(i: usize) -> Self {
        SlotId(i)
    }
}

/// The exit slots of one vertex, by [`SlotId`] (`slots[id]`).
#[derive(Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(transparent)]
pub struct Slots(Vec<Slot>);

impl Slots {
    pub fn len(&self) -> usize {
        self.0.len()
    }

    pub fn is_empty(&self) -> bool {
        self.0.is_empty()
    }

    pub fn iter(&self) -> std::slice::Iter<'_, Slot> {
        self.0.iter()
    }

    pub fn iter_mut(&mut self) -> std::slice::IterMut<'_, Slot> {
        self.0.iter_mut()
    }

    /// Every slot's id, in order.
    pub fn ids(&self) -> impl Iterator<Item = SlotId> {
        (0..self.0.len()).map(SlotId)
    }

    /// Every slot with its id, in order.
    pub fn enumerate(&self) -> impl Iterator<Item = (SlotId, &Slot)> {
        self.0.iter().enumerate().map(|(k, s)| (SlotId(k), s))
    }

    /// The first slot that satisfies `p`.
    pub fn position(&self, p: impl FnMut(&Slot) -> bool) -> Option<SlotId> {
        self.0.iter().position(p).map(SlotId)
    }

    /// Adds `s` after the others; returns its id.
    pub fn push(&mut self, s: Slot) -> SlotId {
        self.0.push(s);
        SlotId(self.0.len() - 1)
    }

    /// Removes slot `k` (the slots after it move up one).
    pub fn remove(&mut self, k: SlotId) -> Slot {
        self.0.remove(k.0)
    }

    pub fn clear(&mut self) {
        self.0.clear();
    }

    pub fn as_slice(&self) -> &[Slot] {
        &self.0
    }
}

impl std::fmt::Debug for Slots {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        self.0.fmt(f)
    }
}

impl Index<SlotId> for Slots {
    type Output = Slot;
    fn index(&self, k: SlotId) -> &Slot {
        &self.0[k.0]
    }
}

impl IndexMut<SlotId> for Slots {
    fn index_mut(&mut self, k: SlotId) -> &mut Slot {
        &mut self.0[k.0]
    }
}

impl IntoIterator for Slots {
    type Item = Slot;
    type IntoIter = std::vec::IntoIter<Slot>;
    fn into_iter(self) -> Self::IntoIter {
        self.0.into_iter()
    }
}

impl<'a> IntoIterator for &'a Slots {
    type Item = &'a Slot;
    type IntoIter = std::slice::Iter<'a, Slot>;
    fn into_iter(self) -> Self::IntoIter {
        self.0.iter()
    }
}

impl<'a> IntoIterator for &'a mut Slots {
    type Item = &'a mut Slot;
    type IntoIter = std::slice::IterMut<'a, Slot>;
    fn into_iter(self) -> Self::IntoIter {
        self.0.iter_mut()
    }
}
