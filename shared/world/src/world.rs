//! `vtm-world/1` world files: a hand-drawn garden path network.
//!
//! The main type is [`World`], loaded from TOML by [`World::load`] or
//! [`World::from_toml_str`]. A world is a set of crossings (graph vertices:
//! crossings and dead ends) joined by paths (edges, polylines with a width),
//! one crossing carrying the coloured base marker, and a start position on a
//! path. The loader checks every rule of the format and reports the file, the
//! line, the item and the reason of the first broken one.
//!
//! Crossings and maps: a world's crossings are the map's vertices by the map
//! contract ([`crate::contract`]): a crossing of exactly two paths that
//! turns by less than [`crate::contract::VERTEX_MIN_TURN_DEG`] is named in
//! [`World::notes`] (a bend inside one edge below
//! [`crate::contract::BEND_MAX_TURN_DEG`] when no path there is wider than
//! [`crate::contract::BEND_MAX_WIDTH_M`], else the grey band, where a map
//! may have it or not), and the loader refuses a base or a start crossing
//! that is such a bend. Via points draw curves, not corners: a path should
//! turn at a via point by at most [`crate::contract::VIA_MAX_TURN_DEG`]
//! ([`World::via_turn_deg`], measured as a crossing's turn, but between the
//! points [`crate::contract::VIA_PROBE_M`] back and ahead along the path,
//! where vision sees the ends of an arc). A via point
//! turning by more, up to [`crate::contract::VIA_REFUSE_TURN_DEG`], is in
//! the grey band of via points ([`World::grey_vias`]): named in
//! [`World::notes`], and a map may have a vertex there or not, as at a
//! grey-band crossing. The loader refuses a sharper one, naming the path,
//! the point and the angle: make it a crossing, or round the curve with
//! more via points.
//!
//! Ground truth queries ([`World::surface_at`], [`World::nearest_path`],
//! [`World::exits`]) serve the simulator, the renderer, the vision tests and
//! the scorer.
//!
//! How the garden looks to the synthetic camera (sun and hard shadows,
//! ground colours and patches, camera response) is the optional
//! `[appearance]` table, or `appearance = "random:SEED"`: every key, its
//! unit, range and default are in [`appearance`]. It never changes ground
//! truth; absent, the renderer draws its built-in look.
//!
//! ```toml
//! format = "vtm-world/1"
//! name = "tiny"
//! [[crossing]]
//! id = "A"
//! at = [0.0, 0.0]
//! [[crossing]]
//! id = "B"
//! at = [12.0, 0.0]
//! [[path]]
//! between = ["A", "B"]
//! width_m = 1.6
//! via = [[6.0, 2.0]]
//! [base]
//! crossing = "A"
//! [start]
//! from = "A"
//! toward = "B"
//! ```

use nalgebra::Vector2;
use std::path::Path;

use crate::error::{WorldError, WorldErrorKind};
use crate::geometry::{azimuth_to_yaw, bearing_deg, closest_on_segment, wrap_deg, Pose2};

/// The format tag every world file carries.
pub const FORMAT: &str = "vtm-world/1";
/// Default path width when `width_m` is omitted.
pub const DEFAULT_WIDTH_M: f64 = 1.5;
/// Allowed path widths, inclusive.
pub const WIDTH_RANGE_M: (f64, f64) = (0.8, 4.0);
/// Shortest allowed path.
pub const MIN_PATH_LENGTH_M: f64 = 8.0;
/// Smallest allowed angle between two exits of one crossing.
pub const MIN_EXIT_SEPARATION_DEG: f64 = 40.0;
/// Exit azimuths are measured to the point this far along the path.
pub const EXIT_PROBE_M: f64 = 3.0;
/// Default base marker colour (`#d22828`).
pub const DEFAULT_BASE_COLOR: [u8; 3] = [0xd2, 0x28, 0x28];
/// Default base marker radius.
pub const DEFAULT_BASE_RADIUS_M: f64 = 0.5;
/// Allowed base marker radii, inclusive.
pub const BASE_RADIUS_RANGE_M: (f64, f64) = (0.1, 2.0);
/// The crossing disc radius is this factor times the widest path at the crossing.
pub const CROSSING_DISC_FACTOR: f64 = 0.75;
/// Empty grass margin around the network in [`World::bounds`].
pub const BOUNDS_MARGIN_M: f64 = 8.0;

/// A loaded, checked world.
#[derive(Debug, Clone, PartialEq)]
pub struct World {
    pub name: String,
    pub description: String,
    pub crossings: Vec<Crossing>,
    pub paths: Vec<PathSeg>,
    pub base: Base,
    pub start: Start,
    /// How the world looks to the synthetic camera (`[appearance]`,
    /// [`appearance`]); `None`: the renderer's built-in look.
    pub appearance: Option<Appearance>,
}

/// A vertex of the path network: a crossing, or a dead end (degree 1).
#[derive(Debug, Clone, PartialEq)]
pub struct Crossing {
    pub id: String,
    /// `[east, north]` metres.
    pub at: Vector2<f64>,
}

/// An edge of the path network, traversable both ways.
#[derive(Debug, Clone, PartialEq)]
pub struct PathSeg {
    /// Index of the crossing at the first end.
    pub a: usize,
    /// Index of the crossing at the last end.
    pub b: usize,
    pub width_m: f64,
    /// Polyline from crossing `a` to crossing `b`, both endpoints included.
    pub points: Vec<Vector2<f64>>,
    pub length_m: f64,
}

/// The marked crossing.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Base {
    pub crossing: usize,
    pub color_rgb: [u8; 3],
    pub radius_m: f64,
}

/// Where the robot starts: on `path`, `fraction` of its length from the end at
/// crossing `from`, facing crossing `toward`. When several paths join the two
/// crossings, `path` is the first of them in the file.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Start {
    pub path: usize,
    pub from: usize,
    pub toward: usize,
    pub fraction: f64,
}

/// One exit of a crossing.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Exit {
    pub path: usize,
    /// Bearing from the crossing to the point [`EXIT_PROBE_M`] along the path.
    pub azimuth_deg: f64,
    /// The crossing at the other end.
    pub to: usize,
    /// azimuth, at `to`, of the exit of the same path leading back here
    pub back_azimuth_deg: f64,
    pub length_m: f64,
}

/// Ground truth class of a point of the world plane.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Surface {
    Grass,
    Path,
    BaseMarker,
}

pub mod appearance;
mod contract;
mod load;
mod via;

pub use appearance::{Appearance, Look};
pub use contract::CrossingKind;
pub use via::{turn_at_probe_deg, via_turn_deg, SharpVia};

impl World {
    /// Reads and checks a `vtm-world/1` file. Errors name the file, the line
    /// where known, the item and the reason.
    pub fn load(path: &Path) -> Result<World, WorldError> {
        let text = std::fs::read_to_string(path).map_err(|e| {
            WorldError::new(
                WorldErrorKind::Io,
                format!("cannot read world file: {e}; check the path (worlds live in `worlds/`)"),
            )
            .in_file(path)
        })?;
        load::parse(&text, path.parent()).map_err(|e| e.in_file(path))
    }

    /// Parses and checks a `vtm-world/1` TOML document (files it names, such
    /// as texture images, relative to the current directory).
    pub fn from_toml_str(text: &str) -> Result<World, WorldError> {
        load::parse(text, None)
    }

    /// Index of the crossing with this id.
    pub fn crossing_index(&self, id: &str) -> Option<usize> {
        self.crossings.iter().position(|c| c.id == id)
    }

    /// Number of paths ending at a crossing (1 for a dead end).
    pub fn degree(&self, crossing: usize) -> usize {
        self.paths
            .iter()
            .map(|p| usize::from(p.a == crossing) + usize::from(p.b == crossing))
            .sum()
    }

    /// Radius of the path-coloured disc at a crossing: the widest path ending
    /// there times [`CROSSING_DISC_FACTOR`] (0 for an index out of range).
    pub fn crossing_radius_m(&self, crossing: usize) -> f64 {
        self.widest_path_m(crossing) * CROSSING_DISC_FACTOR
    }

    /// Width of the widest path ending at a crossing (0 for an index out of
    /// range).
    pub fn widest_path_m(&self, crossing: usize) -> f64 {
        self.paths
            .iter()
            .filter(|p| p.a == crossing || p.b == crossing)
            .map(|p| p.width_m)
            .fold(0.0, f64::max)
    }

    /// Azimuth of the exit of `path` at its end at crossing `from`.
    fn exit_azimuth(&self, path: usize, from: usize) -> f64 {
        let c = self.crossings[from].at;
        let (p, _) = self.point_along(path, from, EXIT_PROBE_M);
        bearing_deg(c, p)
    }

    /// The exits of a crossing, sorted by azimuth (empty for an index out of range).
    pub fn exits(&self, crossing: usize) -> Vec<Exit> {
        let mut out = Vec::new();
        if crossing >= self.crossings.len() {
            return out;
        }
        for (i, p) in self.paths.iter().enumerate() {
            for (here, there) in [(p.a, p.b), (p.b, p.a)] {
                if here == crossing {
                    out.push(Exit {
                        path: i,
                        azimuth_deg: self.exit_azimuth(i, here),
                        to: there,
                        back_azimuth_deg: self.exit_azimuth(i, there),
                        length_m: p.length_m,
                    });
                }
            }
        }
        out.sort_by(|x, y| x.azimuth_deg.total_cmp(&y.azimuth_deg));
        out
    }

    /// The start pose: on the start path, `fraction` of its length from
    /// `from`, facing along the path toward `toward`.
    pub fn start_pose(&self) -> Pose2 {
        let s = &self.start;
        let len = self.paths[s.path].length_m;
        let (p, yaw) = self.point_along(s.path, s.from, s.fraction * len);
        Pose2::new(p.x, p.y, yaw)
    }

    /// The point at arc length `s_m` (clamped to the path) along `path`
    /// measured from its end at crossing `from`, with the travel yaw there
    /// (radians CCW from east, moving away from `from`). If `from` is not an
    /// end of the path, the arc is measured from end `a`.
    ///
    /// Panics if `path` is out of range.
    pub fn point_along(&self, path: usize, from: usize, s_m: f64) -> (Vector2<f64>, f64) {
        let p = &self.paths[path];
        let reverse = from == p.b && from != p.a;
        let s = if s_m.is_finite() {
            s_m.clamp(0.0, p.length_m)
        } else {
            0.0
        };
        let s_fwd = if reverse { p.length_m - s } else { s };
        let (pt, dir) = point_at_arc(&p.points, s_fwd, reverse);
        let dir = if reverse { -dir } else { dir };
        (pt, dir.y.atan2(dir.x))
    }

    /// Ground truth surface class at a world point (exact geometry, no noise).
    pub fn surface_at(&self, p: Vector2<f64>) -> Surface {
        let base = &self.base;
        if (p - self.crossings[base.crossing].at).norm() <= base.radius_m {
            return Surface::BaseMarker;
        }
        for (c, cr) in self.crossings.iter().enumerate() {
            if (p - cr.at).norm() <= self.crossing_radius_m(c) {
                return Surface::Path;
            }
        }
        for path in &self.paths {
            if polyline_distance(&path.points, p).0 <= 0.5 * path.width_m {
                return Surface::Path;
            }
        }
        Surface::Grass
    }

    /// `(path index, distance from its centreline in m, arc length from its
    /// end a)` of the path nearest to `p`.
    pub fn nearest_path(&self, p: Vector2<f64>) -> (usize, f64, f64) {
        let mut best = (0, f64::INFINITY, 0.0);
        for (i, path) in self.paths.iter().enumerate() {
            let (d, s) = polyline_distance(&path.points, p);
            if d < best.1 {
                best = (i, d, s);
            }
        }
        best
    }

    /// Minimum and maximum corners of the area to draw or simulate: every
    /// crossing and path point, plus [`BOUNDS_MARGIN_M`].
    pub fn bounds(&self) -> (Vector2<f64>, Vector2<f64>) {
        let mut lo = Vector2::new(f64::INFINITY, f64::INFINITY);
        let mut hi = Vector2::new(f64::NEG_INFINITY, f64::NEG_INFINITY);
        let pts = self
            .crossings
            .iter()
            .map(|c| c.at)
            .chain(self.paths.iter().flat_map(|p| p.points.iter().copied()));
        for q in pts {
            lo = lo.inf(&q);
            hi = hi.sup(&q);
        }
        let m = Vector2::new(BOUNDS_MARGIN_M, BOUNDS_MARGIN_M);
        (lo - m, hi + m)
    }
}

/// Distance from `p` to a polyline, and the arc length of the closest point.
pub fn polyline_distance(points: &[Vector2<f64>], p: Vector2<f64>) -> (f64, f64) {
    let mut best = (f64::INFINITY, 0.0);
    let mut acc = 0.0;
    for w in points.windows(2) {
        let (q, t) = closest_on_segment(p, w[0], w[1]);
        let seg = (w[1] - w[0]).norm();
        let d = (p - q).norm();
        if d < best.0 {
            best = (d, acc + t * seg);
        }
        acc += seg;
    }
    best
}

/// Point at forward arc length `s` along a polyline and the unit direction of
/// the segment there. At a via point the segment ahead in the travel
/// direction is used (`reverse` travels from the last point to the first).
fn point_at_arc(points: &[Vector2<f64>], s: f64, reverse: bool) -> (Vector2<f64>, Vector2<f64>) {
    let n = points.len();
    let mut acc = 0.0;
    for k in 0..n - 1 {
        let (a, b) = (points[k], points[k + 1]);
        let seg = (b - a).norm();
        let at_end = k + 2 == n;
        // Going forward, a point exactly at a via belongs to the next segment;
        // going backward, to this one.
        let inside = if reverse {
            s <= acc + seg || at_end
        } else {
            s < acc + seg || at_end
        };
        if inside {
            let t = ((s - acc) / seg).clamp(0.0, 1.0);
            return (a + (b - a) * t, (b - a) / seg);
        }
        acc += seg;
    }
    let d = points[n - 1] - points[n - 2];
    (points[n - 1], d / d.norm())
}

/// Yaw (radians CCW from east) facing azimuth `azimuth_deg`; re-exported for
/// callers that build poses from exit azimuths.
pub fn exit_yaw(exit: &Exit) -> f64 {
    azimuth_to_yaw(exit.azimuth_deg)
}

#[cfg(test)]
mod tests;
