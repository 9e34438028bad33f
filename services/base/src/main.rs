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
use vtm_base::client::{ClientConfig, ClientEvent, OdometryState};
use vtm_base::link::{Link, LinkSpec};
use vtm_base::{ArcosClient, CompassEvent, Tcm2Client, Tcm2ClientConfig};
use vtm_shared::clock::LaunchClock;
use vtm_shared::payloads::{compass_flags, odometry_flags, CompassHeading, Odometry};
use vtm_shared::ports::{Publisher, Subscriber};
use vtm_shared::runtime::{self, Shutdown};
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
}

/// A link given as a spec or as `@FILE`.
#[derive(Debug, Clone)]
enum LinkSource {
    Spec(LinkSpec),
    File(PathBuf),
}

impl LinkSource {
    fn parse(s: &str) -> Result<LinkSource> {
        match s.strip_prefix('@') {
            Some(f) => Ok(LinkSource::File(PathBuf::from(f))),
            None => Ok(LinkSource::Spec(LinkSpec::parse(s)?)),
        }
    }

    fn resolve(&self) -> Result<LinkSpec> {
        match self {
            LinkSource::Spec(s) => Ok(s.clone()),
            LinkSource::File(f) => {
                let text = std::fs::read_to_string(f)
                    .with_context(|| format!("reading link path file {}", f.display()))?;
                Ok(LinkSpec::parse(text.trim())?)
            }
        }
    }

    fn describe(&self) -> String {
        match self {
            LinkSource::Spec(s) => s.describe(),
            LinkSource::File(f) => format!("@{}", f.display()),
        }
    }
}

/// A link that reopens itself with a bounded retry period.
struct Reopening {
    source: LinkSource,
    link: Option<Link>,
    baud: u32,
    next_try_ns: u64,
    last_error: Option<String>,
    /// Set after the first failure of an outage: further opens and failures log at debug level
    /// until the link works again (bounded log rate).
    in_outage: bool,
}

impl Reopening {
    fn new(source: LinkSource) -> Self {
        Reopening {
            source,
            link: None,
            baud: 9600,
            next_try_ns: 0,
            last_error: None,
            in_outage: false,
        }
    }

    /// Tries to open when closed; returns true when a link was just opened.
    fn ensure_open(&mut self, now_ns: u64, what: &str) -> bool {
        if self.link.is_some() || now_ns < self.next_try_ns {
            return false;
        }
        self.next_try_ns = now_ns + 500_000_000;
        let r = self
            .source
            .resolve()
            .and_then(|spec| Ok(Link::open(&spec, self.baud, Duration::from_millis(5))?));
        match r {
            Ok(l) => {
                if self.in_outage {
                    tracing::debug!(link = %l.name(), "{what} link open");
                } else {
                    info!(link = %l.name(), "{what} link open");
                }
                self.link = Some(l);
                self.last_error = None;
                true
            }
            Err(e) => {
                let msg = format!("{e:#}");
                if self.last_error.as_deref() != Some(&msg) {
                    warn!(
                        "{what} link {} not available: {msg}; retrying every 0.5 s",
                        self.source.describe()
                    );
                    self.last_error = Some(msg);
                }
                false
            }
        }
    }

    /// Logs a link failure: once per outage at warn level, then at debug level.
    fn report_failure(&mut self, what: &str, e: &str) {
        if self.in_outage {
            tracing::debug!("{what} link failed: {e}");
        } else {
            warn!("{what} link failed: {e}; reopening every 0.5 s");
            self.in_outage = true;
        }
    }

    /// Reads; on error closes the link and returns Err.
    fn read(&mut self, buf: &mut [u8]) -> Result<usize, String> {
        let Some(l) = self.link.as_mut() else {
            return Ok(0);
        };
        match l.read(buf) {
            Ok(n) => Ok(n),
            Err(e) => {
                self.link = None;
                Err(e.to_string())
            }
        }
    }

    fn write(&mut self, bytes: &[u8]) -> Result<(), String> {
        let Some(l) = self.link.as_mut() else {
            return Ok(());
        };
        l.write_all(bytes).map_err(|e| {
            self.link = None;
            e.to_string()
        })
    }
}

fn odometry_msg(o: &OdometryState, connected: bool) -> Odometry {
    let mut flags = 0;
    if o.motors_on {
        flags |= odometry_flags::MOTORS_ON;
    }
    if connected {
        flags |= odometry_flags::CONNECTED;
    }
    Odometry {
        seq: o.seq,
        time_ns: o.time_ns,
        x_m: o.x_m,
        y_m: o.y_m,
        heading_rad: o.heading_rad,
        forward_mps: o.forward_mps,
        turn_rate_radps: o.turn_rate_radps,
        left_wheel_mps: o.left_wheel_mps,
        right_wheel_mps: o.right_wheel_mps,
        battery_v: o.battery_v,
        stall_bumpers: o.stall_bumpers,
        flags,
        session: o.session,
    }
}

fn main() {
    runtime::init_logging();
    if let Err(e) = run() {
        tracing::error!("vtm-base: {e:#}");
        std::process::exit(1);
    }
}

fn run() -> Result<()> {
    let args = Args::parse();
    let clock = LaunchClock::from_env().map_err(anyhow::Error::msg)?;
    let shutdown = Shutdown::install().map_err(anyhow::Error::msg)?;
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

    let cfg = ClientConfig {
        host_baud_code: args.baud_38400.then_some(2),
        robot_compass,
        max_forward_mps: args.max_forward_mps,
        max_turn_radps: args.max_turn_degps.to_radians(),
        ..ClientConfig::default()
    };
    let mut client = ArcosClient::new(cfg);
    let mut robot = Reopening::new(robot_src);
    let mut compass = compass_src.map(|s| {
        (
            Reopening::new(s),
            Tcm2Client::new(Tcm2ClientConfig::default()),
        )
    });
    let mut compass_seq = 0u64;
    let mut buf = [0u8; 1024];
    let mut last_stats_ns = 0u64;
    let mut last_logged = client.stats();
    info!(robot = %robot.source.describe(), "vtm-base starting");

    while !shutdown.requested() {
        let now = clock.now_ns();
        if robot.ensure_open(now, "robot") {
            robot.baud = 9600;
            client.link_up(now);
        }
        match robot.read(&mut buf) {
            Ok(n) if n > 0 => client.handle_bytes(&buf[..n], clock.now_ns()),
            Ok(_) => {}
            Err(e) => {
                robot.report_failure("robot", &e);
                client.link_down(clock.now_ns());
            }
        }
        steering.drain(|s| client.set_steering(s.forward_mps, s.turn_rate_radps, now))?;
        let out = client.tick(clock.now_ns());
        if let Err(e) = robot.write(&out) {
            robot.report_failure("robot", &e);
            client.link_down(clock.now_ns());
        }
        while let Some(ev) = client.poll_event() {
            match ev {
                ClientEvent::Connected {
                    session,
                    identity,
                    params,
                } => info!(
                    session,
                    name = %identity.name,
                    class = %identity.class,
                    subclass = %identity.subclass,
                    dist_conv = params.dist_conv_factor,
                    known = vtm_base::RobotParams::known(&identity.subclass),
                    "robot connected"
                ),
                ClientEvent::Odometry(o) => {
                    odo_pub.send(&odometry_msg(&o, true))?;
                }
                ClientEvent::LinkLost { session } => {
                    warn!(session, "robot link lost (no SIP); reconnecting");
                    odo_pub.send(&odometry_msg(client.odometry(), false))?;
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
                    compass_seq += 1;
                    compass_pub.send(&CompassHeading {
                        seq: compass_seq,
                        time_ns: clock.now_ns(),
                        azimuth_deg: heading_deg.rem_euclid(360.0),
                        error_bits: u32::from(error as u16),
                        flags: if error == 0 { compass_flags::VALID } else { 0 },
                        ..Default::default()
                    })?;
                }
                ClientEvent::Closed => {}
            }
        }
        if let Some((link, tcm)) = compass.as_mut() {
            let now = clock.now_ns();
            link.ensure_open(now, "compass");
            match link.read(&mut buf) {
                Ok(n) if n > 0 => {
                    link.in_outage = false;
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
                        compass_seq += 1;
                        compass_pub.send(&CompassHeading {
                            seq: compass_seq,
                            time_ns: r.time_ns,
                            azimuth_deg: r.heading_deg,
                            pitch_deg: r.pitch_deg,
                            roll_deg: r.roll_deg,
                            error_bits: u32::from(r.error_bits),
                            flags: if r.error_bits == 0 {
                                compass_flags::VALID
                            } else {
                                0
                            },
                        })?;
                    }
                    CompassEvent::Silent => {
                        warn!("compass silent for 1 s; re-sending its init sequence");
                        compass_seq += 1;
                        compass_pub.send(&CompassHeading {
                            seq: compass_seq,
                            time_ns: clock.now_ns(),
                            ..Default::default()
                        })?;
                    }
                    CompassEvent::CommandError(code) => warn!("compass answered :E{code:03X}"),
                }
            }
        }
        // Faults are counted by the decoder; log them at most every 5 s.
        let now = clock.now_ns();
        if now.saturating_sub(last_stats_ns) >= 5_000_000_000 {
            last_stats_ns = now;
            let s = client.stats();
            let faults = |d: &vtm_proto::arcos::DecoderStats| {
                (d.garbage_bytes, d.bad_checksums, d.truncated)
            };
            if faults(&s.decoder) != faults(&last_logged.decoder)
                || s.link_losses != last_logged.link_losses
            {
                warn!(
                    garbage_bytes = s.decoder.garbage_bytes,
                    bad_checksums = s.decoder.bad_checksums,
                    truncated = s.decoder.truncated,
                    link_losses = s.link_losses,
                    sessions = s.sessions,
                    "robot link faults so far (skipped and resynchronised)"
                );
            }
            last_logged = s;
        }
        if robot.link.is_none() {
            // Nothing to read: do not spin while the link is closed.
            std::thread::sleep(Duration::from_millis(10));
        }
    }
    info!("vtm-base: shutting down (ENABLE 0, CLOSE)");
    let now = clock.now_ns();
    client.shutdown(now);
    let out = client.tick(now);
    let _ = robot.write(&out);
    Ok(())
}
