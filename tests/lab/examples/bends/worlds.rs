//! The worlds of the sweep: a dead end A (the base), a point X and a dead
//! end B. In the crossing sweep X is a crossing of two paths A-X and X-B; in
//! the kink sweep X is a via point of the one path A-B (no crossing there);
//! in the arc sweep X is the middle of an arc of the one path A-B.

use nalgebra::Vector2;
use vtm_world::geometry::bearing_deg;
use vtm_world::{Base, Crossing, PathSeg, Start, World};

/// Length of each leg (A-X and X-B), m.
pub const LEG_M: f64 = 12.0;
/// Radius of the curved approach, m.
const ARC_R_M: f64 = 10.0;
/// The arc sweep's radius unless the case says, m.
pub const ARC_SWEEP_R_M: f64 = 5.0;
/// The robot starts this far from A toward X, m.
const START_M: f64 = 4.8;

/// What X is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum Sweep {
    /// A crossing of two paths that turns there.
    Crossing,
    /// A via point of one path that kinks there.
    Kink,
    /// The middle of a circular arc of one path (no crossing), the arc
    /// turning by the case's turn in all.
    Arc,
}

/// One world of a sweep.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Case {
    pub sweep: Sweep,
    pub turn_deg: f64,
    pub width_m: f64,
    pub curved: bool,
    pub seed: u64,
    /// The width of X-B when it differs from A-X's (`width_m`), m.
    #[serde(default)]
    pub width_out_m: Option<f64>,
    /// The arc's radius (arc sweep), m.
    #[serde(default)]
    pub arc_radius_m: Option<f64>,
}

/// The point `s` metres along a polyline from its first point.
fn along(points: &[Vector2<f64>], s: f64) -> Vector2<f64> {
    let mut left = s;
    for w in points.windows(2) {
        let seg = (w[1] - w[0]).norm();
        if left <= seg {
            return w[0] + (w[1] - w[0]) * (left / seg);
        }
        left -= seg;
    }
    *points.last().expect("a polyline has points")
}

fn length(points: &[Vector2<f64>]) -> f64 {
    points.windows(2).map(|w| (w[1] - w[0]).norm()).sum()
}

/// The points of A-X (straight, or an arc ending at X heading north) and
/// of X-B (straight), turning at X by the case's turn measured as the loader
/// measures exits (the bearing of the point 3 m along each side).
fn legs(c: &Case) -> (Vec<Vector2<f64>>, Vec<Vector2<f64>>) {
    let from_x: Vec<Vector2<f64>> = if c.curved {
        (0..=6)
            .map(|k| {
                let phi = -(k as f64) * 10.0_f64.to_radians() * (LEG_M / ARC_R_M) * 0.955;
                Vector2::new(-ARC_R_M + ARC_R_M * phi.cos(), ARC_R_M * phi.sin())
            })
            .collect()
    } else {
        vec![Vector2::zeros(), Vector2::new(0.0, -LEG_M)]
    };
    let x = Vector2::zeros();
    let az_in = bearing_deg(x, along(&from_x, vtm_world::world::EXIT_PROBE_M));
    let side = if c.seed.is_multiple_of(2) { 1.0 } else { -1.0 };
    let az_out = (az_in + 180.0 + side * c.turn_deg).to_radians();
    let b = Vector2::new(LEG_M * az_out.sin(), LEG_M * az_out.cos());
    (from_x.iter().rev().copied().collect(), vec![x, b])
}

/// The points of the arc sweep's one path: a straight leg of [`LEG_M`], an
/// arc of `radius_m` turning by `turn_deg` whose middle is X (heading
/// north there), a straight leg of [`LEG_M`]; via points every metre of arc.
fn arc_path(turn_deg: f64, radius_m: f64, side: f64) -> Vec<Vector2<f64>> {
    let half = 0.5 * turn_deg.to_radians();
    let at = |h: f64| Vector2::new(side * radius_m * (1.0 - h.cos()), radius_m * h.sin());
    let dir = |h: f64| Vector2::new(side * h.sin(), h.cos());
    let steps = ((2.0 * half * radius_m).ceil() as usize).max(1);
    let arc: Vec<Vector2<f64>> = (0..=steps)
        .map(|k| at(-half + 2.0 * half * k as f64 / steps as f64))
        .collect();
    let mut points = vec![at(-half) - dir(-half) * LEG_M];
    points.extend(arc);
    points.push(at(half) + dir(half) * LEG_M);
    points
}

/// The world of a case. Built directly, not loaded: the loader refuses a
/// start toward a bend and a sharp via-point kink (the contract's rules for
/// worlds to map), and these worlds exist to measure them. Their geometry is
/// otherwise the loader's kind (legs 12 m, exits 90+ degrees apart).
pub fn world_of(c: &Case) -> World {
    let (a_x, x_b) = legs(c);
    let seg = |points: Vec<Vector2<f64>>, a: usize, b: usize, width_m: f64| PathSeg {
        a,
        b,
        width_m,
        length_m: length(&points),
        points,
    };
    let crossing = |id: &str, at: Vector2<f64>| Crossing {
        id: id.to_string(),
        at,
    };
    let (a, x, b) = (a_x[0], x_b[0], x_b[1]);
    let (crossings, paths, fraction) = match c.sweep {
        Sweep::Crossing => (
            vec![crossing("A", a), crossing("X", x), crossing("B", b)],
            vec![
                seg(a_x.clone(), 0, 1, c.width_m),
                seg(x_b, 1, 2, c.width_out_m.unwrap_or(c.width_m)),
            ],
            START_M / length(&a_x),
        ),
        Sweep::Arc => {
            let side = if c.seed.is_multiple_of(2) { 1.0 } else { -1.0 };
            let points = arc_path(c.turn_deg, c.arc_radius_m.unwrap_or(ARC_SWEEP_R_M), side);
            let (a, b) = (points[0], *points.last().expect("a path has points"));
            let all = length(&points);
            (
                vec![crossing("A", a), crossing("B", b)],
                vec![seg(points, 0, 1, c.width_m)],
                START_M / all,
            )
        }
        Sweep::Kink => {
            let mut points = a_x.clone();
            points.push(b);
            let all = length(&points);
            (
                vec![crossing("A", a), crossing("B", b)],
                vec![seg(points, 0, 1, c.width_m)],
                START_M / all,
            )
        }
    };
    World {
        name: format!("bend-{:.0}", c.turn_deg),
        description: String::new(),
        crossings,
        paths,
        base: Base {
            crossing: 0,
            color_rgb: vtm_world::world::DEFAULT_BASE_COLOR,
            radius_m: vtm_world::world::DEFAULT_BASE_RADIUS_M,
        },
        start: Start {
            path: 0,
            from: 0,
            toward: 1,
            fraction,
        },
        appearance: None,
    }
}

/// Where X is in every world of the sweep.
pub const X_AT: [f64; 2] = [0.0, 0.0];
