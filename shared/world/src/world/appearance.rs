//! The optional `[appearance]` table of `vtm-world/1`: how the garden looks
//! to the synthetic camera (`vtm-render`), apart from its geometry. Ground
//! truth never depends on it: [`World::surface_at`], exits and scoring are
//! the same with any appearance.
//!
//! Absent, the world looks as it always did (the renderer's built-in look,
//! byte for byte). Present, every key is optional and defaults to that look;
//! each has a unit and an inclusive range, and the loader refuses a value
//! outside it with the file and line.
//!
//! ```toml
//! [appearance.sun]
//! azimuth_deg = 135.0      # compass bearing of the sun, degrees, [0, 360)   (default 180)
//! elevation_deg = 35.0     # above the horizon, degrees, 5..=90              (default 45)
//! overcast = 0.2           # 0 clear sun .. 1 heavy overcast                 (default 0.5)
//!
//! [appearance.ground]
//! grass = "#46782e"        # mean grass colour, #rrggbb                      (default #46782e)
//! gravel = "#a8987c"       # mean path (gravel) colour, #rrggbb              (default #a8987c)
//! texture_scale = 1.0      # size of grain and colour variation, 0.5..=2     (default 1)
//! edge_raggedness = 1.0    # path-edge noise amplitude, 0..=3                (default 1)
//! patch_density = 0.05     # share of ground in patches of the other surface, 0..=0.3 (default 0)
//! patch_size_m = 0.6       # typical patch diameter, metres, 0.2..=3         (default 0.6)
//! grass_texture = "grass.png"   # image tiled over the grass, PNG or JPEG     (default none)
//! gravel_texture = "gravel.png" # image tiled over the paths                  (default none)
//! texture_tile_m = 1.0     # side of the ground one image covers, metres, 0.1..=20 (default 1)
//!
//! [appearance.camera]
//! exposure_gain = 1.0      # overall exposure, 0.5..=2                       (default 1)
//! gain_noise = 0.03        # per-frame exposure jitter, +- fraction, 0..=0.2 (default 0.03)
//! vignetting = 0.22        # brightness lost at the image corners, 0..=0.6   (default 0.22)
//! white_balance_drift = 0.05 # slow red/blue gain drift, +- fraction, 0..=0.2 (default 0)
//! auto_exposure_lag_s = 0.5  # auto-exposure time constant, seconds, 0..=5; 0 = off (default 0)
//! tilt_deg = 0.5           # camera pitch per frame (bumps), +- degrees, 0..=3 (default 0)
//!
//! [[appearance.shadow_caster]] # a tree: a canopy disc on a pole
//! kind = "tree"
//! at = [4.0, 2.5]          # trunk, [east, north] metres, off every path
//! height_m = 5.0           # canopy height, 1..=30
//! radius_m = 2.0           # canopy radius, 0.3..=8
//!
//! [[appearance.shadow_caster]] # a hedge: a box standing on the grass
//! kind = "hedge"
//! at = [10.0, -3.0]        # centre of its footprint, off every path
//! length_m = 8.0           # 0.5..=40
//! width_m = 1.0            # 0.2..=4
//! height_m = 1.8           # 0.3..=6
//! azimuth_deg = 90.0       # compass direction of its length, [0, 360)
//! ```
//!
//! The sun: `overcast` sets global illumination (clear sun 1.3x, heavy
//! overcast 0.7x today's brightness, linear in between, today's at 0.5), the
//! contrast of the soft light field, and the depth of the hard shadows
//! (their light is `1 - 0.6 * (1 - overcast)` of the sunlit ground). Only
//! the casters' shadows are drawn, never the objects: a caster's footprint
//! must keep [`CASTER_CLEARANCE_M`] from every path. A shadow falls from the
//! object away from the sun, `height / tan(elevation)` long.
//!
//! Patches (leaves, bare earth, puddles) are blobs of about `patch_size_m`
//! that look like the other surface: gravel-coloured on grass, grass-coloured
//! on the path.
//!
//! Auto-exposure (`auto_exposure_lag_s > 0`) meters the ground the camera
//! sees and scales the gain so its mean level is `exposure_gain` times a
//! fixed reference; the gain follows the scene with a first-order lag of
//! that time constant. The lag needs the gain of the frame before: the
//! renderer takes it as an explicit state value the caller carries
//! (`vtm_render::Exposure`); without one a frame is exposed as if the
//! camera had settled on its scene, so frames stay a pure function of the
//! pose and the frame number.
//!
//! Tilt: each frame the camera pitches by an amount drawn uniformly within
//! `+- tilt_deg` (seeded by the frame number), drawn as a shift of whole
//! image rows (exact at the centre column, a few pixels off at the corners
//! at 1 degree).
//!
//! Texture images: a file named relative to the world file's directory (to
//! the current directory for a world read from a string, to the look file's
//! for an `--appearance` file), sides of [`MIN_TEXTURE_PX`] to
//! [`MAX_TEXTURE_PX`] pixels, read once when the world loads. An image
//! replaces its surface's procedural colour and grain (so `grass` and
//! `grass_texture`, or `gravel` and `gravel_texture`, are refused together);
//! the light field, shadows, patches, vignetting, exposure and sensor noise
//! fall on it as on the procedural ground. Its pixels are the surface's
//! colour under the built-in look's light (a pixel of the default grass
//! colour renders as the default grass does), row 0 to the north, tiled
//! every `texture_tile_m` metres east and north without filtering.
//!
//! Not modelled yet: motion blur and camera roll.
//!
//! `appearance = "random:SEED"` (a string instead of the table) draws every
//! key from a seeded distribution of plausible outdoor looks: see
//! [`Appearance::random`]. Like every top-level key it goes before the
//! file's first table (next to `name`).
//!
//! The tools draw any world under another look by naming it: [`Look`]
//! (`none`, `random:SEED`, or a file holding an `[appearance]` table).

use nalgebra::Vector2;

use super::World;
use random::draw_random;

mod look;
mod parse;
mod random;
#[cfg(test)]
mod tests;
mod texture;
#[cfg(test)]
mod texture_tests;

pub use look::{Look, MAX_RANDOM_LOOKS};
pub(super) use parse::parse;
pub use texture::{Texture, Textures, MAX_TEXTURE_PX, MIN_TEXTURE_PX};

/// Smallest distance from a shadow caster's footprint to a path's edge.
pub const CASTER_CLEARANCE_M: f64 = 0.3;

/// How the world looks to the synthetic camera.
#[derive(Debug, Clone, PartialEq)]
pub struct Appearance {
    /// `Some(seed)` when drawn by `appearance = "random:SEED"`.
    pub random_seed: Option<u64>,
    pub sun: Sun,
    pub ground: Ground,
    pub camera: CameraLook,
    pub shadow_casters: Vec<ShadowCaster>,
    /// Texture images of the ground (none by default).
    pub textures: Textures,
}

/// Sun position and sky.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sun {
    /// Compass bearing toward the sun, degrees clockwise from north.
    pub azimuth_deg: f64,
    pub elevation_deg: f64,
    /// 0 clear sun .. 1 heavy overcast.
    pub overcast: f64,
}

/// Ground colours and texture.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ground {
    pub grass_rgb: [u8; 3],
    pub gravel_rgb: [u8; 3],
    pub texture_scale: f64,
    pub edge_raggedness: f64,
    pub patch_density: f64,
    pub patch_size_m: f64,
}

/// Camera response.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CameraLook {
    pub exposure_gain: f64,
    pub gain_noise: f64,
    pub vignetting: f64,
    pub white_balance_drift: f64,
    /// Auto-exposure time constant, seconds; 0: fixed exposure.
    pub auto_exposure_lag_s: f64,
    /// Largest camera pitch per frame, degrees.
    pub tilt_deg: f64,
}

/// An object whose hard shadow falls on the ground.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ShadowCaster {
    /// A canopy disc of `radius_m` at `height_m` on a pole at `at`.
    Tree {
        at: Vector2<f64>,
        height_m: f64,
        radius_m: f64,
    },
    /// A box on the ground centred at `at`, its length along `azimuth_deg`.
    Hedge {
        at: Vector2<f64>,
        length_m: f64,
        width_m: f64,
        height_m: f64,
        azimuth_deg: f64,
    },
}

/// Mean grass colour of the built-in look.
pub const DEFAULT_GRASS_RGB: [u8; 3] = [0x46, 0x78, 0x2e];
/// Mean gravel colour of the built-in look.
pub const DEFAULT_GRAVEL_RGB: [u8; 3] = [0xa8, 0x98, 0x7c];

impl Default for Appearance {
    /// The built-in look, with no shadow casters.
    fn default() -> Self {
        Appearance {
            random_seed: None,
            sun: Sun {
                azimuth_deg: 180.0,
                elevation_deg: 45.0,
                overcast: 0.5,
            },
            ground: Ground {
                grass_rgb: DEFAULT_GRASS_RGB,
                gravel_rgb: DEFAULT_GRAVEL_RGB,
                texture_scale: 1.0,
                edge_raggedness: 1.0,
                patch_density: 0.0,
                patch_size_m: 0.6,
            },
            camera: CameraLook {
                exposure_gain: 1.0,
                gain_noise: 0.03,
                vignetting: 0.22,
                white_balance_drift: 0.0,
                auto_exposure_lag_s: 0.0,
                tilt_deg: 0.0,
            },
            shadow_casters: Vec::new(),
            textures: Textures::default(),
        }
    }
}

impl Appearance {
    /// The look `appearance = "random:SEED"` gives `world` (see the
    /// distribution in [`random`]).
    pub fn random(seed: u64, world: &World) -> Appearance {
        draw_random(seed, world)
    }
}

impl ShadowCaster {
    /// Points of the footprint, at most 0.25 m apart (a tree: its trunk).
    pub fn footprint(&self) -> Vec<Vector2<f64>> {
        match *self {
            ShadowCaster::Tree { at, .. } => vec![at],
            ShadowCaster::Hedge {
                at,
                length_m,
                width_m,
                azimuth_deg,
                ..
            } => {
                let yaw = crate::geometry::azimuth_to_yaw(azimuth_deg);
                let (u, v) = (
                    Vector2::new(yaw.cos(), yaw.sin()),
                    Vector2::new(-yaw.sin(), yaw.cos()),
                );
                let (nl, nw) = (
                    (length_m / 0.25).ceil() as usize,
                    (width_m / 0.25).ceil() as usize,
                );
                let mut pts = Vec::with_capacity((nl + 1) * (nw + 1));
                for i in 0..=nl {
                    for j in 0..=nw {
                        let a = (i as f64 / nl as f64 - 0.5) * length_m;
                        let b = (j as f64 / nw as f64 - 0.5) * width_m;
                        pts.push(at + u * a + v * b);
                    }
                }
                pts
            }
        }
    }

    /// Smallest distance from the footprint to a path's edge (negative on a
    /// path); `None` for a world without paths.
    pub fn clearance_m(&self, world: &World) -> Option<f64> {
        if world.paths.is_empty() {
            return None;
        }
        let edge = |p: Vector2<f64>| {
            let paths = (world.paths.iter())
                .map(|q| super::polyline_distance(&q.points, p).0 - 0.5 * q.width_m)
                .fold(f64::INFINITY, f64::min);
            let discs = (0..world.crossings.len())
                .map(|c| (p - world.crossings[c].at).norm() - world.crossing_radius_m(c))
                .fold(f64::INFINITY, f64::min);
            paths.min(discs)
        };
        self.footprint().into_iter().map(edge).reduce(f64::min)
    }
}
