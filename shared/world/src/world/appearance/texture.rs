//! Ground texture images: `grass_texture`, `gravel_texture` and
//! `texture_tile_m` of `[appearance.ground]` (documented in [`super`]), read
//! and checked when the world loads, so that rendering never touches a file.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use super::parse::{invalid, At};
use crate::error::{WorldError, WorldErrorKind};

/// Smallest side of a texture image, pixels.
pub const MIN_TEXTURE_PX: usize = 8;
/// Largest side of a texture image, pixels.
pub const MAX_TEXTURE_PX: usize = 4096;

/// One decoded texture image.
#[derive(Debug, Clone, PartialEq)]
pub struct Texture {
    /// The file as the world names it (relative to the world file's
    /// directory when it is not absolute).
    pub file: PathBuf,
    pub width_px: usize,
    pub height_px: usize,
    /// Row-major RGB pixels, row 0 the image's top (north) edge.
    pub rgb: Arc<[[u8; 3]]>,
}

/// The ground's texture images; `None`: that surface is procedural.
#[derive(Debug, Clone, PartialEq)]
pub struct Textures {
    pub grass: Option<Texture>,
    pub gravel: Option<Texture>,
    /// Side of the square of ground one image covers, metres.
    pub tile_m: f64,
}

impl Default for Textures {
    /// No textures, one image per metre.
    fn default() -> Self {
        Textures {
            grass: None,
            gravel: None,
            tile_m: 1.0,
        }
    }
}

impl Texture {
    /// Decodes the image at `path` (PNG or JPEG); `file` is the name the
    /// world gave it. Errors say what is wrong with the file.
    pub fn read(path: &Path, file: &Path) -> Result<Texture, String> {
        let img = image::ImageReader::open(path)
            .map_err(|e| format!("cannot open {}: {e}", path.display()))?
            .with_guessed_format()
            .map_err(|e| format!("cannot read {}: {e}", path.display()))?
            .decode()
            .map_err(|e| {
                format!(
                    "cannot decode {}: {e}; give a PNG or JPEG image",
                    path.display()
                )
            })?
            .to_rgb8();
        let (w, h) = (img.width() as usize, img.height() as usize);
        let ok = MIN_TEXTURE_PX..=MAX_TEXTURE_PX;
        if !ok.contains(&w) || !ok.contains(&h) {
            return Err(format!(
                "{} is {w}x{h} pixels; a texture's sides are {MIN_TEXTURE_PX}..={MAX_TEXTURE_PX} \
                 pixels",
                path.display()
            ));
        }
        let rgb: Vec<[u8; 3]> = img.pixels().map(|p| p.0).collect();
        Ok(Texture {
            file: file.to_path_buf(),
            width_px: w,
            height_px: h,
            rgb: rgb.into(),
        })
    }
}

/// The raw texture keys of `[appearance.ground]`.
pub(super) struct RawTextures<'a> {
    pub(super) grass: Option<&'a str>,
    pub(super) gravel: Option<&'a str>,
    pub(super) tile_m: Option<f64>,
    /// Whether the procedural colours `grass` and `gravel` are given.
    pub(super) grass_rgb_given: bool,
    pub(super) gravel_rgb_given: bool,
}

/// The textures `raw` names, read relative to `dir` (the world file's
/// directory; `None`: the current directory).
pub(super) fn textures_of(
    raw: &RawTextures<'_>,
    at: &At<'_>,
    dir: Option<&Path>,
) -> Result<Textures, WorldError> {
    let d = Textures::default();
    let tile_m = at.ranged("texture_tile_m", raw.tile_m, d.tile_m, 0.1, 20.0)?;
    if raw.tile_m.is_some() && raw.grass.is_none() && raw.gravel.is_none() {
        return Err(at_key(
            at,
            "texture_tile_m",
            "texture_tile_m scales texture images, and none is given: add grass_texture or \
             gravel_texture, or remove it"
                .into(),
        ));
    }
    let one = |key: &str, colour: &str, file: Option<&str>, colour_given: bool| {
        let Some(file) = file else { return Ok(None) };
        if colour_given {
            return Err(at_key(
                at,
                key,
                format!("{key} replaces the {colour} colour: give {colour} or {key}, not both"),
            ));
        }
        let written = PathBuf::from(file);
        let path = match dir {
            Some(d) if written.is_relative() => d.join(&written),
            _ => written.clone(),
        };
        Texture::read(&path, &written).map(Some).map_err(|m| {
            let mut e = at_key(at, key, format!("{key}: {m}"));
            e.kind = WorldErrorKind::Io;
            e
        })
    };
    Ok(Textures {
        grass: one("grass_texture", "grass", raw.grass, raw.grass_rgb_given)?,
        gravel: one("gravel_texture", "gravel", raw.gravel, raw.gravel_rgb_given)?,
        tile_m,
    })
}

fn at_key(at: &At<'_>, key: &str, msg: String) -> WorldError {
    invalid(at.text, at.header, at.n, key, msg)
}
