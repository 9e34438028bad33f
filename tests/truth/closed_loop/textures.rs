//! Ground from texture images (issue 31): a world whose grass and gravel
//! are PNG files this test writes, not the renderer's procedural ground,
//! mapped by the whole stepped pipeline with real vision and scored against
//! the world's ground truth.

use std::path::Path;

use vtm_explorer::StrategyKind;
use vtm_lab::stepped::{self, RunConfig};
use vtm_world::{CameraModel, World};

/// A deterministic 64-bit mix (splitmix64's finaliser).
fn mix(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// Uniform in `-half..=half` from `(x, y, k)`.
fn jitter(x: u32, y: u32, k: u64, half: i32) -> i32 {
    let h = mix(((x as u64) << 32 | y as u64) ^ k.wrapping_mul(0x9e37_79b9_7f4a_7c15));
    (h % (2 * half as u64 + 1)) as i32 - half
}

fn px(base: [i32; 3], d: [i32; 3]) -> image::Rgb<u8> {
    image::Rgb(std::array::from_fn(|i| {
        (base[i] + d[i]).clamp(0, 255) as u8
    }))
}

/// Lawn: blades as short vertical streaks and dry, yellowish blotches;
/// darker and more varied than the renderer's procedural grass.
fn grass(w: u32) -> image::RgbImage {
    image::RgbImage::from_fn(w, w, |x, y| {
        let blade = jitter(x, y / 4, 1, 24);
        let f = std::f64::consts::TAU / w as f64;
        let dry = (12.0 * ((x as f64 * f).sin() * (2.0 * y as f64 * f).cos())).max(0.0) as i32;
        px([58, 104, 38], [blade / 2 + dry, blade + dry / 2, blade / 3])
    })
}

/// Gravel: grains of 2 x 2 pixels, some dark stones and pale pebbles.
fn gravel(w: u32) -> image::RgbImage {
    image::RgbImage::from_fn(w, w, |x, y| {
        let (gx, gy) = (x / 2, y / 2);
        let mut g = jitter(gx, gy, 2, 26);
        match mix((gx as u64) << 20 ^ gy as u64 ^ 77) % 14 {
            0 => g -= 55,
            1 => g += 35,
            _ => {}
        }
        let tint = jitter(gx, gy, 3, 8);
        px([172, 158, 132], [g + tint, g, g - tint])
    })
}

/// The shipped `minimal` world with its grass and gravel from [`grass`] and
/// [`gravel`], written into `dir` beside the images and loaded from there.
fn textured_minimal(dir: &Path) -> World {
    grass(128).save(dir.join("lawn.png")).unwrap();
    gravel(96).save(dir.join("gravel.png")).unwrap();
    let shipped = concat!(env!("CARGO_MANIFEST_DIR"), "/../worlds/minimal.toml");
    let text = std::fs::read_to_string(shipped).unwrap();
    let file = dir.join("minimal-textured.toml");
    let ground = "\n[appearance.ground]\ngrass_texture = \"lawn.png\"\n\
                  gravel_texture = \"gravel.png\"\ntexture_tile_m = 0.6\n";
    std::fs::write(&file, text + ground).unwrap();
    World::load(&file).unwrap_or_else(|e| panic!("{e}"))
}

/// The camera sees the images: a frame differs from the procedural world's
/// (the built-in look) in most of its pixels.
#[test]
fn a_world_with_png_grass_and_gravel_renders_from_the_images() {
    let dir = tempfile::tempdir().unwrap();
    let w = textured_minimal(dir.path());
    let t = &w.appearance.as_ref().unwrap().textures;
    assert_eq!(t.grass.as_ref().map(|g| g.width_px), Some(128));
    let plain = World {
        appearance: None,
        ..w.clone()
    };
    let cam = CameraModel::default();
    let pose = w.start_pose();
    let frame = |world: &World| {
        let r = vtm_render::Renderer::new(world, &cam, 3);
        let mut f = vec![0u8; 640 * 480 * 3];
        r.render_into(&pose, 0, &mut f);
        f
    };
    let (a, b) = (frame(&w), frame(&plain));
    let differ = a.chunks(3).zip(b.chunks(3)).filter(|(p, q)| p != q).count();
    assert!(differ > 640 * 480 / 4, "only {differ} pixels differ");
}

/// The whole pipeline (camera frames rendered from the images, GeNav,
/// explorer) maps the textured world completely and correctly.
#[test]
fn vision_maps_a_world_whose_ground_comes_from_png_files() {
    let dir = tempfile::tempdir().unwrap();
    let w = textured_minimal(dir.path());
    let mut cfg = RunConfig::new(StrategyKind::Default, 1);
    cfg.max_sim_s = 900.0;
    let out = stepped::run(&w, &CameraModel::default(), &cfg);
    assert!(out.complete, "not complete after {} s", out.sim_s);
    assert!(out.score.correct, "{:?}", out.score.reasons);
    assert!(
        out.reports.iter().all(|r| r.distance_m < 1.5),
        "{:?}",
        out.reports
    );
}
