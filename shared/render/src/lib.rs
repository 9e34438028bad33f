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
//! function of `(world, camera, seed, pose, frame_seq)`.
//!
//! Speed: everything that does not depend on the pose is precomputed. Each
//! pixel's ground point in the robot frame is tabulated once; the world
//! surface (signed distance to the noisy path edge, illumination, colour
//! variation) is rasterised once into a grid of [`CELL_M`] cells. Per pixel a
//! frame costs one rigid transform, a bilinear lookup and three integer
//! hashes.

pub mod map;
pub mod noise;

use nalgebra::Vector2;
use std::mem::MaybeUninit;
use vtm_world::{CameraModel, Pose2, World};

use noise::{hash2, mix64, smoothstep, value_noise, SplitMix};

pub use map::world_map_rgb;

/// Edge of one cell of the precomputed world grid.
pub const CELL_M: f64 = 0.04;
/// The grid never exceeds this many cells; huge worlds get coarser cells.
pub const MAX_CELLS: usize = 24_000_000;
/// Signed distance units per metre stored in the grid (0.5 cm steps).
const SD_PER_M: f64 = 200.0;
/// Colour of the sky above the horizon.
pub const SKY_RGB: [u8; 3] = [168, 198, 232];

/// One precomputed grid cell.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(C)]
struct Cell {
    /// Signed distance to the (noisy) path edge in 0.5 cm units, positive
    /// on the path, clamped to +-127.
    sd: i8,
    /// Illumination, 128 = 1.0 (shadows and the low-frequency field).
    light: u8,
    /// Medium-scale colour variation, 128 = neutral.
    var: u8,
    /// Bit 0: the cell lies near the base marker (test the exact disc).
    flags: u8,
}

const FAR_GRASS: Cell = Cell {
    sd: -127,
    light: 128,
    var: 128,
    flags: 0,
};

/// The synthetic camera. Cheap to share (`&self` rendering); building it
/// rasterises the world (a fraction of a second for the shipped worlds).
#[derive(Debug, Clone)]
pub struct Renderer {
    width: usize,
    height: usize,
    seed: u64,
    /// Robot-frame ground point per pixel `[x forward, y left]`; NaN for sky.
    ground: Vec<[f32; 2]>,
    /// Per-pixel lens falloff, 128 = 1.0.
    vignette: Vec<u8>,
    /// Sky colour per row (only used above the horizon).
    sky_rows: Vec<[u8; 3]>,
    grid: Vec<Cell>,
    nx: usize,
    ny: usize,
    origin: Vector2<f64>,
    cell_m: f64,
    base_at: Vector2<f64>,
    base_r2: f64,
    base_rgb: [u8; 3],
    /// Seeds of the per-pixel grain hashes.
    grain_seed: u32,
}

impl Renderer {
    /// Precomputes the pixel table and rasterises `world` for `camera`.
    pub fn new(world: &World, camera: &CameraModel, seed: u64) -> Renderer {
        let width = camera.width_px() as usize;
        let height = camera.height_px() as usize;
        let mut ground = Vec::with_capacity(width * height);
        let mut vignette = Vec::with_capacity(width * height);
        let cal = camera.calibration();
        let diag2 = (cal.cx_px.powi(2) + cal.cy_px.powi(2)).max(1.0);
        for v in 0..height {
            for u in 0..width {
                match camera.pixel_to_ground(u as f64, v as f64) {
                    Some(g) => ground.push([g.x as f32, g.y as f32]),
                    None => ground.push([f32::NAN, f32::NAN]),
                }
                let r2 = ((u as f64 - cal.cx_px).powi(2) + (v as f64 - cal.cy_px).powi(2)) / diag2;
                vignette.push((128.0 * (1.0 - 0.22 * r2)).round() as u8);
            }
        }
        let sky_rows = (0..height)
            .map(|v| {
                let t = v as f64 / height.max(1) as f64;
                [
                    (SKY_RGB[0] as f64 + 40.0 * t).min(255.0) as u8,
                    (SKY_RGB[1] as f64 + 30.0 * t).min(255.0) as u8,
                    (SKY_RGB[2] as f64 + 15.0 * t).min(255.0) as u8,
                ]
            })
            .collect();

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
            ground,
            vignette,
            sky_rows,
            grid: vec![FAR_GRASS; nx * ny],
            nx,
            ny,
            origin: lo,
            cell_m,
            base_at: world.crossings[base.crossing].at,
            base_r2: base.radius_m * base.radius_m,
            base_rgb: base.color_rgb,
            grain_seed: (mix64(seed ^ 0x6772_6169_6e00) & 0xffff_ffff) as u32,
        };
        r.rasterise(world);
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

    fn cell_centre(&self, ix: usize, iy: usize) -> Vector2<f64> {
        self.origin + Vector2::new(ix as f64 + 0.5, iy as f64 + 0.5) * self.cell_m
    }

    fn rasterise(&mut self, world: &World) {
        let s32 = |k: u64| (mix64(self.seed ^ k) & 0xffff_ffff) as u32;
        let (edge_a, edge_b, edge_c) = (s32(1), s32(2), s32(3));
        let edge_noise = |p: Vector2<f64>| {
            0.07 * value_noise(p.x, p.y, 0.9, edge_a)
                + 0.035 * value_noise(p.x, p.y, 0.22, edge_b)
                + 0.015 * value_noise(p.x, p.y, 0.06, edge_c)
        };
        let reach = 127.0 / SD_PER_M + 0.15;
        let quant = |v: f64| (v * SD_PER_M).round().clamp(-127.0, 127.0) as i8;

        // Path bodies: signed distance to each segment's edge.
        let mut shapes: Vec<(Vector2<f64>, Vector2<f64>, f64)> = Vec::new();
        for p in &world.paths {
            for w in p.points.windows(2) {
                shapes.push((w[0], w[1], 0.5 * p.width_m));
            }
        }
        for (c, cr) in world.crossings.iter().enumerate() {
            shapes.push((cr.at, cr.at, world.crossing_radius_m(c)));
        }
        for (a, b, half) in shapes {
            let lo = a.inf(&b) - Vector2::repeat(half + reach);
            let hi = a.sup(&b) + Vector2::repeat(half + reach);
            let (x0, y0) = self.cell_of(lo);
            let (x1, y1) = self.cell_of(hi);
            for iy in y0..=y1 {
                for ix in x0..=x1 {
                    let p = self.cell_centre(ix, iy);
                    let (q, _) = vtm_world::geometry::closest_on_segment(p, a, b);
                    let v = half - (p - q).norm();
                    if v < -reach {
                        continue;
                    }
                    let sd = quant(v + edge_noise(p));
                    let cell = &mut self.grid[iy * self.nx + ix];
                    cell.sd = cell.sd.max(sd);
                }
            }
        }

        // Base marker neighbourhood.
        let br = self.base_r2.sqrt() + 2.0 * self.cell_m;
        let (x0, y0) = self.cell_of(self.base_at - Vector2::repeat(br));
        let (x1, y1) = self.cell_of(self.base_at + Vector2::repeat(br));
        for iy in y0..=y1 {
            for ix in x0..=x1 {
                if (self.cell_centre(ix, iy) - self.base_at).norm() <= br {
                    self.grid[iy * self.nx + ix].flags |= 1;
                }
            }
        }

        // Shadows: soft dark blobs, mostly near paths so that they are seen.
        let mut rng = SplitMix(mix64(self.seed ^ 0x5348_4144));
        let total_len: f64 = world.paths.iter().map(|p| p.length_m).sum();
        let n_shadows = ((total_len / 9.0).round() as usize).clamp(3, 400);
        let mut shadows = Vec::with_capacity(n_shadows);
        for _ in 0..n_shadows {
            let pi = (rng.next_u64() % world.paths.len() as u64) as usize;
            let path = &world.paths[pi];
            let (c, yaw) = world.point_along(pi, path.a, rng.range(0.0, path.length_m));
            let side = rng.range(-2.5, 2.5);
            let centre = c + Vector2::new(-yaw.sin(), yaw.cos()) * side;
            let radius = rng.range(0.7, 2.2);
            let depth = rng.range(0.3, 0.5);
            shadows.push((centre, radius, depth));
        }
        let (light_a, light_b, var_a, var_b) = (s32(4), s32(5), s32(6), s32(7));
        let (nx, ny) = (self.nx, self.ny);
        for iy in 0..ny {
            for ix in 0..nx {
                let p = self.cell_centre(ix, iy);
                let mut light = 1.0
                    + 0.14 * value_noise(p.x, p.y, 9.0, light_a)
                    + 0.06 * value_noise(p.x, p.y, 2.5, light_b);
                for &(c, r, depth) in &shadows {
                    let d2 = (p - c).norm_squared();
                    if d2 < r * r {
                        // Soft edge over the outer 45% of the radius, slightly
                        // ragged like foliage.
                        let d = d2.sqrt() + 0.12 * r * value_noise(p.x, p.y, 0.3, light_b ^ 9);
                        light *= 1.0 - depth * (1.0 - smoothstep(0.55 * r, r, d));
                    }
                }
                let var = 0.65 * value_noise(p.x, p.y, 0.35, var_a)
                    + 0.35 * value_noise(p.x, p.y, 1.6, var_b);
                let cell = &mut self.grid[iy * nx + ix];
                cell.light = (light * 128.0).round().clamp(0.0, 255.0) as u8;
                cell.var = (128.0 + 100.0 * var).round().clamp(0.0, 255.0) as u8;
            }
        }
    }

    /// Grid cell containing `p`, clamped to the grid.
    fn cell_of(&self, p: Vector2<f64>) -> (usize, usize) {
        let f = (p - self.origin) / self.cell_m;
        let cx = f.x.floor().clamp(0.0, (self.nx - 1) as f64) as usize;
        let cy = f.y.floor().clamp(0.0, (self.ny - 1) as f64) as usize;
        (cx, cy)
    }

    /// Renders the frame seen from `pose` into `out`, a `width * height * 3`
    /// RGB8 buffer (row-major, top row first). Every byte of the frame is
    /// written. A shorter buffer receives the whole pixels that fit; bytes
    /// beyond the frame are left alone.
    pub fn render_into(&self, pose: &Pose2, frame_seq: u64, out: &mut [u8]) {
        self.render_generic(pose, frame_seq, out, |b| b);
    }

    /// [`Renderer::render_into`] for an uninitialised buffer such as a loaned
    /// iceoryx2 sample; afterwards the first `frame_len()` bytes are
    /// initialised.
    pub fn render_into_uninit(&self, pose: &Pose2, frame_seq: u64, out: &mut [MaybeUninit<u8>]) {
        self.render_generic(pose, frame_seq, out, MaybeUninit::new);
    }

    #[inline(always)]
    fn render_generic<T: Copy>(
        &self,
        pose: &Pose2,
        frame_seq: u64,
        out: &mut [T],
        wrap: impl Fn(u8) -> T,
    ) {
        let n = self.width * self.height;
        let frame_key = mix64(self.seed ^ mix64(frame_seq ^ 0x0046_5241_4d45));
        // Exposure jitter of +-3% per frame.
        let gain = 124 + (frame_key >> 56) as i32 % 9; // 124..=132, 128 = 1.0
        let inv = 1.0 / self.cell_m;
        let (s, c) = pose.yaw_rad.sin_cos();
        let (s, c) = ((s * inv) as f32, (c * inv) as f32);
        let gx0 = ((pose.east_m - self.origin.x) * inv) as f32;
        let gy0 = ((pose.north_m - self.origin.y) * inv) as f32;
        // Grain lattices in cell units: gravel 6 mm and 2 cm, grass 5 mm and 1.6 cm.
        let k_fine = (self.cell_m / 0.006) as f32;
        let k_mid = (self.cell_m / 0.02) as f32;
        let k_blade = (self.cell_m / 0.005) as f32;
        let k_tuft = (self.cell_m / 0.016) as f32;
        let base_gx = ((self.base_at.x - self.origin.x) * inv) as f32;
        let base_gy = ((self.base_at.y - self.origin.y) * inv) as f32;
        let base_r2 = (self.base_r2 * inv * inv) as f32;
        let (nx, ny) = (self.nx as i32, self.ny as i32);
        let gs = self.grain_seed;
        let noise_seed = frame_key as u32;

        for (i, px) in out.chunks_exact_mut(3).take(n).enumerate() {
            let [rx, ry] = self.ground[i];
            if rx.is_nan() {
                let sky = self.sky_rows[i / self.width];
                px[0] = wrap(sky[0]);
                px[1] = wrap(sky[1]);
                px[2] = wrap(sky[2]);
                continue;
            }
            // Position in grid units.
            let fx = gx0 + c * rx - s * ry;
            let fy = gy0 + s * rx + c * ry;
            let ixf = fx.floor();
            let iyf = fy.floor();
            let (ix, iy) = (ixf as i32, iyf as i32);
            let (sd, cell) = if ix >= 0 && iy >= 0 && ix + 1 < nx && iy + 1 < ny {
                let k = (iy * nx + ix) as usize;
                let c00 = self.grid[k];
                let c10 = self.grid[k + 1];
                let c01 = self.grid[k + self.nx];
                let c11 = self.grid[k + self.nx + 1];
                let tx = fx - ixf;
                let ty = fy - iyf;
                let top = c00.sd as f32 + (c10.sd as f32 - c00.sd as f32) * tx;
                let bot = c01.sd as f32 + (c11.sd as f32 - c01.sd as f32) * tx;
                (top + (bot - top) * ty, c00)
            } else {
                (FAR_GRASS.sd as f32, FAR_GRASS)
            };
            let dv = cell.var as i32 - 128;

            // Grass albedo.
            let hb = hash2((fx * k_blade) as i32, (fy * k_blade) as i32, gs);
            let ht = hash2((fx * k_tuft) as i32, (fy * k_tuft) as i32, gs ^ 0x55);
            let blade = (hb & 63) as i32 - 32 + ((ht & 31) as i32 - 16);
            let dry = (dv - 30).max(0);
            let gr = 70 + dv / 5 + dry / 2 + blade * 3 / 5;
            let gg = 120 + dv / 3 + blade;
            let gb = 46 + dv / 8 + blade * 2 / 5;

            // Gravel albedo (only where it shows).
            // Path weight in 1/256: the edge blends over 2 cm (4 sd units).
            let t = ((sd * 32.0) as i32 + 128).clamp(0, 256);
            let (mut r, mut g, mut b) = if t == 0 {
                (gr, gg, gb)
            } else {
                let hf = hash2((fx * k_fine) as i32, (fy * k_fine) as i32, gs ^ 0xAA);
                let hm = hash2((fx * k_mid) as i32, (fy * k_mid) as i32, gs ^ 0x33);
                let mut grain = (hf & 63) as i32 - 32 + ((hm & 15) as i32 - 8);
                if (hf >> 8) & 15 == 0 {
                    grain += 40; // a pale pebble
                }
                let grey = ((hf >> 12) & 15) as i32 - 8; // grey-brown mix per grain
                let pr = 168 + dv / 4 + grain - grey;
                let pg = 152 + dv / 4 + grain * 15 / 16;
                let pb = 124 + dv / 5 + grain * 7 / 8 + grey * 2;
                (
                    gr + ((pr - gr) * t >> 8),
                    gg + ((pg - gg) * t >> 8),
                    gb + ((pb - gb) * t >> 8),
                )
            };
            if cell.flags & 1 != 0 {
                let dx = fx - base_gx;
                let dy = fy - base_gy;
                if dx * dx + dy * dy <= base_r2 {
                    let hf = hash2((fx * k_mid) as i32, (fy * k_mid) as i32, gs ^ 0x77);
                    let spot = (hf & 15) as i32 - 8 + dv / 8;
                    r = self.base_rgb[0] as i32 + spot;
                    g = self.base_rgb[1] as i32 + spot;
                    b = self.base_rgb[2] as i32 + spot;
                }
            }

            // Illumination, vignetting, exposure, sensor noise.
            let l = (cell.light as i32 * self.vignette[i] as i32 * gain) >> 14;
            let hn = hash2(i as i32, 0, noise_seed);
            let n0 = ((hn & 255) as i32 + ((hn >> 8) & 255) as i32 - 255) >> 4;
            let n1 = (((hn >> 16) & 255) as i32 + ((hn >> 24) & 255) as i32 - 255) >> 4;
            let n2 = (n0 + n1) >> 1;
            r = ((r * l) >> 7) + n0;
            g = ((g * l) >> 7) + n1;
            b = ((b * l) >> 7) + n2;
            px[0] = wrap(r.clamp(0, 255) as u8);
            px[1] = wrap(g.clamp(0, 255) as u8);
            px[2] = wrap(b.clamp(0, 255) as u8);
        }
    }
}

#[cfg(test)]
mod tests;
