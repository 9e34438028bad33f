//! `vtm-replay FILE`: the recorded-data feeder. It publishes a recording
//! back into the topics, under the payload types, of the processes it
//! replaces: `--replace camera` (frames; base and simulator run live) or
//! `--replace camera,base` (frames, odometry, compass: no robot, no
//! simulator). `--rate K` plays K times the recorded rate; `--step` the next
//! frame only once vision has processed the previous one (and the explorer
//! has answered any crossing it reported), so a replay is deterministic.
//! The policy is `vtm_record::replay`; what a damaged file gives,
//! `vtm_record::reader`. It exits 0 at the end of the recording, having
//! replayed what was readable; 1 when nothing could be replayed or the
//! frames are not the pipeline's size.

use std::path::PathBuf;
use std::time::{Duration, Instant};

use anyhow::{bail, Result};
use clap::Parser;
use tracing::{error, info, warn};

use vtm_record::reader::{ReadError, Replayed};
use vtm_record::recording::Recording;
use vtm_record::replay::{Pace, Replace, Schedule, StepGate, Waiting};
use vtm_runtime::clock::LaunchClock;
use vtm_runtime::ports::{CopyFrame, FramePublisher, Publisher, Subscriber, VtmNode};
use vtm_runtime::runtime::{create_node, heartbeat, init_logging, EventLoop, Flow, Shutdown};
use vtm_shared::payloads::{
    CompassHeading, CrossingDescription, ExitDecision, FrameHeader, Odometry, Steering,
};
use vtm_shared::topics::{CAMERA_FRAME, COMPASS, CROSSING, DECISION, ODOMETRY, STEERING};

/// Replays an MCAP recording of vtm in place of live processes.
#[derive(Debug, Parser)]
#[command(name = "vtm-replay", version, about)]
struct Args {
    /// The recording (MCAP, written by vtm-record).
    file: PathBuf,
    /// The processes replaced: camera, or camera,base.
    #[arg(long, default_value = "camera")]
    replace: Replace,
    /// K times the recorded rate (launch-clock time).
    #[arg(long, conflicts_with_all = ["step", "pace"])]
    rate: Option<f64>,
    /// Publish the next frame only once vision processed the previous one.
    #[arg(long, conflicts_with = "pace")]
    step: bool,
    /// `step` or a rate K: the same as --step or --rate K (for launch files).
    #[arg(long)]
    pace: Option<Pace>,
    /// With --step: wait at most this long (real ms) for vision or the
    /// explorer before going on regardless.
    #[arg(long, default_value_t = 30_000)]
    step_timeout_ms: u64,
}

struct Out {
    frames: Option<FramePublisher>,
    odometry: Option<Publisher<Odometry>>,
    compass: Option<Publisher<CompassHeading>>,
}

impl Out {
    /// The publishers of the processes `r` replaces.
    fn open(node: &VtmNode, r: Replace) -> Result<Out> {
        Ok(Out {
            frames: r
                .camera
                .then(|| FramePublisher::new(node, &CAMERA_FRAME))
                .transpose()?,
            odometry: r
                .base
                .then(|| Publisher::new(node, &ODOMETRY))
                .transpose()?,
            compass: r.base.then(|| Publisher::new(node, &COMPASS)).transpose()?,
        })
    }

    /// Publishes `msg` when a replaced process published it; a frame's
    /// capture time when a frame went out.
    fn publish(&self, msg: Replayed, r: Replace, clock: &LaunchClock) -> Result<Option<u64>> {
        match msg {
            Replayed::Frame(mut h, px) => {
                if !r.keeps_recorded_times() {
                    h.capture_time_ns = clock.now_ns();
                }
                if let Some(f) = &self.frames {
                    publish_frame(f, h, &px)?;
                    return Ok(Some(h.capture_time_ns));
                }
            }
            Replayed::Odometry(o) => {
                if let Some(p) = &self.odometry {
                    p.send(&o)?;
                }
            }
            Replayed::Compass(c) => {
                if let Some(p) = &self.compass {
                    p.send(&c)?;
                }
            }
            _ => {}
        }
        Ok(None)
    }
}

struct StepPorts {
    steering: Subscriber<Steering>,
    crossings: Subscriber<CrossingDescription>,
    decisions: Subscriber<ExitDecision>,
}

fn main() {
    init_logging();
    let args = Args::parse();
    match run(&args) {
        Ok(()) => {}
        Err(e) => {
            error!("{e:#}");
            eprintln!("vtm-replay: error: {e:#}");
            std::process::exit(1);
        }
    }
}

fn run(args: &Args) -> Result<()> {
    let shutdown = Shutdown::install()?;
    let clock = LaunchClock::from_env()?;
    let pace = match (args.step, args.pace, args.rate) {
        (true, _, _) => Pace::Step,
        (_, Some(p), _) => p,
        (_, None, rate) => Pace::Rate(rate.unwrap_or(1.0)),
    };
    let mut schedule = Schedule::new(match pace {
        Pace::Rate(k) => k,
        Pace::Step => 1.0,
    })?;
    let recording = Recording::open(&args.file)?;
    let node = create_node("vtm-replay")?;
    let r = args.replace;
    let out = Out::open(&node, r)?;
    let step = match pace {
        Pace::Step => Some(StepPorts {
            steering: Subscriber::new(&node, &STEERING)?,
            crossings: Subscriber::new(&node, &CROSSING)?,
            decisions: Subscriber::new(&node, &DECISION)?,
        }),
        Pace::Rate(_) => None,
    };
    info!(file = %args.file.display(), replace = ?r, ?pace, "replaying");
    let start_ns = clock.now_ns();
    let mut gate = StepGate::new();
    let (mut published, mut skipped, mut frames) = (0u64, 0u64, 0u64);
    let step_timeout = Duration::from_millis(args.step_timeout_ms.max(100));
    for item in recording {
        if shutdown.requested() {
            break;
        }
        heartbeat();
        let item = match item {
            Ok(i) => i,
            Err(e @ ReadError::BadMessage { .. }) => {
                skipped += 1;
                if skipped.is_power_of_two() {
                    warn!(skipped, "{e}");
                }
                continue;
            }
            Err(e @ (ReadError::FrameSize { .. } | ReadError::Ros2Profile { .. })) => bail!("{e}"),
            Err(e @ ReadError::Corrupt { .. }) => {
                if published == 0 {
                    bail!("{e}");
                }
                warn!("{e}");
                break;
            }
        };
        if !r.publishes(&item.msg) {
            continue;
        }
        match (&pace, &step) {
            (Pace::Rate(_), _) => {
                let due = start_ns + schedule.due_ns(item.log_time_ns);
                wait_until(&clock, &shutdown, due);
            }
            // Nothing, not even odometry, goes out while vision still
            // works on the last frame: it reads exactly what it read live.
            (Pace::Step, Some(p)) => wait_gate(p, &mut gate, &shutdown, step_timeout)?,
            (Pace::Step, None) => {}
        }
        if let Some(capture_ns) = out.publish(item.msg, r, &clock)? {
            gate.published(capture_ns);
            frames += 1;
        }
        published += 1;
    }
    if let (Pace::Step, Some(p)) = (&pace, &step) {
        // The last frame processed too, then the end.
        wait_gate(p, &mut gate, &shutdown, step_timeout)?;
    }
    if published == 0 && !shutdown.requested() {
        bail!(
            "{}: nothing to replay for --replace {}",
            args.file.display(),
            replace_text(r)
        );
    }
    info!(published, frames, skipped, "replay finished");
    println!(
        "replayed {published} messages ({frames} frames, {skipped} skipped) from {}",
        args.file.display()
    );
    Ok(())
}

fn replace_text(r: Replace) -> &'static str {
    match (r.camera, r.base) {
        (true, true) => "camera,base",
        (true, false) => "camera",
        _ => "base",
    }
}

fn publish_frame(f: &FramePublisher, h: FrameHeader, px: &[u8]) -> Result<()> {
    match f.publish_filled(h, CopyFrame(px))? {
        Ok(_) => Ok(()),
        Err(e) => bail!("frame {} not published: {e}", h.seq),
    }
}

/// Sleeps until launch time `due_ns`, in slices, so shutdown and the
/// heartbeat are never late.
fn wait_until(clock: &LaunchClock, shutdown: &Shutdown, due_ns: u64) {
    loop {
        let now = clock.now_ns();
        if now >= due_ns || shutdown.requested() {
            return;
        }
        heartbeat();
        let left = clock.real_duration(Duration::from_nanos(due_ns - now));
        std::thread::sleep(left.min(Duration::from_millis(100)));
    }
}

/// Waits, on vision's and the explorer's events, until the step gate opens
/// or `timeout` passed (then it warns and goes on).
fn wait_gate(
    p: &StepPorts,
    gate: &mut StepGate,
    shutdown: &Shutdown,
    timeout: Duration,
) -> Result<()> {
    let started = Instant::now();
    let take = |gate: &mut StepGate| -> Result<()> {
        p.crossings
            .drain(|c| gate.on_crossing(c.vision_session, c.seq))?;
        p.decisions
            .drain(|d| gate.on_decision(d.vision_session, d.crossing_seq))?;
        p.steering.drain(|s| gate.on_steering(s.time_ns))?;
        Ok(())
    };
    take(gate)?;
    if gate.waiting() == Waiting::Nothing {
        return Ok(());
    }
    let ev = EventLoop::new(
        vec![
            p.steering.listener(),
            p.crossings.listener(),
            p.decisions.listener(),
        ],
        Duration::from_millis(50),
    );
    ev.run::<anyhow::Error>(shutdown, |_| {
        take(gate)?;
        let w = gate.waiting();
        if w == Waiting::Nothing {
            return Ok(Flow::Stop);
        }
        if started.elapsed() >= timeout {
            warn!(waiting = ?w, "--step: no answer within {timeout:?}; going on");
            gate.give_up();
            return Ok(Flow::Stop);
        }
        Ok(Flow::Continue)
    })
}
