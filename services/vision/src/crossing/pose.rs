//! [`OdomPose`]: an odometry pose, and the conversions between the robot
//! frame and the odometry frame.

use nalgebra::Vector2;

/// An odometry pose (the base driver's frame: x, y metres, heading CCW radians).
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct OdomPose {
    pub x_m: f64,
    pub y_m: f64,
    pub heading_rad: f64,
    pub session: u32,
}

impl OdomPose {
    pub fn position(&self) -> Vector2<f64> {
        Vector2::new(self.x_m, self.y_m)
    }
    /// A robot-frame point in the odometry frame.
    pub fn to_odom(&self, p: Vector2<f64>) -> Vector2<f64> {
        let (s, c) = self.heading_rad.sin_cos();
        Vector2::new(self.x_m + c * p.x - s * p.y, self.y_m + s * p.x + c * p.y)
    }
    /// An odometry-frame point in the robot frame.
    pub fn to_robot(&self, p: Vector2<f64>) -> Vector2<f64> {
        let (s, c) = self.heading_rad.sin_cos();
        let d = p - self.position();
        Vector2::new(c * d.x + s * d.y, -s * d.x + c * d.y)
    }
}
