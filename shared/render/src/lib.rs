//! `vtm-render`: the synthetic camera of the simulated garden.
//!
//! The main type is [`Renderer`]: built once from a [`World`], a
//! [`CameraModel`] and a seed, it renders 640x480 RGB8 frames for a robot
//! pose straight into a caller's buffer ([`Renderer::render_into`], or
//! [`Renderer::render_into_uninit`] for a loaned shared-memory sample) — there
//! is no intermediate frame. [`world_map_rgb`] draws a top-down picture of a
//! world.
//!
//! Realism follows the paper's synthetic images: procedurally textured grass
//! (green, varied, with dry patches) and gravel (sand / grey-brown grains),
//! irregular path edges (noise on the boundary), uneven illumination (a
//! low-frequency brightness field over the world plus lens vignetting), soft
//! tree shadows, the base marker blob in the base colour, and per-frame sensor
//! noise and exposure jitter seeded by `(seed, frame_seq)`. Output is a pure
//! function of `(world, camera, seed, pose, frame_seq)`. A world's
//! `[appearance]` (`vtm_world::world::appearance`) sets the sun (global light,
//! contrast, hard shadows of its trees and hedges), the ground colours, grain
//! scale, edge raggedness and patches, and the camera's gain, gain noise,
//! vignetting, white balance drift and tilt (a per-frame pitch drawn as a
//! shift of whole rows of precomputed rays); all of it is rasterised with the world
//! or fixed per frame, and without one the frames are the built-in look's.
//! Its auto-exposure lags behind the scene: the lag's state is an
//! [`Exposure`] the caller carries ([`Renderer::exposure_after`],
//! [`Renderer::render_exposed_into`]); [`Renderer::render_into`] exposes
//! each frame as if the camera had settled on it.
//!
//! Speed: everything that does not depend on the pose is precomputed. The
//! ground seen by each image row is tabulated once (for a pinhole camera
//! without roll a row sees a straight, evenly sampled line across the robot's
//! path: constant forward distance, lateral offset linear in the column); the world
//! surface (signed distance to the noisy path edge, illumination, colour
//! variation) is rasterised once into tiled grids of [`CELL_M`] cells (and
//! 8x coarser cells for ground beyond [`COARSE_FROM_M`]). Per pixel a frame
//! costs a fixed-point step along the row, one 8-byte cell load (a bilinear
//! edge blend only in edge cells), two texture hashes and a noise-table read
//! (its speed, measured by `cargo bench -p vtm-render --bench render`:
//! `docs/speed.md`, "Renderer").

mod exposure;
mod frame;
mod grid;
mod look;
pub mod map;
pub mod noise;
mod texture;

use nalgebra::Vector2;
use std::mem::MaybeUninit;

use grid::{Cell, Level, FAR_GRASS};
use look::Look;
use vtm_world::{CameraModel, Pose2, World};

use noise::mix64;

pub use exposure::{AutoExposure, Exposure, AUTO_EXPOSURE_REF};
pub use map::world_map_rgb;

/// Edge of one cell of the precomputed world grid.
pub const CELL_M: f64 = 0.04;
/// The grid never exceeds this many cells; huge worlds get coarser cells.
pub const MAX_CELLS: usize = 8_000_000;
/// Entries of the sensor noise table (a power of two, more than a frame's
/// pixels, read sequentially from a per-frame random offset).
const NOISE_LEN: usize = 1 << 19;
/// Ground further ahead than this is drawn as if at this distance.
pub const MAX_VIEW_M: f64 = 2000.0;
/// Colour distant ground fades to (aerial perspective).
pub const HAZE_RGB: [i32; 3] = [150, 172, 170];
/// Ground nearer than this is not hazed at all.
pub const HAZE_START_M: f64 = 12.0;

/// Haze weight (0..=256) of ground `distance_m` ahead: none up to
/// [`HAZE_START_M`], rising to 70% near the horizon.
fn haze_weight(distance_m: f64) -> i32 {
    let d = (distance_m - HAZE_START_M).max(0.0);
    (180.0 * (1.0 - (-d / 40.0).exp())).round() as i32
}

/// Colour of the sky above the horizon.
pub const SKY_RGB: [u8; 3] = [168, 198, 232];

/// The ground seen by one image row, robot frame: pixel `u` sees
/// `[x_m, y0_m + dy_m * u]`.
#[derive(Debug, Clone, Copy, PartialEq)]
struct RowRay {
    /// Grid level: 0 full resolution, 1 coarse.
    level: usize,
    /// Aerial-perspective haze toward [`HAZE_RGB`], 0..=256 (256 = all haze).
    haze: i32,
    x_m: f64,
    y0_m: f64,
    dy_m: f64,
}

/// Rows seeing ground further than this use the coarse level (fewer cache
/// misses, less aliasing; such ground is hazy and far beyond the vision's range).
pub const COARSE_FROM_M: f64 = 10.0;

/// Base colours for one value of the medium-scale variation.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Albedo {
    grass: [i32; 3],
    gravel: [i32; 3],
    spot: i32,
}

/// Base colours by variation; `look` shifts the grass and gravel means.
fn albedo_table(look: &Look) -> Vec<Albedo> {
    let (ga, gr) = (look.grass_offset, look.gravel_offset);
    (0..256)
        .map(|var| {
            let dv = var - 128;
            let dry = (dv - 30).max(0);
            Albedo {
                // Green, varied; the brightest patches turn dry and yellowish.
                grass: [
                    70 + ga[0] + dv / 5 + dry / 2,
                    120 + ga[1] + dv / 3,
                    46 + ga[2] + dv / 8,
                ],
                // Sand / grey-brown gravel.
                gravel: [
                    168 + gr[0] + dv / 4,
                    152 + gr[1] + dv / 4,
                    124 + gr[2] + dv / 5,
                ],
                spot: dv / 8,
            }
        })
        .collect()
}

/// The ground line of rows `-margin..height + margin` of `camera`'s image.
fn row_rays(camera: &CameraModel, margin: usize) -> Vec<Option<RowRay>> {
    let width = camera.width_px() as usize;
    let height = camera.height_px() as usize;
    let last = (width.max(2) - 1) as f64;
    (0..height + 2 * margin)
        .map(|k| {
            let v = k as f64 - margin as f64;
            let a = camera.pixel_to_ground(0.0, v)?;
            let b = camera.pixel_to_ground(last, v)?;
            // Rows just below the horizon see ground kilometres away:
            // pull them in along their rays to MAX_VIEW_M (all hazy grass
            // there) so that grid coordinates stay small.
            let k = (MAX_VIEW_M / a.x).min(1.0);
            Some(RowRay {
                level: usize::from(a.x > COARSE_FROM_M),
                haze: haze_weight(a.x),
                x_m: a.x * k,
                y0_m: a.y * k,
                dy_m: (b.y - a.y) / last * k,
            })
        })
        .collect()
}

/// Sky colour of rows `-margin..height + margin`.
fn sky_rows(height: usize, margin: usize) -> Vec<[u8; 3]> {
    (0..height + 2 * margin)
        .map(|k| {
            let t = (k as f64 - margin as f64) / height.max(1) as f64;
            [
                (SKY_RGB[0] as f64 + 40.0 * t).clamp(0.0, 255.0) as u8,
                (SKY_RGB[1] as f64 + 30.0 * t).clamp(0.0, 255.0) as u8,
                (SKY_RGB[2] as f64 + 15.0 * t).clamp(0.0, 255.0) as u8,
            ]
        })
        .collect()
}

/// A buffer that is not the size of the frame the renderer draws: the camera
/// calibration and the frame transport disagree.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FrameSizeError {
    pub width_px: usize,
    pub height_px: usize,
    pub buffer_bytes: usize,
}

impl std::fmt::Display for FrameSizeError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "the renderer draws {}x{} RGB8 frames ({} bytes) but the buffer holds {} bytes",
            self.width_px,
            self.height_px,
            self.width_px * self.height_px * 3,
            self.buffer_bytes
        )
    }
}

impl std::error::Error for FrameSizeError {}

/// The synthetic camera. Cheap to share (`&self` rendering); building it
/// rasterises the world (at most [`MAX_CELLS`] cells for any world; its
/// time and memory: `docs/speed.md`, "Renderer").
#[derive(Clone)]
pub struct Renderer {
    width: usize,
    height: usize,
    seed: u64,
    /// Robot-frame ground line of each row (`None` above the horizon),
    /// from `row_margin` rows above the image to as many below it.
    rows: Vec<Option<RowRay>>,
    /// Rows of [`RowRay`]s beyond each side of the image: the largest shift
    /// of the look's camera tilt.
    row_margin: usize,
    /// Vertical focal length in pixels (rows per radian of pitch, near the centre).
    fy_px: f64,
    /// Per-pixel lens falloff, 128 = 1.0.
    vignette: Vec<u8>,
    /// Sky colour per row of `rows` (only used above the horizon).
    sky_rows: Vec<[u8; 3]>,
    /// Rasterised world during construction (row-major); emptied by `pack`.
    grid: Vec<Cell>,
    /// The render grid at full resolution and coarse (`COARSE` x cells);
    /// always two levels.
    levels: Vec<Level>,
    nx: usize,
    ny: usize,
    origin: Vector2<f64>,
    cell_m: f64,
    base_at: Vector2<f64>,
    base_r2: f64,
    base_rgb: [u8; 3],
    /// Seeds of the per-pixel grain hashes.
    grain_seed: u32,
    /// Triangular sensor noise `[r, g, b, _]`, read from a frame-dependent
    /// offset.
    noise: Vec<[i8; 4]>,
    /// Base colours by `var`.
    albedo: Vec<Albedo>,
    /// The world's appearance as renderer constants.
    look: Look,
}

impl Renderer {
    /// Precomputes the pixel table and rasterises `world` for `camera`.
    pub fn new(world: &World, camera: &CameraModel, seed: u64) -> Renderer {
        let look = Look::of(world.appearance.as_ref());
        let width = camera.width_px() as usize;
        let height = camera.height_px() as usize;
        let mut vignette = Vec::with_capacity(width * height);
        let cal = camera.calibration();
        let diag2 = (cal.cx_px.powi(2) + cal.cy_px.powi(2)).max(1.0);
        // Rows beyond the image for a tilting camera (bumps): frame rows
        // read the rays `row_margin` rows up to down.
        let row_margin = (cal.fy_px * look.tilt_deg.to_radians().tan()).ceil() as usize;
        let rows = row_rays(camera, row_margin);
        for v in 0..height {
            for u in 0..width {
                let r2 = ((u as f64 - cal.cx_px).powi(2) + (v as f64 - cal.cy_px).powi(2)) / diag2;
                vignette.push((128.0 * (1.0 - look.vignetting * r2)).round() as u8);
            }
        }
        let sky_rows = sky_rows(height, row_margin);

        let (lo, hi) = world.bounds();
        let span = hi - lo;
        let mut cell_m = CELL_M;
        while (span.x / cell_m).ceil() * (span.y / cell_m).ceil() > MAX_CELLS as f64 {
            cell_m *= 1.25;
        }
        let nx = (span.x / cell_m).ceil() as usize + 2;
        let ny = (span.y / cell_m).ceil() as usize + 2;
        let base = world.base;
        let mut r = Renderer {
            width,
            height,
            seed,
            rows,
            row_margin,
            fy_px: cal.fy_px,
            vignette,
            sky_rows,
            grid: vec![FAR_GRASS; nx * ny],
            levels: Vec::new(),
            nx,
            ny,
            origin: lo,
            cell_m,
            base_at: world.crossings[base.crossing].at,
            base_r2: base.radius_m * base.radius_m,
            base_rgb: base.color_rgb,
            grain_seed: (mix64(seed ^ 0x6772_6169_6e00) & 0xffff_ffff) as u32,
            albedo: albedo_table(&look),
            look,
            noise: (0..NOISE_LEN as u64)
                .map(|k| {
                    let h = mix64(seed ^ 0x4e4f_4953_4500 ^ (k << 8));
                    let tri = |b: u64| {
                        let (x, y) = ((b & 255) as i32, ((b >> 8) & 255) as i32);
                        ((x + y - 255) >> 4) as i8
                    };
                    let (r, g) = (tri(h), tri(h >> 16));
                    let b = ((r as i32 + g as i32 + tri(h >> 32) as i32) / 2) as i8;
                    [r, g, b, 0]
                })
                .collect(),
        };
        r.rasterise(world);
        r.pack();
        r
    }

    /// Frame width in pixels.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Frame height in pixels.
    pub fn height(&self) -> usize {
        self.height
    }

    /// Bytes of one RGB8 frame: `width * height * 3`.
    pub fn frame_len(&self) -> usize {
        self.width * self.height * 3
    }

    /// The seed the world texture and the sensor noise derive from.
    pub fn seed(&self) -> u64 {
        self.seed
    }

    /// Renders the frame seen from `pose` into `out`, a `width * height * 3`
    /// RGB8 buffer (row-major, top row first). Every byte of the frame is
    /// written. A shorter buffer receives the whole pixels that fit; bytes
    /// beyond the frame are left alone.
    /// With auto-exposure on, the frame is exposed as if the camera had
    /// settled on this scene ([`Renderer::render_exposed_into`] takes the
    /// lagging state instead).
    pub fn render_into(&self, pose: &Pose2, frame_seq: u64, out: &mut [u8]) {
        self.render_generic(pose, frame_seq, None, out, |b| b);
    }

    /// [`Renderer::render_into`] under the auto-exposure state `exposure`
    /// (from [`Renderer::exposure_after`]; ignored when the world's
    /// appearance has no auto-exposure).
    pub fn render_exposed_into(
        &self,
        pose: &Pose2,
        frame_seq: u64,
        exposure: Exposure,
        out: &mut [u8],
    ) {
        self.render_generic(pose, frame_seq, Some(exposure), out, |b| b);
    }

    /// [`Renderer::render_into_uninit`] under the auto-exposure state
    /// `exposure` (as [`Renderer::render_exposed_into`]).
    pub fn render_exposed_into_uninit(
        &self,
        pose: &Pose2,
        frame_seq: u64,
        exposure: Exposure,
        out: &mut [MaybeUninit<u8>],
    ) -> Result<(), FrameSizeError> {
        self.uninit_into(pose, frame_seq, Some(exposure), out)
    }

    /// [`Renderer::render_into`] for an uninitialised buffer such as a loaned
    /// iceoryx2 sample. `out` must be exactly [`Renderer::frame_len`] bytes:
    /// then every byte is written and `Ok` returned; any other length is an
    /// error and nothing is written. (`vtm-camera` relies on this to send the
    /// loan without zeroing it first.)
    pub fn render_into_uninit(
        &self,
        pose: &Pose2,
        frame_seq: u64,
        out: &mut [MaybeUninit<u8>],
    ) -> Result<(), FrameSizeError> {
        self.uninit_into(pose, frame_seq, None, out)
    }

    /// Both uninit variants: the length checked, then every byte written.
    fn uninit_into(
        &self,
        pose: &Pose2,
        frame_seq: u64,
        exposure: Option<Exposure>,
        out: &mut [MaybeUninit<u8>],
    ) -> Result<(), FrameSizeError> {
        if out.len() != self.frame_len() {
            return Err(FrameSizeError {
                width_px: self.width,
                height_px: self.height,
                buffer_bytes: out.len(),
            });
        }
        self.render_generic(pose, frame_seq, exposure, out, MaybeUninit::new);
        Ok(())
    }
}

/// A set of pixels of a frame as runs within rows, for
/// [`Renderer::render_pixels_into`]; built by [`Renderer::pixel_runs`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PixelRuns {
    width: usize,
    height: usize,
    /// `(v, u0, u1)`: pixels `u0..u1` of row `v`, sorted, not overlapping.
    runs: Vec<(u32, u32, u32)>,
}

impl PixelRuns {
    /// Pixels in the set.
    pub fn pixels(&self) -> usize {
        self.runs.iter().map(|&(_, a, b)| (b - a) as usize).sum()
    }

    /// Runs `(v, u0, u1)` in the set.
    pub fn runs(&self) -> &[(u32, u32, u32)] {
        &self.runs
    }
}

impl Renderer {
    /// The pixels `v * width + u` of `pixels` (any order, repeats allowed,
    /// indices beyond the frame ignored) as runs within rows.
    pub fn pixel_runs(&self, pixels: &[u32]) -> PixelRuns {
        let n = (self.width * self.height) as u32;
        let mut px: Vec<u32> = pixels.iter().copied().filter(|&i| i < n).collect();
        px.sort_unstable();
        px.dedup();
        let w = self.width as u32;
        let mut runs: Vec<(u32, u32, u32)> = Vec::new();
        for i in px {
            let (v, u) = (i / w, i % w);
            match runs.last_mut() {
                Some((rv, _, u1)) if *rv == v && *u1 == u => *u1 += 1,
                _ => runs.push((v, u, u + 1)),
            }
        }
        PixelRuns {
            width: self.width,
            height: self.height,
            runs,
        }
    }

    /// Renders only the pixels of `runs` into `out`, a whole-frame buffer
    /// ([`Renderer::frame_len`] bytes): each gets exactly the value
    /// [`Renderer::render_into`] gives it; every other byte is left alone.
    /// For a consumer known to read only those pixels (vision in the
    /// stepped pipeline: `vtm_vision::Genav::pixels_read`). A buffer of
    /// another size, or runs made for another frame size, are an error and
    /// nothing is written.
    pub fn render_pixels_into(
        &self,
        pose: &Pose2,
        frame_seq: u64,
        runs: &PixelRuns,
        out: &mut [u8],
    ) -> Result<(), FrameSizeError> {
        self.pixels_into(pose, frame_seq, None, runs, out)
    }

    /// [`Renderer::render_pixels_into`] under the auto-exposure state
    /// `exposure`: each pixel exactly as [`Renderer::render_exposed_into`]
    /// gives it.
    pub fn render_pixels_exposed_into(
        &self,
        pose: &Pose2,
        frame_seq: u64,
        exposure: Exposure,
        runs: &PixelRuns,
        out: &mut [u8],
    ) -> Result<(), FrameSizeError> {
        self.pixels_into(pose, frame_seq, Some(exposure), runs, out)
    }

    fn pixels_into(
        &self,
        pose: &Pose2,
        frame_seq: u64,
        exposure: Option<Exposure>,
        runs: &PixelRuns,
        out: &mut [u8],
    ) -> Result<(), FrameSizeError> {
        if out.len() != self.frame_len() || (runs.width, runs.height) != (self.width, self.height) {
            return Err(FrameSizeError {
                width_px: self.width,
                height_px: self.height,
                buffer_bytes: out.len(),
            });
        }
        let fc = self.frame_consts(pose, frame_seq, exposure);
        for &(v, u0, u1) in &runs.runs {
            let (v, u0, u1) = (v as usize, u0 as usize, u1 as usize);
            let at = (v * self.width + u0) * 3;
            self.render_span(&fc, v, u0, &mut out[at..at + (u1 - u0) * 3], |b| b);
        }
        Ok(())
    }
}

impl std::fmt::Debug for Renderer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Renderer")
            .field("width", &self.width)
            .field("height", &self.height)
            .field("seed", &self.seed)
            .field("cell_m", &self.cell_m)
            .field("cells", &(self.nx, self.ny))
            .field("origin", &(self.origin.x, self.origin.y))
            .finish_non_exhaustive()
    }
}

#[cfg(test)]
mod tests;

#[cfg(test)]
mod look_tests;
