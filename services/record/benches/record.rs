//! What recording costs: `cargo bench -p vtm-record --bench record`.
//!
//! Renders 30 s of camera frames (450 at 15 Hz) driving along the first
//! path of `worlds/minimal.toml`, and records them, with the odometry,
//! compass and steering messages of the same time, into an in-memory MCAP
//! file as `vtm-record` does: raw (zstd and lz4) and JPEG (quality 80 and
//! 50). Prints, per mode, the recorder's CPU time per frame (this thread's
//! user + system time from `/proc/thread-self/stat`, so a shared machine's
//! other load is not counted; everything per frame included: conversion,
//! JPEG encoding, chunk compression) and the file size per minute.

use std::io::Cursor;
use std::time::Instant;

use vtm_record::channels::{self, ImageMode};
use vtm_record::writer::{Codec, McapSink, SinkOptions};
use vtm_render::Renderer;
use vtm_shared::payloads::{source_kind, CompassHeading, FrameHeader, Odometry, Steering};
use vtm_world::{CameraModel, Pose2, World};

const HZ: f64 = 15.0;
const FRAMES: usize = 450;

/// User + system CPU seconds of this thread (clock ticks of 10 ms: the
/// runs below take several seconds each).
fn thread_cpu_s() -> f64 {
    let stat = std::fs::read_to_string("/proc/thread-self/stat").unwrap_or_default();
    // Fields after the command name in parentheses: utime is the 14th, stime the 15th.
    let rest = stat.rsplit_once(')').map(|(_, r)| r).unwrap_or("");
    let f: Vec<&str> = rest.split_whitespace().collect();
    let tick = |i: usize| {
        f.get(i)
            .and_then(|v| v.parse::<f64>().ok())
            .unwrap_or(f64::NAN)
    };
    (tick(11) + tick(12)) / 100.0
}

fn frames() -> Vec<Vec<u8>> {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../worlds/minimal.toml");
    let world = World::load(std::path::Path::new(path)).expect("worlds/minimal.toml loads");
    let r = Renderer::new(&world, &CameraModel::default(), 7);
    let start = world.start_pose();
    // 0.3 m/s along the start heading.
    (0..FRAMES)
        .map(|i| {
            let d = 0.3 * i as f64 / HZ;
            let pose = Pose2 {
                east_m: start.east_m + d * start.yaw_rad.cos(),
                north_m: start.north_m + d * start.yaw_rad.sin(),
                yaw_rad: start.yaw_rad,
            };
            let mut f = vec![0u8; r.frame_len()];
            r.render_into(&pose, i as u64, &mut f);
            f
        })
        .collect()
}

fn record(frames: &[Vec<u8>], image: ImageMode, codec: Codec) -> (f64, f64, usize) {
    let opts = SinkOptions {
        image,
        codec,
        ..Default::default()
    };
    let wall = Instant::now();
    let cpu0 = thread_cpu_s();
    let mut sink = McapSink::new(Cursor::new(Vec::new()), opts).unwrap();
    for (i, px) in frames.iter().enumerate() {
        let t = (i as f64 / HZ * 1e9) as u64;
        let h = FrameHeader::rgb8(i as u64, t, source_kind::SIM);
        sink.write(&channels::frame_record(&h, px, t + 1_000_000, image).unwrap())
            .unwrap();
        // What comes with a frame: steering; odometry at 10 Hz, compass at 8.
        let s = Steering {
            seq: i as u64,
            time_ns: t,
            forward_mps: 0.3,
            ..Default::default()
        };
        sink.write(&channels::steering_record(&s, t + 2_000_000))
            .unwrap();
        if i % 3 != 2 {
            let o = Odometry {
                seq: i as u64,
                time_ns: t,
                x_m: 0.02 * i as f64,
                ..Default::default()
            };
            for r in channels::odometry_records(&o, t + 500_000) {
                sink.write(&r).unwrap();
            }
        }
        if i % 2 == 0 {
            let c = CompassHeading {
                seq: i as u64,
                time_ns: t,
                azimuth_deg: 90.0,
                ..Default::default()
            };
            sink.write(&channels::compass_record(&c, t + 700_000))
                .unwrap();
        }
    }
    let bytes = sink.finish().unwrap().into_inner().len();
    let cpu = thread_cpu_s() - cpu0;
    (cpu, wall.elapsed().as_secs_f64(), bytes)
}

fn main() {
    // `cargo bench` passes --bench; a plain `cargo test` of benches passes nothing.
    let t0 = Instant::now();
    let frames = frames();
    println!(
        "rendered {FRAMES} frames of minimal ({:.0} s at 15 Hz) in {:.1} s",
        FRAMES as f64 / HZ,
        t0.elapsed().as_secs_f64()
    );
    println!("| frames | chunks | CPU per frame | wall per frame | MB per minute |");
    println!("|---|---|---|---|---|");
    for (name, image, codec) in [
        ("raw RGB8", ImageMode::Raw, Codec::Zstd),
        ("raw RGB8", ImageMode::Raw, Codec::Lz4),
        ("JPEG 80", ImageMode::Jpeg { quality: 80 }, Codec::Zstd),
        ("JPEG 50", ImageMode::Jpeg { quality: 50 }, Codec::Zstd),
    ] {
        let (cpu, wall, bytes) = record(&frames, image, codec);
        let minutes = FRAMES as f64 / HZ / 60.0;
        println!(
            "| {name} | {codec:?} | {:.2} ms | {:.2} ms | {:.1} |",
            cpu * 1e3 / FRAMES as f64,
            wall * 1e3 / FRAMES as f64,
            bytes as f64 / 1e6 / minutes
        );
    }
}
