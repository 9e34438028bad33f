//! The greedy bound: what a greedy online explorer drives when it always
//! knows where it is. Crossings are recognisable (perfect localisation: on
//! arrival it knows which crossing it reached and by which of its exits),
//! so a path driven is known at both ends at once; nothing is verified,
//! nothing is doubted. At a crossing with an unexplored exit it takes one
//! by the same exit-order rule as the default strategy
//! ([`vtm_explorer::ExitOrder`]); otherwise it drives to the nearest
//! crossing that has one, along paths it has driven, by the default's
//! route rule (fewest paths, then fewest metres); when no exit is left
//! anywhere it has reached, it is done.
//!
//! Main entry point: [`greedy_walk`], the crossings traversed (arrivals,
//! the first included, as the experiments count them); [`greedy_mean`]
//! averages it over seeds (the random exit order). The oracle
//! ([`crate::oracle`]) is the fewest any explorer could need; this is what
//! a greedy one needs, the yardstick of the default's online search.

use std::collections::VecDeque;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use vtm_explorer::strategy::metric::TURN_OUTWARD_WEIGHT;
use vtm_explorer::ExitOrder;
use vtm_world::geometry::{azimuth_diff_deg, bearing_deg};
use vtm_world::score::GroundTruth;

use crate::graphsim::SimStart;

/// A walk longer than this many paths driven per path of the world stops
/// (none should: every arrival explores a path or heads for one).
const MAX_PER_PATH: u64 = 1000;

/// What one greedy exploration drove.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct GreedyWalk {
    /// Crossings reached, the first arrival included.
    pub traversals: u64,
    /// Every exit of every crossing reached was explored.
    pub complete: bool,
}

/// The greedy explorer on `truth` from `start` (on the path `start.path`
/// from `start.from` toward `start.toward`, whose far end is not known
/// yet), exits ordered by `order`, ties and random order from `seed`.
pub fn greedy_walk(
    truth: &GroundTruth,
    start: SimStart,
    order: ExitOrder,
    seed: u64,
) -> GreedyWalk {
    let n = truth.exits.len();
    let leg = (start.from < n)
        .then(|| {
            truth.exits[start.from]
                .iter()
                .position(|x| x.path == start.path && x.to == start.toward)
        })
        .flatten();
    let Some(leg) = leg else {
        return GreedyWalk {
            traversals: 0,
            complete: false,
        };
    };
    let mut w = Walk {
        truth,
        order,
        rng: ChaCha8Rng::seed_from_u64(seed ^ 0x6752_4545_4459),
        explored: truth.exits.iter().map(|x| vec![false; x.len()]).collect(),
        reached: vec![false; n],
        first: start.toward,
        at: start.toward,
        entry: Some(far_end(truth, start.from, leg)),
        traversals: 1,
    };
    w.reached[w.at] = true;
    let limit = MAX_PER_PATH * (truth.paths() as u64 + 1);
    while w.traversals < limit {
        let k = match w.open_here() {
            open if !open.is_empty() => w.choose(&open),
            _ => match w.route_to_open() {
                Some(k) => k,
                None => {
                    return GreedyWalk {
                        traversals: w.traversals,
                        complete: true,
                    }
                }
            },
        };
        w.drive(k);
    }
    GreedyWalk {
        traversals: w.traversals,
        complete: false,
    }
}

/// The mean of [`greedy_walk`] over `seeds` seeds (1 to `seeds`); `None`
/// when a walk does not complete (a world not connected from its start).
pub fn greedy_mean(
    truth: &GroundTruth,
    start: SimStart,
    order: ExitOrder,
    seeds: u64,
) -> Option<f64> {
    let mut sum = 0u64;
    for seed in 1..=seeds.max(1) {
        let w = greedy_walk(truth, start, order, seed);
        if !w.complete {
            return None;
        }
        sum += w.traversals;
    }
    Some(sum as f64 / seeds.max(1) as f64)
}

/// The exit of the far end of exit `k` of crossing `c` by which a robot
/// driving it arrives: the far crossing's exit of the same path whose
/// azimuth is nearest the path's back azimuth (for a path from `c` back to
/// itself, the other of its two ends).
fn far_end(truth: &GroundTruth, c: usize, k: usize) -> usize {
    let x = &truth.exits[c][k];
    truth.exits[x.to]
        .iter()
        .enumerate()
        .filter(|&(i, y)| y.path == x.path && y.to == c && !(x.to == c && i == k))
        .map(|(i, y)| (i, azimuth_diff_deg(y.azimuth_deg, x.back_azimuth_deg).abs()))
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(i, _)| i)
        .expect("every path of a ground truth has two ends")
}

/// A greedy exploration in progress: at crossing `at`, arrived by its exit
/// `entry`.
struct Walk<'a> {
    truth: &'a GroundTruth,
    order: ExitOrder,
    rng: ChaCha8Rng,
    /// Per crossing and exit: driven (from either end).
    explored: Vec<Vec<bool>>,
    reached: Vec<bool>,
    /// The first crossing reached.
    first: usize,
    at: usize,
    entry: Option<usize>,
    traversals: u64,
}

impl Walk<'_> {
    fn open_here(&self) -> Vec<usize> {
        (0..self.explored[self.at].len())
            .filter(|&k| !self.explored[self.at][k])
            .collect()
    }

    /// Drives exit `k` of the current crossing to its far end.
    fn drive(&mut self, k: usize) {
        let x = &self.truth.exits[self.at][k];
        let back = far_end(self.truth, self.at, k);
        self.explored[self.at][k] = true;
        self.explored[x.to][back] = true;
        self.at = x.to;
        self.entry = Some(back);
        self.reached[self.at] = true;
        self.traversals += 1;
    }

    /// The exit to take among `open`, by the exit order (the default
    /// strategy's rule: [`ExitOrder`]), ties at random.
    fn choose(&mut self, open: &[usize]) -> usize {
        let exits = &self.truth.exits[self.at];
        let az = |k: usize| exits[k].azimuth_deg;
        // The way in is `entry`'s azimuth; straight on is opposite it.
        let entry_az = self.entry.map(|e| exits[e].azimuth_deg);
        let turn = |k: usize| entry_az.map_or(0.0, |en| azimuth_diff_deg(az(k), en + 180.0).abs());
        let here = self.truth.positions[self.at];
        let first = self.truth.positions[self.first];
        let outward = |k: usize| {
            let d = ((here[0] - first[0]).powi(2) + (here[1] - first[1]).powi(2)).sqrt();
            if d < 1.0 {
                return 0.0;
            }
            let to_first = bearing_deg(here.into(), first.into());
            azimuth_diff_deg(az(k), to_first).abs()
        };
        let score = |k: usize| match self.order {
            ExitOrder::Random => 0.0,
            ExitOrder::SharpestTurn => turn(k),
            ExitOrder::TurnAndOutward => {
                TURN_OUTWARD_WEIGHT * outward(k) + (1.0 - TURN_OUTWARD_WEIGHT) * turn(k)
            }
        };
        let best = open.iter().map(|&k| score(k)).fold(f64::MIN, f64::max);
        let ties: Vec<usize> = open
            .iter()
            .copied()
            .filter(|&k| score(k) >= best - 1e-9)
            .collect();
        ties[self.rng.gen_range(0..ties.len())]
    }

    /// The first exit on the way to the nearest reached crossing with an
    /// unexplored exit, along driven paths: fewest paths, then fewest
    /// metres; `None` when there is none.
    fn route_to_open(&self) -> Option<usize> {
        let n = self.truth.exits.len();
        let has_open = |c: usize| self.reached[c] && self.explored[c].iter().any(|e| !e);
        // (paths, metres, first exit) per crossing, breadth first by paths.
        let mut best: Vec<Option<(u64, f64, usize)>> = vec![None; n];
        best[self.at] = Some((0, 0.0, usize::MAX));
        let mut q = VecDeque::from([self.at]);
        let mut found: Option<(u64, f64, usize)> = None;
        while let Some(c) = q.pop_front() {
            let (h, m, first) = best[c].expect("queued crossings have a route");
            if found.is_some_and(|(fh, ..)| h > fh) {
                break;
            }
            if c != self.at && has_open(c) {
                if found.is_none_or(|(fh, fm, _)| h < fh || (h == fh && m < fm)) {
                    found = Some((h, m, first));
                }
                continue;
            }
            for (k, x) in self.truth.exits[c].iter().enumerate() {
                if !self.explored[c][k] {
                    continue;
                }
                let (nm, nf) = (m + x.length_m, if c == self.at { k } else { first });
                match best[x.to] {
                    None => {
                        best[x.to] = Some((h + 1, nm, nf));
                        q.push_back(x.to);
                    }
                    Some((bh, bm, _)) if bh == h + 1 && nm < bm => {
                        best[x.to] = Some((h + 1, nm, nf))
                    }
                    _ => {}
                }
            }
        }
        found.map(|(.., first)| first)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::oracle::covering_walk;

    fn net(pos: &[[f64; 2]], paths: &[(usize, usize)]) -> GroundTruth {
        GroundTruth::straight(pos, paths, 0)
    }

    /// On the path `path` from `from` toward `toward`.
    fn start(from: usize, toward: usize, path: usize) -> SimStart {
        SimStart {
            from,
            toward,
            path,
            fraction: 0.5,
        }
    }

    fn outcomes(t: &GroundTruth, s: SimStart, order: ExitOrder) -> Vec<u64> {
        let mut v: Vec<u64> = (0..64)
            .map(|seed| {
                let w = greedy_walk(t, s, order, seed);
                assert!(w.complete, "seed {seed}");
                w.traversals
            })
            .collect();
        v.sort_unstable();
        v.dedup();
        v
    }

    /// A star of three spokes, reached along spoke 0: each spoke out and
    /// back (the way in is a spoke not yet driven), the last one out only:
    /// 1 + 2 + 2 + 1, whatever the order.
    #[test]
    fn a_star_drives_every_spoke_out_and_back_but_the_last() {
        let t = net(
            &[[0.0, 0.0], [0.0, -20.0], [20.0, 0.0], [0.0, 20.0]],
            &[(0, 1), (0, 2), (0, 3)],
        );
        for order in [
            ExitOrder::Random,
            ExitOrder::SharpestTurn,
            ExitOrder::TurnAndOutward,
        ] {
            assert_eq!(outcomes(&t, start(1, 0, 0), order), [6], "{order:?}");
        }
    }

    /// A ring of four reached along one of its paths: once round, either
    /// way: the first arrival and four paths.
    #[test]
    fn a_ring_is_driven_once_round() {
        let t = net(
            &[[0.0, 0.0], [20.0, 0.0], [20.0, 20.0], [0.0, 20.0]],
            &[(0, 1), (1, 2), (2, 3), (3, 0)],
        );
        assert_eq!(outcomes(&t, start(0, 1, 0), ExitOrder::Random), [5]);
    }

    /// Two paths between crossings 0 and 1 (one straight, one round a
    /// bed) and a dead end 2 by which the robot arrives at 0. Taking a
    /// parallel path first: 0 -> 1 -> 0 by the other -> 2, 4 in all; the
    /// way in first: 0 -> 2 -> 0 -> 1 -> 0, 5. The sharpest turn takes the
    /// way in (it counts as 180 degrees) first.
    #[test]
    fn parallel_paths_are_two_paths() {
        let pos = [[0.0, 0.0], [30.0, 0.0], [-20.0, 0.0]];
        let mut t = net(&pos, &[(0, 1), (0, 1), (0, 2)]);
        // Path 1 leaves 0 at 60 degrees and reaches 1 from 300 (round a bed).
        for (c, az) in [(0usize, 60.0), (1, 300.0)] {
            let x = t.exits[c].iter_mut().find(|x| x.path == 1).unwrap();
            x.azimuth_deg = az;
            x.back_azimuth_deg = if c == 0 { 300.0 } else { 60.0 };
            x.length_m = 40.0;
        }
        assert_eq!(outcomes(&t, start(2, 0, 2), ExitOrder::Random), [4, 5]);
        assert_eq!(outcomes(&t, start(2, 0, 2), ExitOrder::SharpestTurn), [5]);
    }

    /// A loop path from crossing 1 back to itself (a lollipop) at the end
    /// of a stick 0-1, reached at 1 along the stick: round the loop (1),
    /// then the stick (1): 3, or the stick first, back, then the loop: 4.
    #[test]
    fn a_loop_path_is_driven_once() {
        let mut t = net(&[[0.0, 0.0], [20.0, 0.0]], &[(0, 1)]);
        for (az, back) in [(45.0, 135.0), (135.0, 45.0)] {
            t.exits[1].push(vtm_world::score::GroundExit {
                path: 1,
                azimuth_deg: az,
                to: 1,
                back_azimuth_deg: back,
                length_m: 30.0,
            });
        }
        assert_eq!(outcomes(&t, start(0, 1, 0), ExitOrder::Random), [3, 4]);
    }

    /// The way to the nearest crossing with an unexplored exit: fewest
    /// paths first (7, one 50 m path away, before 5, two 5 m paths away),
    /// then fewest metres (1, one 30 m path away, before 7).
    #[test]
    fn it_heads_for_the_fewest_paths_then_the_fewest_metres() {
        let pos = [
            [0.0, 0.0],   // 0: where the robot is, every exit driven
            [30.0, 0.0],  // 1: exit to 4 unexplored
            [0.0, 5.0],   // 2
            [-20.0, 0.0], // 3: a dead end, driven
            [40.0, 0.0],  // 4
            [0.0, 10.0],  // 5: exit to 6 unexplored
            [0.0, 20.0],  // 6
            [0.0, -50.0], // 7: exit to 8 unexplored
            [0.0, -60.0], // 8
        ];
        let paths = [
            (0, 1),
            (1, 4),
            (0, 2),
            (2, 5),
            (5, 6),
            (0, 3),
            (0, 7),
            (7, 8),
        ];
        let t = net(&pos, &paths);
        let driven = [0, 2, 3, 5, 6];
        let explored = t
            .exits
            .iter()
            .map(|xs| xs.iter().map(|x| driven.contains(&x.path)).collect())
            .collect();
        let mut w = Walk {
            truth: &t,
            order: ExitOrder::Random,
            rng: ChaCha8Rng::seed_from_u64(1),
            explored,
            reached: vec![true, true, true, true, false, true, false, true, false],
            first: 3,
            at: 0,
            entry: None,
            traversals: 6,
        };
        let k = w.route_to_open().unwrap();
        assert_eq!(t.exits[0][k].to, 1);
        // With 1's exit explored too: 7 (one path, 50 m) before 5 (two
        // paths, 10 m).
        let k14 = t.exits[1].iter().position(|x| x.to == 4).unwrap();
        w.explored[1][k14] = true;
        let k = w.route_to_open().unwrap();
        assert_eq!(t.exits[0][k].to, 7);
        // Nothing open anywhere reached: done.
        for xs in &mut w.explored {
            xs.iter_mut().for_each(|e| *e = true);
        }
        assert_eq!(w.route_to_open(), None);
    }

    /// Never fewer than the oracle's covering walk, on small random
    /// networks (parallel paths and loops included); always complete.
    #[test]
    fn never_below_the_oracle_on_random_networks() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        for case in 0..200 {
            let n = rng.gen_range(2..=8);
            let mut paths: Vec<(usize, usize)> = (1..n).map(|v| (rng.gen_range(0..v), v)).collect();
            for _ in 0..rng.gen_range(0..=5) {
                let a = rng.gen_range(0..n);
                let b = (a + rng.gen_range(1..n)) % n;
                paths.push((a, b));
            }
            let pos: Vec<[f64; 2]> = (0..n)
                .map(|_| [rng.gen_range(0.0..100.0), rng.gen_range(0.0..100.0)])
                .collect();
            let t = net(&pos, &paths);
            let (a, b) = paths[0];
            let oracle = 1 + covering_walk(&t, b).unwrap();
            let w = greedy_walk(&t, start(a, b, 0), ExitOrder::Random, case);
            assert!(w.complete, "case {case}: {paths:?}");
            assert!(w.traversals >= oracle, "case {case}: {w:?} < {oracle}");
        }
    }
}
