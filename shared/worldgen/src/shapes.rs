//! The network shapes of [`crate::Kind`]: crossing positions and paths
//! (with via points), and the geometry that keeps them valid for the loader
//! and visible to vision (exit separation, clearance, no straight corners).

use nalgebra::Vector2;
use rand::Rng;
use rand_chacha::ChaCha8Rng;

use crate::{Net, MAX_CORNER_DEG, SPACING_M};

pub(crate) fn jitter(rng: &mut ChaCha8Rng, m: f64) -> Vector2<f64> {
    Vector2::new(rng.gen_range(-m..=m), rng.gen_range(-m..=m))
}

pub(crate) fn width(rng: &mut ChaCha8Rng) -> f64 {
    (rng.gen_range(1.2..2.0f64) * 10.0).round() / 10.0
}

/// Square lattice, row-major, the last row partial.
pub(crate) fn grid(n: usize, rng: &mut ChaCha8Rng) -> Option<Net> {
    let cols = (n as f64).sqrt().ceil() as usize;
    let at: Vec<_> = (0..n)
        .map(|i| {
            let (r, c) = (i / cols, i % cols);
            Vector2::new(c as f64 * SPACING_M, r as f64 * SPACING_M) + jitter(rng, 1.5)
        })
        .collect();
    let mut paths = Vec::new();
    for i in 0..n {
        let (r, c) = (i / cols, i % cols);
        if c + 1 < cols && i + 1 < n {
            paths.push((i, i + 1, width(rng), vec![]));
        }
        if i + cols < n {
            paths.push((i, i + cols, width(rng), vec![]));
        }
        let _ = r;
    }
    finish(at, paths, rng)
}

/// Triangular lattice with about a fifth of the paths removed (kept connected).
pub(crate) fn lattice(n: usize, rng: &mut ChaCha8Rng) -> Option<Net> {
    let cols = (n as f64).sqrt().ceil() as usize;
    let h = SPACING_M * 3f64.sqrt() / 2.0;
    let at: Vec<_> = (0..n)
        .map(|i| {
            let (r, c) = (i / cols, i % cols);
            let shift = if r % 2 == 1 { SPACING_M / 2.0 } else { 0.0 };
            Vector2::new(c as f64 * SPACING_M + shift, r as f64 * h) + jitter(rng, 1.0)
        })
        .collect();
    let mut all = Vec::new();
    for i in 0..n {
        for j in i + 1..n {
            let d = (at[i] - at[j]).norm();
            if d < SPACING_M * 1.25 {
                all.push((i, j));
            }
        }
    }
    let mut keep = vec![true; all.len()];
    let drop_target = all.len() / 5;
    let mut dropped = 0;
    let mut tries = 0;
    while dropped < drop_target && tries < all.len() * 4 {
        tries += 1;
        let k = rng.gen_range(0..all.len());
        if !keep[k] {
            continue;
        }
        keep[k] = false;
        let e: Vec<_> = all
            .iter()
            .zip(&keep)
            .filter(|(_, &k)| k)
            .map(|(e, _)| *e)
            .collect();
        if connected(n, &e) {
            dropped += 1;
        } else {
            keep[k] = true;
        }
    }
    let paths = all
        .iter()
        .zip(&keep)
        .filter(|(_, &k)| k)
        .map(|(&(a, b), _)| (a, b, width(rng), vec![]))
        .collect();
    finish(at, paths, rng)
}

/// A ring of crossings, a dead-end spoke outward from some of them, and a
/// corridor from the ring out to the base.
pub(crate) fn ring(n: usize, rng: &mut ChaCha8Rng) -> Option<Net> {
    // n = corridor + ring + spokes, every ring crossing but the corridor's
    // with a dead-end spoke (a ring crossing of two paths would run on almost
    // straight: invisible). Corridor 1-3 crossings, the last the base.
    let mut corridor = (n / 8).clamp(1, 3);
    if (n - corridor + 1) % 2 == 1 {
        corridor = if corridor == 3 { 2 } else { corridor + 1 };
    }
    let ring_n = (n - corridor).div_ceil(2);
    if ring_n < 3 {
        return None;
    }
    let r = (SPACING_M * ring_n as f64 / std::f64::consts::TAU).max(SPACING_M * 0.8);
    let mut at = Vec::new();
    for i in 0..ring_n {
        let a = i as f64 / ring_n as f64 * std::f64::consts::TAU;
        at.push(Vector2::new(r * a.cos(), r * a.sin()) + jitter(rng, 0.8));
    }
    let mut paths: Paths = Vec::new();
    for i in 0..ring_n {
        let j = (i + 1) % ring_n;
        // Ring paths bow outward a little: curved, like a garden ring.
        let mid = (at[i] + at[j]) / 2.0;
        let via = mid + mid.normalize() * rng.gen_range(0.0..1.5);
        paths.push((i, j, width(rng), vec![via]));
    }
    for c in 1..ring_n {
        let out = at[c].normalize();
        let len = rng.gen_range(10.0..13.0);
        at.push(at[c] + out * len);
        paths.push((c, at.len() - 1, width(rng), vec![]));
    }
    // The corridor zig-zags outward (its crossings are corners vision sees).
    let mut prev = 0;
    let mut bearing = at[0].y.atan2(at[0].x);
    let side = if rng.gen_bool(0.5) { 1.0 } else { -1.0 };
    for k in 0..corridor {
        if k > 0 {
            bearing += side
                * if k % 2 == 1 { 1.0 } else { -1.0 }
                * rng.gen_range(70f64..90.0).to_radians();
        }
        let p = at[prev] + Vector2::new(bearing.cos(), bearing.sin()) * rng.gen_range(13.0..16.0);
        at.push(p);
        paths.push((prev, at.len() - 1, width(rng), vec![]));
        prev = at.len() - 1;
    }
    let base = prev;
    let start_toward = paths
        .iter()
        .find_map(|p| (p.1 == base).then_some(p.0))
        .unwrap_or(0);
    Some(Net {
        at,
        paths,
        base,
        start_toward,
    })
}

/// Scattered crossings joined by neighbourhood paths (see
/// [`neighbourhood_paths`]). Crossings where a path would run on straight
/// get a dead-end spur (a new crossing); that many fewer sites are drawn so
/// the count comes out at `n`.
pub(crate) fn scattered(
    n: usize,
    rng: &mut ChaCha8Rng,
    keep: f64,
    curve: f64,
    gabriel: f64,
) -> Option<Net> {
    let mix = Mix {
        keep,
        curve,
        gabriel,
        spread: false,
    };
    scattered_on(scatter, n, rng, mix)
}

/// Which paths [`neighbourhood_paths`] adds to the spanning tree: a share
/// `keep` of the other relative-neighbourhood paths, `gabriel` x `keep` of
/// the other Gabriel paths, curved by up to `curve` x 20% of their length;
/// with `spread`, none that would leave a crossing within 45 degrees of a
/// path already there.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Mix {
    pub keep: f64,
    pub curve: f64,
    pub gabriel: f64,
    pub spread: bool,
}

/// Draws `n` crossing sites (or none when they do not fit).
pub(crate) type Sites = fn(usize, &mut ChaCha8Rng) -> Option<Vec<Vector2<f64>>>;

/// [`scattered`] on the sites that `sites` draws, with the paths of `mix`.
pub(crate) fn scattered_on(sites: Sites, n: usize, rng: &mut ChaCha8Rng, mix: Mix) -> Option<Net> {
    let mut spurs_guess = n / 8;
    for _round in 0..8 {
        let k = n - spurs_guess.min(n - 4);
        let (mut at, mut paths, mut unused) = neighbourhood_paths(sites(k, rng)?, rng, mix)?;
        // A third path where a neighbourhood path is left over, else a spur.
        for c in 0..k {
            if is_straight(&at, &paths, c) {
                let fits = |&(a, b): &(usize, usize)| {
                    (a == c || b == c)
                        && separates(&at, &paths, a, bearing(at[a], at[b]))
                        && separates(&at, &paths, b, bearing(at[b], at[a]))
                };
                if let Some(u) = unused.iter().position(fits) {
                    let (a, b) = unused.swap_remove(u);
                    paths.push((a, b, width(rng), vec![]));
                }
            }
        }
        let straight: Vec<usize> = (0..k).filter(|&c| is_straight(&at, &paths, c)).collect();
        if k + straight.len() > n {
            spurs_guess = straight.len();
            continue;
        }
        let mut ok = true;
        for &c in &straight {
            ok &= add_spur(&mut at, &mut paths, c, rng);
        }
        // Fewer straight crossings than guessed: spurs where there is room.
        let mut tries = 0;
        while ok && at.len() < n && tries < 50 * n {
            tries += 1;
            let c = rng.gen_range(0..at.len());
            if exit_bearings(&at, &paths, c).len() < 4 {
                add_spur(&mut at, &mut paths, c, rng);
            }
        }
        if ok && at.len() == n {
            return finish(at, paths, rng);
        }
        spurs_guess = straight.len();
    }
    None
}

pub(crate) type Paths = Vec<(usize, usize, f64, Vec<Vector2<f64>>)>;

/// Crossings, their paths, and the neighbourhood paths left over (shortest first).
type Scattered = (Vec<Vector2<f64>>, Paths, Vec<(usize, usize)>);

/// The crossings `at` joined by the Euclidean minimum spanning tree plus
/// the paths of `mix`.
fn neighbourhood_paths(at: Vec<Vector2<f64>>, rng: &mut ChaCha8Rng, mix: Mix) -> Option<Scattered> {
    let Mix {
        keep,
        curve,
        gabriel,
        spread,
    } = mix;
    let n = at.len();
    let mut cand = Vec::new();
    for i in 0..n {
        for j in i + 1..n {
            let dij = (at[i] - at[j]).norm();
            if dij > SPACING_M * 2.2 {
                continue;
            }
            let rng_edge = (0..n).all(|k| {
                k == i || k == j || (at[i] - at[k]).norm().max((at[j] - at[k]).norm()) >= dij
            });
            let mid = (at[i] + at[j]) / 2.0;
            let gab_edge = (0..n).all(|k| k == i || k == j || (at[k] - mid).norm() >= dij / 2.0);
            if rng_edge || gab_edge {
                cand.push((dij, i, j, rng_edge));
            }
        }
    }
    cand.sort_by(|a, b| a.0.total_cmp(&b.0));
    // Kruskal: the spanning tree first.
    let mut parent: Vec<usize> = (0..n).collect();
    fn find(p: &mut [usize], x: usize) -> usize {
        let mut r = x;
        while p[r] != r {
            r = p[r];
        }
        let mut y = x;
        while p[y] != r {
            let next = p[y];
            p[y] = r;
            y = next;
        }
        r
    }
    let mut chosen = Vec::new();
    let mut rest = Vec::new();
    for &(_, i, j, is_rng) in &cand {
        let (ri, rj) = (find(&mut parent, i), find(&mut parent, j));
        if ri != rj {
            parent[ri] = rj;
            chosen.push((i, j));
        } else {
            rest.push((i, j, is_rng));
        }
    }
    let mut unused = Vec::new();
    for (i, j, is_rng) in rest {
        let p = if is_rng { keep } else { gabriel * keep };
        if rng.gen_bool(p.clamp(0.0, 1.0)) && !(spread && crowds(&at, &chosen, i, j)) {
            chosen.push((i, j));
        } else {
            unused.push((i, j)); // shortest first
        }
    }
    let paths = chosen
        .into_iter()
        .map(|(a, b)| {
            let d = at[b] - at[a];
            let normal = Vector2::new(-d.y, d.x) / d.norm();
            let bow = rng.gen_range(-0.2..=0.2) * curve * d.norm();
            let via = if bow.abs() > 0.5 {
                vec![(at[a] + at[b]) / 2.0 + normal * bow]
            } else {
                vec![]
            };
            (a, b, width(rng), via)
        })
        .collect();
    // A bow that brings an exit within 45 degrees of another is straightened.
    let mut paths: Paths = paths;
    for k in 0..paths.len() {
        if paths[k].3.is_empty() {
            continue;
        }
        let (a, b) = (paths[k].0, paths[k].1);
        let via = paths[k].3[0];
        let others: Paths = paths
            .iter()
            .enumerate()
            .filter(|&(j, _)| j != k)
            .map(|(_, p)| p.clone())
            .collect();
        if !separates(&at, &others, a, bearing(at[a], via))
            || !separates(&at, &others, b, bearing(at[b], via))
        {
            paths[k].3.clear();
        }
    }
    Some((at, paths, unused))
}

/// Whether a straight path `i`-`j` would leave `i` or `j` within 45 degrees
/// of a path of `chosen`.
fn crowds(at: &[Vector2<f64>], chosen: &[(usize, usize)], i: usize, j: usize) -> bool {
    chosen.iter().any(|&(a, b)| {
        [(i, j), (j, i)].into_iter().any(|(c, d)| {
            let other = if a == c {
                Some(b)
            } else {
                (b == c).then_some(a)
            };
            other.is_some_and(|o| gap_deg(bearing(at[c], at[d]), bearing(at[c], at[o])) < 45.0)
        })
    })
}

/// Bearings (radians) of the exits of crossing `c`: toward the first via
/// point, or the other end.
fn exit_bearings(at: &[Vector2<f64>], paths: &Paths, c: usize) -> Vec<f64> {
    paths
        .iter()
        .filter_map(|(a, b, _, via)| {
            let toward = if *a == c {
                via.first().copied().unwrap_or(at[*b])
            } else if *b == c {
                via.last().copied().unwrap_or(at[*a])
            } else {
                return None;
            };
            let d = toward - at[c];
            Some(d.y.atan2(d.x))
        })
        .collect()
}

fn bearing(from: Vector2<f64>, to: Vector2<f64>) -> f64 {
    let d = to - from;
    d.y.atan2(d.x)
}

/// Whether a new exit of crossing `c` at `bearing` (radians) is 45 degrees
/// or more from each of its exits.
fn separates(at: &[Vector2<f64>], paths: &Paths, c: usize, bearing: f64) -> bool {
    exit_bearings(at, paths, c)
        .iter()
        .all(|&e| gap_deg(e, bearing) >= 45.0)
}

pub(crate) fn gap_deg(x: f64, y: f64) -> f64 {
    let d = (x - y).rem_euclid(std::f64::consts::TAU);
    d.min(std::f64::consts::TAU - d).to_degrees()
}

/// A crossing of two paths that run on nearly straight (with a margin below
/// [`MAX_CORNER_DEG`], since exits are measured 3 m along curved paths).
fn is_straight(at: &[Vector2<f64>], paths: &Paths, c: usize) -> bool {
    let b = exit_bearings(at, paths, c);
    b.len() == 2 && gap_deg(b[0], b[1]) > MAX_CORNER_DEG - 20.0
}

/// Adds a dead-end path of 10-13 m from `c` into the widest gap between
/// its exits, if that gap is 110 degrees or more and the new path keeps
/// clear of every crossing and path. Returns whether it did.
fn add_spur(at: &mut Vec<Vector2<f64>>, paths: &mut Paths, c: usize, rng: &mut ChaCha8Rng) -> bool {
    let mut b = exit_bearings(at, paths, c);
    b.sort_by(f64::total_cmp);
    let (mut best, mut gap) = (0.0, std::f64::consts::TAU);
    if !b.is_empty() {
        gap = 0.0;
        for (i, x) in b.iter().enumerate() {
            let y = if i + 1 < b.len() {
                b[i + 1]
            } else {
                b[0] + std::f64::consts::TAU
            };
            if y - x > gap {
                gap = y - x;
                best = x + (y - x) / 2.0;
            }
        }
    }
    if gap.to_degrees() < 110.0 {
        return false;
    }
    for _ in 0..12 {
        let spread = (gap - 100f64.to_radians()).max(0.0);
        let bearing = match b.as_slice() {
            // A dead end becomes a corner, not a straight run.
            [only] => {
                only + rng.gen_range(70f64..95.0).to_radians()
                    * if rng.gen_bool(0.5) { 1.0 } else { -1.0 }
            }
            _ => best + rng.gen_range(-0.25..=0.25) * spread,
        };
        let p = at[c] + Vector2::new(bearing.cos(), bearing.sin()) * rng.gen_range(10.0..13.0);
        if clear_of(at, paths, c, p) {
            at.push(p);
            let w = width(rng);
            paths.push((c, at.len() - 1, w, vec![]));
            return true;
        }
    }
    false
}

/// Whether a new straight path from crossing `c` to a new crossing at `p`
/// keeps clear of every other crossing and path.
fn clear_of(at: &[Vector2<f64>], paths: &Paths, c: usize, p: Vector2<f64>) -> bool {
    at.iter().all(|q| (q - p).norm() >= SPACING_M * 0.75)
        && at
            .iter()
            .enumerate()
            .all(|(k, q)| k == c || segment_distance(at[c], p, *q) >= 6.0)
        && paths.iter().all(|(a, b, _, via)| {
            let mut pts = vec![at[*a]];
            pts.extend(via.iter().copied());
            pts.push(at[*b]);
            pts.windows(2).all(|s| {
                segment_distance(s[0], s[1], p) >= 6.0
                    && (*a == c || *b == c || !segments_cross(s[0], s[1], at[c], p))
            })
        })
}

fn segments_cross(p1: Vector2<f64>, p2: Vector2<f64>, q1: Vector2<f64>, q2: Vector2<f64>) -> bool {
    let o = |a: Vector2<f64>, b: Vector2<f64>, c: Vector2<f64>| {
        (b.x - a.x) * (c.y - a.y) - (b.y - a.y) * (c.x - a.x)
    };
    o(p1, p2, q1) * o(p1, p2, q2) < 0.0 && o(q1, q2, p1) * o(q1, q2, p2) < 0.0
}

/// A tree grown from one crossing: each new crossing leaves a crossing of
/// degree below four at 13-17 m, at least 50 degrees from its other exits; a
/// crossing that becomes a two-path corner turns by 65-115 degrees. Long
/// zig-zag corridors, side branches, no loop.
pub(crate) fn tree(n: usize, rng: &mut ChaCha8Rng) -> Option<Net> {
    let mut at = vec![Vector2::new(0.0, 0.0)];
    let mut dirs: Vec<Vec<f64>> = vec![vec![]]; // exit bearings (radians) per crossing
    let mut paths: Paths = Vec::new();
    let mut tries = 0;
    while at.len() < n {
        tries += 1;
        if tries > n * 200 {
            return None;
        }
        // Prefer growing from the newest crossings: corridors.
        let k = at.len();
        let from = if rng.gen_bool(0.7) {
            k - 1 - rng.gen_range(0..k.min(3))
        } else {
            rng.gen_range(0..k)
        };
        if dirs[from].len() >= 4 {
            continue;
        }
        let bearing = match dirs[from].as_slice() {
            [] => rng.gen_range(0.0..std::f64::consts::TAU),
            [e] => {
                e + rng.gen_range(65f64..115.0).to_radians()
                    * if rng.gen_bool(0.5) { 1.0 } else { -1.0 }
            }
            _ => rng.gen_range(0.0..std::f64::consts::TAU),
        };
        let sep_ok = dirs[from].iter().all(|e| {
            let d = (bearing - e).rem_euclid(std::f64::consts::TAU);
            d.min(std::f64::consts::TAU - d).to_degrees() >= 50.0
        });
        if !sep_ok {
            continue;
        }
        let len = rng.gen_range(13.0..17.0);
        let p = at[from] + Vector2::new(bearing.cos(), bearing.sin()) * len;
        if !clear_of(&at, &paths, from, p) {
            continue;
        }
        at.push(p);
        dirs.push(vec![bearing + std::f64::consts::PI]);
        dirs[from].push(bearing);
        paths.push((from, at.len() - 1, width(rng), vec![]));
    }
    finish(at, paths, rng)
}

pub(crate) fn segment_distance(a: Vector2<f64>, b: Vector2<f64>, p: Vector2<f64>) -> f64 {
    let d = b - a;
    let t = ((p - a).dot(&d) / d.norm_squared()).clamp(0.0, 1.0);
    (a + d * t - p).norm()
}

/// `n` points at least 0.8 x spacing apart: a jittered hexagonal pattern over
/// an area with about a third more sites than needed, sites dropped at random.
fn scatter(n: usize, rng: &mut ChaCha8Rng) -> Option<Vec<Vector2<f64>>> {
    let sites = n + n / 3 + 2;
    let cols = (sites as f64 * 1.3).sqrt().ceil() as usize;
    let h = SPACING_M * 3f64.sqrt() / 2.0;
    let mut pts: Vec<_> = (0..sites)
        .map(|i| {
            let (r, c) = (i / cols, i % cols);
            let shift = if r % 2 == 1 { SPACING_M / 2.0 } else { 0.0 };
            Vector2::new(c as f64 * SPACING_M + shift, r as f64 * h) + jitter(rng, SPACING_M * 0.18)
        })
        .collect();
    // Drop sites at random, but keep the rest connected at neighbour range
    // (otherwise the spanning tree would need very long paths).
    let mut tries = 0;
    while pts.len() > n && tries < 10 * sites {
        tries += 1;
        let k = rng.gen_range(0..pts.len());
        let mut cand = pts.clone();
        cand.swap_remove(k);
        let e: Vec<_> = (0..cand.len())
            .flat_map(|i| (i + 1..cand.len()).map(move |j| (i, j)))
            .filter(|&(i, j)| (cand[i] - cand[j]).norm() < SPACING_M * 1.6)
            .collect();
        if connected(cand.len(), &e) {
            pts = cand;
        }
    }
    (pts.len() == n).then_some(pts)
}

pub(crate) fn connected(n: usize, edges: &[(usize, usize)]) -> bool {
    let mut adj = vec![Vec::new(); n];
    for &(a, b) in edges {
        adj[a].push(b);
        adj[b].push(a);
    }
    let mut seen = vec![false; n];
    let mut stack = vec![0];
    seen[0] = true;
    while let Some(c) = stack.pop() {
        for &d in &adj[c] {
            if !seen[d] {
                seen[d] = true;
                stack.push(d);
            }
        }
    }
    seen.iter().all(|&s| s)
}

/// Picks the base (a random crossing; a dead end when there is one, half of
/// the time) and the start path out of it.
pub(crate) fn finish(at: Vec<Vector2<f64>>, paths: Paths, rng: &mut ChaCha8Rng) -> Option<Net> {
    let n = at.len();
    let e: Vec<_> = paths.iter().map(|p| (p.0, p.1)).collect();
    if !connected(n, &e) {
        return None;
    }
    let mut degree = vec![0; n];
    for &(a, b) in &e {
        degree[a] += 1;
        degree[b] += 1;
    }
    let dead_ends: Vec<_> = (0..n).filter(|&c| degree[c] == 1).collect();
    let base = if !dead_ends.is_empty() && rng.gen_bool(0.5) {
        dead_ends[rng.gen_range(0..dead_ends.len())]
    } else {
        rng.gen_range(0..n)
    };
    let nbrs: Vec<_> = e
        .iter()
        .filter_map(|&(a, b)| {
            if a == base {
                Some(b)
            } else if b == base {
                Some(a)
            } else {
                None
            }
        })
        .collect();
    let start_toward = nbrs[rng.gen_range(0..nbrs.len())];
    Some(Net {
        at,
        paths,
        base,
        start_toward,
    })
}
