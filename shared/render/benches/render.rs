//! Renderer throughput on one core: `cargo bench -p vtm-render --bench render`.
//!
//! Renders the middle world from several poses (on a path, at a crossing, at
//! the base, looking across grass) and prints frames/s and ms/frame for each,
//! in the built-in look, under the random appearance `random:3`, and with
//! grass and gravel from texture images (256 x 256 pixels per metre, made
//! here).
//! The target is at least 200 frames/s in a release build.

use std::hint::black_box;
use std::time::{Duration, Instant};
use vtm_render::Renderer;
use vtm_world::world::appearance::{Texture, Textures};
use vtm_world::world::Appearance;
use vtm_world::{CameraModel, Pose2, World};

/// CPU time of this thread: the machine is shared, so frames per CPU-second
/// is the one-core figure; wall-clock frames/s is printed too.
fn thread_cpu_s() -> f64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: clock_gettime writes into the timespec we pass.
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    if rc != 0 {
        return f64::NAN;
    }
    ts.tv_sec as f64 + ts.tv_nsec as f64 * 1e-9
}

fn main() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../worlds/middle.toml");
    let world = World::load(std::path::Path::new(path)).expect("worlds/middle.toml loads");
    let builtin = bench_world(&world);
    let look = Appearance::random(3, &world);
    let casters = look.shadow_casters.len();
    let lit = World {
        appearance: Some(look),
        ..world
    };
    let random = bench_world(&lit);
    let textured = bench_world(&World {
        appearance: Some(textured()),
        ..lit
    });
    println!("slowest pose: {builtin:.1} frames/s per CPU-second on one core (target >= 200)");
    println!("slowest pose under random:3 ({casters} shadow casters): {random:.1} frames/s");
    println!("slowest pose with texture images: {textured:.1} frames/s");
}

/// The built-in look with grass and gravel from two 256 x 256 images.
fn textured() -> Appearance {
    let image = |k: u32, base: [u8; 3]| {
        let rgb: Vec<[u8; 3]> = (0..256 * 256u32)
            .map(|i| {
                let h = (i.wrapping_mul(0x9e37_79b9) ^ k).rotate_left(13) % 41;
                base.map(|c| (c as u32 + h).saturating_sub(20).min(255) as u8)
            })
            .collect();
        Some(Texture {
            file: format!("bench-{k}.png").into(),
            width_px: 256,
            height_px: 256,
            rgb: rgb.into(),
        })
    };
    Appearance {
        textures: Textures {
            grass: image(1, [64, 110, 40]),
            gravel: image(2, [170, 156, 128]),
            tile_m: 1.0,
        },
        ..Appearance::default()
    }
}

/// Frames per CPU-second at the slowest of the poses.
fn bench_world(world: &World) -> f64 {
    let camera = CameraModel::default();
    let t0 = Instant::now();
    let r = Renderer::new(world, &camera, 7);
    println!(
        "Renderer::new(middle, appearance: {}): {:.1} ms",
        world.appearance.is_some(),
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
        let cpu0 = thread_cpu_s();
        let mut n = 0u64;
        while start.elapsed() < Duration::from_secs(2) {
            r.render_into(black_box(&pose), n, black_box(&mut frame));
            n += 1;
        }
        let cpu = thread_cpu_s() - cpu0;
        let wall = start.elapsed().as_secs_f64();
        let fps = n as f64 / cpu;
        worst = worst.min(fps);
        println!(
            "{name:>12}: {fps:7.1} frames/s  {:6.3} ms/frame (CPU time)   wall {:7.1} frames/s  ({n} frames)",
            1e3 * cpu / n as f64,
            n as f64 / wall
        );
    }
    worst
}
