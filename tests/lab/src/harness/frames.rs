//! What the closed loop sees: the [`FrameSource`] a run renders its frames
//! through, and [`GtRenderer`], a small ground-truth renderer (flat colours,
//! texture and sensor noise) for tests that must not depend on `vtm_render`.

use nalgebra::Vector2;
use vtm_world::geometry::Pose2;
use vtm_world::{CameraModel, Surface, World};

/// Renders the camera frame seen from a true pose.
pub trait FrameSource {
    /// Writes a `width * height * 3` RGB8 frame for `pose` into `out`;
    /// frame `seq` is captured at `seq` harness periods (`super::DT`).
    fn render(&mut self, pose: &Pose2, seq: u64, out: &mut [u8]);
}

/// The real renderer as the harness's camera: whole frames, or only the
/// pixels vision reads (the same values), with the look's auto-exposure
/// run from frame to frame as `vtm-camera` runs it.
pub struct Rendered {
    renderer: vtm_render::Renderer,
    runs: Option<vtm_render::PixelRuns>,
    exposure: vtm_render::AutoExposure,
}

impl Rendered {
    /// Whole frames of `renderer`.
    pub fn whole(renderer: vtm_render::Renderer) -> Self {
        Rendered {
            renderer,
            runs: None,
            exposure: vtm_render::AutoExposure::new(),
        }
    }

    /// Only the pixels of `runs` (those vision reads) of `renderer`.
    pub fn partial(renderer: vtm_render::Renderer, runs: vtm_render::PixelRuns) -> Self {
        Rendered {
            runs: Some(runs),
            ..Rendered::whole(renderer)
        }
    }
}

impl FrameSource for Rendered {
    fn render(&mut self, pose: &Pose2, seq: u64, out: &mut [u8]) {
        let time_ns = (seq as f64 * super::DT * 1e9) as u64;
        let e = self.exposure.at(&self.renderer, pose, time_ns);
        let r = &self.renderer;
        let done = self.runs.as_ref().is_some_and(|runs| {
            r.render_pixels_exposed_into(pose, seq, e, runs, out)
                .is_ok()
        });
        if !done {
            r.render_exposed_into(pose, seq, e, out);
        }
    }
}

#[inline]
fn hash(a: u32, b: u32, c: u32) -> u32 {
    let mut h =
        a.wrapping_mul(0x9E37_79B1) ^ b.wrapping_mul(0x85EB_CA77) ^ c.wrapping_mul(0xC2B2_AE3D);
    h ^= h >> 15;
    h = h.wrapping_mul(0x2C1B_3C6D);
    h ^= h >> 12;
    h = h.wrapping_mul(0x297A_2D39);
    h ^ (h >> 15)
}

/// A ground-truth renderer: the world's surface classes rasterised at 4 cm,
/// drawn through the camera model with per-cell texture and per-frame noise.
pub struct GtRenderer {
    lo: Vector2<f64>,
    cell: f64,
    nx: usize,
    ny: usize,
    raster: Vec<u8>,
    /// Robot-frame ground point of every pixel (`None`: sky or beyond 40 m).
    rays: Vec<Option<Vector2<f32>>>,
    seed: u32,
}

impl GtRenderer {
    pub fn new(world: &World, camera: &CameraModel, seed: u32) -> Self {
        let (lo, hi) = world.bounds();
        let cell = 0.04;
        let nx = (((hi.x - lo.x) / cell).ceil() as usize).max(1);
        let ny = (((hi.y - lo.y) / cell).ceil() as usize).max(1);
        let mut raster = vec![0u8; nx * ny];
        for j in 0..ny {
            for i in 0..nx {
                let p = lo + Vector2::new((i as f64 + 0.5) * cell, (j as f64 + 0.5) * cell);
                raster[j * nx + i] = match world.surface_at(p) {
                    Surface::Grass => 0,
                    Surface::Path => 1,
                    Surface::BaseMarker => 2,
                };
            }
        }
        let (w, h) = (camera.width_px() as usize, camera.height_px() as usize);
        let mut rays = Vec::with_capacity(w * h);
        for v in 0..h {
            for u in 0..w {
                rays.push(
                    camera
                        .pixel_to_ground(u as f64, v as f64)
                        .filter(|g| g.x < 40.0)
                        .map(|g| Vector2::new(g.x as f32, g.y as f32)),
                );
            }
        }
        GtRenderer {
            lo,
            cell,
            nx,
            ny,
            raster,
            rays,
            seed,
        }
    }
}

impl FrameSource for GtRenderer {
    fn render(&mut self, pose: &Pose2, seq: u64, out: &mut [u8]) {
        let (s, c) = (pose.yaw_rad.sin() as f32, pose.yaw_rad.cos() as f32);
        let (e, n) = (pose.east_m as f32, pose.north_m as f32);
        let inv = 1.0 / self.cell as f32;
        let (lx, ly) = (self.lo.x as f32, self.lo.y as f32);
        for (k, (ray, px)) in self.rays.iter().zip(out.chunks_exact_mut(3)).enumerate() {
            let noise = (hash(k as u32, seq as u32, self.seed) & 15) as i32 - 8;
            let rgb: [i32; 3] = match ray {
                None => [150, 180, 220],
                Some(g) => {
                    let wx = e + c * g.x - s * g.y;
                    let wy = n + s * g.x + c * g.y;
                    let i = ((wx - lx) * inv).floor();
                    let j = ((wy - ly) * inv).floor();
                    let (cls, tex) =
                        if i >= 0.0 && j >= 0.0 && (i as usize) < self.nx && (j as usize) < self.ny
                        {
                            let (i, j) = (i as usize, j as usize);
                            (
                                self.raster[j * self.nx + i],
                                (hash(i as u32, j as u32, 77) % 31) as i32 - 15,
                            )
                        } else {
                            (0, 0)
                        };
                    match cls {
                        1 => [165 + tex, 145 + tex, 115 + tex],
                        2 => [210 + tex / 3, 40, 40],
                        _ => [75 + tex, 125 + tex, 55 + tex / 2],
                    }
                }
            };
            for ch in 0..3 {
                px[ch] = (rgb[ch] + noise).clamp(0, 255) as u8;
            }
        }
    }
}
