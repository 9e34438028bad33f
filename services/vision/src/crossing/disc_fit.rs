//! [`fit_disc`]: the crossing disc as a circle through points of its edge,
//! robust to the points that are not on it (where an exit leaves the disc
//! the edge lies farther out, along the exit's sides; a misclassified cell
//! puts one nearer), however many: the circle most points agree on.

use nalgebra::{Matrix3, Vector2, Vector3};

/// A circle fitted to edge points.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DiscFit {
    pub centre: Vector2<f64>,
    pub radius_m: f64,
    /// Standard deviation of the kept points' distance from the circle, m.
    pub residual_sd_m: f64,
    /// Points kept (on the circle).
    pub points: usize,
    /// The largest angle, seen from the centre, with no kept point, degrees.
    pub largest_gap_deg: f64,
}

/// The algebraic (Kåsa) least-squares circle through `pts`, `None` when
/// they are fewer than three or collinear.
fn kasa(pts: &[Vector2<f64>]) -> Option<(Vector2<f64>, f64)> {
    if pts.len() < 3 {
        return None;
    }
    let mean = pts.iter().fold(Vector2::zeros(), |a, p| a + p) / pts.len() as f64;
    let mut a = Matrix3::<f64>::zeros();
    let mut b = Vector3::<f64>::zeros();
    for p in pts {
        let q = p - mean;
        let row = Vector3::new(q.x, q.y, 1.0);
        a += row * row.transpose();
        b += row * -(q.x * q.x + q.y * q.y);
    }
    let s = a.try_inverse()? * b;
    let c = Vector2::new(-s.x / 2.0, -s.y / 2.0);
    let r2 = c.norm_squared() - s.z;
    (r2 > 0.0 && r2.is_finite()).then(|| (c + mean, r2.sqrt()))
}

/// The circle through three points, `None` when they are collinear.
fn through(a: Vector2<f64>, b: Vector2<f64>, c: Vector2<f64>) -> Option<(Vector2<f64>, f64)> {
    let (ab, ac) = (b - a, c - a);
    let d = 2.0 * (ab.x * ac.y - ab.y * ac.x);
    if d.abs() < 1e-9 {
        return None;
    }
    let (nb, nc) = (ab.norm_squared(), ac.norm_squared());
    let o = Vector2::new(ac.y * nb - ab.y * nc, ab.x * nc - ac.x * nb) / d;
    Some((a + o, o.norm()))
}

/// The points of `pts` within `tol_m` of the circle `(c, r)`.
fn inliers(pts: &[Vector2<f64>], (c, r): (Vector2<f64>, f64), tol_m: f64) -> Vec<Vector2<f64>> {
    pts.iter()
        .copied()
        .filter(|p| ((p - c).norm() - r).abs() <= tol_m)
        .collect()
}

/// The circle of radius `radius_m` (a range) through the most of the edge
/// points `pts` (taken in the order seen, which for a look round is round
/// the disc): each candidate passes through three points a third, a
/// quarter or a sixth of the list apart, is scored by the points within
/// `tol_m` of it (the nearer, the more), and the best is refitted to those (least squares).
/// `None` when fewer than `min_points` lie on it.
pub fn fit_disc(
    pts: &[Vector2<f64>],
    radius_m: std::ops::RangeInclusive<f64>,
    tol_m: f64,
    min_points: usize,
) -> Option<DiscFit> {
    let n = pts.len();
    if n < min_points.max(3) {
        return None;
    }
    // Scored as MSAC does: a point counts the more the nearer it lies.
    let score = |(c, r): (Vector2<f64>, f64)| -> f64 {
        pts.iter()
            .map(|p| (1.0 - (((p - c).norm() - r) / tol_m).powi(2)).max(0.0))
            .sum()
    };
    let mut best: Option<((Vector2<f64>, f64), f64)> = None;
    for i in 0..n {
        for (s1, s2) in [(n / 3, 2 * n / 3), (n / 4, n / 2), (n / 6, n / 3)] {
            let Some(circle) = through(pts[i], pts[(i + s1) % n], pts[(i + s2) % n]) else {
                continue;
            };
            if !radius_m.contains(&circle.1) {
                continue;
            }
            let k = score(circle);
            if best.is_none_or(|(_, b)| k > b) {
                best = Some((circle, k));
            }
        }
    }
    let (circle, _) = best?;
    let (c, r) = kasa(&inliers(pts, circle, tol_m))?;
    let kept = inliers(pts, (c, r), tol_m);
    if kept.len() < min_points.max(3) || !radius_m.contains(&r) {
        return None;
    }
    let sd = (kept
        .iter()
        .map(|p| ((p - c).norm() - r).powi(2))
        .sum::<f64>()
        / kept.len() as f64)
        .sqrt();
    let mut angles: Vec<f64> = kept
        .iter()
        .map(|p| (p.y - c.y).atan2(p.x - c.x).to_degrees())
        .collect();
    angles.sort_by(f64::total_cmp);
    let wrap = 360.0 - (angles[angles.len() - 1] - angles[0]);
    let gap = angles.windows(2).map(|w| w[1] - w[0]).fold(wrap, f64::max);
    Some(DiscFit {
        centre: c,
        radius_m: r,
        residual_sd_m: sd,
        points: kept.len(),
        largest_gap_deg: gap,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn on_circle(
        c: Vector2<f64>,
        r: f64,
        from_deg: f64,
        to_deg: f64,
        n: usize,
    ) -> Vec<Vector2<f64>> {
        (0..n)
            .map(|k| {
                let a = (from_deg + (to_deg - from_deg) * k as f64 / (n - 1) as f64).to_radians();
                c + Vector2::new(a.cos(), a.sin()) * r
            })
            .collect()
    }

    #[test]
    fn a_disc_seen_all_round_is_found_despite_its_exits() {
        let c = Vector2::new(3.0, -1.5);
        let mut pts = on_circle(c, 2.6, 0.0, 350.0, 120);
        // Three exits: points 1.5-3 m beyond the edge in their directions,
        // and two cells misread nearer.
        for az in [20.0f64, 140.0, 260.0] {
            for k in 0..10 {
                let a = (az + k as f64).to_radians();
                pts.push(c + Vector2::new(a.cos(), a.sin()) * (4.1 + 0.15 * k as f64));
            }
        }
        pts.push(c + Vector2::new(1.0, 0.0));
        pts.push(c + Vector2::new(0.0, -0.8));
        let f = fit_disc(&pts, 0.5..=4.0, 0.12, 20).expect("a fit");
        assert!((f.centre - c).norm() < 0.05, "{f:?}");
        assert!((f.radius_m - 2.6).abs() < 0.05, "{f:?}");
        assert!(f.points >= 110 && f.largest_gap_deg < 30.0, "{f:?}");
    }

    #[test]
    fn a_disc_whose_exits_hold_most_of_the_points_is_still_found() {
        // The disc's edge seen over 180 degrees; over the other 180 the
        // edge points lie 0.5-3 m beyond it, along exits' sides.
        let c = Vector2::new(1.0, 2.0);
        let mut pts = on_circle(c, 2.25, -90.0, 90.0, 50);
        for k in 0..90 {
            let a = (92.0 + 176.0 * k as f64 / 90.0f64).to_radians();
            let r = 2.75 + 2.5 * ((k * 7) % 11) as f64 / 11.0;
            pts.push(c + Vector2::new(a.cos(), a.sin()) * r);
        }
        let f = fit_disc(&pts, 0.5..=4.0, 0.12, 20).expect("a fit");
        assert!((f.centre - c).norm() < 0.05, "{f:?}");
        assert!((f.radius_m - 2.25).abs() < 0.05, "{f:?}");
    }

    #[test]
    fn an_arc_of_half_the_disc_still_gives_its_centre() {
        let c = Vector2::new(-0.4, 1.1);
        let f = fit_disc(&on_circle(c, 3.0, -80.0, 100.0, 60), 0.5..=4.0, 0.12, 20).expect("a fit");
        assert!((f.centre - c).norm() < 0.05, "{f:?}");
        assert!(f.largest_gap_deg > 170.0, "{f:?}");
    }

    #[test]
    fn too_few_or_collinear_points_give_no_fit() {
        assert_eq!(fit_disc(&[], 0.5..=4.0, 0.12, 3), None);
        let line: Vec<_> = (0..30).map(|k| Vector2::new(k as f64 * 0.1, 1.0)).collect();
        assert_eq!(fit_disc(&line, 0.5..=4.0, 0.12, 20), None);
        let few = on_circle(Vector2::zeros(), 2.0, 0.0, 300.0, 10);
        assert_eq!(fit_disc(&few, 0.5..=4.0, 0.12, 20), None);
    }
}
