//! [`clearance_centre`]: the centre of a crossing as the point of its open
//! ground farthest from every edge seen (the centre of the largest empty
//! circle), from the rays of a look round on the spot.
//!
//! A circle fitted to the edge ([`super::fit_disc`]) needs the disc's rim
//! all round; where wide exits take most of the rim (a cross of 4 m paths
//! keeps a few degrees of it between each pair of exits), the edge seen is
//! mostly the exits' sides and the circle is anyone's. The open ground's
//! deepest point does not care: the disc, wider than every path into it,
//! holds it at its centre. Where a ray ends at the view's range, the ground
//! beyond is unknown: its end bounds the depth as an edge point does, so
//! that the far reaches of an exit, whose sides the view no longer tells
//! from the path, are never deeper than the disc.

use nalgebra::Vector2;
use serde::{Deserialize, Serialize};
use std::f64::consts::TAU;

/// One look along the robot's heading: from `from` (odometry frame) at
/// `heading_rad`, the path runs clear `clear_m`; `edge` when ground seen
/// not to be path ends it there, not the view's range.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Ray {
    pub from: Vector2<f64>,
    pub heading_rad: f64,
    pub clear_m: f64,
    pub edge: bool,
}

impl Ray {
    /// Where the ray ends, odometry frame.
    fn end(&self) -> Vector2<f64> {
        self.from + self.clear_m * Vector2::new(self.heading_rad.cos(), self.heading_rad.sin())
    }
}

/// The deepest point of the open ground and its depth.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Clearance {
    /// Odometry frame.
    pub centre: Vector2<f64>,
    /// Its distance from the nearest edge point, m.
    pub clearance_m: f64,
    /// How many rays ended at an edge.
    pub edges: usize,
}

/// Grid step of the search, m.
const STEP_M: f64 = 0.1;
/// A point is open ground only this far inside the ray nearest its bearing, m.
const MARGIN_M: f64 = 0.2;
/// Points this near the rays' origin are open (the robot stands there), m.
const STANDING_M: f64 = 0.3;
/// A point whose bearing has no ray within this is unseen, degrees.
const MAX_RAY_GAP_DEG: f64 = 6.0;
/// Points within this of the deepest share it: the centre is their mean, m.
const TIE_M: f64 = 0.05;

/// The point within `search_m` of the rays' origin (their mean start)
/// whose distance from the nearest ray end is largest, among the points
/// the rays show open. `None` with fewer than `min_edges` rays ending at an
/// edge.
pub fn clearance_centre(rays: &[Ray], search_m: f64, min_edges: usize) -> Option<Clearance> {
    let edges = rays.iter().filter(|r| r.edge).count();
    if edges < min_edges.max(1) {
        return None;
    }
    let ends: Vec<Vector2<f64>> = rays.iter().map(Ray::end).collect();
    let o = rays.iter().map(|r| r.from).sum::<Vector2<f64>>() / rays.len() as f64;
    let mut by_heading: Vec<(f64, f64)> = rays
        .iter()
        .map(|r| (r.heading_rad.rem_euclid(TAU), r.clear_m))
        .collect();
    by_heading.sort_by(|a, b| a.0.total_cmp(&b.0));
    let n = (search_m / STEP_M).ceil() as i32;
    let mut open: Vec<(Vector2<f64>, f64)> = Vec::new();
    for ix in -n..=n {
        for iy in -n..=n {
            let d = Vector2::new(f64::from(ix), f64::from(iy)) * STEP_M;
            let r = d.norm();
            if r > search_m || !is_open(&by_heading, d) {
                continue;
            }
            let c = o + d;
            let depth = ends
                .iter()
                .map(|e| (e - c).norm())
                .fold(f64::INFINITY, f64::min);
            open.push((c, depth));
        }
    }
    let best = open.iter().map(|p| p.1).fold(f64::NEG_INFINITY, f64::max);
    let tied: Vec<Vector2<f64>> = open
        .iter()
        .filter(|p| p.1 >= best - TIE_M)
        .map(|p| p.0)
        .collect();
    if tied.is_empty() {
        return None;
    }
    Some(Clearance {
        centre: tied.iter().sum::<Vector2<f64>>() / tied.len() as f64,
        clearance_m: best,
        edges,
    })
}

/// Whether the point `d` from the origin is open ground: near the origin,
/// or inside the ray nearest its bearing (`rays`: heading in [0, 2 pi),
/// sorted, with the ray's clear length).
fn is_open(rays: &[(f64, f64)], d: Vector2<f64>) -> bool {
    let r = d.norm();
    if r <= STANDING_M {
        return true;
    }
    let b = d.y.atan2(d.x).rem_euclid(TAU);
    let i = rays.partition_point(|x| x.0 < b);
    let near = [i.checked_sub(1).unwrap_or(rays.len() - 1), i % rays.len()];
    let Some((gap, clear)) = near
        .iter()
        .map(|&k| {
            let g = (rays[k].0 - b).abs();
            (g.min(TAU - g), rays[k].1)
        })
        .min_by(|a, b| a.0.total_cmp(&b.0))
    else {
        return false;
    };
    gap.to_degrees() <= MAX_RAY_GAP_DEG && r <= clear - MARGIN_M
}

#[cfg(test)]
mod tests;
