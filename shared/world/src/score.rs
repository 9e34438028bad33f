//! The scorer: is a `vtm-map/1` map correct for a world?
//!
//! Main entry points: [`score`] (map against a [`World`]) and [`score_truth`]
//! (map against an abstract [`GroundTruth`] graph). A map is correct when it
//! has the same number of vertices and of directed edges as the world, no
//! unexplored exit, a base, and a one-to-one match from the base along exits
//! whose azimuths agree within [`AZIMUTH_TOLERANCE_DEG`]: a breadth-first
//! search pairs the base vertex with the base crossing, then pairs every map
//! edge of a matched vertex with the world exit of nearest azimuth, and checks
//! that the induced vertex correspondence is a bijection.
//!
//! The ground truth of a world follows the map contract
//! ([`crate::contract`]): [`GroundTruth::from_world`] contracts every
//! two-path crossing that is a bend inside one edge, and a map may leave out
//! grey-band crossings ([`GroundTruth::optional`]): [`score_truth`] tries the
//! subsets of them that fit the map's vertex count (at most
//! [`MAX_GREY_SUBSETS`]).

use crate::geometry::{azimuth_diff_deg, bearing_deg, wrap_deg};
use crate::map::{MapEdge, MapVertex, TopoMap, MAP_FORMAT};
use crate::world::{CrossingKind, World};
use nalgebra::Vector2;
use serde::{Deserialize, Serialize};
use std::collections::{HashMap, VecDeque};

mod contraction;
pub use contraction::{grey_subsets, MAX_GREY_SUBSETS};

/// Largest azimuth difference (degrees) between a map edge and its world exit.
pub const AZIMUTH_TOLERANCE_DEG: f64 = 20.0;

/// One exit of a ground-truth crossing.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GroundExit {
    /// Path index (two paths may join the same pair of crossings).
    pub path: usize,
    pub azimuth_deg: f64,
    /// Crossing index at the other end.
    pub to: usize,
    /// Azimuth of this path seen from `to`.
    pub back_azimuth_deg: f64,
    pub length_m: f64,
}

/// An abstract path network: crossings with positions, exits and the base.
/// Its vertices are the map's (vertex `v` is world crossing
/// [`Self::crossing_of`]`(v)`); every index in it is a vertex index.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GroundTruth {
    pub base: usize,
    /// `[east, north]` metres per crossing.
    pub positions: Vec<[f64; 2]>,
    /// Exits per crossing, sorted by azimuth.
    pub exits: Vec<Vec<GroundExit>>,
    /// World crossing index per vertex (empty: vertex `v` is crossing `v`).
    #[serde(default)]
    pub crossings: Vec<usize>,
    /// Grey-band vertices ([`crate::contract::TwoPathKind::Either`]): a map
    /// may have each as a vertex or not.
    #[serde(default)]
    pub optional: Vec<usize>,
}

impl GroundTruth {
    /// The abstract graph of a loaded world under the map contract: every
    /// bend ([`CrossingKind::Bend`]) contracted into the edge through it,
    /// grey-band crossings ([`CrossingKind::Either`]) kept and listed in
    /// [`Self::optional`].
    pub fn from_world(world: &World) -> Self {
        let kinds: Vec<CrossingKind> = (0..world.crossings.len())
            .map(|c| world.crossing_kind(c))
            .collect();
        Self::of_kinds(world, &kinds)
    }

    /// [`Self::from_world`] with a vertex at every via point of the grey
    /// band ([`World::grey_vias`]: a path turning there by more than
    /// [`crate::contract::VIA_MAX_TURN_DEG`], no crossing drawn), each
    /// listed in [`Self::optional`] after the grey-band crossings: its
    /// exact map has them all, and a map with any of them or none is
    /// correct for it. Vertex `v` of a via point has a
    /// [`Self::crossing_of`] past the world's crossings: the crossing of
    /// [`World::with_vias_as_crossings`] (in `grey_vias` order). The graph
    /// simulators drive [`Self::from_world`], with no vertex at a via point.
    pub fn with_grey_vias(world: &World) -> Self {
        let vias = world.grey_vias();
        let cut = world.with_vias_as_crossings(&vias);
        let kinds: Vec<CrossingKind> = (0..world.crossings.len())
            .map(|c| world.crossing_kind(c))
            .chain(vias.iter().map(|s| CrossingKind::Either {
                turn_deg: s.turn_deg,
            }))
            .collect();
        Self::of_kinds(&cut, &kinds)
    }

    /// The graph of `world`, every crossing of kind `kinds[c]`: the bends
    /// contracted, the grey band listed in [`Self::optional`].
    fn of_kinds(world: &World, kinds: &[CrossingKind]) -> Self {
        let of_kind = |f: fn(&CrossingKind) -> bool| -> Vec<usize> {
            (0..kinds.len()).filter(|&c| f(&kinds[c])).collect()
        };
        let mut raw = Self::every_crossing(world);
        raw.optional = of_kind(|k| matches!(k, CrossingKind::Either { .. }));
        raw.contract(&of_kind(|k| matches!(k, CrossingKind::Bend { .. })))
    }

    /// The abstract graph of a loaded world with every crossing a vertex
    /// (no contract applied).
    pub fn every_crossing(world: &World) -> Self {
        GroundTruth {
            crossings: (0..world.crossings.len()).collect(),
            optional: Vec::new(),
            base: world.base.crossing,
            positions: world.crossings.iter().map(|c| [c.at.x, c.at.y]).collect(),
            exits: (0..world.crossings.len())
                .map(|i| {
                    world
                        .exits(i)
                        .into_iter()
                        .map(|x| GroundExit {
                            path: x.path,
                            azimuth_deg: x.azimuth_deg,
                            to: x.to,
                            back_azimuth_deg: x.back_azimuth_deg,
                            length_m: x.length_m,
                        })
                        .collect()
                })
                .collect(),
        }
    }

    /// An abstract graph of straight paths between `pos` (azimuths and
    /// lengths from geometry); path `i` is `paths[i]`.
    pub fn straight(pos: &[[f64; 2]], paths: &[(usize, usize)], base: usize) -> GroundTruth {
        let mut exits = vec![Vec::new(); pos.len()];
        for (path, &(a, b)) in paths.iter().enumerate() {
            let pa = Vector2::new(pos[a][0], pos[a][1]);
            let pb = Vector2::new(pos[b][0], pos[b][1]);
            let az = bearing_deg(pa, pb);
            let len = (pb - pa).norm();
            exits[a].push(GroundExit {
                path,
                azimuth_deg: az,
                to: b,
                back_azimuth_deg: wrap_deg(az + 180.0),
                length_m: len,
            });
            exits[b].push(GroundExit {
                path,
                azimuth_deg: wrap_deg(az + 180.0),
                to: a,
                back_azimuth_deg: az,
                length_m: len,
            });
        }
        for e in &mut exits {
            e.sort_by(|x: &GroundExit, y: &GroundExit| x.azimuth_deg.total_cmp(&y.azimuth_deg));
        }
        GroundTruth {
            base,
            positions: pos.to_vec(),
            exits,
            crossings: Vec::new(),
            optional: Vec::new(),
        }
    }

    /// Number of paths (undirected edges).
    pub fn paths(&self) -> usize {
        self.exits.iter().map(Vec::len).sum::<usize>() / 2
    }

    /// The exact, complete map of this graph (map vertex `i` is vertex `i`).
    pub fn exact_map(&self) -> TopoMap {
        let vertices = (0..self.exits.len())
            .map(|i| MapVertex {
                id: i as u32,
                base: i == self.base,
                position_m: self.positions.get(i).copied(),
                doubt: None,
            })
            .collect();
        let mut edges = Vec::new();
        for (i, exits) in self.exits.iter().enumerate() {
            for x in exits {
                edges.push(MapEdge {
                    from: i as u32,
                    to: Some(x.to as u32),
                    azimuth_deg: x.azimuth_deg,
                    length_m: Some(x.length_m),
                });
            }
        }
        TopoMap {
            format: MAP_FORMAT.to_string(),
            complete: true,
            base: Some(self.base as u32),
            confidence: None,
            vertices,
            edges,
        }
    }
}

/// The exact, complete map of a world (ground truth for tests and experiments).
pub fn exact_map(world: &World) -> TopoMap {
    GroundTruth::from_world(world).exact_map()
}

/// The verdict on one map.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Score {
    pub correct: bool,
    /// Why the map is incorrect (empty when correct).
    pub reasons: Vec<String>,
    pub map_vertices: usize,
    pub world_vertices: usize,
    /// Explored directed edges of the map.
    pub map_edges: usize,
    /// Directed edges of the world (twice the paths).
    pub world_edges: usize,
    /// Map vertices matched to crossings by the search from the base.
    pub matched_vertices: usize,
    /// Largest azimuth difference among matched edges, degrees.
    pub max_azimuth_error_deg: f64,
}

/// Scores a map against a world under the map contract: against
/// [`GroundTruth::from_world`], and, when that finds it wrong and the world
/// has via points in the grey band, against [`GroundTruth::with_grey_vias`]
/// (a map may have a vertex at each such via point or not); the verdict of
/// the first that finds it correct, else the first's.
pub fn score(map: &TopoMap, world: &World) -> Score {
    let plain = score_truth(map, &GroundTruth::from_world(world));
    if plain.correct || world.grey_vias().is_empty() {
        return plain;
    }
    let with_vias = score_truth(map, &GroundTruth::with_grey_vias(world));
    if with_vias.correct {
        with_vias
    } else {
        plain
    }
}

/// Matches the edges of one map vertex to the exits of its crossing, in
/// order of their best available fit within [`AZIMUTH_TOLERANCE_DEG`], so a
/// tolerance conflict is reported rather than hidden by the order of the
/// file: the exit of every edge (if any), which exits are used, the largest
/// azimuth error matched.
fn match_edges(
    edges: &[(f64, Option<u32>)],
    exits: &[GroundExit],
) -> (Vec<Option<usize>>, Vec<bool>, f64) {
    let mut cands: Vec<(f64, usize, usize)> = Vec::new();
    for (ei, (az, _)) in edges.iter().enumerate() {
        for (xi, x) in exits.iter().enumerate() {
            let d = azimuth_diff_deg(*az, x.azimuth_deg).abs();
            if d <= AZIMUTH_TOLERANCE_DEG {
                cands.push((d, ei, xi));
            }
        }
    }
    cands.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut used = vec![false; exits.len()];
    let mut edge_match: Vec<Option<usize>> = vec![None; edges.len()];
    let mut max_err: f64 = 0.0;
    for (d, ei, xi) in cands {
        if edge_match[ei].is_none() && !used[xi] {
            edge_match[ei] = Some(xi);
            used[xi] = true;
            max_err = max_err.max(d);
        }
    }
    (edge_match, used, max_err)
}

/// Scores a map against an abstract ground-truth graph. A map that is wrong
/// for the whole graph and has `k` vertices fewer is scored again against
/// the graph with each subset of `k` grey-band vertices contracted
/// ([`grey_subsets`], bounded by [`MAX_GREY_SUBSETS`]); the first that
/// fits makes it correct, else the verdict on the whole graph stands.
pub fn score_truth(map: &TopoMap, truth: &GroundTruth) -> Score {
    let whole = score_exact(map, truth);
    let short = truth.exits.len().saturating_sub(map.vertices.len());
    if whole.correct || short == 0 || short > truth.optional.len() {
        return whole;
    }
    grey_subsets(&truth.optional, short)
        .into_iter()
        .map(|left_out| score_exact(map, &truth.contract(&left_out)))
        .find(|s| s.correct)
        .unwrap_or(whole)
}

/// What the counts of a map scored as `s` say against it: invalid,
/// vertices and explored edges other than the world's, exits unexplored.
fn size_reasons(map: &TopoMap, s: &Score) -> Vec<String> {
    let mut reasons = Vec::new();
    if let Err(e) = map.validate() {
        reasons.push(format!("invalid map: {e}"));
    }
    if s.map_vertices != s.world_vertices {
        reasons.push(format!(
            "{} vertices, the world has {} crossings",
            s.map_vertices, s.world_vertices
        ));
    }
    if s.map_edges != s.world_edges {
        reasons.push(format!(
            "{} explored directed edges, the world has {}",
            s.map_edges, s.world_edges
        ));
    }
    let unexplored = map.unexplored();
    if unexplored > 0 {
        reasons.push(format!("{unexplored} exits unexplored"));
    }
    reasons
}

/// Scores a map against exactly this graph (every vertex required).
fn score_exact(map: &TopoMap, truth: &GroundTruth) -> Score {
    let world_edges: usize = truth.exits.iter().map(Vec::len).sum();
    let map_edges = map.edges.iter().filter(|e| e.to.is_some()).count();
    let mut s = Score {
        correct: false,
        reasons: Vec::new(),
        map_vertices: map.vertices.len(),
        world_vertices: truth.exits.len(),
        map_edges,
        world_edges,
        matched_vertices: 0,
        max_azimuth_error_deg: 0.0,
    };
    let mut reasons = size_reasons(map, &s);
    let Some(base) = map.base else {
        reasons.push("the map has no base".to_string());
        s.reasons = reasons;
        return s;
    };
    // Out-edges per map vertex id.
    let mut out: HashMap<u32, Vec<(f64, Option<u32>)>> = HashMap::new();
    for e in &map.edges {
        out.entry(e.from).or_default().push((e.azimuth_deg, e.to));
    }
    let mut m2w: HashMap<u32, usize> = HashMap::new();
    let mut w2m: HashMap<usize, u32> = HashMap::new();
    let mut queue = VecDeque::new();
    m2w.insert(base, truth.base);
    w2m.insert(truth.base, base);
    queue.push_back(base);
    while let Some(v) = queue.pop_front() {
        let c = m2w[&v];
        let edges = out.get(&v).cloned().unwrap_or_default();
        let exits = &truth.exits[c];
        if edges.len() != exits.len() {
            reasons.push(format!(
                "vertex {v} (crossing #{c}) has {} edges, the crossing has {} exits",
                edges.len(),
                exits.len()
            ));
        }
        let (edge_match, used, max_err) = match_edges(&edges, exits);
        s.max_azimuth_error_deg = s.max_azimuth_error_deg.max(max_err);
        for (ei, (az, to)) in edges.iter().enumerate() {
            let Some(xi) = edge_match[ei] else {
                reasons.push(format!(
                    "vertex {v} (crossing #{c}): edge at {az:.1} deg matches no exit within {AZIMUTH_TOLERANCE_DEG} deg"
                ));
                continue;
            };
            let Some(t) = to else { continue };
            let d = exits[xi].to;
            match (m2w.get(t), w2m.get(&d)) {
                (Some(&mapped), _) if mapped != d => reasons.push(format!(
                    "edge {v}->{t} at {az:.1} deg: vertex {t} is crossing #{mapped} but the exit leads to #{d}"
                )),
                (None, Some(&other)) => reasons.push(format!(
                    "edge {v}->{t} at {az:.1} deg leads to crossing #{d}, already matched to vertex {other}"
                )),
                (None, None) => {
                    m2w.insert(*t, d);
                    w2m.insert(d, *t);
                    queue.push_back(*t);
                }
                _ => {}
            }
        }
        for (xi, x) in exits.iter().enumerate() {
            if !used[xi] {
                reasons.push(format!(
                    "crossing #{c} exit at {:.1} deg has no edge at vertex {v}",
                    x.azimuth_deg
                ));
            }
        }
    }
    s.matched_vertices = m2w.len();
    if m2w.len() != map.vertices.len() {
        reasons.push(format!(
            "{} of {} map vertices are not reached from the base",
            map.vertices.len().saturating_sub(m2w.len()),
            map.vertices.len()
        ));
    }
    reasons.dedup();
    s.correct = reasons.is_empty();
    s.reasons = reasons;
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::wrap_deg;
    use crate::map::MapVertex;

    /// A square loop with a tail and a diagonal: 5 crossings, 6 paths.
    fn sample() -> GroundTruth {
        GroundTruth::straight(
            &[
                [0.0, 0.0],
                [20.0, 0.0],
                [20.0, 20.0],
                [0.0, 20.0],
                [-15.0, 0.0],
            ],
            &[(0, 1), (1, 2), (2, 3), (3, 0), (0, 4), (1, 3)],
            0,
        )
    }

    fn sym(n: usize) -> GroundTruth {
        // A cycle of n crossings: every vertex looks the same except the base.
        let pos: Vec<[f64; 2]> = (0..n)
            .map(|i| {
                let a = i as f64 / n as f64 * std::f64::consts::TAU;
                [30.0 * a.cos(), 30.0 * a.sin()]
            })
            .collect();
        let paths: Vec<(usize, usize)> = (0..n).map(|i| (i, (i + 1) % n)).collect();
        GroundTruth::straight(&pos, &paths, 0)
    }

    #[test]
    fn exact_map_is_correct() {
        for t in [sample(), sym(4), sym(7)] {
            let s = score_truth(&t.exact_map(), &t);
            assert!(s.correct, "{:?}", s.reasons);
            assert_eq!(s.matched_vertices, t.exits.len());
        }
    }

    #[test]
    fn renumbered_and_noisy_map_is_correct() {
        let t = sample();
        let mut m = t.exact_map();
        // Renumber vertices (id -> 10 + (4 - id)) and add 15 deg of azimuth error.
        let f = |id: u32| 10 + (4 - id);
        for v in &mut m.vertices {
            v.id = f(v.id);
            v.position_m = None;
        }
        for e in &mut m.edges {
            e.from = f(e.from);
            e.to = e.to.map(f);
            e.azimuth_deg = wrap_deg(e.azimuth_deg + 15.0);
        }
        m.base = Some(f(0));
        m.edges.reverse();
        let s = score_truth(&m, &t);
        assert!(s.correct, "{:?}", s.reasons);
        assert!((s.max_azimuth_error_deg - 15.0).abs() < 1e-9);
    }

    #[test]
    fn missing_edge_is_incorrect() {
        let t = sample();
        let mut m = t.exact_map();
        m.edges.remove(3);
        assert!(!score_truth(&m, &t).correct);
    }

    #[test]
    fn unexplored_edge_is_incorrect() {
        let t = sample();
        let mut m = t.exact_map();
        m.edges[2].to = None;
        let s = score_truth(&m, &t);
        assert!(!s.correct);
        assert!(
            s.reasons.iter().any(|r| r.contains("unexplored")),
            "{:?}",
            s.reasons
        );
    }

    #[test]
    fn extra_vertex_is_incorrect() {
        let t = sample();
        let mut m = t.exact_map();
        m.vertices.push(MapVertex {
            id: 99,
            base: false,
            position_m: None,
            doubt: None,
        });
        assert!(!score_truth(&m, &t).correct);
    }

    #[test]
    fn merged_pair_is_incorrect() {
        // Merge crossings 2 and 3 of the loop of 7 (all degree 2): vertex 3
        // disappears and its edges are redirected to 2.
        let t = sym(7);
        let mut m = t.exact_map();
        m.vertices.retain(|v| v.id != 3);
        for e in &mut m.edges {
            if e.from == 3 {
                e.from = 2;
            }
            if e.to == Some(3) {
                e.to = Some(2);
            }
        }
        m.edges.retain(|e| !(e.from == 2 && e.to == Some(2)));
        assert!(!score_truth(&m, &t).correct);
    }

    #[test]
    fn swapped_targets_are_incorrect() {
        // In a symmetric cycle, swapping the targets of the two exits of one
        // vertex keeps every count and azimuth but breaks the correspondence.
        let t = sym(6);
        let mut m = t.exact_map();
        let idx: Vec<usize> = (0..m.edges.len())
            .filter(|&i| m.edges[i].from == 2)
            .collect();
        let (a, b) = (idx[0], idx[1]);
        let ta = m.edges[a].to;
        m.edges[a].to = m.edges[b].to;
        m.edges[b].to = ta;
        let s = score_truth(&m, &t);
        assert!(!s.correct);
        // Swapping targets across two different vertices in the sample too.
        let t = sample();
        let mut m = t.exact_map();
        let a = m
            .edges
            .iter()
            .position(|e| e.from == 1 && e.to == Some(2))
            .unwrap();
        let b = m
            .edges
            .iter()
            .position(|e| e.from == 1 && e.to == Some(3))
            .unwrap();
        m.edges[a].to = Some(3);
        m.edges[b].to = Some(2);
        assert!(!score_truth(&m, &t).correct);
    }

    #[test]
    fn azimuths_off_by_25_degrees_are_incorrect() {
        let t = sample();
        let mut m = t.exact_map();
        for e in m.edges.iter_mut().filter(|e| e.from == 1) {
            e.azimuth_deg = wrap_deg(e.azimuth_deg + 25.0);
        }
        let s = score_truth(&m, &t);
        assert!(!s.correct);
        assert!(
            s.reasons.iter().any(|r| r.contains("matches no exit")),
            "{:?}",
            s.reasons
        );
    }

    #[test]
    fn no_base_is_incorrect() {
        let t = sample();
        let mut m = t.exact_map();
        m.base = None;
        m.vertices[0].base = false;
        assert!(!score_truth(&m, &t).correct);
    }
}
