//! `vtm-camera`: the camera grabber process. Writes 640x480 RGB8 frames into
//! loaned shared-memory samples of `camera/frame`.
//!
//! Sources:
//! - `sim`: renders from the simulator's true pose (`sim/ground_truth`) with
//!   `vtm_render`, straight into the loaned sample;
//! - `v4l`: a V4L2 device negotiated to 640x480 YUYV or MJPEG, converted to
//!   RGB8 straight into the loaned sample;
//! - `replay`: refused with a pointer to the feeder: recorded frames are
//!   published by `vtm-replay FILE` (crate `vtm-record`), which stands in
//!   for this process (`launch/vtm replay FILE`).

use std::path::PathBuf;
use std::time::{Duration, Instant};

use anyhow::{bail, Context, Result};
use clap::{Parser, ValueEnum};
use tracing::{info, warn};

use vtm_runtime::clock::LaunchClock;
use vtm_runtime::ports::{FramePublisher, Subscriber};
use vtm_runtime::runtime::{create_node, init_logging, Shutdown};
use vtm_shared::payloads::{source_kind, FrameHeader, GroundTruthPose};
use vtm_shared::topics::{CAMERA_FRAME, GROUND_TRUTH};
use vtm_world::{CameraModel, Pose2, World};

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum Source {
    Sim,
    V4l,
    Replay,
}

/// The vtm camera grabber.
#[derive(Debug, Parser)]
#[command(name = "vtm-camera", version, about)]
struct Args {
    /// Where frames come from.
    #[arg(long, value_enum, default_value = "sim")]
    source: Source,
    /// World file to render (source `sim`).
    #[arg(long, default_value = "worlds/default.toml")]
    world: PathBuf,
    /// Camera calibration shared with vision.
    #[arg(long, default_value = "launch/config/camera.toml")]
    camera_config: PathBuf,
    /// Seed of the renderer's textures and noise (source `sim`).
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Frames per second of launch time.
    #[arg(long, default_value_t = 15.0)]
    fps: f64,
    /// V4L2 device (source `v4l`).
    #[arg(long, default_value = "/dev/video0")]
    device: PathBuf,
    /// Stop publishing when the true pose is older than this (source `sim`), seconds of launch time.
    #[arg(long, default_value_t = 1.0)]
    pose_timeout_s: f64,
}

fn main() -> Result<()> {
    init_logging();
    let args = Args::parse();
    if !(args.fps > 0.0 && args.fps <= 240.0) {
        bail!("--fps {} is out of range (0, 240]", args.fps);
    }
    let shutdown = Shutdown::install()?;
    let clock = LaunchClock::from_env()?;
    let camera = CameraModel::load(&args.camera_config)
        .with_context(|| "loading the camera calibration (--camera-config)".to_string())?;
    vtm_camera::check_calibration_size(&camera)
        .with_context(|| format!("camera calibration {}", args.camera_config.display()))?;
    match args.source {
        Source::Sim => run_sim(&args, &camera, &clock, &shutdown),
        Source::V4l => run_v4l(&args, &clock, &shutdown),
        Source::Replay => bail!(
            "vtm-camera does not replay recordings: the feeder vtm-replay FILE publishes \
             recorded frames in place of this process (launch/vtm replay FILE); \
             use --source sim or --source v4l here"
        ),
    }
}

/// Sleeps until `next` (real time), or returns at once if it has passed.
fn sleep_until(next: Instant) {
    if let Some(d) = next.checked_duration_since(Instant::now()) {
        std::thread::sleep(d);
    }
}

fn run_sim(
    args: &Args,
    camera: &CameraModel,
    clock: &LaunchClock,
    shutdown: &Shutdown,
) -> Result<()> {
    let world = World::load(&args.world).context("loading the world (--world)")?;
    let renderer = vtm_render::Renderer::new(&world, camera, args.seed);
    let node = create_node("vtm-camera")?;
    let publisher = FramePublisher::new(&node, &CAMERA_FRAME)?;
    let truth = Subscriber::new(&node, &GROUND_TRUTH)?;
    let period = clock.real_duration(Duration::from_secs_f64(1.0 / args.fps));
    let pose_timeout_ns = (args.pose_timeout_s * 1e9) as u64;
    info!(world = %args.world.display(), fps = args.fps, scale = clock.scale(), "rendering frames from the simulator's true pose");
    let mut pose: Option<GroundTruthPose> = None;
    let mut seq = 0u64;
    // The look's auto-exposure (none in the built-in look), run frame to frame.
    let mut exposure = vtm_render::AutoExposure::new();
    let mut next = Instant::now();
    let mut waiting_logged = Instant::now() - Duration::from_secs(60);
    while !shutdown.requested() {
        vtm_runtime::runtime::heartbeat();
        next += period;
        sleep_until(next);
        if Instant::now() > next + period * 4 {
            // We fell far behind (machine busy): skip frames instead of bursting.
            next = Instant::now();
        }
        if let Some(p) = truth.latest()? {
            pose = Some(p);
        }
        let now = clock.now_ns();
        let fresh = match pose {
            Some(p) => now.saturating_sub(p.time_ns) <= pose_timeout_ns,
            None => false,
        };
        if !fresh {
            if waiting_logged.elapsed() > Duration::from_secs(5) {
                warn!("no fresh true pose on sim/ground_truth: not publishing frames (is vtm-sim running?)");
                waiting_logged = Instant::now();
            }
            continue;
        }
        let p = pose.unwrap();
        let pose2 = Pose2::new(p.east_m, p.north_m, p.yaw_rad);
        let frame = vtm_camera::RenderedFrame {
            renderer: &renderer,
            pose: pose2,
            seq,
            exposure: exposure.at(&renderer, &pose2, now),
        };
        // The frame exists once rendered: its capture stamp is taken then,
        // just before it is published (FrameHeader::capture_time_ns).
        let header = || FrameHeader::rgb8(seq, clock.now_ns(), source_kind::SIM);
        // The size was checked at start: an error here is a bug, so stop.
        publisher.publish_filled_stamped(frame, header)??;
        seq += 1;
    }
    info!(frames = seq, "camera stopped");
    Ok(())
}

fn run_v4l(args: &Args, clock: &LaunchClock, shutdown: &Shutdown) -> Result<()> {
    use std::ops::ControlFlow;
    let mut cam = vtm_camera::v4l_device::V4lCamera::open(&args.device)?;
    info!(device = %args.device.display(), format = ?cam.negotiated(), "V4L2 camera opened");
    let node = create_node("vtm-camera")?;
    let publisher = FramePublisher::new(&node, &CAMERA_FRAME)?;
    let mut seq = 0u64;
    let mut bad = 0u64;
    let mut last_bad_log = Instant::now() - Duration::from_secs(60);
    let mut failure: Option<anyhow::Error> = None;
    cam.stream(4, Duration::from_secs(2), |frame| {
        vtm_runtime::runtime::heartbeat();
        if shutdown.requested() {
            return ControlFlow::Break(());
        }
        // Stamped at the dequeue: the frame as the camera delivered it,
        // before our conversion (FrameHeader::capture_time_ns).
        let header = FrameHeader::rgb8(seq, clock.now_ns(), source_kind::V4L);
        let sent = publisher.publish_with(header, |buf| frame.convert_into(buf));
        match sent {
            Ok(Ok(_)) => seq += 1,
            Ok(Err(e)) => {
                // A corrupt frame (e.g. a broken MJPEG) is skipped, not sent.
                bad += 1;
                if last_bad_log.elapsed() > Duration::from_secs(5) {
                    warn!(skipped = bad, "skipping a frame that does not convert: {e}");
                    last_bad_log = Instant::now();
                }
            }
            Err(e) => {
                failure = Some(e.into());
                return ControlFlow::Break(());
            }
        }
        ControlFlow::Continue(())
    })?;
    if let Some(e) = failure {
        return Err(e);
    }
    info!(frames = seq, skipped = bad, "camera stopped");
    Ok(())
}
