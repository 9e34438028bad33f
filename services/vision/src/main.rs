//! `vtm-vision`: wires [`vtm_vision::Genav`] to iceoryx2.
//!
//! Reads `camera/frame` (in place: the shared-memory payload goes straight
//! to `Genav::step`, timed by the frame's capture time, not its receipt), `base/compass`, `base/odometry`, `explorer/decision`;
//! writes `vision/steering` on every frame (and a stop whenever frames stop
//! for 0.5 s, and at shutdown) and `vision/crossing` (re-sent every 200 ms
//! until the decision for it arrives, backing off to once a second after
//! 50 re-sends). Steering names the frame it answers (seq, capture and
//! receipt), when vision was done with it, and the decision it carries out. After the steering of each frame it
//! writes `vision/overlay`: what it saw, in pixels
//! ([`vtm_vision::overlay`]), which the recorder and the view draw over the
//! frame.
//!
//! The behaviour's state ([`vtm_vision::GenavState`]) is persisted to
//! `$VTM_RUN_DIR/vision-state.json` at every phase change and at most once a
//! second otherwise; a restarted vision of the same launch resumes it with the
//! same `vision_session`, so the explorer's owed decision still matches.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use anyhow::{bail, Context, Result};
use clap::Parser;
use tracing::{info, warn};

use vtm_geom::CameraModel;
use vtm_runtime::clock::{monotonic_ns, LaunchClock};
use vtm_runtime::files::{private_dir, read_state, write_atomic};
use vtm_runtime::ports::{FrameSample, FrameSubscriber, Publisher, Subscriber};
use vtm_runtime::runtime::{create_node, init_logging, run_dir, EventLoop, Flow, Shutdown};
use vtm_shared::payloads::{
    behaviour, CompassHeading, CrossingDescription, ExitDecision, Odometry, Steering,
    VisionOverlay, FRAME_HEIGHT_PX, FRAME_WIDTH_PX,
};
use vtm_shared::resend::Resend;
use vtm_shared::topics::{
    CAMERA_FRAME, COMPASS, CROSSING, DECISION, ODOMETRY, STEERING, VISION_OVERLAY,
};
use vtm_vision::intake::{Answers, Intake, RateLimit, Taken};
use vtm_vision::overlay::overlay;
use vtm_vision::service::{
    description, parse_state, session_id, state_file, SaveSchedule, SavedState, RESEND_FAST,
    RESEND_SLOW_NS,
};
use vtm_vision::{annotate, Genav, SteeringCmd, VisionConfig};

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
    /// State file; default `$VTM_RUN_DIR/vision-state.json`. One of the same
    /// `--run` is resumed at start; one of another run is ignored.
    #[arg(long)]
    state: Option<PathBuf>,
    /// The run the state belongs to; default `launch:<launch epoch>` under
    /// `vtm-launch`. Without a launcher and without `--run` nothing is resumed.
    #[arg(long)]
    run: Option<String>,
}

/// Logs `msg` at warn level when `limit` admits it at `now_ns`.
fn warn_limited(limit: &mut RateLimit, now_ns: u64, msg: &str) {
    match limit.admit(now_ns) {
        Some(0) => warn!("{msg}"),
        Some(suppressed) => warn!(suppressed, "{msg}"),
        None => {}
    }
}

/// The configuration and the camera calibration (which must be 640x480).
fn load_configs(args: &Args) -> Result<(VisionConfig, CameraModel)> {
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
    let (w, h) = (camera.width_px(), camera.height_px());
    if (w, h) != (FRAME_WIDTH_PX, FRAME_HEIGHT_PX) {
        bail!(
            "camera calibration {}: {w}x{h}, but camera/frame carries {FRAME_WIDTH_PX}x{FRAME_HEIGHT_PX} frames; \
             calibrate the camera at {FRAME_WIDTH_PX}x{FRAME_HEIGHT_PX}",
            args.camera_config.display()
        );
    }
    Ok((cfg, camera))
}

/// The state file: where it is and the run it belongs to (`None`: no
/// launcher and no `--run`, nothing resumed or saved).
struct StateStore {
    path: PathBuf,
    run: Option<String>,
    log: RateLimit,
}

impl StateStore {
    fn open(args: &Args, clock: &LaunchClock) -> Result<StateStore> {
        let path = args
            .state
            .clone()
            .unwrap_or_else(|| run_dir().join("vision-state.json"));
        if let Some(d) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            private_dir(d).context("the vision state directory")?;
        }
        let run = args
            .run
            .clone()
            .or_else(|| (clock.epoch_ns() > 0).then(|| format!("launch:{}", clock.epoch_ns())));
        Ok(StateStore {
            path,
            run,
            log: RateLimit::new(5_000_000_000),
        })
    }

    /// Resumes `genav` from the saved state of this run, if any: the session
    /// to report under (the saved one, or a fresh one).
    fn resume(&self, genav: &mut Genav) -> Result<u64> {
        let fresh = || session_id(monotonic_ns() ^ ((std::process::id() as u64) << 32));
        let Some(run) = &self.run else {
            return Ok(fresh());
        };
        let Some(bytes) = read_state(&self.path)? else {
            return Ok(fresh());
        };
        let path = self.path.display();
        match parse_state(&bytes, run) {
            SavedState::Resume(st) => {
                info!(
                    state = %path,
                    mode = st.genav.mode(),
                    seq = st.genav.seq(),
                    dr = ?st.genav.dead_reckoning_m(),
                    "resuming the saved vision state"
                );
                genav.restore(st.genav);
                Ok(st.vision_session)
            }
            SavedState::Foreign { format, run } => {
                warn!(
                    state = %path,
                    format,
                    run,
                    "vision state of another run or format: not resumed, starting afresh"
                );
                Ok(fresh())
            }
            SavedState::Unreadable(e) => {
                warn!(state = %path, "vision state unreadable ({e}): starting afresh");
                Ok(fresh())
            }
        }
    }

    fn save(&mut self, genav: &Genav, session: u64) {
        let Some(run) = &self.run else { return };
        let res = serde_json::to_vec(&state_file(genav, run, session))
            .map_err(anyhow::Error::from)
            .and_then(|b| write_atomic(&self.path, &b).map_err(anyhow::Error::from));
        if let Err(e) = res {
            let msg = format!("cannot save the vision state: {e:#}");
            warn_limited(&mut self.log, monotonic_ns(), &msg);
        }
    }
}

/// The ports of `vtm-vision`.
struct Ports {
    frames: FrameSubscriber,
    compass: Subscriber<CompassHeading>,
    odometry: Subscriber<Odometry>,
    decisions: Subscriber<ExitDecision>,
    steering: Publisher<Steering>,
    crossings: Publisher<CrossingDescription>,
    overlay: Publisher<VisionOverlay>,
}

/// The running process: the behaviour, the input policy, the schedules.
struct Shell<'a> {
    args: &'a Args,
    camera: CameraModel,
    ports: &'a Ports,
    genav: Genav,
    session: u64,
    store: StateStore,
    saves: SaveSchedule,
    resend: Resend,
    intake: Intake,
    clock: LaunchClock,
    frame_count: u64,
    log_fault: RateLimit,
    log_stale: RateLimit,
    log_header: RateLimit,
}

impl Shell<'_> {
    /// A stop that answers no frame (frames stale, shutdown), stamped `now`.
    fn stop(&mut self, mode: u32, now: u64) -> Result<()> {
        self.steer(&SteeringCmd::stop(mode), now, None)
    }

    /// Publishes steering for time `now` (a frame's capture time, or launch
    /// time), stamped with the frame it answers, the decision it carries
    /// out and, right before publishing, the launch time vision is done.
    fn steer(&mut self, cmd: &SteeringCmd, now: u64, answers: Option<Answers>) -> Result<()> {
        let msg = self.intake.steering(cmd, now, answers, self.clock.now_ns());
        self.ports.steering.send(&msg)?;
        Ok(())
    }

    /// One wake-up of the event loop at launch time `now`.
    fn wake(&mut self, now: u64) -> Result<Flow> {
        let ports = self.ports;
        // The frame first, then the other inputs: everything published
        // before the frame is then in, whatever the wake-up raced with (the
        // odometry and compass `vtm-replay --step` sent ahead of it, a
        // decision that arrived between the drains), so a frame is always
        // processed with the inputs that preceded it.
        let frame = ports.frames.latest()?;
        let received_ns = self.clock.now_ns();
        // The compass is stamped with its own time (the launch clock the
        // frames' capture time is on), so a replay at another rate sees the
        // same ages.
        ports.compass.drain(|c| self.intake.compass(c))?;
        ports.odometry.drain(|o| self.intake.odometry(o))?;
        let mut ds = Vec::new();
        ports.decisions.drain(|d| ds.push(*d))?;
        for d in ds {
            self.take_decision(&d);
        }
        if let Some(sample) = frame {
            self.take_frame(sample, now, received_ns)?;
        }
        // Inputs gone stale: stop.
        if self.intake.frames_stale(now) {
            let msg = format!(
                "no camera frame for {} ms: stopped",
                self.args.frame_timeout_ms
            );
            warn_limited(&mut self.log_stale, now, &msg);
            self.stop(behaviour::STOP, now)?;
        }
        if let Some(r) = self.genav.pending_report() {
            if self.resend.due(monotonic_ns()) {
                ports.crossings.send(&description(r, self.session))?;
                if self.resend.worth_a_warning() {
                    warn!(
                        seq = r.seq,
                        resends = self.resend.count(),
                        "no decision for the crossing yet: still re-sending"
                    );
                }
            }
        }
        if self.saves.due(&self.genav, Instant::now()) {
            self.store.save(&self.genav, self.session);
        }
        Ok(Flow::Continue)
    }

    fn take_decision(&mut self, d: &ExitDecision) {
        match self.intake.decision(&mut self.genav, d, self.session) {
            Taken::CarriedOut(dec) => info!(seq = d.crossing_seq, ?dec, "decision taken"),
            Taken::UnknownKind(k) => {
                let msg = format!("decision of unknown kind {k} ignored");
                warn_limited(&mut self.log_header, self.clock.now_ns(), &msg);
            }
            Taken::OtherSession | Taken::NotPending(_) => {}
        }
    }

    /// A new frame, taken at launch time `received_ns`: a step of the behaviour.
    fn take_frame(&mut self, sample: FrameSample, now: u64, received_ns: u64) -> Result<()> {
        self.intake.frame_arrived(now);
        self.frame_count += 1;
        let header = *sample.user_header();
        let answers = Answers {
            frame_seq: header.seq,
            capture_ns: header.capture_time_ns,
            received_ns,
        };
        if let Err(e) = header.check(sample.payload().len()) {
            let msg = format!("frame {} rejected: {e}; stopped", header.seq);
            warn_limited(&mut self.log_header, now, &msg);
            let stop = SteeringCmd::stop(behaviour::FAULT);
            return self.steer(&stop, now, Some(answers));
        }
        // Vision's own timing is the frame's capture time, never the time of
        // receipt: a replay at another rate (or a late frame) changes nothing.
        let captured = header.capture_time_ns;
        let inp = self.intake.step_input(captured);
        // In place: the payload is the shared-memory frame.
        let out = self.genav.step(sample.payload(), &inp);
        if let Some(f) = out.fault {
            warn_limited(
                &mut self.log_fault,
                now,
                &format!("frame {}: {f}", header.seq),
            );
        }
        let debug = self.args.debug_png.as_deref();
        let mut snap = debug.is_some()
            && self.args.debug_every > 0
            && self.frame_count.is_multiple_of(self.args.debug_every);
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
            self.ports.crossings.send(&description(r, self.session))?;
            self.resend.sent_new(monotonic_ns());
            // Waiting for this crossing's decision: none carried out.
            self.intake.reported();
            snap |= debug.is_some();
        }
        // After the crossing, stamped with the frame's capture time: the
        // steering of a frame says vision is done with it (and with any
        // crossing it reported), which `vtm-replay --step` waits for.
        self.steer(&out.steering, captured, Some(answers))?;
        // What vision saw, for drawing over the frame (after the steering:
        // the robot's loop never waits on it).
        let o = overlay(
            self.genav.analysis(),
            &self.camera,
            self.frame_count,
            header.seq,
            captured,
        );
        self.ports.overlay.send(&o)?;
        if let (true, Some(dir)) = (snap, debug) {
            self.debug_picture(dir, sample.payload(), header.seq);
        }
        Ok(())
    }

    fn debug_picture(&mut self, dir: &Path, frame: &[u8], seq: u64) {
        let img = annotate(frame, self.genav.analysis(), &self.camera);
        let path = dir.join(format!("frame-{seq:07}.png"));
        if let Err(e) = img.save(&path) {
            let msg = format!("cannot write debug picture {}: {e}", path.display());
            warn_limited(&mut self.log_fault, self.clock.now_ns(), &msg);
        }
    }
}

fn main() -> Result<()> {
    init_logging();
    let args = Args::parse();
    let shutdown = Shutdown::install()?;
    let clock = LaunchClock::from_env()?;
    let (cfg, camera) = load_configs(&args)?;
    if let Some(d) = &args.debug_png {
        std::fs::create_dir_all(d)
            .with_context(|| format!("creating --debug-png directory {}", d.display()))?;
    }
    let mut store = StateStore::open(&args, &clock)?;
    let mut genav = Genav::new(cfg.clone(), camera);
    let session = store.resume(&mut genav)?;
    store.save(&genav, session);

    let node = create_node("vtm-vision")?;
    let ports = Ports {
        frames: FrameSubscriber::new(&node, &CAMERA_FRAME)?,
        compass: Subscriber::new(&node, &COMPASS)?,
        odometry: Subscriber::new(&node, &ODOMETRY)?,
        decisions: Subscriber::new(&node, &DECISION)?,
        steering: Publisher::new(&node, &STEERING)?,
        crossings: Publisher::new(&node, &CROSSING)?,
        overlay: Publisher::new(&node, &VISION_OVERLAY)?,
    };
    info!(session, "vision ready");
    let mut shell = Shell {
        args: &args,
        camera,
        ports: &ports,
        saves: SaveSchedule::new(&genav, Instant::now()),
        genav,
        session,
        store,
        resend: Resend::every(args.resend_ms.max(20) * 1_000_000)
            .backing_off(RESEND_FAST, RESEND_SLOW_NS),
        intake: Intake::new(&cfg, args.frame_timeout_ms * 1_000_000),
        clock,
        frame_count: 0,
        log_fault: RateLimit::new(2_000_000_000),
        log_stale: RateLimit::new(2_000_000_000),
        log_header: RateLimit::new(2_000_000_000),
    };
    let ev = EventLoop::new(
        vec![
            ports.frames.listener(),
            ports.decisions.listener(),
            ports.compass.listener(),
            ports.odometry.listener(),
        ],
        Duration::from_millis(50),
    );
    ev.run::<anyhow::Error>(&shutdown, |_wake| shell.wake(clock.now_ns()))?;
    let _ = shell.stop(behaviour::STOP, clock.now_ns());
    info!("vision stopped");
    Ok(())
}
