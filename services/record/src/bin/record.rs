//! `vtm-record`: subscribes to every topic and writes chunked, compressed
//! MCAP (see `vtm_record::channels` for the channel table). Frames are
//! recorded raw (`foxglove.RawImage`) or, with `--jpeg Q`, as
//! `foxglove.CompressedImage`; with `--map FILE` the explorer's `map.json`
//! is recorded at every update. `--profile ros2` writes ROS 2 messages in
//! CDR instead (see `vtm_record::ros2`), for `ros2 bag` and `rosbags`; its
//! camera info and camera mount come from `--camera-config`.
//!
//! Its memory is bounded by the chunk size; the open chunk is closed every
//! `--flush-ms`, so a SIGKILLed recorder leaves a file readable up to then.
//! A file that cannot be created or written (full disk, unwritable path)
//! is an error that stops the recorder (exit status 1), never the pipeline:
//! it only subscribes, and every topic's overflow is safe.

use std::fs::File;
use std::io::BufWriter;
use std::path::PathBuf;
use std::time::{Duration, Instant};

use anyhow::{Context, Result};
use clap::Parser;
use tracing::{error, info};

use vtm_geom::CameraModel;
use vtm_record::channels::{ImageMode, TopicSelection};
use vtm_record::profile::{Conversion, Profile};
use vtm_record::taps::{Frames, Taps};
use vtm_record::writer::{Codec, McapSink, SinkOptions};
use vtm_runtime::clock::LaunchClock;
use vtm_runtime::runtime::{create_node, init_logging, EventLoop, Flow, Shutdown};

/// Records every topic of a running pipeline into an MCAP file.
#[derive(Debug, Parser)]
#[command(name = "vtm-record", version, about)]
struct Args {
    /// The MCAP file to write (replaced if it exists).
    #[arg(long)]
    out: PathBuf,
    /// Record frames as JPEG of this quality (1-100) instead of raw RGB8
    /// (0: raw, as without it).
    #[arg(long, value_parser = clap::value_parser!(u8).range(0..=100))]
    jpeg: Option<u8>,
    /// The topics recorded: all, or a comma-separated list of topic names
    /// (camera/frame, vision/crossing, ..., explorer/map).
    #[arg(long, default_value = "all")]
    topics: TopicSelection,
    /// Chunk compression: zstd or lz4.
    #[arg(long, default_value = "zstd")]
    compression: Codec,
    /// Uncompressed size of a chunk, KiB (bounds the recorder's memory).
    #[arg(long, default_value_t = 4096)]
    chunk_kib: u64,
    /// Close the open chunk this often (real ms): what a SIGKILL may lose.
    #[arg(long, default_value_t = 1000)]
    flush_ms: u64,
    /// The explorer's map.json, recorded at every change (`explorer/map`).
    #[arg(long)]
    map: Option<PathBuf>,
    /// The recording's profile: foxglove (Foxglove schemas and JSON) or
    /// ros2 (ROS 2 messages in CDR, for ros2 bag and rosbags).
    #[arg(long, default_value = "foxglove")]
    profile: Profile,
    /// The camera calibration (format vtm-camera/1) the ros2 profile's
    /// camera info and camera mount come from; without it, the calibration
    /// shipped in launch/config/camera.toml.
    #[arg(long)]
    camera_config: Option<PathBuf>,
}

fn main() {
    init_logging();
    let args = Args::parse();
    if let Err(e) = run(&args) {
        error!("{e:#}");
        eprintln!("vtm-record: error: {e:#}");
        std::process::exit(1);
    }
}

fn run(args: &Args) -> Result<()> {
    let shutdown = Shutdown::install()?;
    let clock = LaunchClock::from_env()?;
    let image = match args.jpeg {
        Some(quality) if quality > 0 => ImageMode::Jpeg { quality },
        _ => ImageMode::Raw,
    };
    let camera = match &args.camera_config {
        Some(p) => *CameraModel::load(p)
            .with_context(|| format!("--camera-config {}", p.display()))?
            .calibration(),
        None => Default::default(),
    };
    let conv = Conversion::new(args.profile, image, camera);
    let out = &args.out;
    let file = File::create(out).with_context(|| {
        format!(
            "cannot create the recording {}: give a --out in a directory that exists and is writable",
            out.display()
        )
    })?;
    let opts = SinkOptions {
        image,
        codec: args.compression,
        chunk_bytes: args.chunk_kib.max(64) * 1024,
    };
    let write_err = |what: &str| {
        format!(
            "{what} the recording {}: the recorder stops (the pipeline goes on); \
             free space on its disk or record elsewhere",
            out.display()
        )
    };
    let mut sink =
        McapSink::with_profile(BufWriter::with_capacity(1 << 20, file), opts, args.profile)
            .with_context(|| write_err("cannot start"))?;
    for r in &conv.start(clock.now_ns())? {
        sink.write(r)
            .with_context(|| write_err("cannot write to"))?;
    }

    let node = create_node("vtm-record")?;
    let taps = Taps::new(&node, args.map.clone())?;
    info!(file = %out.display(), ?image, profile = ?args.profile, "recording");
    let flush_every = Duration::from_millis(args.flush_ms.max(50));
    let mut last_flush = Instant::now();
    let listeners = taps.listeners();
    let ev = EventLoop::new(listeners, Duration::from_millis(100));
    ev.run::<anyhow::Error>(&shutdown, |_| {
        let recs = taps.take(clock.now_ns(), &args.topics, &conv, Frames::All)?;
        for r in &recs {
            sink.write(r)
                .with_context(|| write_err("cannot write to"))?;
        }
        if last_flush.elapsed() >= flush_every {
            last_flush = Instant::now();
            sink.flush().with_context(|| write_err("cannot write to"))?;
        }
        Ok(Flow::Continue)
    })?;
    let n = sink.messages();
    let mut w = sink.finish().with_context(|| write_err("cannot finish"))?;
    std::io::Write::flush(&mut w).with_context(|| write_err("cannot finish"))?;
    info!(file = %out.display(), messages = n, "recording finished");
    Ok(())
}
