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
//! Speed: everything that does not depend on the pose is precomputed. The
//! ground seen by each image row is tabulated once (for a pinhole camera
//! without roll a row sees a straight, evenly sampled line across the robot's
//! path: constant forward distance, lateral offset linear in the column); the world
//! surface (signed distance to the noisy path edge, illumination, colour
//! variation) is rasterised once into tiled grids of [`CELL_M`] cells (and
//! 8x coarser cells for ground beyond [`COARSE_FROM_M`]). Per pixel a frame
//! costs a fixed-point step along the row, one 8-byte cell load (a bilinear
//! edge blend only in edge cells), two texture hashes and a noise-table read:
//! about 2.7-4 ms per 640x480 frame on one core of the build machine
//! (`cargo bench -p vtm-render --bench render`).

pub mod map;
pub mod noise;

use nalgebra::Vector2;
use std::mem::MaybeUninit;
use vtm_world::{CameraModel, Pose2, World};

use noise::{hash2_fast, mix64, smoothstep, value_noise, SplitMix};

pub use map::world_map_rgb;

/// Edge of one cell of the precomputed world grid.
pub const CELL_M: f64 = 0.04;
/// The grid never exceeds this many cells; huge worlds get coarser cells.
pub const MAX_CELLS: usize = 8_000_000;
/// Signed distance units per metre stored in the grid (0.5 cm steps).
const SD_PER_M: f64 = 200.0;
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

const FAR_GRASS: Cell = Cell {
    sd: -127,
    light: 128,
    var: 128,
    flags: 0,
};

/// Side of the square tiles the render grid is stored in (locality in both
/// directions, whatever the robot's heading).
const TILE: usize = 16;

/// A cell as rendering reads it: the signed distances at its four corners
/// (for bilinear interpolation from a single load) and its own fields.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(C, align(8))]
struct Packed {
    /// `sd` of cells (x, y), (x+1, y), (x, y+1), (x+1, y+1).
    sd: [i8; 4],
    light: u8,
    var: u8,
    flags: u8,
    _pad: u8,
}

/// `Packed::flags`: near the base marker (test the exact disc).
const NEAR_BASE: u8 = 1;
/// `Packed::flags`: all four corners are grass beyond the blend band.
const PURE_GRASS: u8 = 2;
/// `Packed::flags`: all four corners are path beyond the blend band.
const PURE_PATH: u8 = 4;

const FAR_PACKED: Packed = Packed {
    sd: [-127; 4],
    light: 128,
    var: 128,
    flags: PURE_GRASS,
    _pad: 0,
};

/// One resolution of the tiled render grid.
#[derive(Debug, Clone)]
struct Level {
    tiles: Vec<Packed>,
    tiles_x: usize,
    nx: usize,
    ny: usize,
    cell_m: f64,
}

/// Cells of the coarse level per fine cell side: 32 cm cells for distant ground.
const COARSE: usize = 8;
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

fn albedo_table() -> Vec<Albedo> {
    (0..256)
        .map(|var| {
            let dv = var - 128;
            let dry = (dv - 30).max(0);
            Albedo {
                // Green, varied; the brightest patches turn dry and yellowish.
                grass: [70 + dv / 5 + dry / 2, 120 + dv / 3, 46 + dv / 8],
                // Sand / grey-brown gravel.
                gravel: [168 + dv / 4, 152 + dv / 4, 124 + dv / 5],
                spot: dv / 8,
            }
        })
        .collect()
}

/// The synthetic camera. Cheap to share (`&self` rendering); building it
/// rasterises the world (a fraction of a second and 10-40 MB for the
/// shipped worlds; at most [`MAX_CELLS`] cells, about 70 MB, for any world).
#[derive(Clone)]
pub struct Renderer {
    width: usize,
    height: usize,
    seed: u64,
    /// Robot-frame ground line of each row (`None` above the horizon).
    rows: Vec<Option<RowRay>>,
    /// Per-pixel lens falloff, 128 = 1.0.
    vignette: Vec<u8>,
    /// Sky colour per row (only used above the horizon).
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
}

impl Renderer {
    /// Precomputes the pixel table and rasterises `world` for `camera`.
    pub fn new(world: &World, camera: &CameraModel, seed: u64) -> Renderer {
        let width = camera.width_px() as usize;
        let height = camera.height_px() as usize;
        let mut vignette = Vec::with_capacity(width * height);
        let cal = camera.calibration();
        let diag2 = (cal.cx_px.powi(2) + cal.cy_px.powi(2)).max(1.0);
        let last = (width.max(2) - 1) as f64;
        let rows = (0..height)
            .map(|v| {
                let a = camera.pixel_to_ground(0.0, v as f64)?;
                let b = camera.pixel_to_ground(last, v as f64)?;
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
            .collect();
        for v in 0..height {
            for u in 0..width {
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
            rows,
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
            albedo: albedo_table(),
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

    /// Converts the row-major raster into the tiled render levels.
    fn pack(&mut self) {
        self.levels = vec![self.pack_level(1), self.pack_level(COARSE)];
        self.grid = Vec::new();
    }

    /// A level sampling every `step`-th raster cell.
    fn pack_level(&self, step: usize) -> Level {
        let (fnx, fny) = (self.nx, self.ny);
        let nx = fnx.div_ceil(step);
        let ny = fny.div_ceil(step);
        let tiles_x = nx.div_ceil(TILE);
        let tiles_y = ny.div_ceil(TILE);
        let mut tiles = vec![FAR_PACKED; tiles_x * tiles_y * TILE * TILE];
        let at = |x: usize, y: usize| {
            let (x, y) = (x * step, y * step);
            if x < fnx && y < fny {
                self.grid[y * fnx + x]
            } else {
                FAR_GRASS
            }
        };
        for y in 0..ny {
            for x in 0..nx {
                let c = at(x, y);
                let sd = [c.sd, at(x + 1, y).sd, at(x, y + 1).sd, at(x + 1, y + 1).sd];
                // Near the base if any raster cell of the block is.
                let mut f = 0;
                for by in y * step..((y + 1) * step).min(fny) {
                    for bx in x * step..((x + 1) * step).min(fnx) {
                        f |= self.grid[by * fnx + bx].flags & NEAR_BASE;
                    }
                }
                if sd.iter().all(|&v| v <= -4) {
                    f |= PURE_GRASS;
                } else if sd.iter().all(|&v| v >= 4) {
                    f |= PURE_PATH;
                }
                tiles[tile_index(tiles_x, x, y)] = Packed {
                    sd,
                    light: c.light,
                    var: c.var,
                    flags: f,
                    _pad: 0,
                };
            }
        }
        Level {
            tiles,
            tiles_x,
            nx,
            ny,
            cell_m: self.cell_m * step as f64,
        }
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
                    self.grid[iy * self.nx + ix].flags |= NEAR_BASE;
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
                let light = 1.0
                    + 0.14 * value_noise(p.x, p.y, 9.0, light_a)
                    + 0.06 * value_noise(p.x, p.y, 2.5, light_b);
                let var = 0.65 * value_noise(p.x, p.y, 0.35, var_a)
                    + 0.35 * value_noise(p.x, p.y, 1.6, var_b);
                let cell = &mut self.grid[iy * nx + ix];
                cell.light = (light * 128.0).round().clamp(0.0, 255.0) as u8;
                cell.var = (128.0 + 100.0 * var).round().clamp(0.0, 255.0) as u8;
            }
        }
        for (c, r, depth) in shadows {
            let (x0, y0) = self.cell_of(c - Vector2::repeat(r));
            let (x1, y1) = self.cell_of(c + Vector2::repeat(r));
            for iy in y0..=y1 {
                for ix in x0..=x1 {
                    let p = self.cell_centre(ix, iy);
                    let d2 = (p - c).norm_squared();
                    if d2 >= r * r {
                        continue;
                    }
                    // Soft edge over the outer 45% of the radius, slightly
                    // ragged like foliage.
                    let d = d2.sqrt() + 0.12 * r * value_noise(p.x, p.y, 0.3, light_b ^ 9);
                    let f = 1.0 - depth * (1.0 - smoothstep(0.55 * r, r, d));
                    let cell = &mut self.grid[iy * nx + ix];
                    cell.light = (cell.light as f64 * f).round().clamp(0.0, 255.0) as u8;
                }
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
        let (sin, cos) = pose.yaw_rad.sin_cos();
        let params: [LevelFrame; 2] = std::array::from_fn(|i| {
            let lv = &self.levels[i];
            let inv = 1.0 / lv.cell_m;
            let bits =
                |lattice_m: f64| (lv.cell_m / lattice_m).log2().round().clamp(0.0, 24.0) as u32;
            let one = 4_294_967_296.0;
            let r_cells = self.base_r2.sqrt() * inv * 65536.0;
            LevelFrame {
                s: sin * inv,
                c: cos * inv,
                gx0: (pose.east_m - self.origin.x) * inv,
                gy0: (pose.north_m - self.origin.y) * inv,
                fine_shift: 32 - bits(0.005),
                mid_shift: 32 - bits(0.02),
                base_fx: ((self.base_at.x - self.origin.x) * inv * one) as i64,
                base_fy: ((self.base_at.y - self.origin.y) * inv * one) as i64,
                base_r2: (r_cells * r_cells) as i64,
                nx: lv.nx as u64,
                ny: lv.ny as u64,
            }
        });
        let gs = self.grain_seed;
        let mask = NOISE_LEN - 1;
        let stride = 1;
        let mut nidx = (frame_key >> 40) as usize & mask;

        let n = n.min(out.len() / 3);
        let w = self.width;
        for (v, row) in out[..n * 3].chunks_mut(w * 3).enumerate() {
            let Some(ray) = self.rows[v] else {
                let sky = self.sky_rows[v];
                for px in row.chunks_exact_mut(3) {
                    px[0] = wrap(sky[0]);
                    px[1] = wrap(sky[1]);
                    px[2] = wrap(sky[2]);
                }
                nidx = (nidx + stride * w) & mask;
                continue;
            };
            // Grid position of the row's first pixel and step per column, in
            // 32.32 fixed-point cells (exact stepping, no float conversions
            // per pixel).
            let lv = &self.levels[ray.level];
            let (tiles, tiles_x) = (&lv.tiles[..], lv.tiles_x);
            let LevelFrame {
                s,
                c,
                gx0,
                gy0,
                fine_shift,
                mid_shift,
                base_fx,
                base_fy,
                base_r2,
                nx,
                ny,
            } = params[ray.level];
            let (x, y0, dy) = (ray.x_m, ray.y0_m, ray.dy_m);
            let haze = ray.haze;
            let one = 4_294_967_296.0; // 2^32
            let mut fx = ((gx0 + c * x - s * y0) * one) as i64;
            let mut fy = ((gy0 + s * x + c * y0) * one) as i64;
            let (dfx, dfy) = ((-s * dy * one) as i64, (c * dy * one) as i64);
            let vig_row = &self.vignette[v * w..(v + 1) * w];
            for (u, px) in row.chunks_exact_mut(3).enumerate() {
                nidx = (nidx + stride) & mask;
                let (ix, iy) = (fx >> 32, fy >> 32);
                let cell = if (ix as u64) < nx && (iy as u64) < ny {
                    tiles[tile_index(tiles_x, ix as usize, iy as usize)]
                } else {
                    FAR_PACKED
                };
                // Path weight in 1/256: the edge blends over 2 cm (4 sd units).
                let t = if cell.flags & PURE_GRASS != 0 {
                    0
                } else if cell.flags & PURE_PATH != 0 {
                    256
                } else {
                    let [s00, s10, s01, s11] = cell.sd.map(|v| v as i32);
                    let tx = ((fx >> 24) & 255) as i32;
                    let ty = ((fy >> 24) & 255) as i32;
                    let top = s00 * 256 + (s10 - s00) * tx;
                    let bot = s01 * 256 + (s11 - s01) * tx;
                    // sd in 1/65536 units; t = 128 + 32 * sd.
                    let sd = top * 256 + (bot - top) * ty;
                    ((sd >> 11) + 128).clamp(0, 256)
                };

                // One fine (5 mm) and one mid (2 cm) lattice hash feed both
                // textures: grass blades / tufts and gravel grains / pebbles.
                let hf = hash2_fast((fx >> fine_shift) as i32, (fy >> fine_shift) as i32, gs);
                let hm = hash2_fast(
                    (fx >> mid_shift) as i32,
                    (fy >> mid_shift) as i32,
                    gs ^ 0x5555,
                );
                let (bx, by) = (
                    fx.wrapping_sub(base_fx) >> 16,
                    fy.wrapping_sub(base_fy) >> 16,
                );
                fx = fx.wrapping_add(dfx);
                fy = fy.wrapping_add(dfy);

                let alb = &self.albedo[cell.var as usize];
                let (mut r, mut g, mut b) = (0, 0, 0);
                if t < 256 {
                    let blade = ((hf >> 24) & 63) as i32 - 32 + (((hm >> 24) & 31) as i32 - 16);
                    r = alb.grass[0] + ((blade * 5) >> 3);
                    g = alb.grass[1] + blade;
                    b = alb.grass[2] + ((blade * 3) >> 3);
                }
                if t > 0 {
                    let mut grain = ((hf >> 16) & 63) as i32 - 32 + (((hm >> 16) & 15) as i32 - 8);
                    if (hf >> 8) & 15 == 0 {
                        grain += 40; // a pale pebble
                    }
                    let grey = ((hf >> 12) & 15) as i32 - 8; // grey-brown mix per grain
                    let pr = alb.gravel[0] + grain - grey;
                    let pg = alb.gravel[1] + grain - (grain >> 4);
                    let pb = alb.gravel[2] + grain - (grain >> 3) + grey * 2;
                    if t == 256 {
                        (r, g, b) = (pr, pg, pb);
                    } else {
                        r += ((pr - r) * t) >> 8;
                        g += ((pg - g) * t) >> 8;
                        b += ((pb - b) * t) >> 8;
                    }
                }
                if cell.flags & NEAR_BASE != 0
                    && bx.wrapping_mul(bx).wrapping_add(by.wrapping_mul(by)) <= base_r2
                {
                    let spot = ((hm >> 4) & 15) as i32 - 8 + alb.spot;
                    r = self.base_rgb[0] as i32 + spot;
                    g = self.base_rgb[1] as i32 + spot;
                    b = self.base_rgb[2] as i32 + spot;
                }

                // Illumination, vignetting, exposure, sensor noise.
                let l = (cell.light as i32 * vig_row[u] as i32 * gain) >> 14;
                let nz = self.noise[nidx];
                r = (r * l) >> 7;
                g = (g * l) >> 7;
                b = (b * l) >> 7;
                if haze > 0 {
                    r += ((HAZE_RGB[0] - r) * haze) >> 8;
                    g += ((HAZE_RGB[1] - g) * haze) >> 8;
                    b += ((HAZE_RGB[2] - b) * haze) >> 8;
                }
                r += nz[0] as i32;
                g += nz[1] as i32;
                b += nz[2] as i32;
                px[0] = wrap(r.clamp(0, 255) as u8);
                px[1] = wrap(g.clamp(0, 255) as u8);
                px[2] = wrap(b.clamp(0, 255) as u8);
            }
        }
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

/// Per-frame constants of one level: rotation scaled to cells, the robot's
/// grid position, texture lattice scales, the base disc in cells.
#[derive(Debug, Clone, Copy)]
struct LevelFrame {
    /// Sine and cosine of the yaw, divided by the cell size.
    s: f64,
    c: f64,
    /// The robot's position in cells.
    gx0: f64,
    gy0: f64,
    /// Right shifts of 32.32 cell coordinates giving the 5 mm and 2 cm
    /// texture lattices.
    fine_shift: u32,
    mid_shift: u32,
    /// Base centre in 32.32 cells, radius squared in 16.16 cells squared.
    base_fx: i64,
    base_fy: i64,
    base_r2: i64,
    nx: u64,
    ny: u64,
}

/// Index of cell `(x, y)` in a tiled grid `tiles_x` tiles wide.
#[inline(always)]
fn tile_index(tiles_x: usize, x: usize, y: usize) -> usize {
    (((y / TILE) * tiles_x + x / TILE) * TILE + y % TILE) * TILE + x % TILE
}

#[cfg(test)]
mod tests;
