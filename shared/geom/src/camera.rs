//! Calibrated pinhole camera looking at a flat ground plane.
//!
//! One model serves the renderer (ground → pixel, pixel → ground for every pixel
//! of a synthetic frame) and the vision service (pixel → ground for crossing
//! exits). Both read the same file, `launch/config/camera.toml`
//! (format `vtm-camera/1`).
//!
//! Frames:
//! - robot frame: `x` forward, `y` left, `z` up, origin on the ground below the
//!   robot centre;
//! - camera (optical) frame: `z` along the optical axis, `x` right, `y` down;
//! - image: `u` column from the left, `v` row from the top, pixel centres at
//!   integer coordinates.
//!
//! The camera sits `forward_m` ahead of the robot centre, `height_m` above the
//! ground, pitched down by `tilt_deg`, with no roll or yaw.

use nalgebra::Vector2;
use serde::{Deserialize, Serialize};
use std::path::Path;

use crate::error::{WorldError, WorldErrorKind};

/// The on-disk calibration, format `vtm-camera/1`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CameraCalibration {
    pub format: CameraFormatTag,
    pub width_px: u32,
    pub height_px: u32,
    pub fx_px: f64,
    pub fy_px: f64,
    pub cx_px: f64,
    pub cy_px: f64,
    pub height_m: f64,
    pub tilt_deg: f64,
    pub forward_m: f64,
}

/// The `format = "vtm-camera/1"` tag; any other value is rejected.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum CameraFormatTag {
    #[serde(rename = "vtm-camera/1")]
    V1,
}

impl Default for CameraCalibration {
    /// The calibration shipped in `launch/config/camera.toml`.
    fn default() -> Self {
        CameraCalibration {
            format: CameraFormatTag::V1,
            width_px: 640,
            height_px: 480,
            fx_px: 400.0,
            fy_px: 400.0,
            cx_px: 319.5,
            cy_px: 239.5,
            height_m: 1.4,
            tilt_deg: 16.0,
            forward_m: 0.2,
        }
    }
}

/// A ready-to-use camera model built from a [`CameraCalibration`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CameraModel {
    cal: CameraCalibration,
    sin_tilt: f64,
    cos_tilt: f64,
}

impl CameraModel {
    /// Checks the calibration and builds the model.
    pub fn new(cal: CameraCalibration) -> Result<Self, WorldError> {
        let bad = |what: &str| {
            Err(WorldError::new(
                WorldErrorKind::Invalid,
                format!("camera calibration: {what}"),
            ))
        };
        if cal.width_px == 0 || cal.height_px == 0 || cal.width_px > 8192 || cal.height_px > 8192 {
            return bad("width_px and height_px must be between 1 and 8192");
        }
        if !(cal.fx_px > 0.0 && cal.fy_px > 0.0 && cal.fx_px.is_finite() && cal.fy_px.is_finite()) {
            return bad("fx_px and fy_px must be positive");
        }
        if !(cal.cx_px.is_finite() && cal.cy_px.is_finite()) {
            return bad("cx_px and cy_px must be finite");
        }
        if !(cal.height_m > 0.05 && cal.height_m < 10.0) {
            return bad("height_m must be between 0.05 and 10 m");
        }
        if !(cal.tilt_deg > 0.0 && cal.tilt_deg < 89.0) {
            return bad("tilt_deg must be between 0 and 89 degrees (pitched down)");
        }
        if !cal.forward_m.is_finite() || cal.forward_m.abs() > 5.0 {
            return bad("forward_m must be within 5 m of the robot centre");
        }
        let t = cal.tilt_deg.to_radians();
        Ok(CameraModel {
            cal,
            sin_tilt: t.sin(),
            cos_tilt: t.cos(),
        })
    }

    /// Reads and checks a `vtm-camera/1` TOML file.
    pub fn load(path: &Path) -> Result<Self, WorldError> {
        let text = std::fs::read_to_string(path).map_err(|e| {
            WorldError::new(
                WorldErrorKind::Io,
                format!("cannot read camera calibration: {e}"),
            )
            .in_file(path)
        })?;
        Self::from_toml_str(&text).map_err(|e| e.in_file(path))
    }

    /// Parses and checks a `vtm-camera/1` TOML document.
    pub fn from_toml_str(text: &str) -> Result<Self, WorldError> {
        let cal: CameraCalibration = toml::from_str(text).map_err(|e| {
            let line = e.span().map(|s| 1 + text[..s.start].matches('\n').count());
            let mut err = WorldError::new(WorldErrorKind::Syntax, e.message().to_string());
            err.line = line;
            err
        })?;
        Self::new(cal)
    }

    pub fn calibration(&self) -> &CameraCalibration {
        &self.cal
    }

    pub fn width_px(&self) -> u32 {
        self.cal.width_px
    }

    pub fn height_px(&self) -> u32 {
        self.cal.height_px
    }

    /// The ground point (robot frame, metres: `x` forward, `y` left) seen at
    /// pixel `(u, v)`, or `None` when the ray does not hit the ground ahead
    /// (at or above the horizon).
    #[inline]
    pub fn pixel_to_ground(&self, u: f64, v: f64) -> Option<Vector2<f64>> {
        let xc = (u - self.cal.cx_px) / self.cal.fx_px;
        let yc = (v - self.cal.cy_px) / self.cal.fy_px;
        // Ray in the robot frame for the camera-frame direction (xc, yc, 1).
        let fwd = self.cos_tilt - yc * self.sin_tilt;
        let left = -xc;
        let up = -yc * self.cos_tilt - self.sin_tilt;
        if up >= -1e-9 {
            return None;
        }
        let t = self.cal.height_m / -up;
        Some(Vector2::new(self.cal.forward_m + t * fwd, t * left))
    }

    /// The pixel `(u, v)` at which the ground point `p` (robot frame, metres)
    /// appears, or `None` when it is behind the camera. The pixel may lie
    /// outside the image; see [`CameraModel::in_image`].
    #[inline]
    pub fn ground_to_pixel(&self, p: Vector2<f64>) -> Option<(f64, f64)> {
        let f = p.x - self.cal.forward_m;
        let left = p.y;
        let up = -self.cal.height_m;
        let zc = f * self.cos_tilt - up * self.sin_tilt;
        if zc <= 1e-6 {
            return None;
        }
        let xc = -left;
        let yc = -f * self.sin_tilt - up * self.cos_tilt;
        Some((
            self.cal.cx_px + self.cal.fx_px * xc / zc,
            self.cal.cy_px + self.cal.fy_px * yc / zc,
        ))
    }

    /// Whether pixel coordinates fall inside the image.
    #[inline]
    pub fn in_image(&self, u: f64, v: f64) -> bool {
        u >= -0.5
            && v >= -0.5
            && u < self.cal.width_px as f64 - 0.5
            && v < self.cal.height_px as f64 - 0.5
    }

    /// Ground distance ahead of the robot centre seen at the middle of the
    /// bottom row and of the top row: the near and far edges of the view.
    pub fn view_depth_m(&self) -> (f64, f64) {
        let u = self.cal.cx_px;
        let near = self
            .pixel_to_ground(u, self.cal.height_px as f64 - 1.0)
            .map_or(f64::NAN, |p| p.x);
        let far = self.pixel_to_ground(u, 0.0).map_or(f64::INFINITY, |p| p.x);
        (near, far)
    }
}

impl Default for CameraModel {
    fn default() -> Self {
        CameraModel::new(CameraCalibration::default()).expect("default calibration is valid")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shipped_file_matches_default() {
        let text = include_str!("../../../launch/config/camera.toml");
        let m = CameraModel::from_toml_str(text).unwrap();
        assert_eq!(m, CameraModel::default());
    }

    #[test]
    fn view_spans_about_one_to_five_metres_and_three_to_each_side() {
        let m = CameraModel::default();
        let (near, _) = m.view_depth_m();
        assert!((1.0..1.8).contains(&near), "near {near}");
        // The ground 5 m ahead is inside the image, about 3-4 m to each side.
        let (_, v5) = m.ground_to_pixel(Vector2::new(5.0, 0.0)).unwrap();
        assert!(m.in_image(320.0, v5), "5 m ahead at row {v5}");
        let side = m.pixel_to_ground(0.0, v5).unwrap();
        assert!(
            (2.5..5.0).contains(&side.y),
            "5 m ahead sees {} m to the left",
            side.y
        );
        // The bottom row is wider than the widest path (2 m).
        let l = m.pixel_to_ground(0.0, 479.0).unwrap();
        let r = m.pixel_to_ground(639.0, 479.0).unwrap();
        assert!(l.y - r.y > 2.3, "bottom row spans {} m", l.y - r.y);
    }

    #[test]
    fn round_trip_pixel_ground_pixel() {
        let m = CameraModel::default();
        for v in (0..480).step_by(37) {
            for u in (0..640).step_by(41) {
                // Rows above the horizon see sky.
                let Some(g) = m.pixel_to_ground(u as f64, v as f64) else {
                    assert!(v < 240, "row {v} should see the ground");
                    continue;
                };
                let (u2, v2) = m.ground_to_pixel(g).unwrap();
                assert!((u2 - u as f64).abs() < 1e-6 && (v2 - v as f64).abs() < 1e-6);
            }
        }
    }

    #[test]
    fn geometry_by_hand() {
        // The optical axis hits the ground at height / tan(tilt) ahead of the camera.
        let m = CameraModel::default();
        let c = m.calibration();
        let g = m.pixel_to_ground(c.cx_px, c.cy_px).unwrap();
        let expect = c.forward_m + c.height_m / c.tilt_deg.to_radians().tan();
        assert!((g.x - expect).abs() < 1e-9 && g.y.abs() < 1e-12);
        // A point to the left appears left of centre.
        let (u, _) = m.ground_to_pixel(Vector2::new(3.0, 0.5)).unwrap();
        assert!(u < c.cx_px);
        // Above the horizon nothing is seen.
        assert!(m.pixel_to_ground(c.cx_px, -2000.0).is_none());
    }

    #[test]
    fn rejects_bad_calibration() {
        let err =
            CameraModel::from_toml_str("format = \"vtm-camera/1\"\nwidth_px = 0\n").unwrap_err();
        assert!(err.to_string().contains("line") || err.to_string().contains("missing"));
        let cal = CameraCalibration {
            tilt_deg: -3.0,
            ..CameraCalibration::default()
        };
        assert!(CameraModel::new(cal).is_err());
    }
}
