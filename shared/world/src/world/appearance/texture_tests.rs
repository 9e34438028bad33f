//! Texture images in `[appearance.ground]` against the format's rules: read
//! relative to the world file (or a look file), pixels as written, and every
//! bad file or key refused with its line and what to do.

use std::path::Path;

use super::*;
use crate::error::WorldErrorKind;
use crate::world::World;

use super::tests::TINY;

/// A 16 x 8 image whose pixel (x, y) is `[x, y, 200]`.
fn write_png(path: &Path, w: u32, h: u32) {
    image::RgbImage::from_fn(w, h, |x, y| image::Rgb([x as u8, y as u8, 200]))
        .save(path)
        .unwrap();
}

/// `TINY` plus `ground` as its `[appearance.ground]` body, written to
/// `dir/world.toml` and loaded from there.
fn load_in(dir: &Path, ground: &str) -> Result<World, crate::error::WorldError> {
    let path = dir.join("world.toml");
    std::fs::write(&path, format!("{TINY}[appearance.ground]\n{ground}")).unwrap();
    World::load(&path)
}

/// Line (1-based) of `key` in a file [`load_in`] wrote with `ground`.
fn line_of(ground: &str, key: &str) -> usize {
    TINY.lines().count() + 2 + ground.lines().position(|l| l.starts_with(key)).unwrap()
}

#[test]
fn a_texture_beside_the_world_file_is_read_with_its_pixels() {
    let dir = tempfile::tempdir().unwrap();
    write_png(&dir.path().join("grass.png"), 16, 8);
    std::fs::create_dir(dir.path().join("tex")).unwrap();
    write_png(&dir.path().join("tex/gravel.png"), 8, 12);
    let w = load_in(
        dir.path(),
        "grass_texture = \"grass.png\"\ngravel_texture = \"tex/gravel.png\"\ntexture_tile_m = 0.5\n",
    )
    .unwrap();
    let t = &w.appearance.as_ref().unwrap().textures;
    let g = t.grass.as_ref().unwrap();
    assert_eq!((g.width_px, g.height_px, g.rgb.len()), (16, 8, 128));
    assert_eq!(g.file, Path::new("grass.png"));
    // Row-major, row 0 the image's top row.
    assert_eq!(g.rgb[0], [0, 0, 200]);
    assert_eq!(g.rgb[16 * 3 + 5], [5, 3, 200]);
    let p = t.gravel.as_ref().unwrap();
    assert_eq!((p.width_px, p.height_px), (8, 12));
    assert_eq!(t.tile_m, 0.5);
    // Without textures the ground is procedural, one image per metre.
    let plain = load_in(dir.path(), "").unwrap();
    assert_eq!(
        plain.appearance.unwrap().textures,
        Textures {
            grass: None,
            gravel: None,
            tile_m: 1.0
        }
    );
}

#[test]
fn bad_texture_files_and_keys_are_refused_at_their_line() {
    let dir = tempfile::tempdir().unwrap();
    write_png(&dir.path().join("tiny.png"), 4, 4);
    write_png(&dir.path().join("ok.png"), 16, 16);
    std::fs::write(dir.path().join("text.png"), "not an image").unwrap();
    for (ground, key, says, kind) in [
        (
            "grass_texture = \"missing.png\"\n",
            "grass_texture",
            "cannot open",
            WorldErrorKind::Io,
        ),
        (
            "gravel_texture = \"text.png\"\n",
            "gravel_texture",
            "PNG or JPEG",
            WorldErrorKind::Io,
        ),
        (
            "grass_texture = \"tiny.png\"\n",
            "grass_texture",
            "8..=4096",
            WorldErrorKind::Io,
        ),
        (
            "grass = \"#46782e\"\ngrass_texture = \"ok.png\"\n",
            "grass_texture",
            "not both",
            WorldErrorKind::Invalid,
        ),
        (
            "texture_tile_m = 2.0\n",
            "texture_tile_m",
            "none is given",
            WorldErrorKind::Invalid,
        ),
        (
            "grass_texture = \"ok.png\"\ntexture_tile_m = 50.0\n",
            "texture_tile_m",
            "0.1..=20",
            WorldErrorKind::Invalid,
        ),
    ] {
        let e = load_in(dir.path(), ground).unwrap_err();
        assert_eq!(e.line, Some(line_of(ground, key)), "{ground}: {e}");
        assert!(e.message.contains(key) && e.message.contains(says), "{e}");
        assert_eq!(e.kind, kind, "{e}");
        assert_eq!(
            e.file.as_deref(),
            Some(dir.path().join("world.toml").as_path())
        );
    }
}

#[test]
fn a_look_file_names_its_textures_relative_to_itself() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::create_dir(dir.path().join("looks")).unwrap();
    write_png(&dir.path().join("looks/lawn.png"), 16, 16);
    let look_file = dir.path().join("looks/lawn.toml");
    std::fs::write(
        &look_file,
        "[appearance.ground]\ngrass_texture = \"lawn.png\"\n",
    )
    .unwrap();
    let world = World::from_toml_str(TINY).unwrap();
    let a = Look::File(look_file)
        .appearance_for(&world)
        .unwrap()
        .unwrap();
    assert_eq!(a.textures.grass.unwrap().width_px, 16);
}
