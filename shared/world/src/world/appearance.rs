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
//!
//! [appearance.camera]
//! exposure_gain = 1.0      # overall exposure, 0.5..=2                       (default 1)
//! gain_noise = 0.03        # per-frame exposure jitter, +- fraction, 0..=0.2 (default 0.03)
//! vignetting = 0.22        # brightness lost at the image corners, 0..=0.6   (default 0.22)
//! white_balance_drift = 0.05 # slow red/blue gain drift, +- fraction, 0..=0.2 (default 0)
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
//! `appearance = "random:SEED"` (a string instead of the table) draws every
//! key from a seeded distribution of plausible outdoor looks: see
//! [`Appearance::random`].

use nalgebra::Vector2;
use serde::Deserialize;

use super::World;
use random::draw_random;

mod random;
use crate::error::{WorldError, WorldErrorKind};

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
            },
            shadow_casters: Vec::new(),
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

// ---------------------------------------------------------------------------
// On-disk form

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawAppearance {
    #[serde(default)]
    sun: RawSun,
    #[serde(default)]
    ground: RawGround,
    #[serde(default)]
    camera: RawCamera,
    #[serde(default)]
    shadow_caster: Vec<RawCaster>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSun {
    azimuth_deg: Option<f64>,
    elevation_deg: Option<f64>,
    overcast: Option<f64>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawGround {
    grass: Option<String>,
    gravel: Option<String>,
    texture_scale: Option<f64>,
    edge_raggedness: Option<f64>,
    patch_density: Option<f64>,
    patch_size_m: Option<f64>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawCamera {
    exposure_gain: Option<f64>,
    gain_noise: Option<f64>,
    vignetting: Option<f64>,
    white_balance_drift: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawCaster {
    kind: String,
    at: [f64; 2],
    height_m: f64,
    radius_m: Option<f64>,
    length_m: Option<f64>,
    width_m: Option<f64>,
    azimuth_deg: Option<f64>,
}

// ---------------------------------------------------------------------------
// Lines and errors

/// Line (1-based) of `key` in the `n`-th table headed `header`, else of the
/// header, else `None`.
fn line_of(text: &str, header: &str, n: usize, key: Option<&str>) -> Option<usize> {
    let lines: Vec<&str> = text.lines().collect();
    let is_header = |l: &str| {
        let t = l.trim_start();
        t.starts_with(header)
            && t[header.len()..]
                .trim_start()
                .chars()
                .next()
                .is_none_or(|c| c == '#')
    };
    let start = (0..lines.len()).filter(|&i| is_header(lines[i])).nth(n)?;
    let Some(key) = key else {
        return Some(start + 1);
    };
    let found = lines[start + 1..]
        .iter()
        .take_while(|l| !l.trim_start().starts_with('['))
        .position(|l| {
            let t = l.trim_start();
            t.starts_with(key) && t[key.len()..].trim_start().starts_with('=')
        });
    Some(start + 1 + found.map_or(0, |k| k + 1))
}

fn invalid(text: &str, header: &str, n: usize, key: &str, msg: String) -> WorldError {
    let mut e = WorldError::new(WorldErrorKind::Invalid, msg).for_item(header.to_string());
    e.line = line_of(text, header, n, Some(key)).or_else(|| line_of(text, "[appearance]", 0, None));
    e
}

/// Where a key lives, for error messages: its table header and occurrence.
struct At<'a> {
    text: &'a str,
    header: &'a str,
    n: usize,
}

impl At<'_> {
    /// `v` (default `default`) checked against `lo..=hi`.
    fn ranged(
        &self,
        key: &str,
        v: Option<f64>,
        default: f64,
        lo: f64,
        hi: f64,
    ) -> Result<f64, WorldError> {
        let x = v.unwrap_or(default);
        if x.is_finite() && (lo..=hi).contains(&x) {
            return Ok(x);
        }
        Err(invalid(
            self.text,
            self.header,
            self.n,
            key,
            format!("{key} = {x} is outside {lo}..={hi}; set it within that range or leave it out (default {default})"),
        ))
    }

    /// A compass angle in `[0, 360)`.
    fn azimuth(&self, key: &str, v: Option<f64>, default: f64) -> Result<f64, WorldError> {
        let x = self.ranged(key, v, default, 0.0, 360.0)?;
        if x < 360.0 {
            return Ok(x);
        }
        Err(invalid(
            self.text,
            self.header,
            self.n,
            key,
            format!("{key} = 360 is a compass angle in [0, 360); write 0"),
        ))
    }

    fn colour(
        &self,
        key: &str,
        v: &Option<String>,
        default: [u8; 3],
    ) -> Result<[u8; 3], WorldError> {
        let Some(s) = v else { return Ok(default) };
        super::load::parse_color(s).ok_or_else(|| {
            invalid(
                self.text,
                self.header,
                self.n,
                key,
                format!("{key} = {s:?} is not a colour; write #rrggbb, e.g. \"#46782e\""),
            )
        })
    }
}

// ---------------------------------------------------------------------------
// Parsing and checks

/// The appearance of `world` from the raw `appearance` value of its file
/// (`text` for line numbers); `None` when the file has none.
pub(super) fn parse(
    value: Option<toml::Value>,
    text: &str,
    world: &World,
) -> Result<Option<Appearance>, WorldError> {
    let Some(value) = value else { return Ok(None) };
    let raw: RawAppearance = match value {
        toml::Value::String(s) => return random_of(&s, text, world).map(Some),
        toml::Value::Table(t) => toml::Value::Table(t).try_into().map_err(|e: toml::de::Error| {
            let mut err = WorldError::new(
                WorldErrorKind::Invalid,
                format!("{}; the [appearance] keys are listed in the vtm-world/1 format (vtm_world::world::appearance)", e.message().trim()),
            )
            .for_item("[appearance]");
            err.line = line_of(text, "[appearance", 0, None);
            err
        })?,
        other => {
            return Err(invalid(text, "", 0, "appearance", format!("appearance = {other} must be a table [appearance] or \"random:SEED\"")));
        }
    };
    let app = Appearance {
        random_seed: None,
        sun: sun_of(&raw.sun, text)?,
        ground: ground_of(&raw.ground, text)?,
        camera: camera_of(&raw.camera, text)?,
        shadow_casters: (raw.shadow_caster.iter().enumerate())
            .map(|(n, c)| caster_of(c, n, text, world))
            .collect::<Result<_, _>>()?,
    };
    Ok(Some(app))
}

fn random_of(s: &str, text: &str, world: &World) -> Result<Appearance, WorldError> {
    let seed = s
        .strip_prefix("random:")
        .and_then(|n| n.trim().parse::<u64>().ok());
    match seed {
        Some(seed) => Ok(Appearance::random(seed, world)),
        None => {
            let mut e = WorldError::new(
                WorldErrorKind::Invalid,
                format!("appearance = {s:?}: write a table [appearance] or \"random:SEED\" with SEED a whole number, e.g. appearance = \"random:7\""),
            )
            .for_item("appearance");
            e.line = text
                .lines()
                .position(|l| l.trim_start().starts_with("appearance") && l.contains('='))
                .map(|i| i + 1);
            Err(e)
        }
    }
}

fn sun_of(r: &RawSun, text: &str) -> Result<Sun, WorldError> {
    let d = Appearance::default().sun;
    let at = At {
        text,
        header: "[appearance.sun]",
        n: 0,
    };
    Ok(Sun {
        azimuth_deg: at.azimuth("azimuth_deg", r.azimuth_deg, d.azimuth_deg)?,
        elevation_deg: at.ranged("elevation_deg", r.elevation_deg, d.elevation_deg, 5.0, 90.0)?,
        overcast: at.ranged("overcast", r.overcast, d.overcast, 0.0, 1.0)?,
    })
}

fn ground_of(r: &RawGround, text: &str) -> Result<Ground, WorldError> {
    let d = Appearance::default().ground;
    let at = At {
        text,
        header: "[appearance.ground]",
        n: 0,
    };
    Ok(Ground {
        grass_rgb: at.colour("grass", &r.grass, d.grass_rgb)?,
        gravel_rgb: at.colour("gravel", &r.gravel, d.gravel_rgb)?,
        texture_scale: at.ranged("texture_scale", r.texture_scale, d.texture_scale, 0.5, 2.0)?,
        edge_raggedness: at.ranged(
            "edge_raggedness",
            r.edge_raggedness,
            d.edge_raggedness,
            0.0,
            3.0,
        )?,
        patch_density: at.ranged("patch_density", r.patch_density, d.patch_density, 0.0, 0.3)?,
        patch_size_m: at.ranged("patch_size_m", r.patch_size_m, d.patch_size_m, 0.2, 3.0)?,
    })
}

fn camera_of(r: &RawCamera, text: &str) -> Result<CameraLook, WorldError> {
    let d = Appearance::default().camera;
    let at = At {
        text,
        header: "[appearance.camera]",
        n: 0,
    };
    Ok(CameraLook {
        exposure_gain: at.ranged("exposure_gain", r.exposure_gain, d.exposure_gain, 0.5, 2.0)?,
        gain_noise: at.ranged("gain_noise", r.gain_noise, d.gain_noise, 0.0, 0.2)?,
        vignetting: at.ranged("vignetting", r.vignetting, d.vignetting, 0.0, 0.6)?,
        white_balance_drift: at.ranged(
            "white_balance_drift",
            r.white_balance_drift,
            d.white_balance_drift,
            0.0,
            0.2,
        )?,
    })
}

fn caster_of(
    r: &RawCaster,
    n: usize,
    text: &str,
    world: &World,
) -> Result<ShadowCaster, WorldError> {
    let at = At {
        text,
        header: "[[appearance.shadow_caster]]",
        n,
    };
    let need = |key: &str, v: Option<f64>| {
        v.ok_or_else(|| {
            invalid(
                text,
                at.header,
                n,
                "kind",
                format!("a {} shadow caster needs {key}", r.kind),
            )
        })
    };
    let pos = Vector2::new(r.at[0], r.at[1]);
    let caster = match r.kind.as_str() {
        "tree" => ShadowCaster::Tree {
            at: pos,
            height_m: at.ranged("height_m", Some(r.height_m), 5.0, 1.0, 30.0)?,
            radius_m: at.ranged(
                "radius_m",
                Some(need("radius_m", r.radius_m)?),
                2.0,
                0.3,
                8.0,
            )?,
        },
        "hedge" => ShadowCaster::Hedge {
            at: pos,
            length_m: at.ranged(
                "length_m",
                Some(need("length_m", r.length_m)?),
                8.0,
                0.5,
                40.0,
            )?,
            width_m: at.ranged("width_m", Some(need("width_m", r.width_m)?), 1.0, 0.2, 4.0)?,
            height_m: at.ranged("height_m", Some(r.height_m), 1.8, 0.3, 6.0)?,
            azimuth_deg: at.azimuth(
                "azimuth_deg",
                Some(need("azimuth_deg", r.azimuth_deg)?),
                0.0,
            )?,
        },
        k => {
            return Err(invalid(
                text,
                at.header,
                n,
                "kind",
                format!("kind = {k:?}: a shadow caster is \"tree\" or \"hedge\""),
            ))
        }
    };
    if let Some(d) = caster
        .clearance_m(world)
        .filter(|&d| d < CASTER_CLEARANCE_M)
    {
        return Err(invalid(
            text,
            at.header,
            n,
            "at",
            format!("this {} stands {d:.2} m from a path's edge (at least {CASTER_CLEARANCE_M} m): move it onto the grass", r.kind),
        ));
    }
    Ok(caster)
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
