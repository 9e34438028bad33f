//! The garden variety ([`crate::Variety::Garden`]): what real gardens have
//! and the plain kinds never draw, added to a drawn network.
//!
//! In order, each change tried and kept only when the path still fits
//! ([`crate::fit::path_fits`]):
//! 1. the network is spread by 15-40% (room for the rest);
//! 2. near-straight two-path crossings: a path is split at a new crossing
//!    where it turns by 0-[`NEAR_STRAIGHT_MAX_TURN_DEG`] degrees (bends,
//!    the contract's grey band and just above it);
//! 3. mixed widths, 0.8-4 m;
//! 4. parallel paths: a second (sometimes a third) path between the two
//!    crossings of a path, curving round a bed, short or long;
//! 5. bends: via points on straight paths.
//!
//! The turn of a split is drawn from a fixed range, not from the contract's
//! thresholds, so that a world stays the same when those are measured anew.

use nalgebra::Vector2;
use rand::seq::SliceRandom;
use rand::Rng;
use rand_chacha::ChaCha8Rng;

use crate::fit::{exits, path_fits, SEPARATION_DEG};
use crate::Net;

/// Largest turn (degrees) of a near-straight crossing the variety draws.
pub const NEAR_STRAIGHT_MAX_TURN_DEG: f64 = 55.0;
/// Share of worlds that get near-straight crossings, and parallel paths.
const NEAR_STRAIGHT_SHARE: f64 = 0.6;
const PARALLEL_SHARE: f64 = 0.6;
/// Shortest distance between two crossings joined by parallel paths.
const PARALLEL_MIN_M: f64 = 12.0;
/// Shortest path a split may cut in two.
const SPLIT_MIN_M: f64 = 18.0;

/// How many near-straight crossings to add to a world of `n` crossings (the
/// kind then draws `n` less that many).
pub(crate) fn splits(n: usize, rng: &mut ChaCha8Rng) -> usize {
    if !rng.gen_bool(NEAR_STRAIGHT_SHARE) {
        return 0;
    }
    rng.gen_range(1..=(n / 10).clamp(1, 6)).min(n - 6)
}

/// Adds the variety's features to `net`; false when the `splits` near-straight
/// crossings did not fit (the caller draws again).
pub(crate) fn decorate(net: &mut Net, splits: usize, rng: &mut ChaCha8Rng) -> bool {
    let f = rng.gen_range(1.15..1.4);
    for p in &mut net.at {
        *p *= f;
    }
    for (_, _, _, via) in &mut net.paths {
        for v in via {
            *v *= f;
        }
    }
    round_kinks(net);
    for _ in 0..splits {
        if !split_one(net, rng) {
            return false;
        }
    }
    widths(net, rng);
    if rng.gen_bool(PARALLEL_SHARE) {
        let pairs = rng.gen_range(1..=(net.at.len() / 12).clamp(1, 8));
        for _ in 0..pairs {
            parallel(net, rng);
        }
    }
    bends(net, rng);
    true
}

/// The drawn network's curves rounded: every path with via points is cut at
/// its corners (Chaikin's scheme, three times), so that no via point kinks
/// by more than the loader's via-point rule allows; a path that does not fit
/// so keeps its via points.
fn round_kinks(net: &mut Net) {
    for k in 0..net.paths.len() {
        let (a, b, w, via) = net.paths[k].clone();
        if via.is_empty() {
            continue;
        }
        let mut pts = vec![net.at[a]];
        pts.extend(via);
        pts.push(net.at[b]);
        for _ in 0..3 {
            let mut cut = vec![pts[0]];
            for s in pts.windows(2) {
                cut.push(s[0] * 0.75 + s[1] * 0.25);
                cut.push(s[0] * 0.25 + s[1] * 0.75);
            }
            cut.push(pts[pts.len() - 1]);
            // The cuts next to the crossings keep the exits where they were.
            cut.remove(1);
            cut.remove(cut.len() - 2);
            pts = cut;
        }
        pts.dedup_by(|p, q| (*p - *q).norm() < 0.6);
        let n = pts.len();
        try_path(net, k, (a, b, w, pts[1..n - 1].to_vec()));
    }
}

/// Tries to undo-or-keep: applies `change` to path `k`, keeps it if the
/// path fits, restores the old path otherwise.
fn try_path(net: &mut Net, k: usize, new: (usize, usize, f64, Vec<Vector2<f64>>)) -> bool {
    let old = std::mem::replace(&mut net.paths[k], new);
    if path_fits(net, k) {
        true
    } else {
        net.paths[k] = old;
        false
    }
}

fn unit_normal(a: Vector2<f64>, b: Vector2<f64>) -> (Vector2<f64>, Vector2<f64>) {
    let u = (b - a).normalize();
    (u, Vector2::new(-u.y, u.x))
}

/// Splits a long path at a new crossing where it turns by a drawn angle.
fn split_one(net: &mut Net, rng: &mut ChaCha8Rng) -> bool {
    let mut cand: Vec<usize> = (0..net.paths.len())
        .filter(|&k| (net.at[net.paths[k].1] - net.at[net.paths[k].0]).norm() >= SPLIT_MIN_M)
        .collect();
    cand.shuffle(rng);
    for k in cand.into_iter().take(20) {
        let (a, b, w, _) = net.paths[k].clone();
        let turn = rng.gen_range(0.0..NEAR_STRAIGHT_MAX_TURN_DEG).to_radians();
        let (u, nrm) = unit_normal(net.at[a], net.at[b]);
        let half = (net.at[b] - net.at[a]).norm() / 2.0;
        let side = if rng.gen_bool(0.5) { 1.0 } else { -1.0 };
        let along = half * rng.gen_range(-0.15..0.15);
        let p = net.at[a] + u * (half + along) + nrm * side * (half * (turn / 2.0).tan());
        if net.at.iter().any(|q| (q - p).norm() < 8.0) {
            continue;
        }
        let old = net.paths[k].clone();
        net.at.push(p);
        let c = net.at.len() - 1;
        let w2 = if rng.gen_bool(0.2) { width(rng) } else { w };
        net.paths[k] = (a, c, w, vec![]);
        net.paths.push((c, b, w2, vec![]));
        let last = net.paths.len() - 1;
        if path_fits(net, k) && path_fits(net, last) {
            let start = (net.base, net.start_toward);
            if start == (a, b) || start == (b, a) {
                net.start_toward = c;
            }
            return true;
        }
        net.paths.pop();
        net.at.pop();
        net.paths[k] = old;
    }
    false
}

/// A width from the garden mix: a fifth narrow (0.8-1.1 m), about half
/// ordinary (1.1-2.2 m), the rest wide (2.2-4 m).
fn width(rng: &mut ChaCha8Rng) -> f64 {
    let r: f64 = rng.gen();
    let w: f64 = if r < 0.2 {
        rng.gen_range(0.8..=1.1)
    } else if r < 0.7 {
        rng.gen_range(1.1..2.2)
    } else {
        rng.gen_range(2.2..=4.0)
    };
    (w * 10.0).round() / 10.0
}

/// Draws every path's width anew, keeping the old one where the new does not fit.
fn widths(net: &mut Net, rng: &mut ChaCha8Rng) {
    for k in 0..net.paths.len() {
        let mut p = net.paths[k].clone();
        p.2 = width(rng);
        try_path(net, k, p);
    }
}

/// A second path between the crossings of a random path, on a side where
/// both crossings have room for another exit.
fn parallel(net: &mut Net, rng: &mut ChaCha8Rng) {
    for _ in 0..12 {
        let k = rng.gen_range(0..net.paths.len());
        let side = if rng.gen_bool(0.5) { 1.0 } else { -1.0 };
        if add_beside(net, k, side, rng) {
            // Sometimes a third, on the other side.
            if rng.gen_bool(0.3) {
                add_beside(net, k, -side, rng);
            }
            return;
        }
    }
}

/// Free angle (radians) from the exit of path `k` at `c`, turning
/// counter-clockwise (`dir` 1) or clockwise (-1), to the next exit.
fn free_angle(net: &Net, k: usize, c: usize, dir: f64) -> (f64, f64) {
    let ex = exits(net, c);
    let mine = ex.iter().find(|e| e.0 == k).map_or(0.0, |e| e.1);
    let tau = std::f64::consts::TAU;
    let gap = ex
        .iter()
        .filter(|e| e.0 != k)
        .map(|e| ((e.1 - mine) * dir).rem_euclid(tau))
        .fold(tau, f64::min);
    (mine, gap)
}

/// The exit angle (radians) off the path for a free angle `gap`, if there is room.
fn off_angle(gap: f64, rng: &mut ChaCha8Rng) -> Option<f64> {
    let sep = SEPARATION_DEG + 2.0;
    let g = gap.to_degrees();
    if g < 2.0 * sep {
        return None;
    }
    let hi = (g - sep).min(70.0);
    Some(rng.gen_range(sep..=hi.max(sep)).to_radians())
}

fn add_beside(net: &mut Net, k: usize, side: f64, rng: &mut ChaCha8Rng) -> bool {
    let (a, b, _, _) = net.paths[k].clone();
    let (pa, pb) = (net.at[a], net.at[b]);
    // `side` 1 is to the left going from a to b: counter-clockwise at a,
    // clockwise at b.
    let (ea, ga) = free_angle(net, k, a, side);
    let (eb, gb) = free_angle(net, k, b, -side);
    let (Some(ta), Some(tb)) = (off_angle(ga, rng), off_angle(gb, rng)) else {
        return false;
    };
    let r = rng.gen_range(3.5..5.0);
    let dir = |t: f64| Vector2::new(t.cos(), t.sin());
    let (d1, d2) = (dir(ea + side * ta), dir(eb - side * tb));
    let (_, nrm) = unit_normal(pa, pb);
    let nrm = nrm * side;
    let off = (d1.dot(&nrm)).max(d2.dot(&nrm)) * r;
    // A bed beside the path, or a long way round a larger one.
    let chord = (pb - pa).norm();
    if chord < PARALLEL_MIN_M {
        return false;
    }
    let bulge = if rng.gen_bool(0.35) {
        rng.gen_range(6.0..14.0f64).min(0.6 * chord)
    } else {
        rng.gen_range(1.0..4.0)
    };
    // A smooth bow leaving each crossing along its exit: the cubic Bezier
    // curve whose control points lie along the exits, as far out as puts
    // its middle `off + bulge` beside the chord. Sampled every 1.5 m or
    // less, so no via point kinks (the loader's via-point rule).
    let lift = 3.0 * (d1.dot(&nrm) + d2.dot(&nrm));
    if lift < 0.3 {
        return false;
    }
    let reach = 8.0 * (off + bulge) / lift;
    let (c1, c2) = (pa + d1 * reach, pb + d2 * reach);
    let at = |t: f64| {
        let u = 1.0 - t;
        pa * (u * u * u) + c1 * (3.0 * u * u * t) + c2 * (3.0 * u * t * t) + pb * (t * t * t)
    };
    let rough = (pa - c1).norm() + (c1 - c2).norm() + (c2 - pb).norm();
    let steps = (rough / 1.5).ceil().max(4.0) as usize;
    let via: Vec<Vector2<f64>> = (1..steps).map(|i| at(i as f64 / steps as f64)).collect();
    net.paths.push((a, b, width(rng), via));
    let last = net.paths.len() - 1;
    if path_fits(net, last) {
        true
    } else {
        net.paths.pop();
        false
    }
}

/// Via points on about two in five straight paths: one bow, or an S, each
/// a sine wave across the chord sampled every 1.5 m or less, so that it
/// curves without kinking (the loader's via-point rule).
fn bends(net: &mut Net, rng: &mut ChaCha8Rng) {
    for k in 0..net.paths.len() {
        let (a, b, w, via) = net.paths[k].clone();
        if !via.is_empty() || !rng.gen_bool(0.4) {
            continue;
        }
        let (pa, pb) = (net.at[a], net.at[b]);
        let (_, nrm) = unit_normal(pa, pb);
        let len = (pb - pa).norm();
        let h = len * if rng.gen_bool(0.5) { 1.0 } else { -1.0 };
        let (h, waves) = if rng.gen_bool(0.6) {
            (h * rng.gen_range(0.05..0.14), 1.0)
        } else {
            (h * rng.gen_range(0.03..0.07), 2.0)
        };
        let steps = (len / 1.5).ceil().max(4.0) as usize;
        let via = (1..steps)
            .map(|i| {
                let t = i as f64 / steps as f64;
                pa + (pb - pa) * t + nrm * (h * (waves * std::f64::consts::PI * t).sin())
            })
            .collect();
        try_path(net, k, (a, b, w, via));
    }
}
