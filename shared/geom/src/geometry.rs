//! Angles, poses and small plane-geometry helpers.
//!
//! World positions are `[east, north]` metres. Yaw is counter-clockwise from
//! east (radians, the mathematical convention used for kinematics); azimuth is
//! clockwise from north (degrees in `[0, 360)`, the compass convention used in
//! every message and map).

use nalgebra::Vector2;
use serde::{Deserialize, Serialize};
use std::f64::consts::{PI, TAU};

/// A robot pose in the world plane.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Pose2 {
    pub east_m: f64,
    pub north_m: f64,
    /// Counter-clockwise from east.
    pub yaw_rad: f64,
}

impl Pose2 {
    pub fn new(east_m: f64, north_m: f64, yaw_rad: f64) -> Self {
        Pose2 {
            east_m,
            north_m,
            yaw_rad,
        }
    }

    pub fn position(&self) -> Vector2<f64> {
        Vector2::new(self.east_m, self.north_m)
    }

    /// Compass azimuth of the heading, degrees clockwise from north.
    pub fn azimuth_deg(&self) -> f64 {
        yaw_to_azimuth(self.yaw_rad)
    }

    /// Unit vector of the heading in `[east, north]`.
    pub fn forward(&self) -> Vector2<f64> {
        Vector2::new(self.yaw_rad.cos(), self.yaw_rad.sin())
    }

    /// A point given in the robot frame (`x` forward, `y` left) in world coordinates.
    #[inline]
    pub fn to_world(&self, p: Vector2<f64>) -> Vector2<f64> {
        let (s, c) = self.yaw_rad.sin_cos();
        Vector2::new(
            self.east_m + c * p.x - s * p.y,
            self.north_m + s * p.x + c * p.y,
        )
    }

    /// A world point in the robot frame (`x` forward, `y` left).
    #[inline]
    pub fn to_robot(&self, p: Vector2<f64>) -> Vector2<f64> {
        let (s, c) = self.yaw_rad.sin_cos();
        let d = p - self.position();
        Vector2::new(c * d.x + s * d.y, -s * d.x + c * d.y)
    }
}

/// Wraps an angle in degrees to `[0, 360)`.
pub fn wrap_deg(a: f64) -> f64 {
    let r = a.rem_euclid(360.0);
    if r >= 360.0 {
        0.0
    } else {
        r
    }
}

/// Wraps an angle in radians to `(-pi, pi]`.
pub fn wrap_pi(a: f64) -> f64 {
    let r = (a + PI).rem_euclid(TAU) - PI;
    if r <= -PI {
        r + TAU
    } else {
        r
    }
}

/// Signed smallest difference `a - b` of two azimuths, in `(-180, 180]` degrees.
pub fn azimuth_diff_deg(a: f64, b: f64) -> f64 {
    let d = wrap_deg(a - b);
    if d > 180.0 {
        d - 360.0
    } else {
        d
    }
}

/// Yaw (radians, CCW from east) to azimuth (degrees, CW from north).
pub fn yaw_to_azimuth(yaw_rad: f64) -> f64 {
    wrap_deg(90.0 - yaw_rad.to_degrees())
}

/// Azimuth (degrees, CW from north) to yaw (radians, CCW from east, in `(-pi, pi]`).
pub fn azimuth_to_yaw(azimuth_deg: f64) -> f64 {
    wrap_pi((90.0 - azimuth_deg).to_radians())
}

/// Azimuth (degrees) of the direction from `a` to `b` (`[east, north]`).
pub fn bearing_deg(a: Vector2<f64>, b: Vector2<f64>) -> f64 {
    let d = b - a;
    wrap_deg(d.x.atan2(d.y).to_degrees())
}

/// Closest point on segment `a`-`b` to `p`, with its parameter in `[0, 1]`.
pub fn closest_on_segment(
    p: Vector2<f64>,
    a: Vector2<f64>,
    b: Vector2<f64>,
) -> (Vector2<f64>, f64) {
    let ab = b - a;
    let len2 = ab.norm_squared();
    if len2 <= 0.0 {
        return (a, 0.0);
    }
    let t = ((p - a).dot(&ab) / len2).clamp(0.0, 1.0);
    (a + ab * t, t)
}

/// Compass-aided dead reckoning: distance increments from wheel odometry,
/// direction from the compass. Unlike the odometry pose it does not drift in
/// heading, and it survives odometry resets (a new connection session): the
/// first pose of a new session only re-anchors the increments.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct DeadReckoner {
    /// Estimated position, `[east, north]` metres from where it started.
    pub east_m: f64,
    pub north_m: f64,
    last: Option<(f64, f64, f64, u32)>,
}

impl DeadReckoner {
    pub fn new() -> Self {
        Self::default()
    }

    /// Feeds one odometry pose (`x`, `y`, heading in the odometry frame, and
    /// its connection session) with the compass azimuth at that moment.
    pub fn update(&mut self, x_m: f64, y_m: f64, heading_rad: f64, session: u32, compass_deg: f64) {
        if !(x_m.is_finite()
            && y_m.is_finite()
            && heading_rad.is_finite()
            && compass_deg.is_finite())
        {
            return;
        }
        if let Some((lx, ly, lh, ls)) = self.last {
            if ls == session {
                let (dx, dy) = (x_m - lx, y_m - ly);
                // Signed distance along the heading of the previous sample
                // (reversing counts negative).
                let d = dx * lh.cos() + dy * lh.sin();
                // Ignore jumps no wheel can make between two readings.
                if d.abs() < 5.0 {
                    let az = compass_deg.to_radians();
                    self.east_m += d * az.sin();
                    self.north_m += d * az.cos();
                }
            }
        }
        self.last = Some((x_m, y_m, heading_rad, session));
    }

    pub fn position(&self) -> Vector2<f64> {
        Vector2::new(self.east_m, self.north_m)
    }

    /// The last odometry sample fed, `(x_m, y_m, heading_rad, session)`.
    pub fn last_sample(&self) -> Option<(f64, f64, f64, u32)> {
        self.last
    }

    /// Carries on from a saved position and the last sample it used.
    pub fn resume(east_m: f64, north_m: f64, last: Option<(f64, f64, f64, u32)>) -> Self {
        DeadReckoner {
            east_m,
            north_m,
            last,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn compass_conventions() {
        assert!((yaw_to_azimuth(0.0) - 90.0).abs() < 1e-12); // east
        assert!((yaw_to_azimuth(PI / 2.0) - 0.0).abs() < 1e-12); // north
        assert!((yaw_to_azimuth(PI) - 270.0).abs() < 1e-12); // west
        assert!((azimuth_to_yaw(180.0) + PI / 2.0).abs() < 1e-12); // south
        let o = Vector2::new(0.0, 0.0);
        assert!((bearing_deg(o, Vector2::new(1.0, 1.0)) - 45.0).abs() < 1e-12);
        assert!((bearing_deg(o, Vector2::new(-1.0, 0.0)) - 270.0).abs() < 1e-12);
        assert!((azimuth_diff_deg(350.0, 10.0) + 20.0).abs() < 1e-12);
        assert!((azimuth_diff_deg(10.0, 350.0) - 20.0).abs() < 1e-12);
    }

    #[test]
    fn dead_reckoning_follows_the_compass_and_survives_resets() {
        let mut dr = DeadReckoner::new();
        // Drive 10 m "forward" in odometry while the compass says north-east.
        for i in 0..=100 {
            dr.update(i as f64 * 0.1, 0.0, 0.0, 1, 45.0);
        }
        let s = 10.0 / 2f64.sqrt();
        assert!((dr.east_m - s).abs() < 1e-9 && (dr.north_m - s).abs() < 1e-9);
        // Odometry resets to zero in a new session: no jump.
        dr.update(0.0, 0.0, 0.0, 2, 45.0);
        assert!((dr.east_m - s).abs() < 1e-9);
        // Reversing south on the compass heading north moves south.
        dr.update(-1.0, 0.0, 0.0, 2, 0.0);
        assert!((dr.north_m - (s - 1.0)).abs() < 1e-9);
    }

    #[test]
    fn frames_round_trip() {
        let pose = Pose2::new(3.0, -2.0, 0.7);
        let p = Vector2::new(1.5, -0.25);
        let w = pose.to_world(p);
        assert!((pose.to_robot(w) - p).norm() < 1e-12);
        // Straight ahead of a robot facing north is further north.
        let n = Pose2::new(0.0, 0.0, PI / 2.0).to_world(Vector2::new(2.0, 0.0));
        assert!(n.x.abs() < 1e-12 && (n.y - 2.0).abs() < 1e-12);
    }
}
