//! The world's `[appearance]` ([`vtm_world::Appearance`]) as the renderer's
//! constants ([`Look`]), and what it adds to the rasterised world: hard
//! shadows of the shadow casters and patches of the other surface. Without
//! an appearance the look is the built-in one, whose constants reproduce the
//! renderer's original arithmetic exactly.

use nalgebra::Vector2;
use vtm_world::world::appearance::{ShadowCaster, DEFAULT_GRASS_RGB, DEFAULT_GRAVEL_RGB};
use vtm_world::world::Appearance;

use crate::grid::SD_PER_M;
use crate::noise::{mix64, smoothstep, value_noise};
use crate::texture::GroundTex;
use crate::Renderer;

/// Half-width of the penumbra of a hard shadow.
const PENUMBRA_M: f64 = 0.03;
/// Radius of a tree's trunk (its shadow's half-width).
const TRUNK_M: f64 = 0.12;

/// Renderer constants of one appearance.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Look {
    /// The appearance's `exposure_gain`.
    pub(crate) exposure_gain: f64,
    /// Exposure gain (128 = 1.0) and the half-span of its per-frame jitter.
    pub(crate) gain_base: i32,
    pub(crate) gain_half: i32,
    /// Largest camera pitch per frame (degrees).
    pub(crate) tilt_deg: f64,
    /// Auto-exposure time constant, seconds (0: fixed exposure).
    pub(crate) ae_lag_s: f64,
    /// Amplitude of the slow red/blue gain drift (fraction).
    pub(crate) wb_drift: f64,
    /// Brightness lost at the image corners (fraction).
    pub(crate) vignetting: f64,
    /// Contrast of the soft light field and soft shadows (1 = built-in).
    pub(crate) contrast: f64,
    /// Scale of the path-edge noise (1 = built-in).
    pub(crate) edge_scale: f64,
    /// Scale of the grain lattices and the colour variation (1 = built-in).
    pub(crate) texture_scale: f64,
    /// Added to the built-in grass and gravel colours.
    pub(crate) grass_offset: [i32; 3],
    pub(crate) gravel_offset: [i32; 3],
    /// Share of the ground in patches and their size (metres).
    pub(crate) patch_density: f64,
    pub(crate) patch_size_m: f64,
    /// Unit vector (east, north) along which shadows fall, and shadow
    /// length per metre of height.
    pub(crate) shadow_dir: Vector2<f64>,
    pub(crate) shadow_per_m: f64,
    /// Light left in a hard shadow (fraction).
    pub(crate) shadow_light: f64,
    pub(crate) casters: Vec<ShadowCaster>,
    /// The ground's texture images.
    pub(crate) textures: GroundTex,
}

impl Look {
    /// The renderer's constants for `appearance` (`None`: built-in).
    pub(crate) fn of(appearance: Option<&Appearance>) -> Look {
        let builtin = appearance.is_none();
        let a = appearance.cloned().unwrap_or_default();
        let (sun, cam, ground) = (a.sun, a.camera, a.ground);
        let brightness = if builtin {
            1.0
        } else {
            1.3 - 0.6 * sun.overcast
        };
        let contrast = if builtin {
            1.0
        } else {
            1.25 - 0.5 * sun.overcast
        };
        let az = sun.azimuth_deg.to_radians();
        let offset = |c: [u8; 3], d: [u8; 3]| std::array::from_fn(|i| c[i] as i32 - d[i] as i32);
        Look {
            exposure_gain: cam.exposure_gain,
            gain_base: (128.0 * cam.exposure_gain * brightness).round() as i32,
            gain_half: (128.0 * cam.gain_noise).round() as i32,
            ae_lag_s: cam.auto_exposure_lag_s,
            tilt_deg: cam.tilt_deg,
            wb_drift: cam.white_balance_drift,
            vignetting: cam.vignetting,
            contrast,
            edge_scale: ground.edge_raggedness,
            texture_scale: ground.texture_scale,
            grass_offset: offset(ground.grass_rgb, DEFAULT_GRASS_RGB),
            gravel_offset: offset(ground.gravel_rgb, DEFAULT_GRAVEL_RGB),
            patch_density: ground.patch_density,
            patch_size_m: ground.patch_size_m,
            shadow_dir: -Vector2::new(az.sin(), az.cos()),
            shadow_per_m: 1.0 / sun.elevation_deg.to_radians().tan(),
            shadow_light: 1.0 - 0.6 * (1.0 - sun.overcast),
            textures: GroundTex::of(&a.textures),
            casters: a.shadow_casters,
        }
    }

    /// Red and blue gains (128 = 1.0) of frame `frame_seq`: a slow drift,
    /// smooth over about 150 frames.
    pub(crate) fn white_balance(&self, seed: u64, frame_seq: u64) -> [i32; 2] {
        if self.wb_drift == 0.0 {
            return [128, 128];
        }
        let s = (mix64(seed ^ 0x5742_4452) & 0xffff_ffff) as u32;
        let t = frame_seq as f64;
        let n1 = value_noise(t, 0.5, 150.0, s);
        let n2 = value_noise(t, 0.5, 90.0, s ^ 1);
        let a = self.wb_drift;
        let g = |x: f64| (128.0 * (1.0 + a * x)).round() as i32;
        [g(n1), g(-0.6 * n1 + 0.4 * n2)]
    }
}

/// A convex polygon as outward edges `(point, outward unit normal)`.
type Convex = Vec<(Vector2<f64>, Vector2<f64>)>;

/// Convex hull of `pts` (monotone chain) as outward edges.
fn hull(mut pts: Vec<Vector2<f64>>) -> Convex {
    pts.sort_by(|a, b| a.x.total_cmp(&b.x).then(a.y.total_cmp(&b.y)));
    let cross = |o: Vector2<f64>, a: Vector2<f64>, b: Vector2<f64>| {
        (a.x - o.x) * (b.y - o.y) - (a.y - o.y) * (b.x - o.x)
    };
    let mut h: Vec<Vector2<f64>> = Vec::new();
    for pass in 0..2 {
        let start = h.len();
        let it: Vec<_> = if pass == 0 {
            pts.clone()
        } else {
            pts.iter().rev().copied().collect()
        };
        for p in it {
            while h.len() >= start + 2 && cross(h[h.len() - 2], h[h.len() - 1], p) <= 1e-12 {
                h.pop();
            }
            h.push(p);
        }
        h.pop();
    }
    // Counter-clockwise: the outward normal of edge a->b is (dy, -dx).
    (0..h.len())
        .filter_map(|i| {
            let (a, b) = (h[i], h[(i + 1) % h.len()]);
            let d = b - a;
            (d.norm() > 1e-9).then(|| (a, Vector2::new(d.y, -d.x) / d.norm()))
        })
        .collect()
}

/// Signed distance (approximate outside, exact inside) of `p` to a convex polygon.
fn convex_sd(poly: &Convex, p: Vector2<f64>) -> f64 {
    poly.iter()
        .map(|(a, n)| n.dot(&(p - a)))
        .fold(f64::NEG_INFINITY, f64::max)
}

impl Renderer {
    /// Hard shadows of the look's casters, multiplied into the cells' light.
    pub(crate) fn rasterise_hard_shadows(&mut self) {
        let look = self.look.clone();
        let s = (mix64(self.seed ^ 0x4841_5244) & 0xffff_ffff) as u32;
        for caster in &look.casters {
            let (shape, lo, hi) = shadow_shape(&look, caster);
            let (x0, y0) = self.cell_of(lo);
            let (x1, y1) = self.cell_of(hi);
            for iy in y0..=y1 {
                for ix in x0..=x1 {
                    let p = self.cell_centre(ix, iy);
                    let sd = shape.sd(p, s);
                    if sd >= PENUMBRA_M {
                        continue;
                    }
                    let m = 1.0 - smoothstep(-PENUMBRA_M, PENUMBRA_M, sd);
                    let f = 1.0 - m * (1.0 - look.shadow_light);
                    let cell = &mut self.grid[iy * self.nx + ix];
                    cell.light = (cell.light as f64 * f).round().clamp(0.0, 255.0) as u8;
                }
            }
        }
    }

    /// Patches of the other surface: the rendered edge distance flips sign
    /// inside blobs covering about `patch_density` of the ground.
    pub(crate) fn rasterise_patches(&mut self) {
        let (density, size) = (self.look.patch_density, self.look.patch_size_m);
        if density <= 0.0 {
            return;
        }
        let s = (mix64(self.seed ^ 0x5041_5443) & 0xffff_ffff) as u32;
        let field = |p: Vector2<f64>| {
            0.75 * value_noise(p.x, p.y, size, s) + 0.25 * value_noise(p.x, p.y, size / 3.0, s ^ 1)
        };
        // The field's (1 - density) quantile, from a fixed sample.
        let mut sample: Vec<f64> = (0..4096)
            .map(|k| {
                field(Vector2::new(
                    k as f64 * 0.37 * size,
                    (k % 64) as f64 * 1.13 * size,
                ))
            })
            .collect();
        sample.sort_by(f64::total_cmp);
        let th = sample[(((1.0 - density) * 4095.0).round() as usize).min(4095)];
        for iy in 0..self.ny {
            for ix in 0..self.nx {
                let p = self.cell_centre(ix, iy);
                let ps = (field(p) - th) * 0.6 * size * SD_PER_M;
                let cell = &mut self.grid[iy * self.nx + ix];
                let sd = cell.sd as f64;
                let new = if sd >= 0.0 { sd.min(-ps) } else { sd.max(ps) };
                cell.sd = new.round().clamp(-127.0, 127.0) as i8;
            }
        }
    }
}

/// The ground a caster's shadow covers, as a signed distance.
enum Shape {
    /// A canopy disc (centre, radius) and the trunk's segment.
    Tree(Vector2<f64>, f64, Vector2<f64>),
    Hedge(Convex),
}

impl Shape {
    fn sd(&self, p: Vector2<f64>, seed: u32) -> f64 {
        match self {
            Shape::Tree(c, r, base) => {
                // Foliage: a slightly ragged disc.
                let canopy = (p - c).norm() - r * (1.0 + 0.08 * value_noise(p.x, p.y, 0.35, seed));
                let (q, _) = vtm_world::geometry::closest_on_segment(p, *base, *c);
                canopy.min((p - q).norm() - TRUNK_M)
            }
            Shape::Hedge(poly) => convex_sd(poly, p),
        }
    }
}

/// A caster's shadow shape and its bounding box.
fn shadow_shape(look: &Look, caster: &ShadowCaster) -> (Shape, Vector2<f64>, Vector2<f64>) {
    let pad = Vector2::repeat(4.0 * PENUMBRA_M);
    match *caster {
        ShadowCaster::Tree {
            at,
            height_m,
            radius_m,
        } => {
            let c = at + look.shadow_dir * (height_m * look.shadow_per_m);
            let r = Vector2::repeat(radius_m * 1.1) + pad;
            (
                Shape::Tree(c, radius_m, at),
                (c - r).inf(&(at - pad)),
                (c + r).sup(&(at + pad)),
            )
        }
        ShadowCaster::Hedge { height_m, .. } => {
            let foot = caster.footprint();
            let d = look.shadow_dir * (height_m * look.shadow_per_m);
            let pts: Vec<_> = foot.iter().flat_map(|&p| [p, p + d]).collect();
            let lo = pts
                .iter()
                .fold(Vector2::repeat(f64::INFINITY), |a, p| a.inf(p))
                - pad;
            let hi = pts
                .iter()
                .fold(Vector2::repeat(f64::NEG_INFINITY), |a, p| a.sup(p))
                + pad;
            (Shape::Hedge(hull(pts)), lo, hi)
        }
    }
}
