//! Renderer throughput on one core: `cargo bench -p vtm-render --bench render`.
//!
//! Renders the middle world from several poses (on a path, at a crossing, at
//! the base, looking across grass) and prints frames/s and ms/frame for each.
//! The target is at least 200 frames/s in a release build.

use std::hint::black_box;
use std::time::{Duration, Instant};
use vtm_render::Renderer;
use vtm_world::{CameraModel, Pose2, World};

fn main() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../worlds/middle.toml");
    let world = World::load(std::path::Path::new(path)).expect("worlds/middle.toml loads");
    let camera = CameraModel::default();
    let t0 = Instant::now();
    let r = Renderer::new(&world, &camera, 7);
    println!(
        "Renderer::new(middle): {:.1} ms",
        t0.elapsed().as_secs_f64() * 1e3
    );
    let e = world.exits(1)[0];
    let b = world.crossings[world.base.crossing].at;
    let c1 = world.crossings[1].at;
    let poses = [
        ("start pose", world.start_pose()),
        (
            "crossing B",
            Pose2::new(c1.x, c1.y, vtm_world::azimuth_to_yaw(e.azimuth_deg)),
        ),
        ("base", Pose2::new(b.x - 2.0, b.y, 0.0)),
        ("grass", Pose2::new(b.x - 6.0, b.y - 6.0, 2.0)),
    ];
    let mut frame = vec![0u8; r.frame_len()];
    let mut worst: f64 = f64::INFINITY;
    for (name, pose) in poses {
        // Warm up, then render for at least a second.
        for k in 0..5 {
            r.render_into(&pose, k, &mut frame);
        }
        let start = Instant::now();
        let mut n = 0u64;
        while start.elapsed() < Duration::from_secs(1) {
            r.render_into(black_box(&pose), n, black_box(&mut frame));
            n += 1;
        }
        let secs = start.elapsed().as_secs_f64();
        let fps = n as f64 / secs;
        worst = worst.min(fps);
        println!(
            "{name:>12}: {fps:7.1} frames/s  {:6.3} ms/frame  ({n} frames)",
            1e3 * secs / n as f64
        );
    }
    println!("slowest pose: {worst:.1} frames/s (target >= 200)");
}
