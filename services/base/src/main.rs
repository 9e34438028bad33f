//! `vtm-base`: connects to the robot (serial device, pty or TCP) and optionally a TCM2 compass,
//! subscribes to `vision/steering`, publishes `base/odometry` and `base/compass`.
//!
//! `--robot` and `--compass` take a device path, `tcp:HOST:PORT`, or `@FILE` (a file holding
//! the path, re-read at every reconnect, as `vtm-sim` writes for its pseudo-terminals).

use anyhow::{Context, Result};
use clap::Parser;
use std::path::PathBuf;
use std::time::Duration;
use tracing::{info, warn};
use vtm_base::carry::{Resolved, SteerTracker};
use vtm_base::client::{ClientConfig, ClientEvent, HandshakeFailure};
use vtm_base::driver::{
    hex, odometry_msg, parse_session, robot_compass_msg, session_text, tcm2_compass_msg, FaultLog,
};
use vtm_base::latency::{Recorder, Sample};
use vtm_base::link::{LinkSource, Reopening};
use vtm_base::{ArcosClient, CompassEvent, Tcm2Client, Tcm2ClientConfig};
use vtm_runtime::clock::LaunchClock;
use vtm_runtime::ports::{Publisher, Subscriber};
use vtm_runtime::runtime::{self, EventLoop, Flow, Shutdown};
use vtm_shared::payloads::{CompassHeading, Odometry, Steering};
use vtm_shared::topics;

#[derive(Parser, Debug)]
#[command(name = "vtm-base", about = "Pioneer 3-AT (ARCOS) and TCM2 driver")]
struct Args {
    /// Robot link: /dev/ttyUSB0, a pty path, tcp:HOST:PORT (MobileSim/AMRISim/vtm-sim: tcp:127.0.0.1:8101) or @FILE.
    #[arg(long)]
    robot: String,
    /// Compass link (TCM2 on its own port): a device path, pty path or @FILE; or `robot` for
    /// the TCM2 wired to the robot (0xC0 packets through the ARCOS link).
    #[arg(long)]
    compass: Option<String>,
    /// After connecting, switch the robot link to 38400 baud with HOSTBAUD (falls back to 9600).
    #[arg(long)]
    baud_38400: bool,
    /// Cap on forward speed, m/s.
    #[arg(long, default_value_t = 1.2)]
    max_forward_mps: f64,
    /// Cap on turn rate, deg/s.
    #[arg(long, default_value_t = 300.0)]
    max_turn_degps: f64,
    /// At exit, write the frame-to-wheel latency summary (JSON, `vtm-latency/1`: p50/p99/max
    /// per hop and the samples) to this file; empty: not recorded. `vtm-latency table FILE`
    /// prints it.
    #[arg(long, default_value = "")]
    latency_out: String,
    /// Longest wait between two turns of the serial side (the robot's SIPs, the compass, the
    /// client's timers and the heartbeat), milliseconds, 1-250. A steering message wakes the
    /// loop at once (its event); without one the loop wakes after this.
    #[arg(long, default_value_t = 10)]
    serial_tick_ms: u64,
}

/// The latest samples kept for `--latency-out` (at 15 fps, about 1.8 hours).
const LATENCY_SAMPLES: usize = 100_000;

/// The frame-to-wheel samples of this process, written at exit.
struct LatencyLog {
    out: PathBuf,
    rec: Recorder,
}

impl LatencyLog {
    fn new(out: &str) -> Option<LatencyLog> {
        (!out.is_empty()).then(|| LatencyLog {
            out: PathBuf::from(out),
            rec: Recorder::new(LATENCY_SAMPLES),
        })
    }

    /// Notes a resolved steering message (`written_ns`: when its bytes were written).
    fn note(&mut self, r: Option<Resolved>, written_ns: Option<u64>) {
        if let Some(s) = r.and_then(|r| Sample::of(&r, written_ns)) {
            self.rec.push(s);
        }
    }

    fn write(&self) -> Result<()> {
        let s = self.rec.summary();
        let text = serde_json::to_vec_pretty(&s)?;
        vtm_runtime::files::write_atomic(&self.out, &text)
            .with_context(|| format!("writing the latency summary {}", self.out.display()))?;
        info!(file = %self.out.display(), frames = s.frames, written = s.written, "latency summary written");
        Ok(())
    }
}

/// The last session number, kept in the run directory so that a restarted vtm-base goes on
/// counting (a consumer of `base/odometry` sees every session change): `{"session": N}`.
struct SessionFile {
    path: PathBuf,
}

impl SessionFile {
    fn new() -> Self {
        SessionFile {
            path: runtime::run_dir().join("base-session.json"),
        }
    }

    /// The persisted number, 0 when there is none; a damaged file is reported and ignored.
    fn load(&self) -> u32 {
        match vtm_runtime::files::read_state(&self.path) {
            Ok(Some(b)) => {
                let text = String::from_utf8_lossy(&b);
                let n = parse_session(&text);
                match n {
                    Some(n) => n,
                    None => {
                        warn!(
                            "session file {} is not {{\"session\": N}} ({:?}); counting from 0",
                            self.path.display(),
                            text.trim()
                        );
                        0
                    }
                }
            }
            Ok(None) => 0,
            Err(e) => {
                warn!("cannot read the session file: {e}; counting sessions from 0");
                0
            }
        }
    }

    fn store(&self, session: u32) {
        let r = self
            .path
            .parent()
            .map(vtm_runtime::files::private_dir)
            .unwrap_or(Ok(()))
            .and_then(|_| {
                vtm_runtime::files::write_atomic(&self.path, session_text(session).as_bytes())
            });
        if let Err(e) = r {
            warn!("cannot save session {session}: {e}; a restarted vtm-base may repeat it");
        }
    }
}

fn main() {
    runtime::init_logging();
    if let Err(e) = run() {
        tracing::error!("vtm-base: {e:#}");
        std::process::exit(1);
    }
}

/// The ARCOS client's configuration from the arguments.
fn client_config(args: &Args, robot_compass: bool) -> ClientConfig {
    ClientConfig {
        host_baud_code: args.baud_38400.then_some(2),
        robot_compass,
        max_forward_mps: args.max_forward_mps,
        max_turn_radps: args.max_turn_degps.to_radians(),
        ..ClientConfig::default()
    }
}

fn run() -> Result<()> {
    let args = Args::parse();
    if !(1..=250).contains(&args.serial_tick_ms) {
        anyhow::bail!(
            "--serial-tick-ms {} is out of range 1-250 (the robot drops a link without SIPs read for 0.8 s)",
            args.serial_tick_ms
        );
    }
    let clock = LaunchClock::from_env()?;
    let shutdown = Shutdown::install()?;
    let robot_src = LinkSource::parse(&args.robot)?;
    let robot_compass = args.compass.as_deref() == Some("robot");
    let compass_src = match args.compass.as_deref() {
        None | Some("robot") => None,
        Some(c) => Some(LinkSource::parse(c)?),
    };

    let node = runtime::create_node("vtm-base")?;
    let steering = Subscriber::new(&node, &topics::STEERING)?;
    let odo_pub = Publisher::new(&node, &topics::ODOMETRY)?;
    let compass_pub = Publisher::new(&node, &topics::COMPASS)?;

    let mut client = ArcosClient::new(client_config(&args, robot_compass));
    let session_file = SessionFile::new();
    let last_session = session_file.load();
    client.set_last_session(last_session);
    let d = Driver {
        clock: &clock,
        robot: Reopening::new(robot_src),
        session_file,
        odo_pub,
        compass_pub,
        compass_seq: 0,
    };
    let compass = compass_src.map(|s| {
        (
            Reopening::new(s),
            Tcm2Client::new(Tcm2ClientConfig::default()),
        )
    });
    info!(robot = %d.robot.source.describe(), last_session, "vtm-base starting");
    let mut base = Base {
        faults: FaultLog::new(client.stats()),
        d,
        client,
        compass,
        buf: [0u8; 1024],
        tracker: SteerTracker::new(),
        latency: LatencyLog::new(&args.latency_out),
    };
    // Wake on each steering message (its event) or after the serial tick; the reads that
    // follow never wait, so a steering message is written as soon as it arrives.
    let tick = Duration::from_millis(args.serial_tick_ms);
    let wake = EventLoop::new(vec![steering.listener()], tick);
    wake.run(&shutdown, |_| -> Result<Flow> {
        base.turn(&steering)?;
        Ok(Flow::Continue)
    })?;
    base.shut_down()
}

/// The client state machine and everything the loop keeps between turns.
struct Base<'a> {
    d: Driver<'a>,
    client: ArcosClient,
    compass: Option<(Reopening, Tcm2Client)>,
    buf: [u8; 1024],
    tracker: SteerTracker,
    latency: Option<LatencyLog>,
    faults: FaultLog,
}

impl Base<'_> {
    /// One turn: what the robot sent, the steering that came, the bytes to write, the
    /// client's events, the compass and the fault log. Nothing in it waits.
    fn turn(&mut self, steering: &Subscriber<Steering>) -> Result<()> {
        let clock = self.d.clock;
        self.read_robot();
        steer_and_write(
            clock,
            steering,
            &mut self.client,
            &mut self.tracker,
            &mut self.d.robot,
            &mut self.latency,
        )?;
        while let Some(ev) = self.client.poll_event() {
            self.d.robot_event(ev, &self.client)?;
        }
        if let Some((link, tcm)) = self.compass.as_mut() {
            self.d.serve_compass(link, tcm, &mut self.buf)?;
        }
        if let Some(s) = self.faults.check(clock.now_ns(), self.client.stats()) {
            // Faults are counted by the decoder; logged at most every 5 s.
            warn!(
                garbage_bytes = s.decoder.garbage_bytes,
                bad_checksums = s.decoder.bad_checksums,
                truncated = s.decoder.truncated,
                link_losses = s.link_losses,
                sessions = s.sessions,
                "robot link faults so far (skipped and resynchronised)"
            );
        }
        Ok(())
    }

    /// Opens the robot link when due and hands the client every byte waiting on it.
    fn read_robot(&mut self) {
        let clock = self.d.clock;
        let now = clock.now_ns();
        let robot = &mut self.d.robot;
        if robot.ensure_open(now, "robot") {
            robot.baud = 9600;
            self.client.link_up(now);
        }
        loop {
            match robot.read(&mut self.buf) {
                Ok(n) if n > 0 => self.client.handle_bytes(&self.buf[..n], clock.now_ns()),
                Ok(_) => return,
                Err(e) => {
                    robot.report_failure("robot", &e);
                    self.client.link_down(clock.now_ns());
                    return;
                }
            }
        }
    }

    /// ENABLE 0 and CLOSE to the robot, and the latency summary.
    fn shut_down(mut self) -> Result<()> {
        info!("vtm-base: shutting down (ENABLE 0, CLOSE)");
        let now = self.d.clock.now_ns();
        self.client.shutdown(now);
        let out = self.client.tick(now);
        let _ = self.d.robot.write(&out);
        if let Some(l) = &self.latency {
            l.write()?;
        }
        Ok(())
    }
}

/// Hands the steering that arrived to the client, ticks it and writes its bytes; notes for
/// `--latency-out` when the bytes carrying a steering message were written.
fn steer_and_write(
    clock: &LaunchClock,
    steering: &Subscriber<Steering>,
    client: &mut ArcosClient,
    tracker: &mut SteerTracker,
    robot: &mut Reopening,
    latency: &mut Option<LatencyLog>,
) -> Result<()> {
    steering.drain(|s| {
        let r = tracker.steer(client, s, clock.now_ns());
        if let Some(l) = latency.as_mut() {
            l.note(r, None);
        }
    })?;
    let tick = tracker.tick(client, clock.now_ns());
    match robot.write(&tick.bytes) {
        Ok(()) => {
            // After `write` returned: the bytes are with the port.
            let written = clock.now_ns();
            if let Some(l) = latency.as_mut() {
                l.note(tick.resolved, Some(written));
            }
        }
        Err(e) => {
            robot.report_failure("robot", &e);
            client.link_down(clock.now_ns());
        }
    }
    Ok(())
}

/// The driver's ports and links, apart from the client state machine.
struct Driver<'a> {
    clock: &'a LaunchClock,
    robot: Reopening,
    session_file: SessionFile,
    odo_pub: Publisher<Odometry>,
    compass_pub: Publisher<CompassHeading>,
    compass_seq: u64,
}

impl Driver<'_> {
    /// Acts on one event of the ARCOS client: logs, publishes, reopens or re-bauds the link.
    fn robot_event(&mut self, ev: ClientEvent, client: &ArcosClient) -> Result<()> {
        let robot = &mut self.robot;
        match ev {
            ClientEvent::Connected {
                session,
                identity,
                params,
            } => {
                robot.policy.working();
                self.session_file.store(session);
                info!(
                    session,
                    name = %identity.name,
                    class = %identity.class,
                    subclass = %identity.subclass,
                    dist_conv = params.dist_conv_factor,
                    known = vtm_base::RobotParams::known(&identity.subclass),
                    "robot connected"
                )
            }
            ClientEvent::HandshakeFailed {
                phase,
                why,
                received,
                failures,
            } => {
                let why = match why {
                    HandshakeFailure::Timeout => "no answer in time",
                    HandshakeFailure::OutOfSequence => "answer out of sequence",
                };
                warn!(
                    link = %robot.source.describe(),
                    failures,
                    "robot handshake failed {}: {why}; received {} byte(s): [{}]{}",
                    phase.name(),
                    received.len(),
                    hex(&received),
                    if received.is_empty() {
                        " (is it an ARCOS robot or simulator, at 9600 baud?)"
                    } else {
                        ""
                    }
                );
            }
            ClientEvent::ReopenLink { failures } => {
                warn!(
                    link = %robot.source.describe(),
                    "{failures} handshakes failed in a row: closing the robot link and opening it again"
                );
                robot.link = None;
                robot.policy.reopen_soon(self.clock.now_ns());
            }
            ClientEvent::Odometry(o) => {
                self.odo_pub.send(&odometry_msg(&o, true))?;
            }
            ClientEvent::LinkLost { session } => {
                warn!(session, "robot link lost (no SIP); reconnecting");
                self.odo_pub.send(&odometry_msg(client.odometry(), false))?;
            }
            ClientEvent::SetBaud(b) => {
                if let Some(l) = robot.link.as_mut() {
                    match l.set_baud(b) {
                        Ok(()) => info!(baud = b, "robot link baud changed"),
                        Err(e) => warn!("cannot change baud: {e}"),
                    }
                }
                robot.baud = b;
            }
            ClientEvent::SteeringTimeout => warn!("no steering for 0.3 s: robot stopped"),
            ClientEvent::RobotCompass { heading_deg, error } => {
                self.compass_seq += 1;
                let msg =
                    robot_compass_msg(self.compass_seq, self.clock.now_ns(), heading_deg, error);
                self.compass_pub.send(&msg)?;
            }
            ClientEvent::Closed => {}
        }
        Ok(())
    }

    /// One turn of the TCM2 on its own port: open, read, write, publish what it reported.
    fn serve_compass(
        &mut self,
        link: &mut Reopening,
        tcm: &mut Tcm2Client,
        buf: &mut [u8],
    ) -> Result<()> {
        let clock = self.clock;
        link.ensure_open(clock.now_ns(), "compass");
        match link.read(buf) {
            Ok(n) if n > 0 => {
                link.policy.working();
                tcm.handle_bytes(&buf[..n], clock.now_ns())
            }
            Ok(_) => {}
            Err(e) => link.report_failure("compass", &e),
        }
        if link.link.is_some() {
            let out = tcm.tick(clock.now_ns());
            if let Err(e) = link.write(&out) {
                link.report_failure("compass", &e);
            }
        }
        while let Some(ev) = tcm.poll_event() {
            match ev {
                CompassEvent::Reading(r) => {
                    self.compass_seq += 1;
                    self.compass_pub
                        .send(&tcm2_compass_msg(self.compass_seq, &r))?;
                }
                CompassEvent::Silent => {
                    warn!("compass silent for 1 s; re-sending its init sequence");
                    self.compass_seq += 1;
                    self.compass_pub.send(&CompassHeading {
                        seq: self.compass_seq,
                        time_ns: clock.now_ns(),
                        ..Default::default()
                    })?;
                }
                CompassEvent::CommandError(code) => warn!("compass answered :E{code:03X}"),
            }
        }
        Ok(())
    }
}
