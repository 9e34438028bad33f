//! The map contract on the ground-truth graph ([`crate::contract`]):
//! contracting two-path vertices into the path through them
//! ([`GroundTruth::contract`]), and the grey band's subsets a map may leave
//! out ([`grey_subsets`]).

use super::{GroundExit, GroundTruth};

/// Most subsets of grey-band vertices [`super::score_truth`] tries as left
/// out of a map (see [`grey_subsets`]).
pub const MAX_GREY_SUBSETS: usize = 4096;

impl GroundTruth {
    /// World crossing index of vertex `v`.
    pub fn crossing_of(&self, v: usize) -> usize {
        self.crossings.get(v).copied().unwrap_or(v)
    }

    /// The vertex that is world crossing `crossing`, if it is one (a bend
    /// contracted into an edge is none).
    pub fn vertex_of(&self, crossing: usize) -> Option<usize> {
        if self.crossings.is_empty() {
            (crossing < self.exits.len()).then_some(crossing)
        } else {
            self.crossings.iter().position(|&c| c == crossing)
        }
    }

    /// Whether vertex `v` can be contracted into the path through it: not
    /// the base, exactly two exits, of two different paths (a vertex whose
    /// two exits are the ends of one loop path stays, or the loop would
    /// vanish).
    pub fn contractible(&self, v: usize) -> bool {
        v != self.base
            && matches!(self.exits.get(v).map(Vec::as_slice), Some([a, b]) if a.path != b.path)
    }

    /// This graph with the vertices `drop` contracted (those that are
    /// [`Self::contractible`]; others stay): each chain of contracted
    /// vertices and the paths through them becomes one path between its far
    /// ends, leaving and arriving at the far ends' azimuths, its length the
    /// sum, its `path` the smallest path index along it. A chain may close
    /// on one vertex (a loop path) or run beside another path (parallel
    /// paths). Vertices are renumbered in order; [`Self::crossings`] keeps
    /// the world crossing of each, and grey-band vertices stay listed.
    pub fn contract(&self, drop: &[usize]) -> GroundTruth {
        let n = self.exits.len();
        let mut dropped = vec![false; n];
        for &v in drop {
            if v < n && self.contractible(v) {
                dropped[v] = true;
            }
        }
        let keep: Vec<usize> = (0..n).filter(|&v| !dropped[v]).collect();
        let mut index = vec![usize::MAX; n];
        for (i, &v) in keep.iter().enumerate() {
            index[v] = i;
        }
        let exits = keep
            .iter()
            .map(|&v| {
                let mut ex: Vec<GroundExit> = self.exits[v]
                    .iter()
                    .map(|x| {
                        let mut joined = self.walk(&dropped, x);
                        joined.to = index[joined.to];
                        joined
                    })
                    .collect();
                ex.sort_by(|a, b| a.azimuth_deg.total_cmp(&b.azimuth_deg));
                ex
            })
            .collect();
        GroundTruth {
            base: index[self.base],
            positions: keep
                .iter()
                .filter_map(|&v| self.positions.get(v).copied())
                .collect(),
            exits,
            crossings: keep.iter().map(|&v| self.crossing_of(v)).collect(),
            optional: (self.optional.iter())
                .filter(|&&v| v < n && !dropped[v])
                .map(|&v| index[v])
                .collect(),
        }
    }

    /// Exit `x` followed through contracted vertices to the first kept one
    /// (its index in this graph).
    fn walk(&self, dropped: &[bool], x: &GroundExit) -> GroundExit {
        let mut out = x.clone();
        let mut path = x.path;
        // A chain from a kept vertex ends at a kept vertex: every contracted
        // vertex on it has two exits, one used coming in and one going out.
        for _ in 0..self.exits.len() {
            if !dropped[out.to] {
                break;
            }
            let [a, b] = &self.exits[out.to][..] else {
                break;
            };
            let next = if a.path == path { b } else { a };
            path = next.path;
            out.path = out.path.min(path);
            out.length_m += next.length_m;
            out.back_azimuth_deg = next.back_azimuth_deg;
            out.to = next.to;
        }
        out
    }
}

/// The subsets of `k` of the `grey` vertices, in lexicographic order, at
/// most [`MAX_GREY_SUBSETS`] of them: a map `k` vertices short of the graph
/// is tried with each left out. Past the bound (e.g. 5 of 40 grey vertices)
/// the rest is not tried, and such a map is scored against the first
/// subsets only: it may be called wrong though a later subset fits it.
pub fn grey_subsets(grey: &[usize], k: usize) -> Vec<Vec<usize>> {
    let n = grey.len();
    let mut out = Vec::new();
    if k > n {
        return out;
    }
    let mut idx: Vec<usize> = (0..k).collect();
    loop {
        out.push(idx.iter().map(|&i| grey[i]).collect());
        if out.len() >= MAX_GREY_SUBSETS {
            return out;
        }
        // The rightmost index that can still move right.
        let Some(i) = (0..k).rev().find(|&i| idx[i] < n - k + i) else {
            return out;
        };
        idx[i] += 1;
        for j in i + 1..k {
            idx[j] = idx[j - 1] + 1;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::score_truth;
    use super::*;

    /// A chain 0 - 1 - 2 - 3 (1 and 2 two-path, turning slightly), a fork at
    /// 3 to the dead ends 4 and 5; base 0.
    fn chain() -> GroundTruth {
        GroundTruth::straight(
            &[
                [0.0, 0.0],
                [0.0, 10.0],
                [1.0, 20.0],
                [1.5, 30.0],
                [-8.0, 38.0],
                [10.0, 38.0],
            ],
            &[(0, 1), (1, 2), (2, 3), (3, 4), (3, 5)],
            0,
        )
    }

    #[test]
    fn a_chain_of_bends_becomes_one_path_between_its_far_ends() {
        let t = chain();
        let c = t.contract(&[1, 2]);
        assert_eq!(c.exits.len(), 4);
        assert_eq!(c.crossings, vec![0, 3, 4, 5]);
        assert_eq!(c.paths(), 3);
        let out = &c.exits[0][0];
        assert_eq!((out.to, out.path), (1, 0));
        // Leaves 0 as path 0 does, arrives at 3 as path 2 does.
        assert_eq!(out.azimuth_deg, t.exits[0][0].azimuth_deg);
        let into3 = t.exits[3].iter().find(|x| x.to == 2).unwrap();
        assert_eq!(out.back_azimuth_deg, into3.azimuth_deg);
        let len: f64 = [0, 1, 2]
            .iter()
            .map(|&v| t.exits[v].iter().find(|x| x.to == v + 1).unwrap().length_m)
            .sum();
        assert!((out.length_m - len).abs() < 1e-9);
        // And back the same way.
        let back = c.exits[1].iter().find(|x| x.to == 0).unwrap();
        assert_eq!(back.path, 0);
        assert_eq!(back.back_azimuth_deg, out.azimuth_deg);
        assert!((back.length_m - len).abs() < 1e-9);
        // The exact map of the contracted graph is correct for it.
        assert!(score_truth(&c.exact_map(), &c).correct);
    }

    #[test]
    fn the_base_and_dead_ends_are_never_contracted() {
        let mut t = chain();
        t.base = 1;
        assert_eq!(t.contract(&[1, 4, 5]), {
            let mut same = t.clone();
            same.crossings = (0..6).collect();
            same
        });
        t.base = 0;
        // A dead end (one exit) and a three-way crossing stay.
        assert_eq!(t.contract(&[3, 4]).exits.len(), 6);
    }

    #[test]
    fn a_loop_through_bends_closes_on_its_crossing() {
        // Base 0 - 1, and a loop 1 - 2 - 3 - 1 whose 2 and 3 are bends.
        let t = GroundTruth::straight(
            &[[0.0, -10.0], [0.0, 0.0], [8.0, 10.0], [-8.0, 10.0]],
            &[(0, 1), (1, 2), (2, 3), (3, 1)],
            0,
        );
        let c = t.contract(&[2, 3]);
        assert_eq!(c.exits.len(), 2);
        let loops: Vec<&GroundExit> = c.exits[1].iter().filter(|x| x.to == 1).collect();
        assert_eq!(loops.len(), 2);
        assert_eq!(loops[0].path, loops[1].path);
        assert_eq!(loops[0].back_azimuth_deg, loops[1].azimuth_deg);
        assert_eq!(loops[1].back_azimuth_deg, loops[0].azimuth_deg);
        assert_eq!(c.paths(), 2);
        assert!(score_truth(&c.exact_map(), &c).correct);
        // The loop's crossing (three exits) stays when asked to go.
        assert_eq!(c.contract(&[1]).exits.len(), 2);
    }

    #[test]
    fn a_bend_beside_a_direct_path_makes_parallel_paths() {
        // 0 - 1 direct, and 0 - 2 - 1 round a bed; 1 - 3 a dead end.
        let t = GroundTruth::straight(
            &[[0.0, 0.0], [20.0, 0.0], [10.0, 8.0], [30.0, 0.0]],
            &[(0, 1), (0, 2), (2, 1), (1, 3)],
            0,
        );
        let c = t.contract(&[2]);
        let to1: Vec<&GroundExit> = c.exits[0].iter().filter(|x| x.to == 1).collect();
        assert_eq!(to1.len(), 2);
        assert_ne!(to1[0].path, to1[1].path);
        assert!(score_truth(&c.exact_map(), &c).correct);
    }

    #[test]
    fn a_grey_band_vertex_may_be_in_the_map_or_not() {
        let mut t = chain();
        t.optional = vec![1, 2];
        // With both, with either one, with neither: correct.
        for left_out in [vec![], vec![1], vec![2], vec![1, 2]] {
            let m = t.contract(&left_out).exact_map();
            let s = score_truth(&m, &t);
            assert!(s.correct, "{left_out:?}: {:?}", s.reasons);
        }
        // Without the grey band, leaving one out is wrong.
        t.optional.clear();
        let s = score_truth(&t.contract(&[1]).exact_map(), &t);
        assert!(!s.correct);
        assert!(
            s.reasons.iter().any(|r| r.contains("vertices")),
            "{:?}",
            s.reasons
        );
        // A map short of more vertices than the grey band has stays wrong.
        t.optional = vec![1];
        assert!(!score_truth(&t.contract(&[1, 2]).exact_map(), &t).correct);
    }

    #[test]
    fn grey_subsets_are_every_k_subset_up_to_the_bound() {
        assert_eq!(
            grey_subsets(&[3, 5, 7], 2),
            vec![vec![3, 5], vec![3, 7], vec![5, 7]]
        );
        assert!(grey_subsets(&[1], 2).is_empty());
        let many: Vec<usize> = (0..40).collect();
        assert_eq!(grey_subsets(&many, 5).len(), MAX_GREY_SUBSETS);
    }
}
