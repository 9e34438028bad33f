//! `vtm-vision`: wires [`vtm_vision::Genav`] to iceoryx2.
//!
//! Reads `camera/frame` (in place: the shared-memory payload goes straight
//! to `Genav::step`), `base/compass`, `base/odometry`, `explorer/decision`;
//! writes `vision/steering` on every frame (and a stop whenever frames stop
//! for 0.5 s, and at shutdown) and `vision/crossing` (re-sent every 200 ms
//! until the decision for it arrives).

use std::path::PathBuf;
use std::time::{Duration, Instant};

use anyhow::{Context, Result};
use clap::Parser;
use tracing::{info, warn};

use vtm_shared::clock::{monotonic_ns, LaunchClock};
use vtm_shared::payloads::{
    behaviour, compass_flags, crossing_flags, decision_kind, CrossingDescription, Steering,
    MAX_EXITS,
};
use vtm_shared::ports::{FrameSubscriber, Publisher, Subscriber};
use vtm_shared::runtime::{create_node, init_logging, EventLoop, Flow, Shutdown};
use vtm_shared::topics::{CAMERA_FRAME, COMPASS, CROSSING, DECISION, ODOMETRY, STEERING};
use vtm_vision::{annotate, CrossingReport, Decision, Genav, OdomPose, StepInput, VisionConfig};
use vtm_world::CameraModel;

/// GeNav: path traversing, crossing recognition and crossing passage.
#[derive(Debug, Parser)]
#[command(name = "vtm-vision", version, about)]
struct Args {
    /// Vision configuration (TOML, `VisionConfig` fields; missing ones take defaults).
    #[arg(long, default_value = "launch/config/vision.toml")]
    config: PathBuf,
    /// Camera calibration (`vtm-camera/1`), the one the renderer uses.
    #[arg(long, default_value = "launch/config/camera.toml")]
    camera_config: PathBuf,
    /// Write annotated PNG frames into this directory (every `--debug-every`
    /// frames and at every crossing report).
    #[arg(long)]
    debug_png: Option<PathBuf>,
    /// With `--debug-png`: one picture every this many frames (0: only at crossings).
    #[arg(long, default_value_t = 30)]
    debug_every: u64,
    /// No frame for this long (launch-clock ms) means stop.
    #[arg(long, default_value_t = 500)]
    frame_timeout_ms: u64,
    /// Re-send the pending crossing this often (real ms).
    #[arg(long, default_value_t = 200)]
    resend_ms: u64,
}

/// One log line per `every` for a recurring condition, with the count suppressed meanwhile.
struct RateLimit {
    every: Duration,
    last: Option<Instant>,
    suppressed: u64,
}

impl RateLimit {
    fn new(every: Duration) -> Self {
        RateLimit {
            every,
            last: None,
            suppressed: 0,
        }
    }
    fn warn(&mut self, msg: &str) {
        if self.last.is_none_or(|t| t.elapsed() >= self.every) {
            if self.suppressed > 0 {
                warn!(suppressed = self.suppressed, "{msg}");
            } else {
                warn!("{msg}");
            }
            self.last = Some(Instant::now());
            self.suppressed = 0;
        } else {
            self.suppressed += 1;
        }
    }
}

fn description(r: &CrossingReport, session: u64) -> CrossingDescription {
    let mut d = CrossingDescription {
        seq: r.seq,
        time_ns: r.time_ns,
        vision_session: session,
        exit_count: r.exits_azimuth_deg.len().min(MAX_EXITS) as u32,
        entry_azimuth_deg: r.entry_azimuth_deg.unwrap_or(0.0),
        unavailable_azimuth_deg: r.unavailable_azimuth_deg.unwrap_or(0.0),
        dr_east_m: r.dr_east_m,
        dr_north_m: r.dr_north_m,
        compass_azimuth_deg: r.compass_azimuth_deg,
        odom_session: r.odom.session,
        ..Default::default()
    };
    for (slot, a) in d.exits_azimuth_deg.iter_mut().zip(&r.exits_azimuth_deg) {
        *slot = *a;
    }
    if r.base_seen {
        d.flags |= crossing_flags::BASE_SEEN;
    }
    if r.dead_end {
        d.flags |= crossing_flags::DEAD_END;
    }
    if r.unavailable_azimuth_deg.is_some() {
        d.flags |= crossing_flags::EXIT_UNAVAILABLE;
    }
    if r.entry_azimuth_deg.is_some() {
        d.flags |= crossing_flags::HAS_ENTRY;
    }
    d
}

fn main() -> Result<()> {
    init_logging();
    let args = Args::parse();
    let shutdown = Shutdown::install().map_err(anyhow::Error::msg)?;
    let clock = LaunchClock::from_env().map_err(anyhow::Error::msg)?;
    let cfg = if args.config.exists() {
        VisionConfig::load(&args.config)?
    } else {
        warn!(file = %args.config.display(), "vision config not found: using the built-in defaults");
        VisionConfig::default()
    };
    let camera = CameraModel::load(&args.camera_config).with_context(|| {
        format!(
            "loading the camera calibration {}",
            args.camera_config.display()
        )
    })?;
    if let Some(d) = &args.debug_png {
        std::fs::create_dir_all(d)
            .with_context(|| format!("creating --debug-png directory {}", d.display()))?;
    }
    // Random per process start (time and pid mixed), never 0.
    let session = {
        let mut z = monotonic_ns() ^ ((std::process::id() as u64) << 32) ^ 0x9E37_79B9_7F4A_7C15;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        (z ^ (z >> 31)).max(1)
    };
    let mut genav = Genav::new(cfg.clone(), camera);

    let node = create_node("vtm-vision")?;
    let frames = FrameSubscriber::new(&node, &CAMERA_FRAME)?;
    let compass = Subscriber::new(&node, &COMPASS)?;
    let odometry = Subscriber::new(&node, &ODOMETRY)?;
    let decisions = Subscriber::new(&node, &DECISION)?;
    let steering = Publisher::new(&node, &STEERING)?;
    let crossings = Publisher::new(&node, &CROSSING)?;
    info!(session, "vision ready");

    let mut steer_seq = 0u64;
    let publish_steer = |seq: &mut u64, fwd: f64, turn: f64, mode: u32, now: u64| -> Result<()> {
        *seq += 1;
        steering.send(&Steering {
            seq: *seq,
            time_ns: now,
            forward_mps: fwd,
            turn_rate_radps: turn,
            mode,
            _reserved: 0,
        })?;
        Ok(())
    };

    let mut last_compass: Option<(f64, u64)> = None;
    let mut last_odom: Option<OdomPose> = None;
    let mut last_frame_ns: Option<u64> = None;
    let mut last_resend = Instant::now();
    let resend = Duration::from_millis(args.resend_ms.max(20));
    let compass_timeout_ns = (cfg.compass_timeout_s * 1e9) as u64;
    let frame_timeout_ns = args.frame_timeout_ms * 1_000_000;
    let mut log_fault = RateLimit::new(Duration::from_secs(2));
    let mut log_stale = RateLimit::new(Duration::from_secs(2));
    let mut log_header = RateLimit::new(Duration::from_secs(2));
    let mut frame_count = 0u64;

    let ev = EventLoop::new(
        vec![
            frames.listener(),
            decisions.listener(),
            compass.listener(),
            odometry.listener(),
        ],
        Duration::from_millis(50),
    );
    ev.run::<anyhow::Error>(&shutdown, |_wake| {
        let now = clock.now_ns();
        compass.drain(|c| {
            if c.flags & compass_flags::VALID != 0 && c.azimuth_deg.is_finite() {
                last_compass = Some((c.azimuth_deg, now));
            }
        })?;
        odometry.drain(|o| {
            last_odom = Some(OdomPose {
                x_m: o.x_m,
                y_m: o.y_m,
                heading_rad: o.heading_rad,
                session: o.session,
            });
        })?;
        let mut ds = Vec::new();
        decisions.drain(|d| ds.push(*d))?;
        for d in ds {
            if d.vision_session != session {
                continue;
            }
            let dec = match d.kind {
                decision_kind::EXIT => Decision::Exit {
                    seq: d.crossing_seq,
                    azimuth_deg: d.azimuth_deg,
                },
                decision_kind::COMPLETE => Decision::Complete {
                    seq: d.crossing_seq,
                },
                k => {
                    log_header.warn(&format!("decision of unknown kind {k} ignored"));
                    continue;
                }
            };
            let before = genav.pending_report().map(|r| r.seq);
            genav.on_decision(&dec);
            if before.is_some() && genav.pending_report().is_none() {
                info!(seq = d.crossing_seq, ?dec, "decision taken");
            }
        }

        if let Some(sample) = frames.latest()? {
            last_frame_ns = Some(now);
            frame_count += 1;
            let header = *sample.user_header();
            let compass_deg = last_compass
                .filter(|(_, t)| now.saturating_sub(*t) <= compass_timeout_ns)
                .map(|(a, _)| a);
            if let Err(e) = header.check(sample.payload().len()) {
                log_header.warn(&format!("frame {} rejected: {e}; stopped", header.seq));
                publish_steer(&mut steer_seq, 0.0, 0.0, behaviour::FAULT, now)?;
            } else {
                let inp = StepInput {
                    now_ns: now,
                    compass_deg,
                    odom: last_odom,
                };
                // In place: the payload is the shared-memory frame.
                let out = genav.step(sample.payload(), &inp);
                if let Some(f) = out.fault {
                    log_fault.warn(&format!("frame {}: {f}", header.seq));
                }
                publish_steer(
                    &mut steer_seq,
                    out.steering.forward_mps,
                    out.steering.turn_rate_radps,
                    out.steering.mode,
                    now,
                )?;
                let mut snap = args.debug_png.is_some()
                    && args.debug_every > 0
                    && frame_count.is_multiple_of(args.debug_every);
                if let Some(r) = &out.crossing {
                    info!(
                        seq = r.seq,
                        exits = ?r.exits_azimuth_deg.iter().map(|a| a.round()).collect::<Vec<_>>(),
                        entry = ?r.entry_azimuth_deg.map(|a| a.round()),
                        base = r.base_seen,
                        dead_end = r.dead_end,
                        unavailable = ?r.unavailable_azimuth_deg,
                        "crossing"
                    );
                    crossings.send(&description(r, session))?;
                    last_resend = Instant::now();
                    snap |= args.debug_png.is_some();
                }
                if let (true, Some(dir)) = (snap, &args.debug_png) {
                    let img = annotate(sample.payload(), genav.analysis(), &camera);
                    let path = dir.join(format!("frame-{:07}.png", header.seq));
                    if let Err(e) = img.save(&path) {
                        log_fault.warn(&format!(
                            "cannot write debug picture {}: {e}",
                            path.display()
                        ));
                    }
                }
            }
        }

        // Inputs gone stale: stop.
        if last_frame_ns.is_none_or(|t| now.saturating_sub(t) > frame_timeout_ns) {
            log_stale.warn("no camera frame for 0.5 s: stopped");
            publish_steer(&mut steer_seq, 0.0, 0.0, behaviour::STOP, now)?;
        }
        if let Some(r) = genav.pending_report() {
            if last_resend.elapsed() >= resend {
                crossings.send(&description(r, session))?;
                last_resend = Instant::now();
            }
        }
        Ok(Flow::Continue)
    })?;
    let _ = publish_steer(&mut steer_seq, 0.0, 0.0, behaviour::STOP, clock.now_ns());
    info!("vision stopped");
    Ok(())
}
