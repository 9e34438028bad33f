//! Whether one path fits into a network: the loader's rules (exit
//! separation, via-point turns, clearance from crossings, no touching
//! paths, length) checked
//! for that path alone, with margins, so the garden variety can try a change
//! and undo it without loading the whole world. The loader still judges the
//! finished world.

use nalgebra::Vector2;
use vtm_world::contract::VIA_MAX_TURN_DEG;
use vtm_world::world::{via_turn_deg, CROSSING_DISC_FACTOR, EXIT_PROBE_M, MIN_PATH_LENGTH_M};

use crate::shapes::{gap_deg, segment_distance};
use crate::Net;

/// Smallest angle between two exits of a crossing a change may leave (the
/// loader needs 40 degrees).
pub(crate) const SEPARATION_DEG: f64 = 43.0;
/// A change's via points turn by this much less than the loader allows.
const VIA_MARGIN_DEG: f64 = 1.0;
/// Grass between the edges of two paths away from the crossings they share.
const GRASS_M: f64 = 1.0;
/// Extra clearance between a path and a crossing it does not join.
const CROSSING_MARGIN_M: f64 = 1.0;

/// The polyline of path `k`, both crossings included.
pub(crate) fn polyline(net: &Net, k: usize) -> Vec<Vector2<f64>> {
    let (a, b, _, via) = &net.paths[k];
    let mut pts = vec![net.at[*a]];
    pts.extend(via.iter().copied());
    pts.push(net.at[*b]);
    pts
}

pub(crate) fn length(pts: &[Vector2<f64>]) -> f64 {
    pts.windows(2).map(|w| (w[1] - w[0]).norm()).sum()
}

/// The point `s` metres along the polyline from its first point.
fn point_at(pts: &[Vector2<f64>], s: f64) -> Vector2<f64> {
    let mut left = s;
    for w in pts.windows(2) {
        let d = (w[1] - w[0]).norm();
        if left <= d {
            return w[0] + (w[1] - w[0]) * (left / d.max(1e-12));
        }
        left -= d;
    }
    pts[pts.len() - 1]
}

/// Bearing (radians, counter-clockwise from east) of the exit of path `k`
/// at its end at crossing `c`, measured as the loader does (to the point
/// [`EXIT_PROBE_M`] along the path).
pub(crate) fn exit_bearing(net: &Net, k: usize, c: usize) -> f64 {
    let mut pts = polyline(net, k);
    if net.paths[k].0 != c {
        pts.reverse();
    }
    let d = point_at(&pts, EXIT_PROBE_M) - pts[0];
    d.y.atan2(d.x)
}

/// The exits of crossing `c`: (path, bearing in radians).
pub(crate) fn exits(net: &Net, c: usize) -> Vec<(usize, f64)> {
    (0..net.paths.len())
        .filter(|&k| net.paths[k].0 == c || net.paths[k].1 == c)
        .map(|k| (k, exit_bearing(net, k, c)))
        .collect()
}

/// Radius of the crossing disc at `c`, as the loader draws it.
pub(crate) fn disc_radius(net: &Net, c: usize) -> f64 {
    net.paths
        .iter()
        .filter(|p| p.0 == c || p.1 == c)
        .map(|p| p.2)
        .fold(0.0, f64::max)
        * CROSSING_DISC_FACTOR
}

fn polyline_distance(pts: &[Vector2<f64>], p: Vector2<f64>) -> f64 {
    pts.windows(2)
        .map(|w| segment_distance(w[0], w[1], p))
        .fold(f64::INFINITY, f64::min)
}

/// Whether path `k`, as it now is in `net`, keeps every rule: long enough,
/// its exits [`SEPARATION_DEG`] from the other exits of its crossings, clear
/// of every crossing it does not join (and the other paths clear of its
/// crossings, whose discs its width may have grown), and a strip of grass
/// between it and every other path away from the crossings they share.
pub(crate) fn path_fits(net: &Net, k: usize) -> bool {
    let pts = polyline(net, k);
    let (a, b, w, _) = net.paths[k].clone();
    if pts.windows(2).any(|s| (s[1] - s[0]).norm() < 0.5) || length(&pts) < MIN_PATH_LENGTH_M + 0.5
    {
        return false;
    }
    if (1..pts.len() - 1).any(|v| via_turn_deg(&pts, v) > VIA_MAX_TURN_DEG - VIA_MARGIN_DEG) {
        return false;
    }
    for c in [a, b] {
        let mine = exit_bearing(net, k, c);
        if exits(net, c)
            .iter()
            .any(|&(j, e)| j != k && gap_deg(e, mine) < SEPARATION_DEG)
        {
            return false;
        }
    }
    let crossings_clear = (0..net.at.len()).filter(|&c| c != a && c != b).all(|c| {
        polyline_distance(&pts, net.at[c]) >= disc_radius(net, c) + w / 2.0 + CROSSING_MARGIN_M
    });
    let ends_clear = net.paths.iter().enumerate().all(|(j, p)| {
        j == k
            || [a, b].iter().all(|&c| {
                p.0 == c
                    || p.1 == c
                    || polyline_distance(&polyline(net, j), net.at[c])
                        >= disc_radius(net, c) + p.2 / 2.0 + 0.2
            })
    });
    crossings_clear && ends_clear && grass_between(net, k, &pts)
}

/// Samples path `k` every half metre; each sample keeps a strip of grass to
/// every other path, except in its first or last metres at a crossing the
/// two paths share (where they meet).
fn grass_between(net: &Net, k: usize, pts: &[Vector2<f64>]) -> bool {
    let (a, b, w, _) = net.paths[k].clone();
    let len = length(pts);
    // (arc length from a, point)
    let samples: Vec<_> = (1..(len / 0.5) as usize)
        .map(|i| (i as f64 * 0.5, point_at(pts, i as f64 * 0.5)))
        .collect();
    net.paths.iter().enumerate().all(|(j, p)| {
        if j == k {
            return true;
        }
        let other = polyline(net, j);
        let need = (w + p.2) / 2.0 + GRASS_M;
        // Paths leaving one crossing 40 degrees apart are `need` apart here.
        let near = need / 40f64.to_radians().sin() + 1.0;
        // Near a shared crossing along this path: its first or last metres.
        let meets = |arc: f64| {
            (arc < near && (p.0 == a || p.1 == a)) || (len - arc < near && (p.0 == b || p.1 == b))
        };
        let (lo, hi) = bbox(&other, need);
        samples.iter().all(|&(arc, s)| {
            s.x < lo.x
                || s.y < lo.y
                || s.x > hi.x
                || s.y > hi.y
                || meets(arc)
                || polyline_distance(&other, s) >= need
        })
    })
}

fn bbox(pts: &[Vector2<f64>], pad: f64) -> (Vector2<f64>, Vector2<f64>) {
    let mut lo = Vector2::new(f64::INFINITY, f64::INFINITY);
    let mut hi = -lo;
    for p in pts {
        lo = lo.inf(p);
        hi = hi.sup(p);
    }
    (lo.add_scalar(-pad), hi.add_scalar(pad))
}
