//! Reading the `[appearance]` table: the on-disk form, line lookup for
//! errors, and the range check of every key (the ranges are documented in
//! [`super`]).

use std::path::Path;

use nalgebra::Vector2;
use serde::Deserialize;

use super::texture::{textures_of, RawTextures, Textures};
use super::{Appearance, CameraLook, Ground, ShadowCaster, Sun, CASTER_CLEARANCE_M};
use crate::error::{WorldError, WorldErrorKind};
use crate::world::World;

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
    grass_texture: Option<String>,
    gravel_texture: Option<String>,
    texture_tile_m: Option<f64>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawCamera {
    exposure_gain: Option<f64>,
    gain_noise: Option<f64>,
    vignetting: Option<f64>,
    white_balance_drift: Option<f64>,
    auto_exposure_lag_s: Option<f64>,
    tilt_deg: Option<f64>,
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

pub(super) fn invalid(text: &str, header: &str, n: usize, key: &str, msg: String) -> WorldError {
    let mut e = WorldError::new(WorldErrorKind::Invalid, msg).for_item(header.to_string());
    e.line = line_of(text, header, n, Some(key)).or_else(|| line_of(text, "[appearance]", 0, None));
    e
}

/// Where a key lives, for error messages: its table header and occurrence.
pub(super) struct At<'a> {
    pub(super) text: &'a str,
    pub(super) header: &'a str,
    pub(super) n: usize,
}

impl At<'_> {
    /// `v` (default `default`) checked against `lo..=hi`.
    pub(super) fn ranged(
        &self,
        key: &str,
        v: Option<f64>,
        default: f64,
        lo: f64,
        hi: f64,
    ) -> Result<f64, WorldError> {
        let hint = format!(" or leave it out (default {default})");
        self.within(key, v.unwrap_or(default), lo, hi, &hint)
    }

    /// A key without a default: present and within `lo..=hi`.
    fn required(&self, key: &str, v: Option<f64>, lo: f64, hi: f64) -> Result<f64, WorldError> {
        let Some(x) = v else {
            return Err(invalid(
                self.text,
                self.header,
                self.n,
                "kind",
                format!("this shadow caster needs {key} ({lo}..={hi})"),
            ));
        };
        self.within(key, x, lo, hi, "")
    }

    /// `x` if within `lo..=hi`, else an error at `key`'s line ending in `hint`.
    fn within(&self, key: &str, x: f64, lo: f64, hi: f64, hint: &str) -> Result<f64, WorldError> {
        if x.is_finite() && (lo..=hi).contains(&x) {
            return Ok(x);
        }
        Err(invalid(
            self.text,
            self.header,
            self.n,
            key,
            format!("{key} = {x} is outside {lo}..={hi}; set it within that range{hint}"),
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
        crate::world::load::parse_color(s).ok_or_else(|| {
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
/// (`text` for line numbers, `dir` the file's directory, which texture
/// images are named relative to; `None`: the current directory); `None`
/// when the file has none.
pub(crate) fn parse(
    value: Option<toml::Value>,
    text: &str,
    world: &World,
    dir: Option<&Path>,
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
        textures: textures_in(&raw.ground, text, dir)?,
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

fn textures_in(r: &RawGround, text: &str, dir: Option<&Path>) -> Result<Textures, WorldError> {
    let raw = RawTextures {
        grass: r.grass_texture.as_deref(),
        gravel: r.gravel_texture.as_deref(),
        tile_m: r.texture_tile_m,
        grass_rgb_given: r.grass.is_some(),
        gravel_rgb_given: r.gravel.is_some(),
    };
    let at = At {
        text,
        header: "[appearance.ground]",
        n: 0,
    };
    textures_of(&raw, &at, dir)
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
        auto_exposure_lag_s: at.ranged(
            "auto_exposure_lag_s",
            r.auto_exposure_lag_s,
            d.auto_exposure_lag_s,
            0.0,
            5.0,
        )?,
        tilt_deg: at.ranged("tilt_deg", r.tilt_deg, d.tilt_deg, 0.0, 3.0)?,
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
    let caster = caster_shape(r, &at)?;
    match caster.clearance_m(world) {
        Some(d) if d < CASTER_CLEARANCE_M => Err(invalid(
            text,
            at.header,
            n,
            "at",
            format!(
                "this {} stands {d:.2} m from a path's edge (at least {CASTER_CLEARANCE_M} m): \
                 move it onto the grass",
                r.kind
            ),
        )),
        _ => Ok(caster),
    }
}

/// The caster a `[[appearance.shadow_caster]]` describes, its keys checked.
fn caster_shape(r: &RawCaster, at: &At<'_>) -> Result<ShadowCaster, WorldError> {
    let pos = Vector2::new(r.at[0], r.at[1]);
    let unused = |keys: &[(&str, bool)]| match keys.iter().find(|(_, set)| *set) {
        Some((k, _)) => Err(invalid(
            at.text,
            at.header,
            at.n,
            k,
            format!("a {} shadow caster has no {k}; remove it", r.kind),
        )),
        None => Ok(()),
    };
    match r.kind.as_str() {
        "tree" => {
            unused(&[
                ("length_m", r.length_m.is_some()),
                ("width_m", r.width_m.is_some()),
                ("azimuth_deg", r.azimuth_deg.is_some()),
            ])?;
            Ok(ShadowCaster::Tree {
                at: pos,
                height_m: at.required("height_m", Some(r.height_m), 1.0, 30.0)?,
                radius_m: at.required("radius_m", r.radius_m, 0.3, 8.0)?,
            })
        }
        "hedge" => {
            unused(&[("radius_m", r.radius_m.is_some())])?;
            Ok(ShadowCaster::Hedge {
                at: pos,
                length_m: at.required("length_m", r.length_m, 0.5, 40.0)?,
                width_m: at.required("width_m", r.width_m, 0.2, 4.0)?,
                height_m: at.required("height_m", Some(r.height_m), 0.3, 6.0)?,
                azimuth_deg: at.azimuth(
                    "azimuth_deg",
                    Some(at.required("azimuth_deg", r.azimuth_deg, 0.0, 360.0)?),
                    0.0,
                )?,
            })
        }
        k => Err(invalid(
            at.text,
            at.header,
            at.n,
            "kind",
            format!("kind = {k:?}: a shadow caster is \"tree\" or \"hedge\""),
        )),
    }
}
