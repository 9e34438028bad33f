//! The map contract's rule for via points ([`crate::contract`]): a path
//! may turn at a via point by at most [`VIA_MAX_TURN_DEG`], measured as a
//! two-path crossing's turn is but with the bearings to the points
//! [`VIA_PROBE_M`] along the path either way, so a kink or arc vision could take
//! for a crossing is a crossing of the world or is not there at all. A
//! sharper via point, up to [`VIA_REFUSE_TURN_DEG`], is in the grey band
//! of via points: named in the world's notes, and a map may have a vertex
//! there or not ([`World::grey_vias`], scored by
//! [`crate::score::GroundTruth::with_grey_vias`]); one sharper than
//! [`VIA_REFUSE_TURN_DEG`] the loader refuses.

use nalgebra::Vector2;

use super::{Crossing, PathSeg, World};
use crate::contract::{two_path_turn_deg, VIA_MAX_TURN_DEG, VIA_PROBE_M, VIA_REFUSE_TURN_DEG};
use crate::geometry::bearing_deg;

/// A via point where a path turns by more than [`VIA_MAX_TURN_DEG`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SharpVia {
    pub path: usize,
    /// Which via point of the path (1 for the first).
    pub via: usize,
    pub at: Vector2<f64>,
    pub turn_deg: f64,
}

/// The point `s` metres along the polyline `pts` from its first point (its
/// last point when shorter).
fn walk<'a>(mut pts: impl Iterator<Item = &'a Vector2<f64>>, s: f64) -> Vector2<f64> {
    let mut prev = *pts.next().expect("a polyline has points");
    let mut left = s;
    for &p in pts {
        let d = (p - prev).norm();
        if left <= d {
            return prev + (p - prev) * (left / d);
        }
        left -= d;
        prev = p;
    }
    prev
}

/// The turn (degrees, 0-180) of a polyline at its point `via` (neither end),
/// measured as [`World::two_path_turn_deg`] measures a crossing's, but
/// between the bearings from the point to the points [`VIA_PROBE_M`] back
/// and ahead along the polyline (or its ends, when nearer). The generator
/// checks its curves by it.
///
/// Panics if `via` is an end of the polyline or beyond it.
pub fn via_turn_deg(points: &[Vector2<f64>], via: usize) -> f64 {
    turn_at_probe_deg(points, via, VIA_PROBE_M)
}

/// [`via_turn_deg`] between the points `probe_m` back and ahead instead
/// of [`VIA_PROBE_M`] (the lab's arc tables compare probes).
///
/// Panics if `via` is an end of the polyline or beyond it.
pub fn turn_at_probe_deg(points: &[Vector2<f64>], via: usize, probe_m: f64) -> f64 {
    assert!(via >= 1 && via + 1 < points.len(), "no via point {via}");
    let back = walk(points[..=via].iter().rev(), probe_m);
    let ahead = walk(points[via..].iter(), probe_m);
    two_path_turn_deg(
        bearing_deg(points[via], back),
        bearing_deg(points[via], ahead),
    )
}

impl World {
    /// The turn (degrees, 0-180) of `path` at its via point `via` (1 for
    /// the first): [`via_turn_deg`] of its polyline.
    ///
    /// Panics if `path` is out of range or `via` is not a via point of it.
    pub fn via_turn_deg(&self, path: usize, via: usize) -> f64 {
        via_turn_deg(&self.paths[path].points, via)
    }

    /// The sharpest via point of every path that turns by more than
    /// [`VIA_MAX_TURN_DEG`], in file order.
    pub fn sharp_vias(&self) -> Vec<SharpVia> {
        (0..self.paths.len())
            .filter_map(|path| {
                let n = self.paths[path].points.len();
                (1..n - 1)
                    .map(|via| SharpVia {
                        path,
                        via,
                        at: self.paths[path].points[via],
                        turn_deg: self.via_turn_deg(path, via),
                    })
                    .filter(|s| s.turn_deg > VIA_MAX_TURN_DEG)
                    .max_by(|a, b| a.turn_deg.total_cmp(&b.turn_deg))
            })
            .collect()
    }

    /// Every via point that turns by more than [`VIA_MAX_TURN_DEG`], path
    /// by path in file order and along each path from its end `a`: the via
    /// points of the grey band, where a map may have a vertex or not (in a
    /// loaded world each turns by at most [`VIA_REFUSE_TURN_DEG`]).
    pub fn grey_vias(&self) -> Vec<SharpVia> {
        (0..self.paths.len())
            .flat_map(|path| {
                (1..self.paths[path].points.len() - 1).map(move |via| SharpVia {
                    path,
                    via,
                    at: self.paths[path].points[via],
                    turn_deg: self.via_turn_deg(path, via),
                })
            })
            .filter(|s| s.turn_deg > VIA_MAX_TURN_DEG)
            .collect()
    }

    /// This world with each of `vias` made a crossing of two paths (ids
    /// `~P.V`, path `P` from 1, via point `V`), appended after the world's
    /// crossings in the order given, and each path cut there: its first
    /// piece keeps the path's index, the others are appended after the
    /// world's paths. Its ground truth has a vertex at each of `vias`
    /// ([`crate::score::GroundTruth::with_grey_vias`]). It is not checked
    /// as the loader checks a world (a piece may be shorter than
    /// [`super::MIN_PATH_LENGTH_M`]).
    pub fn with_vias_as_crossings(&self, vias: &[SharpVia]) -> World {
        let mut out = self.clone();
        let first = self.crossings.len();
        out.crossings.extend(vias.iter().map(|s| Crossing {
            id: format!("~{}.{}", s.path + 1, s.via),
            at: s.at,
        }));
        for (path, p) in self.paths.iter().enumerate() {
            let mut cuts: Vec<(usize, usize)> = (vias.iter().enumerate())
                .filter(|(_, s)| s.path == path)
                .map(|(j, s)| (s.via, first + j))
                .collect();
            if cuts.is_empty() {
                continue;
            }
            cuts.sort_unstable();
            cuts.push((p.points.len() - 1, p.b));
            let (mut from, mut at) = (0, p.a);
            for (n, &(to, crossing)) in cuts.iter().enumerate() {
                let points = p.points[from..=to].to_vec();
                let piece = PathSeg {
                    a: at,
                    b: crossing,
                    width_m: p.width_m,
                    length_m: points.windows(2).map(|w| (w[1] - w[0]).norm()).sum(),
                    points,
                };
                if n == 0 {
                    out.paths[path] = piece;
                } else {
                    out.paths.push(piece);
                }
                (from, at) = (to, crossing);
            }
        }
        out
    }

    /// One note per via point in the grey band ([`Self::grey_vias`]): a
    /// map may have a vertex there or not.
    pub(super) fn via_notes(&self) -> Vec<String> {
        (self.grey_vias().iter())
            .map(|s| {
                format!(
                    "{} turns {:.0} deg at its via point {} ([{:.2}, {:.2}]): in the grey band \
                     of via points ({VIA_MAX_TURN_DEG:.0}-{VIA_REFUSE_TURN_DEG:.0} deg), vision \
                     may take the kink for a crossing, and a map may have it as a vertex or not; \
                     round the curve with more via points to keep it out of maps",
                    self.path_item(s.path),
                    s.turn_deg,
                    s.via,
                    s.at.x,
                    s.at.y
                )
            })
            .collect()
    }

    /// The first via point sharper than the loader accepts, if any.
    pub(super) fn refused_via(&self) -> Option<SharpVia> {
        (self.sharp_vias().into_iter()).find(|s| s.turn_deg > VIA_REFUSE_TURN_DEG)
    }

    /// The loader's message for a refused via point.
    pub(super) fn sharp_via_message(&self, s: &SharpVia) -> String {
        format!(
            "the path turns {:.0} deg at its via point {} ([{:.2}, {:.2}]), more than the \
             {VIA_REFUSE_TURN_DEG:.0} deg a via point may turn (vision often reports so sharp a \
             kink as a crossing; docs/vision/bends.md): make it a crossing (end the path there \
             and start another) or round the curve with more via points, so that it turns by at \
             most {VIA_MAX_TURN_DEG:.0} deg between the points {VIA_PROBE_M} m back and ahead \
             of each",
            s.turn_deg, s.via, s.at.x, s.at.y
        )
    }
}

#[cfg(test)]
mod tests;
