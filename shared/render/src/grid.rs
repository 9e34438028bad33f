//! The world rasterised once per renderer: the row-major build raster ([`Cell`]), the
//! tiled render levels ([`Level`] of [`Packed`] cells) and their flags.

use nalgebra::Vector2;
use vtm_world::World;

use crate::noise::{mix64, smoothstep, value_noise, SplitMix};
use crate::Renderer;

/// Signed distance units per metre stored in the grid (0.5 cm steps).
pub(crate) const SD_PER_M: f64 = 200.0;

/// One precomputed grid cell.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(C)]
pub(crate) struct Cell {
    /// Signed distance to the (noisy) path edge in 0.5 cm units, positive
    /// on the path, clamped to +-127.
    pub(crate) sd: i8,
    /// Illumination, 128 = 1.0 (shadows and the low-frequency field).
    pub(crate) light: u8,
    /// Medium-scale colour variation, 128 = neutral.
    pub(crate) var: u8,
    /// Bit 0: the cell lies near the base marker (test the exact disc).
    pub(crate) flags: u8,
}

pub(crate) const FAR_GRASS: Cell = Cell {
    sd: -127,
    light: 128,
    var: 128,
    flags: 0,
};

/// Side of the square tiles the render grid is stored in (locality in both
/// directions, whatever the robot's heading).
pub(crate) const TILE: usize = 16;

/// A cell as rendering reads it: the signed distances at its four corners
/// (for bilinear interpolation from a single load) and its own fields.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(C, align(8))]
pub(crate) struct Packed {
    /// `sd` of cells (x, y), (x+1, y), (x, y+1), (x+1, y+1).
    pub(crate) sd: [i8; 4],
    pub(crate) light: u8,
    pub(crate) var: u8,
    pub(crate) flags: u8,
    pub(crate) _pad: u8,
}

/// `Packed::flags`: near the base marker (test the exact disc).
pub(crate) const NEAR_BASE: u8 = 1;

/// `Packed::flags`: all four corners are grass beyond the blend band.
pub(crate) const PURE_GRASS: u8 = 2;

/// `Packed::flags`: all four corners are path beyond the blend band.
pub(crate) const PURE_PATH: u8 = 4;

pub(crate) const FAR_PACKED: Packed = Packed {
    sd: [-127; 4],
    light: 128,
    var: 128,
    flags: PURE_GRASS,
    _pad: 0,
};

/// One resolution of the tiled render grid.
#[derive(Debug, Clone)]
pub(crate) struct Level {
    pub(crate) tiles: Vec<Packed>,
    pub(crate) tiles_x: usize,
    pub(crate) nx: usize,
    pub(crate) ny: usize,
    pub(crate) cell_m: f64,
}

/// Cells of the coarse level per fine cell side: 32 cm cells for distant ground.
pub(crate) const COARSE: usize = 8;

/// Index of cell `(x, y)` in a tiled grid `tiles_x` tiles wide.
#[inline(always)]
pub(crate) fn tile_index(tiles_x: usize, x: usize, y: usize) -> usize {
    (((y / TILE) * tiles_x + x / TILE) * TILE + y % TILE) * TILE + x % TILE
}

impl Renderer {
    /// Converts the row-major raster into the tiled render levels.
    pub(crate) fn pack(&mut self) {
        self.levels = vec![self.pack_level(1), self.pack_level(COARSE)];
        self.grid = Vec::new();
    }

    /// A level sampling every `step`-th raster cell.
    pub(crate) fn pack_level(&self, step: usize) -> Level {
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

    pub(crate) fn cell_centre(&self, ix: usize, iy: usize) -> Vector2<f64> {
        self.origin + Vector2::new(ix as f64 + 0.5, iy as f64 + 0.5) * self.cell_m
    }

    /// Draws `world` into the row-major raster: path bodies with ragged
    /// edges, the base marker's neighbourhood, patches, the light field and
    /// shadows.
    pub(crate) fn rasterise(&mut self, world: &World) {
        self.rasterise_bodies(world);
        self.mark_base_zone();
        self.rasterise_patches();
        let shadows = self.soft_shadows(world);
        self.rasterise_light();
        self.apply_soft_shadows(&shadows);
        self.rasterise_hard_shadows();
    }

    /// 32 bits of the renderer's seed mixed with `k`.
    fn seed32(&self, k: u64) -> u32 {
        (mix64(self.seed ^ k) & 0xffff_ffff) as u32
    }

    /// Path bodies and crossing discs: signed distance to each segment's
    /// edge, made ragged by three octaves of value noise.
    fn rasterise_bodies(&mut self, world: &World) {
        let (edge_a, edge_b, edge_c) = (self.seed32(1), self.seed32(2), self.seed32(3));
        let ragged = self.look.edge_scale;
        let edge_noise = |p: Vector2<f64>| {
            ragged
                * (0.07 * value_noise(p.x, p.y, 0.9, edge_a)
                    + 0.035 * value_noise(p.x, p.y, 0.22, edge_b)
                    + 0.015 * value_noise(p.x, p.y, 0.06, edge_c))
        };
        let reach = 127.0 / SD_PER_M + 0.15;
        let quant = |v: f64| (v * SD_PER_M).round().clamp(-127.0, 127.0) as i8;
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
    }

    /// Flags the cells near the base marker (rendering tests the exact disc
    /// there).
    fn mark_base_zone(&mut self) {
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
    }

    /// Soft shadows as `(centre, radius, depth)`: dark blobs, mostly near
    /// paths so that they are seen, one per 9 m of path (3 to 400).
    fn soft_shadows(&self, world: &World) -> Vec<(Vector2<f64>, f64, f64)> {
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
            let depth = rng.range(0.3, 0.5) * self.look.contrast;
            shadows.push((centre, radius, depth));
        }
        shadows
    }

    /// Every cell's illumination (a low-frequency field) and medium-scale
    /// colour variation.
    fn rasterise_light(&mut self) {
        let (light_a, light_b) = (self.seed32(4), self.seed32(5));
        let (var_a, var_b) = (self.seed32(6), self.seed32(7));
        let (nx, ny) = (self.nx, self.ny);
        let (k, ts) = (self.look.contrast, self.look.texture_scale);
        for iy in 0..ny {
            for ix in 0..nx {
                let p = self.cell_centre(ix, iy);
                let light = 1.0
                    + k * 0.14 * value_noise(p.x, p.y, 9.0, light_a)
                    + k * 0.06 * value_noise(p.x, p.y, 2.5, light_b);
                let var = 0.65 * value_noise(p.x, p.y, 0.35 * ts, var_a)
                    + 0.35 * value_noise(p.x, p.y, 1.6 * ts, var_b);
                let cell = &mut self.grid[iy * nx + ix];
                cell.light = (light * 128.0).round().clamp(0.0, 255.0) as u8;
                cell.var = (128.0 + 100.0 * var).round().clamp(0.0, 255.0) as u8;
            }
        }
    }

    /// Darkens the cells under each of `shadows`: a soft edge over the
    /// outer 45% of the radius, slightly ragged like foliage.
    fn apply_soft_shadows(&mut self, shadows: &[(Vector2<f64>, f64, f64)]) {
        let light_b = self.seed32(5);
        let nx = self.nx;
        for &(c, r, depth) in shadows {
            let (x0, y0) = self.cell_of(c - Vector2::repeat(r));
            let (x1, y1) = self.cell_of(c + Vector2::repeat(r));
            for iy in y0..=y1 {
                for ix in x0..=x1 {
                    let p = self.cell_centre(ix, iy);
                    let d2 = (p - c).norm_squared();
                    if d2 >= r * r {
                        continue;
                    }
                    let d = d2.sqrt() + 0.12 * r * value_noise(p.x, p.y, 0.3, light_b ^ 9);
                    let f = 1.0 - depth * (1.0 - smoothstep(0.55 * r, r, d));
                    let cell = &mut self.grid[iy * nx + ix];
                    cell.light = (cell.light as f64 * f).round().clamp(0.0, 255.0) as u8;
                }
            }
        }
    }

    /// Grid cell containing `p`, clamped to the grid.
    pub(crate) fn cell_of(&self, p: Vector2<f64>) -> (usize, usize) {
        let f = (p - self.origin) / self.cell_m;
        let cx = f.x.floor().clamp(0.0, (self.nx - 1) as f64) as usize;
        let cy = f.y.floor().clamp(0.0, (self.ny - 1) as f64) as usize;
        (cx, cy)
    }
}
