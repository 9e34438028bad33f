//! [`GroundGrid`]: a bird's-eye grid of the ground in front of the robot,
//! sampled from the frame through the camera calibration, each cell
//! classified grass, path or base.

use nalgebra::Vector2;
use vtm_geom::CameraModel;

use crate::color::{ColorLut, BASE, PATH};
use crate::traverse::ViewGeometry;

/// Ground grid cell size, m.
pub const CELL_M: f64 = 0.1;
/// Lateral half-extent of the grid, m.
pub const GRID_HALF_WIDTH_M: f64 = 4.5;

/// Cell classes.
pub const UNSEEN: u8 = 0;
pub const GRASS: u8 = 1;
pub const PATHC: u8 = 2;
pub const BASEC: u8 = 3;

const SAMPLES: usize = 5;

/// A bird's-eye grid over the visible ground (robot frame), with the pixel
/// samples of every cell precomputed once: fixed for a camera. A frame's
/// cell classes ([`GroundGrid::classify`]) are the caller's buffer.
#[derive(Debug, Clone)]
pub struct GroundGrid {
    pub nx: usize,
    pub ny: usize,
    pub x0_m: f64,
    pub y0_m: f64,
    /// Byte offsets of each cell's samples (`u32::MAX`: cell not in the image).
    samples: Vec<[u32; SAMPLES]>,
}

impl GroundGrid {
    pub fn new(camera: &CameraModel, geo: &ViewGeometry) -> Self {
        let x0 = (geo.near_m / CELL_M).floor() * CELL_M;
        let x1 = if geo.far_m.is_finite() {
            geo.far_m.min(12.0)
        } else {
            6.0
        };
        let x1 = x1.max(x0 + CELL_M);
        let nx = (((x1 - x0) / CELL_M).ceil() as usize).clamp(1, 200);
        let ny = ((2.0 * GRID_HALF_WIDTH_M / CELL_M).round() as usize).max(1);
        let y0 = -GRID_HALF_WIDTH_M;
        let w = camera.width_px() as usize;
        let mut samples = Vec::with_capacity(nx * ny);
        for ix in 0..nx {
            for iy in 0..ny {
                let cx = x0 + (ix as f64 + 0.5) * CELL_M;
                let cy = y0 + (iy as f64 + 0.5) * CELL_M;
                let q = CELL_M / 4.0;
                let pts = [(0.0, 0.0), (-q, -q), (-q, q), (q, -q), (q, q)];
                let mut s = [u32::MAX; SAMPLES];
                let mut ok = true;
                for (k, (dx, dy)) in pts.iter().enumerate() {
                    match camera.ground_to_pixel(Vector2::new(cx + dx, cy + dy)) {
                        Some((u, v)) if camera.in_image(u, v) => {
                            let (u, v) = (u.round().max(0.0) as usize, v.round().max(0.0) as usize);
                            let u = u.min(w - 1);
                            let v = v.min(camera.height_px() as usize - 1);
                            s[k] = ((v * w + u) * 3) as u32;
                        }
                        _ => ok = false,
                    }
                }
                if !ok {
                    s = [u32::MAX; SAMPLES];
                }
                samples.push(s);
            }
        }
        GroundGrid {
            nx,
            ny,
            x0_m: x0,
            y0_m: y0,
            samples,
        }
    }

    #[inline]
    pub fn index(&self, p: Vector2<f64>) -> Option<usize> {
        let ix = ((p.x - self.x0_m) / CELL_M).floor();
        let iy = ((p.y - self.y0_m) / CELL_M).floor();
        if ix < 0.0 || iy < 0.0 || ix >= self.nx as f64 || iy >= self.ny as f64 {
            return None;
        }
        Some(ix as usize * self.ny + iy as usize)
    }

    /// Centre of cell `i`, robot frame.
    #[inline]
    pub fn centre(&self, i: usize) -> Vector2<f64> {
        let ix = i / self.ny;
        let iy = i % self.ny;
        Vector2::new(
            self.x0_m + (ix as f64 + 0.5) * CELL_M,
            self.y0_m + (iy as f64 + 0.5) * CELL_M,
        )
    }

    /// The pixels [`GroundGrid::classify`] reads, as indices `v * width + u`
    /// (with repeats).
    pub fn sample_pixels(&self) -> impl Iterator<Item = usize> + '_ {
        self.samples
            .iter()
            .filter(|s| s[0] != u32::MAX)
            .flat_map(|s| s.iter().map(|&o| o as usize / 3))
    }

    /// The number of cells (`nx * ny`).
    pub fn len(&self) -> usize {
        self.samples.len()
    }

    /// Whether the grid has no cell.
    pub fn is_empty(&self) -> bool {
        self.samples.is_empty()
    }

    /// Classifies every cell of `frame` by majority of its samples, into
    /// `cells` (one class per cell, indexed as [`GroundGrid::index`]).
    pub fn classify(&self, frame: &[u8], lut: &ColorLut, cells: &mut Vec<u8>) {
        cells.resize(self.samples.len(), UNSEEN);
        for (c, s) in cells.iter_mut().zip(&self.samples) {
            if s[0] == u32::MAX {
                *c = UNSEEN;
                continue;
            }
            let mut path = 0;
            let mut base = 0;
            for &o in s {
                let o = o as usize;
                if let Some(p) = frame.get(o..o + 3) {
                    let k = lut.class(p[0], p[1], p[2]);
                    path += (k & (PATH | BASE) != 0) as u32;
                    base += (k & BASE != 0) as u32;
                }
            }
            *c = if base >= 3 {
                BASEC
            } else if path >= 3 {
                PATHC
            } else {
                GRASS
            };
        }
    }
}
