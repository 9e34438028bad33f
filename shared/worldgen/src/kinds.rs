//! The kinds added with the garden variety: `corridor`, `web` and the sites
//! of `campus` (whose paths are [`crate::shapes::scattered_on`]'s).

use std::f64::consts::TAU;

use nalgebra::Vector2;
use rand::Rng;
use rand_chacha::ChaCha8Rng;

use crate::shapes::{finish, jitter, width, Paths};
use crate::{Net, SPACING_M};

fn dir(bearing: f64) -> Vector2<f64> {
    Vector2::new(bearing.cos(), bearing.sin())
}

fn sign(rng: &mut ChaCha8Rng) -> f64 {
    if rng.gen_bool(0.5) {
        1.0
    } else {
        -1.0
    }
}

/// A long corridor: a spine of crossings heading one way (within 50 degrees
/// of its first heading), each spine crossing with something at its side: a
/// dead end, an elbow (a corner, then a dead end), or a loop that leaves one
/// spine crossing and comes back at the next (sometimes with a dead end off
/// it). Both ends of the spine are dead ends.
pub(crate) fn corridor(n: usize, rng: &mut ChaCha8Rng) -> Option<Net> {
    let heading0 = rng.gen_range(0.0..TAU);
    let mut c = Corridor {
        at: vec![Vector2::zeros()],
        paths: Vec::new(),
        tip: 0,
        heading: heading0,
        heading0,
    };
    // The far end of the spine is one more crossing.
    let mut left = n - 2;
    // An elbow turns forward along the corridor: the next feature goes to
    // the other side.
    let mut after_elbow: Option<f64> = None;
    while left > 0 {
        // Units cost 2 (dead end), 3 (elbow), 4 (loop), 5 (loop and dead
        // end); never leave exactly 1.
        let fits: Vec<usize> = (2..=5).filter(|&u| u <= left && left - u != 1).collect();
        let unit = fits[rng.gen_range(0..fits.len())];
        let side = after_elbow.take().map_or_else(|| sign(rng), |s| -s);
        match unit {
            2 | 3 => {
                let s = c.spine(rng);
                let b = c.heading + side * rng.gen_range(80f64..100.0).to_radians();
                let e = c.add(s, b, rng.gen_range(10.0..13.0), rng);
                if unit == 3 {
                    let turn = side * rng.gen_range(80f64..100.0).to_radians();
                    c.add(e, b - turn, rng.gen_range(10.0..12.0), rng);
                    after_elbow = Some(side);
                }
            }
            _ => {
                let s1 = c.spine(rng);
                let s2 = c.spine(rng);
                let out = c.heading + side * std::f64::consts::FRAC_PI_2;
                let off = rng.gen_range(12.0..14.0);
                let l1 = c.add(s1, out, off, rng);
                let l2 = c.at.len();
                c.at.push(c.at[s2] + dir(out) * off);
                c.paths.push((l1, l2, width(rng), vec![]));
                c.paths.push((l2, s2, width(rng), vec![]));
                if unit == 5 {
                    let from = if rng.gen_bool(0.5) { l1 } else { l2 };
                    c.add(from, out, rng.gen_range(10.0..12.0), rng);
                }
            }
        }
        left -= unit;
    }
    c.spine(rng);
    finish(c.at, c.paths, rng)
}

struct Corridor {
    at: Vec<Vector2<f64>>,
    paths: Paths,
    /// The last spine crossing.
    tip: usize,
    heading: f64,
    heading0: f64,
}

impl Corridor {
    /// The next spine crossing, 14-17 m on, the spine path sometimes curved.
    fn spine(&mut self, rng: &mut ChaCha8Rng) -> usize {
        let turn = rng.gen_range(-18f64..18.0).to_radians();
        let drift = (self.heading + turn - self.heading0 + TAU / 2.0).rem_euclid(TAU) - TAU / 2.0;
        self.heading = self.heading0 + drift.clamp(-50f64.to_radians(), 50f64.to_radians());
        let prev = self.tip;
        let len = rng.gen_range(14.0..17.0);
        let p = self.at[prev] + dir(self.heading) * len;
        let via = if rng.gen_bool(0.3) {
            let nrm = dir(self.heading + std::f64::consts::FRAC_PI_2);
            vec![(self.at[prev] + p) / 2.0 + nrm * rng.gen_range(-1.2..1.2)]
        } else {
            vec![]
        };
        self.at.push(p);
        self.tip = self.at.len() - 1;
        self.paths.push((prev, self.tip, width(rng), via));
        self.tip
    }

    /// A new crossing `len` m from `from` at `bearing`; its index.
    fn add(&mut self, from: usize, bearing: f64, len: f64, rng: &mut ChaCha8Rng) -> usize {
        self.at.push(self.at[from] + dir(bearing) * len);
        self.paths
            .push((from, self.at.len() - 1, width(rng), vec![]));
        self.at.len() - 1
    }
}

/// A spider web: a hub with 5-7 spokes and concentric rings round it, about
/// 13-15 m apart; a ring whose arcs would grow long has twice the crossings
/// of the one inside it (its new crossings reached by spokes from the ring
/// outside, which always has as many), the outermost ring partial. Ring arcs
/// follow the circle (via points).
pub(crate) fn web(n: usize, rng: &mut ChaCha8Rng) -> Option<Net> {
    let spokes = rng.gen_range(5..=7usize).min(n - 1).max(3);
    let gap = SPACING_M * rng.gen_range(0.85..1.0);
    let sizes = ring_sizes(n - 1, spokes, gap);
    let theta0 = rng.gen_range(0.0..TAU);
    let mut at = vec![Vector2::zeros()];
    // Per ring: its number of places round the circle, and (place, crossing).
    let mut rings: Vec<(usize, Vec<(usize, usize)>)> = Vec::new();
    for (k, &m) in sizes.iter().enumerate() {
        // A partial ring takes some consecutive places of the ring inside.
        let partial = k > 0 && m < sizes[k - 1];
        let slots = if partial { sizes[k - 1] } else { m };
        let first = if partial { rng.gen_range(0..slots) } else { 0 };
        let r = gap * (k + 1) as f64;
        let ids = (0..m)
            .map(|j| {
                let slot = (first + j) % slots;
                let a = theta0 + TAU * slot as f64 / slots as f64 + rng.gen_range(-0.03..0.03);
                at.push(Vector2::new(a.cos(), a.sin()) * (r + rng.gen_range(-0.6..0.6)));
                (slot, at.len() - 1)
            })
            .collect();
        rings.push((slots, ids));
    }
    let mut paths: Paths = Vec::new();
    for (k, (slots, ring)) in rings.iter().enumerate() {
        let m = ring.len();
        let arcs = if m < *slots { m - 1 } else { m };
        for j in 0..arcs {
            let (p, q) = (ring[j].1, ring[(j + 1) % m].1);
            paths.push((p, q, width(rng), arc(at[p], at[q])));
        }
        for &(slot, c) in ring {
            let inner = match k {
                0 => Some(0),
                _ => {
                    let (inner_slots, inner) = &rings[k - 1];
                    let s = if slots == inner_slots {
                        Some(slot)
                    } else {
                        (slot % 2 == 0).then_some(slot / 2)
                    };
                    s.and_then(|s| inner.iter().find(|x| x.0 == s).map(|x| x.1))
                }
            };
            if let Some(i) = inner {
                paths.push((i, c, width(rng), vec![]));
            }
        }
    }
    finish(at, paths, rng)
}

/// Crossings per ring: `left` crossings round the hub, `spokes` on the first
/// ring; a ring doubles when its arcs would be longer than 1.9 spacings and
/// two rings of the doubled size still fit (the one after is as large, so
/// every new crossing has a spoke outward); what is left is a partial ring.
fn ring_sizes(mut left: usize, spokes: usize, gap: f64) -> Vec<usize> {
    let (mut sizes, mut m, mut doubled) = (Vec::new(), spokes, false);
    loop {
        let r = gap * (sizes.len() + 1) as f64;
        if !doubled && TAU * r / m as f64 > 1.9 * SPACING_M && left >= 4 * m {
            m *= 2;
            doubled = true;
        } else {
            doubled = false;
        }
        if left < m {
            break;
        }
        sizes.push(m);
        left -= m;
    }
    if left > 0 {
        sizes.push(left);
    }
    sizes
}

/// Via points along the circle round the hub from `p` to `q` (one every
/// 6-8 m of arc).
fn arc(p: Vector2<f64>, q: Vector2<f64>) -> Vec<Vector2<f64>> {
    let (rp, rq) = (p.norm(), q.norm());
    let (ap, aq) = (p.y.atan2(p.x), q.y.atan2(q.x));
    let span = (aq - ap + TAU / 2.0).rem_euclid(TAU) - TAU / 2.0;
    let len = span.abs() * (rp + rq) / 2.0;
    let k = (len / 7.0).ceil() as usize;
    (1..k)
        .map(|i| {
            let t = i as f64 / k as f64;
            let a = ap + span * t;
            Vector2::new(a.cos(), a.sin()) * (rp + (rq - rp) * t)
        })
        .collect()
}

/// Campus sites: `n` points in 1-6 neighbourhoods (clusters of random
/// points at least 0.8 spacing apart), the clusters a spacing or so apart.
pub(crate) fn clusters(n: usize, rng: &mut ChaCha8Rng) -> Option<Vec<Vector2<f64>>> {
    let k = rng.gen_range(1..=(n / 8).clamp(1, 6));
    let mut sizes = vec![n / k; k];
    for s in sizes.iter_mut().take(n % k) {
        *s += 1;
    }
    let radius = |m: usize| SPACING_M * 0.75 * (m as f64).sqrt();
    let mut centres: Vec<(Vector2<f64>, f64)> = vec![(Vector2::zeros(), radius(sizes[0]))];
    for &m in &sizes[1..] {
        let r = radius(m);
        let placed = (0..200).find_map(|_| {
            let (c0, r0) = centres[rng.gen_range(0..centres.len())];
            let d = r0 + r + SPACING_M * rng.gen_range(0.3..0.7);
            let c = c0 + dir(rng.gen_range(0.0..TAU)) * d;
            centres
                .iter()
                .all(|&(o, ro)| (o - c).norm() >= ro + r + SPACING_M * 0.25)
                .then_some((c, r))
        })?;
        centres.push(placed);
    }
    let mut pts: Vec<Vector2<f64>> = Vec::with_capacity(n);
    for (&(c, mut r), &m) in centres.iter().zip(&sizes) {
        let mut got = 0;
        let mut tries = 0;
        while got < m {
            tries += 1;
            if tries % 300 == 0 {
                r *= 1.05;
            }
            let p = c + jitter(rng, r);
            if (p - c).norm() <= r && pts.iter().all(|q| (q - p).norm() >= SPACING_M * 0.8) {
                pts.push(p);
                got += 1;
            }
        }
    }
    Some(pts)
}
