//! The fewest path traversals any explorer could need: an oracle that
//! knows the map still has to drive every path once, and drives some twice
//! to get from one part of the network to another. That is the route
//! inspection (Chinese postman) problem with an open end: the shortest walk
//! from a given crossing that covers every path, ending anywhere, counted
//! in paths driven (every path counts one, whatever its length: the
//! experiments count crossings reached).
//!
//! Main entry point: [`covering_walk`]. The walk exists when the degrees
//! are made even except at its two ends by driving some paths again; the
//! cheapest set of repeats pairs the odd crossings by shortest routes, a
//! minimum-weight perfect matching (`integer_blossom`), minimised over the
//! walk's end. Checked against a breadth-first search over (crossing,
//! paths driven) on small random networks.

use std::collections::VecDeque;

use vtm_world::score::GroundTruth;

/// The fewest paths driven by a walk that starts at crossing `from` and
/// drives every path of `truth` at least once, or `None` when some path
/// cannot be reached from `from` (or `from` is no crossing).
pub fn covering_walk(truth: &GroundTruth, from: usize) -> Option<u64> {
    let n = truth.exits.len();
    if from >= n {
        return None;
    }
    let hops = all_pairs_hops(truth);
    // Every crossing with a path must be reachable.
    if (0..n).any(|v| !truth.exits[v].is_empty() && hops[from][v].is_none()) {
        return None;
    }
    let m = truth.paths() as u64;
    let odd: Vec<usize> = (0..n).filter(|&v| truth.exits[v].len() % 2 == 1).collect();
    // The walk ends at `to`: every crossing but `from` and `to` needs an
    // even degree (with `to == from`, all of them). The crossings left odd
    // are paired by repeated shortest routes.
    let mut best: Option<u64> = None;
    for to in 0..n {
        if hops[from][to].is_none() {
            continue;
        }
        let mut t = odd.clone();
        if from != to {
            for end in [from, to] {
                match t.iter().position(|&v| v == end) {
                    Some(i) => {
                        t.remove(i);
                    }
                    None => t.push(end),
                }
            }
        }
        let extra = pairing_cost(&t, &hops)?;
        best = Some(best.map_or(m + extra, |b| b.min(m + extra)));
    }
    best
}

/// Paths driven by the cheapest pairing of the crossings `t` along
/// shortest routes (`t` has an even count).
fn pairing_cost(t: &[usize], hops: &[Vec<Option<u64>>]) -> Option<u64> {
    let k = t.len();
    if k == 0 {
        return Some(0);
    }
    let mut cost = vec![0i64; k * k];
    for i in 0..k {
        for j in 0..k {
            cost[i * k + j] = hops[t[i]][t[j]]? as i64;
        }
    }
    let mate = integer_blossom::min_weight_perfect_matching(&cost, k);
    let total: i64 = (0..k)
        .filter(|&i| mate[i] > i)
        .map(|i| cost[i * k + mate[i]])
        .sum();
    Some(total as u64)
}

/// Paths on a shortest route between every pair of crossings.
fn all_pairs_hops(truth: &GroundTruth) -> Vec<Vec<Option<u64>>> {
    let n = truth.exits.len();
    (0..n)
        .map(|s| {
            let mut d = vec![None; n];
            d[s] = Some(0u64);
            let mut q = VecDeque::from([s]);
            while let Some(v) = q.pop_front() {
                let dv = d[v].unwrap_or(0);
                for x in &truth.exits[v] {
                    if x.to < n && d[x.to].is_none() {
                        d[x.to] = Some(dv + 1);
                        q.push_back(x.to);
                    }
                }
            }
            d
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// The same by breadth-first search over (crossing, paths driven).
    fn brute_force(paths: &[(usize, usize)], n: usize, from: usize) -> u64 {
        let all = (1u32 << paths.len()) - 1;
        let mut seen = vec![vec![false; 1 << paths.len()]; n];
        let mut q = VecDeque::from([(from, 0u32, 0u64)]);
        seen[from][0] = true;
        while let Some((v, mask, d)) = q.pop_front() {
            if mask == all {
                return d;
            }
            for (i, &(a, b)) in paths.iter().enumerate() {
                for (here, there) in [(a, b), (b, a)] {
                    let next = mask | (1 << i);
                    if here == v && !seen[there][next as usize] {
                        seen[there][next as usize] = true;
                        q.push_back((there, next, d + 1));
                    }
                }
            }
        }
        unreachable!("a connected network is always covered")
    }

    fn network(paths: &[(usize, usize)], n: usize) -> GroundTruth {
        let pos: Vec<[f64; 2]> = (0..n).map(|i| [i as f64 * 10.0, (i % 3) as f64]).collect();
        GroundTruth::straight(&pos, paths, 0)
    }

    #[test]
    fn known_networks() {
        // A chain of three paths: once along it from an end, from the middle
        // crossing the short side twice.
        let chain = network(&[(0, 1), (1, 2), (2, 3)], 4);
        assert_eq!(covering_walk(&chain, 0), Some(3));
        assert_eq!(covering_walk(&chain, 1), Some(4));
        // A star of three spokes from its centre: two spokes there and back.
        let star = network(&[(0, 1), (0, 2), (0, 3)], 4);
        assert_eq!(covering_walk(&star, 0), Some(5));
        // A ring: once round.
        let ring = network(&[(0, 1), (1, 2), (2, 3), (3, 0)], 4);
        assert_eq!(covering_walk(&ring, 2), Some(4));
        // Two rings sharing a crossing, and a loop path at a crossing.
        let eight = network(&[(0, 1), (1, 2), (2, 0), (0, 3), (3, 4), (4, 0), (4, 4)], 5);
        assert_eq!(covering_walk(&eight, 1), Some(7));
        // Not reachable: a path apart from the rest; no such crossing.
        let apart = network(&[(0, 1), (2, 3)], 4);
        assert_eq!(covering_walk(&apart, 0), None);
        assert_eq!(covering_walk(&chain, 9), None);
    }

    #[test]
    fn agrees_with_a_search_over_small_random_networks() {
        let mut rng = ChaCha8Rng::seed_from_u64(13);
        for case in 0..300 {
            let n = rng.gen_range(2..=7);
            // A random spanning tree, then extra paths (parallel ones and
            // loops included), at most 12 in all.
            let mut paths: Vec<(usize, usize)> = (1..n).map(|v| (rng.gen_range(0..v), v)).collect();
            let extra = rng.gen_range(0..=(12 - paths.len()).min(6));
            for _ in 0..extra {
                paths.push((rng.gen_range(0..n), rng.gen_range(0..n)));
            }
            let from = rng.gen_range(0..n);
            let truth = network(&paths, n);
            assert_eq!(
                covering_walk(&truth, from),
                Some(brute_force(&paths, n, from)),
                "case {case}: {paths:?} from {from}"
            );
        }
    }
}
