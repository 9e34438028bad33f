//! Worlds without an `[appearance]` table look exactly as before the
//! appearance model existed: frames of every shipped world (`worlds/*.toml`)
//! at fixed poses, seeds and frame numbers hash to digests computed on the
//! renderer before the appearance model (main at 73b75ac).

use vtm_render::Renderer;
use vtm_world::{CameraModel, Pose2, World};

/// FNV-1a, 64 bits: an independent, fixed digest of frame bytes.
fn fnv1a(h: &mut u64, bytes: &[u8]) {
    for &b in bytes {
        *h ^= b as u64;
        *h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
}

/// Digest of frames of `name` from its start pose, each crossing (looking
/// along its first exit) and a grass pose, for two seeds.
fn digest(name: &str) -> u64 {
    let p = format!("{}/../../worlds/{name}.toml", env!("CARGO_MANIFEST_DIR"));
    let world = World::load(std::path::Path::new(&p)).unwrap();
    assert!(
        world.appearance.is_none(),
        "{name} has no [appearance] table"
    );
    let cam = CameraModel::default();
    let mut poses = vec![world.start_pose()];
    for (i, c) in world.crossings.iter().enumerate().take(3) {
        let e = world.exits(i)[0];
        poses.push(Pose2::new(
            c.at.x,
            c.at.y,
            vtm_world::azimuth_to_yaw(e.azimuth_deg),
        ));
    }
    let b = world.crossings[world.base.crossing].at;
    poses.push(Pose2::new(b.x - 1.5, b.y + 0.4, 0.3));
    let mut h = 0xcbf2_9ce4_8422_2325u64;
    for seed in [1u64, 7] {
        let r = Renderer::new(&world, &cam, seed);
        let mut frame = vec![0u8; r.frame_len()];
        for (k, pose) in poses.iter().enumerate() {
            r.render_into(pose, 3 + 17 * k as u64, &mut frame);
            fnv1a(&mut h, &frame);
        }
    }
    h
}

#[test]
fn shipped_worlds_render_as_before_the_appearance_model() {
    let pinned: [(&str, u64); 6] = [
        ("default", 0x765e56045738c3ae),
        ("large", 0x5951b2b70924a736),
        ("middle", 0x41bc1e023b8912e3),
        ("minimal", 0xd6fa70780ce722b1),
        ("rosarium", 0x15b2c15a850dc1d8),
        ("small", 0x17624fda65b17f43),
    ];
    for (name, want) in pinned {
        let d = digest(name);
        assert_eq!(d, want, "{name}: frames changed (digest 0x{d:016x})");
    }
}
