//! Drawing one frame from the precomputed rows and levels: per-frame constants
//! ([`LevelFrame`]), the row loop and the shading of one ground pixel.

use vtm_world::Pose2;

use crate::grid::{tile_index, Level, Packed, FAR_PACKED, NEAR_BASE, PURE_GRASS, PURE_PATH};
use crate::noise::{hash2_fast, mix64};
use crate::{Albedo, Exposure, Renderer, RowRay, HAZE_RGB, NOISE_LEN};

/// Per-frame constants of one level: rotation scaled to cells, the robot's
/// grid position, texture lattice scales, the base disc in cells.
#[derive(Debug, Clone, Copy)]
pub(crate) struct LevelFrame {
    /// Sine and cosine of the yaw, divided by the cell size.
    pub(crate) s: f64,
    pub(crate) c: f64,
    /// The robot's position in cells.
    pub(crate) gx0: f64,
    pub(crate) gy0: f64,
    /// Right shifts of 32.32 cell coordinates giving the 5 mm and 2 cm
    /// texture lattices.
    pub(crate) fine_shift: u32,
    pub(crate) mid_shift: u32,
    /// Base centre in 32.32 cells, radius squared in 16.16 cells squared.
    pub(crate) base_fx: i64,
    pub(crate) base_fy: i64,
    pub(crate) base_r2: i64,
    pub(crate) nx: u64,
    pub(crate) ny: u64,
    /// 16.16 texture pixels per cell of the grass and gravel images.
    pub(crate) tex: [[i64; 2]; 2],
}

/// Per-frame constants shared by every row: exposure, the noise table
/// offset, both levels' [`LevelFrame`].
#[derive(Debug, Clone, Copy)]
pub(crate) struct FrameConsts {
    gain: i32,
    /// Red and blue white-balance gains, 128 = 1.0.
    wb: [i32; 2],
    /// Index in `Renderer::rows` of image row 0 (the camera's tilt).
    row0: usize,
    /// Noise table index before the first pixel: pixel `(u, v)` reads entry
    /// `nidx0 + v * width + u + 1`.
    nidx0: usize,
    params: [LevelFrame; 2],
}

impl Renderer {
    /// The constants of frame `frame_seq` seen from `pose`, under the
    /// auto-exposure state `exposure` (`None`: settled on this scene).
    pub(crate) fn frame_consts(
        &self,
        pose: &Pose2,
        frame_seq: u64,
        exposure: Option<Exposure>,
    ) -> FrameConsts {
        let frame_key = mix64(self.seed ^ mix64(frame_seq ^ 0x0046_5241_4d45));
        let base = if self.auto_exposure() {
            let e = exposure.unwrap_or_else(|| self.exposure_target(pose));
            (self.look.gain_base as f64 * e.gain).round() as i32
        } else {
            self.look.gain_base
        };
        FrameConsts {
            // Exposure jitter (built-in: +-3%, 124..=132, 128 = 1.0).
            gain: base - self.look.gain_half
                + (frame_key >> 56) as i32 % (2 * self.look.gain_half + 1),
            wb: self.look.white_balance(self.seed, frame_seq),
            row0: self.tilt_row0(frame_key),
            nidx0: (frame_key >> 40) as usize & (NOISE_LEN - 1),
            params: self.level_frames(pose),
        }
    }

    /// `FrameConsts::row0` of a frame: the camera pitched by up to the look's
    /// tilt, uniform, as a shift of whole rows.
    fn tilt_row0(&self, frame_key: u64) -> usize {
        let m = self.row_margin as f64;
        if m == 0.0 {
            return 0;
        }
        let x = ((frame_key >> 8) & 0xffff) as f64 / 65535.0 * 2.0 - 1.0;
        let pitch = self.look.tilt_deg.to_radians() * x;
        let shift = (self.fy_px * pitch.tan()).round().clamp(-m, m);
        (m + shift) as usize
    }

    /// The constants auto-exposure meters with: the look's gain without
    /// jitter or white balance, noise from entry 0.
    pub(crate) fn metering_consts(&self, pose: &Pose2) -> FrameConsts {
        FrameConsts {
            gain: self.look.gain_base,
            wb: [128, 128],
            row0: self.row_margin,
            nidx0: 0,
            params: self.level_frames(pose),
        }
    }

    #[inline(always)]
    pub(crate) fn render_generic<T: Copy>(
        &self,
        pose: &Pose2,
        frame_seq: u64,
        exposure: Option<Exposure>,
        out: &mut [T],
        wrap: impl Fn(u8) -> T + Copy,
    ) {
        let fc = self.frame_consts(pose, frame_seq, exposure);
        let n = (self.width * self.height).min(out.len() / 3);
        let w = self.width;
        for (v, row) in out[..n * 3].chunks_mut(w * 3).enumerate() {
            self.render_span(&fc, v, 0, row, wrap);
        }
    }

    /// Draws pixels `u0..` of row `v` into `out` (3 values per pixel, as
    /// many pixels as fit), exactly as the whole-frame loop draws them.
    #[inline(always)]
    pub(crate) fn render_span<T: Copy>(
        &self,
        fc: &FrameConsts,
        v: usize,
        u0: usize,
        out: &mut [T],
        wrap: impl Fn(u8) -> T,
    ) {
        // Neutral white balance (the built-in look) skips its multiplies.
        if fc.wb == [128, 128] {
            self.span_with::<T, false>(fc, v, u0, out, wrap);
        } else {
            self.span_with::<T, true>(fc, v, u0, out, wrap);
        }
    }

    /// [`Renderer::render_span`], with white balance gains when `WB`.
    #[inline(always)]
    fn span_with<T: Copy, const WB: bool>(
        &self,
        fc: &FrameConsts,
        v: usize,
        u0: usize,
        out: &mut [T],
        wrap: impl Fn(u8) -> T,
    ) {
        let w = self.width;
        let mask = NOISE_LEN - 1;
        let mut nidx = fc.nidx0.wrapping_add(v * w + u0) & mask;
        let Some(ray) = self.rows[fc.row0 + v] else {
            let sky = self.sky_rows[fc.row0 + v];
            for px in out.chunks_exact_mut(3) {
                px[0] = wrap(sky[0]);
                px[1] = wrap(sky[1]);
                px[2] = wrap(sky[2]);
            }
            return;
        };
        let lv = &self.levels[ray.level];
        let lf = &fc.params[ray.level];
        let mut walk = RowWalk::start(lf, &ray, u0);
        let ex = Exposing {
            gain: fc.gain,
            wb: fc.wb,
            haze: ray.haze,
        };
        let vig_row = &self.vignette[v * w + u0..(v + 1) * w];
        for (px, &vig) in out.chunks_exact_mut(3).zip(vig_row) {
            nidx = (nidx + 1) & mask;
            let (rgb, light) = self.ground_at(lv, lf, walk.fx, walk.fy);
            walk.step();
            let [r, g, b] = expose::<WB>(rgb, light, vig, &ex, self.noise[nidx]);
            px[0] = wrap(r);
            px[1] = wrap(g);
            px[2] = wrap(b);
        }
    }

    /// The ground's colour before light and noise at the 32.32 cell position
    /// `(fx, fy)` of level `lv`, and the cell's illumination.
    #[inline(always)]
    fn ground_at(&self, lv: &Level, lf: &LevelFrame, fx: i64, fy: i64) -> ((i32, i32, i32), u8) {
        let (ix, iy) = (fx >> 32, fy >> 32);
        let cell = if (ix as u64) < lf.nx && (iy as u64) < lf.ny {
            lv.tiles[tile_index(lv.tiles_x, ix as usize, iy as usize)]
        } else {
            FAR_PACKED
        };
        let t = path_weight(&cell, fx, fy);
        // One fine (5 mm) and one mid (2 cm) lattice hash feed both
        // textures: grass blades / tufts and gravel grains / pebbles.
        let gs = self.grain_seed;
        let hf = hash2_fast(
            (fx >> lf.fine_shift) as i32,
            (fy >> lf.fine_shift) as i32,
            gs,
        );
        let hm = hash2_fast(
            (fx >> lf.mid_shift) as i32,
            (fy >> lf.mid_shift) as i32,
            gs ^ 0x5555,
        );
        let (bx, by) = (
            fx.wrapping_sub(lf.base_fx) >> 16,
            fy.wrapping_sub(lf.base_fy) >> 16,
        );
        let on_base = cell.flags & NEAR_BASE != 0
            && bx.wrapping_mul(bx).wrapping_add(by.wrapping_mul(by)) <= lf.base_r2;
        let rgb = if self.look.textures.any() {
            self.textured_rgb(&cell, t, (hf, hm), on_base, (lf, fx, fy))
        } else {
            self.ground_rgb(&cell, t, hf, hm, on_base)
        };
        (rgb, cell.light)
    }

    /// The per-frame constants of both levels for `pose`.
    fn level_frames(&self, pose: &Pose2) -> [LevelFrame; 2] {
        let (sin, cos) = pose.yaw_rad.sin_cos();
        std::array::from_fn(|i| {
            let lv = &self.levels[i];
            let inv = 1.0 / lv.cell_m;
            let ts = self.look.texture_scale;
            let bits = |lattice_m: f64| {
                (lv.cell_m / (lattice_m * ts))
                    .log2()
                    .round()
                    .clamp(0.0, 24.0) as u32
            };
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
                tex: self.look.textures.steps(lv.cell_m),
            }
        })
    }

    /// Colour of a ground pixel before light and noise: grass, gravel, their blend by the path
    /// weight `t`, or the base marker; `hf`/`hm` are the fine and mid lattice hashes.
    #[inline(always)]
    fn ground_rgb(
        &self,
        cell: &Packed,
        t: i32,
        hf: u32,
        hm: u32,
        on_base: bool,
    ) -> (i32, i32, i32) {
        let alb = &self.albedo[cell.var as usize];
        let grass = (t < 256).then(|| grass_rgb(alb, hf, hm));
        let gravel = (t > 0).then(|| gravel_rgb(alb, hf, hm));
        self.on_base(blend(grass, gravel, t), alb, hm, on_base)
    }

    /// [`Renderer::ground_rgb`] where a texture image replaces a surface's
    /// procedural colour: `lf`, `fx`, `fy` place the pixel in the images.
    #[inline(always)]
    fn textured_rgb(
        &self,
        cell: &Packed,
        t: i32,
        (hf, hm): (u32, u32),
        on_base: bool,
        (lf, fx, fy): (&LevelFrame, i64, i64),
    ) -> (i32, i32, i32) {
        let alb = &self.albedo[cell.var as usize];
        let tex = &self.look.textures;
        let grass = (t < 256).then(|| match &tex.grass {
            Some(x) => x.at(lf.tex[0], fx, fy),
            None => grass_rgb(alb, hf, hm),
        });
        let gravel = (t > 0).then(|| match &tex.gravel {
            Some(x) => x.at(lf.tex[1], fx, fy),
            None => gravel_rgb(alb, hf, hm),
        });
        self.on_base(blend(grass, gravel, t), alb, hm, on_base)
    }

    /// `rgb`, or the base marker's colour where `on_base`.
    #[inline(always)]
    fn on_base(
        &self,
        rgb: (i32, i32, i32),
        alb: &Albedo,
        hm: u32,
        on_base: bool,
    ) -> (i32, i32, i32) {
        if !on_base {
            return rgb;
        }
        let spot = ((hm >> 4) & 15) as i32 - 8 + alb.spot;
        (
            self.base_rgb[0] as i32 + spot,
            self.base_rgb[1] as i32 + spot,
            self.base_rgb[2] as i32 + spot,
        )
    }
}

/// Procedural grass: the albedo with blades and tufts from the fine and mid
/// lattice hashes.
#[inline(always)]
fn grass_rgb(alb: &Albedo, hf: u32, hm: u32) -> (i32, i32, i32) {
    let blade = ((hf >> 24) & 63) as i32 - 32 + (((hm >> 24) & 31) as i32 - 16);
    (
        alb.grass[0] + ((blade * 5) >> 3),
        alb.grass[1] + blade,
        alb.grass[2] + ((blade * 3) >> 3),
    )
}

/// Procedural gravel: grains, pale pebbles and a grey-brown mix per grain.
#[inline(always)]
fn gravel_rgb(alb: &Albedo, hf: u32, hm: u32) -> (i32, i32, i32) {
    let mut grain = ((hf >> 16) & 63) as i32 - 32 + (((hm >> 16) & 15) as i32 - 8);
    if (hf >> 8) & 15 == 0 {
        grain += 40; // a pale pebble
    }
    let grey = ((hf >> 12) & 15) as i32 - 8; // grey-brown mix per grain
    (
        alb.gravel[0] + grain - grey,
        alb.gravel[1] + grain - (grain >> 4),
        alb.gravel[2] + grain - (grain >> 3) + grey * 2,
    )
}

/// Grass and gravel blended by the path weight `t` (each computed only
/// where it shows: grass for `t < 256`, gravel for `t > 0`).
#[inline(always)]
fn blend(
    grass: Option<(i32, i32, i32)>,
    gravel: Option<(i32, i32, i32)>,
    t: i32,
) -> (i32, i32, i32) {
    match (grass, gravel) {
        (Some(g), None) => g,
        (None, Some(p)) => p,
        (Some((r, g, b)), Some((pr, pg, pb))) => (
            r + (((pr - r) * t) >> 8),
            g + (((pg - g) * t) >> 8),
            b + (((pb - b) * t) >> 8),
        ),
        (None, None) => (0, 0, 0),
    }
}

/// Stepping along one image row: the pixel's position in 32.32 fixed-point
/// cells and the step per column (exact, no float conversions per pixel).
struct RowWalk {
    fx: i64,
    fy: i64,
    dfx: i64,
    dfy: i64,
}

impl RowWalk {
    /// The walk of `ray`'s row from column `u0` (column 0's position stepped
    /// on, wrapping as stepping does).
    #[inline(always)]
    fn start(lf: &LevelFrame, ray: &RowRay, u0: usize) -> RowWalk {
        let (x, y0, dy) = (ray.x_m, ray.y0_m, ray.dy_m);
        let (s, c) = (lf.s, lf.c);
        let one = 4_294_967_296.0; // 2^32
        let (dfx, dfy) = ((-s * dy * one) as i64, (c * dy * one) as i64);
        let fx =
            (((lf.gx0 + c * x - s * y0) * one) as i64).wrapping_add(dfx.wrapping_mul(u0 as i64));
        let fy =
            (((lf.gy0 + s * x + c * y0) * one) as i64).wrapping_add(dfy.wrapping_mul(u0 as i64));
        RowWalk { fx, fy, dfx, dfy }
    }

    #[inline(always)]
    fn step(&mut self) {
        self.fx = self.fx.wrapping_add(self.dfx);
        self.fy = self.fy.wrapping_add(self.dfy);
    }
}

/// A row's exposure: gain, red and blue white balance (128 = 1.0), haze.
struct Exposing {
    gain: i32,
    wb: [i32; 2],
    haze: i32,
}

/// A ground colour `rgb` under illumination `light`, vignetting `vig`, the
/// row's exposure (white balance when `WB`) and sensor noise `nz`.
#[inline(always)]
fn expose<const WB: bool>(
    (mut r, mut g, mut b): (i32, i32, i32),
    light: u8,
    vig: u8,
    ex: &Exposing,
    nz: [i8; 4],
) -> [u8; 3] {
    let l = (light as i32 * vig as i32 * ex.gain) >> 14;
    let (lr, lb) = if WB {
        ((l * ex.wb[0]) >> 7, (l * ex.wb[1]) >> 7)
    } else {
        (l, l)
    };
    r = (r * lr) >> 7;
    g = (g * l) >> 7;
    b = (b * lb) >> 7;
    let haze = ex.haze;
    if haze > 0 {
        r += ((HAZE_RGB[0] - r) * haze) >> 8;
        g += ((HAZE_RGB[1] - g) * haze) >> 8;
        b += ((HAZE_RGB[2] - b) * haze) >> 8;
    }
    r += nz[0] as i32;
    g += nz[1] as i32;
    b += nz[2] as i32;
    [
        r.clamp(0, 255) as u8,
        g.clamp(0, 255) as u8,
        b.clamp(0, 255) as u8,
    ]
}

/// Path weight of a pixel in 1/256 (0 grass, 256 path): the edge blends over 2 cm (4 sd
/// units), bilinear in the cell's corner distances at the 32.32 position `(fx, fy)`.
#[inline(always)]
fn path_weight(cell: &Packed, fx: i64, fy: i64) -> i32 {
    if cell.flags & PURE_GRASS != 0 {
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
    }
}
