//! `vtm-sim`: the simulated P3AT + TCM2. Serves ARCOS on a pseudo-terminal and on TCP, the
//! TCM2 on its own pseudo-terminal, steps the robot on the launch clock and publishes
//! `sim/ground_truth`.

use anyhow::{bail, Context, Result};
use clap::Parser;
use std::io::{ErrorKind, Read, Write};
use std::net::{TcpListener, TcpStream};
use std::os::fd::AsRawFd;
use std::path::{Path, PathBuf};
use std::time::Duration;
use tracing::{info, warn};
use vtm_runtime::clock::LaunchClock;
use vtm_runtime::ports::Publisher;
use vtm_runtime::runtime::{self, Shutdown};
use vtm_shared::topics;
use vtm_sim::cycle::{Active, Simulation};
use vtm_sim::pty::Pty;
use vtm_sim::{ArcosServer, OdometryErrorModel, RobotLimits, SimRobot, Tcm2Config, Tcm2Emulator};
use vtm_world::World;

#[derive(Parser, Debug)]
#[command(
    name = "vtm-sim",
    about = "Simulated Pioneer 3-AT (ARCOS) and TCM2 compass"
)]
struct Args {
    /// World file (`vtm-world/1`); the robot starts at its `[start]`.
    #[arg(long)]
    world: PathBuf,
    /// File to write the ARCOS pty path to (default `$VTM_RUN_DIR/sim-arcos.pty`).
    #[arg(long)]
    pty_file: Option<PathBuf>,
    /// File to write the TCM2 pty path to (default `$VTM_RUN_DIR/sim-tcm2.pty`).
    #[arg(long)]
    compass_pty_file: Option<PathBuf>,
    /// TCP address for ARCOS clients (MobileSim style), or `off`.
    #[arg(long, default_value = "127.0.0.1:8101")]
    tcp: String,
    /// File to write the bound TCP address to (useful with port 0).
    #[arg(long)]
    tcp_file: Option<PathBuf>,
    /// Seed of the odometry and compass noise.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Simulation step, ms of launch time.
    #[arg(long, default_value_t = 10.0)]
    step_ms: f64,
    /// Odometry distance scale error (0.01 = +1 %).
    #[arg(long, default_value_t = 0.01)]
    odo_scale_error: f64,
    /// Odometry heading drift, degrees per metre.
    #[arg(long, default_value_t = 0.2)]
    odo_drift_deg_per_m: f64,
    /// Perfect odometry (no error at all).
    #[arg(long)]
    odo_exact: bool,
    /// Compass heading noise, degrees (1 sigma).
    #[arg(long, default_value_t = 0.5)]
    compass_noise_deg: f64,
    /// Amplitude of the local magnetic distortion, degrees.
    #[arg(long, default_value_t = 3.0)]
    compass_distortion_deg: f64,
    /// Compass continuous output rate, words/s.
    #[arg(long, default_value_t = 8.0)]
    compass_rate_hz: f64,
    /// Do not publish the ground truth on iceoryx2 (serial links only).
    #[arg(long)]
    no_ipc: bool,
}

/// The TCP side: one client at a time; a new connection replaces the old one.
struct TcpSide {
    listener: TcpListener,
    stream: Option<TcpStream>,
}

fn write_path_file(file: &Path, content: &str) -> Result<()> {
    if let Some(d) = file.parent().filter(|d| !d.as_os_str().is_empty()) {
        vtm_runtime::files::private_dir(d)?;
    }
    vtm_runtime::files::write_atomic(file, format!("{content}\n").as_bytes())?;
    Ok(())
}

fn tcp_write(stream: &mut TcpStream, bytes: &[u8]) -> bool {
    if bytes.is_empty() {
        return true;
    }
    match stream.write(bytes) {
        Ok(_) => true,
        Err(e) if e.kind() == ErrorKind::WouldBlock => true,
        Err(_) => false,
    }
}

fn main() {
    runtime::init_logging();
    if let Err(e) = run() {
        tracing::error!("vtm-sim: {e:#}");
        std::process::exit(1);
    }
}

/// The server on the world's start pose and the compass emulator, as the arguments say.
fn simulation(args: &Args, world: &World, now_ns: u64) -> Simulation {
    let err = if args.odo_exact {
        OdometryErrorModel::exact()
    } else {
        OdometryErrorModel {
            scale_error: args.odo_scale_error,
            heading_drift_rad_per_m: args.odo_drift_deg_per_m.to_radians(),
            ..OdometryErrorModel::default()
        }
    };
    let robot = SimRobot::new(world.start_pose(), RobotLimits::default(), err, args.seed);
    let server = ArcosServer::new(robot, ArcosServer::default_identity());
    let emu = Tcm2Emulator::new(Tcm2Config {
        rate_hz: args.compass_rate_hz,
        noise_deg: args.compass_noise_deg,
        distortion_amplitude_deg: args.compass_distortion_deg,
        seed: args.seed ^ 0x7c32,
        ..Tcm2Config::default()
    });
    Simulation::new(server, emu, (args.step_ms * 1e6) as u64, now_ns)
}

/// The ARCOS and TCM2 pseudo-terminals, their paths written where clients look.
fn open_ptys(args: &Args) -> Result<(Pty, Pty)> {
    let run_dir = runtime::run_dir();
    let arcos_pty = Pty::open().context("opening the ARCOS pseudo-terminal")?;
    let tcm2_pty = Pty::open().context("opening the TCM2 pseudo-terminal")?;
    let pty_file = args
        .pty_file
        .clone()
        .unwrap_or_else(|| run_dir.join("sim-arcos.pty"));
    let cpty_file = args
        .compass_pty_file
        .clone()
        .unwrap_or_else(|| run_dir.join("sim-tcm2.pty"));
    write_path_file(&pty_file, &arcos_pty.path().display().to_string())?;
    write_path_file(&cpty_file, &tcm2_pty.path().display().to_string())?;
    info!(
        arcos_pty = %arcos_pty.path().display(),
        tcm2_pty = %tcm2_pty.path().display(),
        pty_file = %pty_file.display(),
        "vtm-sim: ARCOS and TCM2 pseudo-terminals ready"
    );
    Ok((arcos_pty, tcm2_pty))
}

/// The ARCOS TCP listener, unless `--tcp off`.
fn open_tcp(args: &Args) -> Result<Option<TcpSide>> {
    if args.tcp == "off" {
        return Ok(None);
    }
    let listener = TcpListener::bind(&args.tcp).with_context(|| {
        format!(
            "binding ARCOS TCP {} (is another simulator running? use --tcp off or another port)",
            args.tcp
        )
    })?;
    listener.set_nonblocking(true)?;
    let addr = listener.local_addr()?;
    info!(%addr, "vtm-sim: ARCOS TCP server listening");
    if let Some(f) = &args.tcp_file {
        write_path_file(f, &addr.to_string())?;
    }
    Ok(Some(TcpSide {
        listener,
        stream: None,
    }))
}

fn run() -> Result<()> {
    let args = Args::parse();
    if !(args.step_ms > 0.0 && args.step_ms <= 100.0) {
        bail!("--step-ms {} is out of range (0, 100]", args.step_ms);
    }
    let clock = LaunchClock::from_env()?;
    let shutdown = Shutdown::install()?;
    let world = World::load(&args.world)
        .with_context(|| format!("loading world {}", args.world.display()))?;
    let (arcos_pty, tcm2_pty) = open_ptys(&args)?;
    let mut tcp = open_tcp(&args)?;

    let node;
    let gt_pub = if args.no_ipc {
        None
    } else {
        node = runtime::create_node("vtm-sim").map_err(anyhow::Error::from)?;
        Some(Publisher::new(&node, &topics::GROUND_TRUTH).map_err(anyhow::Error::from)?)
    };

    info!(world = %world.name, start = ?world.start_pose(), "vtm-sim running");
    let mut sim = simulation(&args, &world, clock.now_ns());
    let mut buf = [0u8; 4096];
    while !shutdown.requested() {
        runtime::heartbeat();
        // Wait for input or the next step (bounded).
        let wait_ns = sim.wait_ns(clock.now_ns());
        let wait_real_ms = (clock
            .real_duration(Duration::from_nanos(wait_ns))
            .as_millis() as i32)
            .clamp(0, 20);
        poll_inputs(&arcos_pty, &tcm2_pty, tcp.as_ref(), wait_real_ms);
        sim.begin(clock.now_ns());
        loop {
            let n = arcos_pty.read(&mut buf).context("reading the ARCOS pty")?;
            if n == 0 {
                break;
            }
            arcos_pty.write(&sim.arcos_bytes(Active::Pty, &buf[..n]));
        }
        if let Some(t) = tcp.as_mut() {
            serve_tcp(t, &mut sim, &mut buf)?;
        }
        loop {
            let n = tcm2_pty.read(&mut buf).context("reading the TCM2 pty")?;
            if n == 0 {
                break;
            }
            tcm2_pty.write(&sim.tcm2_bytes(&buf[..n]));
        }
        let out = sim.end();
        if let Some(ms) = out.skipped_ms {
            warn!("vtm-sim: fell behind by {ms} ms; skipping ahead");
        }
        if let (Some(p), Some(msg)) = (&gt_pub, &out.ground_truth) {
            if let Err(e) = p.send(msg) {
                warn!("vtm-sim: publishing ground truth failed: {e}");
            }
        }
        if !out.sip.is_empty() {
            match (out.sip_to, tcp.as_mut().and_then(|t| t.stream.as_mut())) {
                (Active::Tcp, Some(s)) => {
                    tcp_write(s, &out.sip);
                }
                _ => {
                    arcos_pty.write(&out.sip);
                }
            }
        }
        tcm2_pty.write(&out.compass);
        if out.log_status {
            log_status(&sim.server);
        }
    }
    info!("vtm-sim: shutting down");
    Ok(())
}

/// Sleeps in `poll(2)` until a port has input or `wait_ms` passed.
fn poll_inputs(arcos: &Pty, tcm2: &Pty, tcp: Option<&TcpSide>, wait_ms: i32) {
    let pollin = |fd| libc::pollfd {
        fd,
        events: libc::POLLIN,
        revents: 0,
    };
    let mut fds = vec![pollin(arcos.fd()), pollin(tcm2.fd())];
    if let Some(t) = tcp {
        fds.push(pollin(t.listener.as_raw_fd()));
        if let Some(s) = &t.stream {
            fds.push(pollin(s.as_raw_fd()));
        }
    }
    // SAFETY: fds is a valid array of pollfd for its length.
    unsafe { libc::poll(fds.as_mut_ptr(), fds.len() as libc::nfds_t, wait_ms) };
}

/// Accepts a new TCP client (replacing the old one) and serves what the current one sent.
fn serve_tcp(t: &mut TcpSide, sim: &mut Simulation, buf: &mut [u8]) -> Result<()> {
    match t.listener.accept() {
        Ok((s, peer)) => {
            s.set_nonblocking(true)?;
            s.set_nodelay(true).ok();
            info!(%peer, "vtm-sim: TCP client connected");
            t.stream = Some(s);
            sim.tcp_connected();
        }
        Err(e) if e.kind() == ErrorKind::WouldBlock => {}
        Err(e) => warn!("vtm-sim: accept failed: {e}"),
    }
    let mut drop_stream = false;
    if let Some(s) = t.stream.as_mut() {
        loop {
            match s.read(buf) {
                Ok(0) => {
                    drop_stream = true;
                    break;
                }
                Ok(n) => {
                    let reply = sim.arcos_bytes(Active::Tcp, &buf[..n]);
                    if !tcp_write(s, &reply) {
                        drop_stream = true;
                        break;
                    }
                }
                Err(e) if e.kind() == ErrorKind::WouldBlock => break,
                Err(_) => {
                    drop_stream = true;
                    break;
                }
            }
        }
    }
    if drop_stream {
        info!("vtm-sim: TCP client disconnected");
        t.stream = None;
        sim.tcp_disconnected();
    }
    Ok(())
}

fn log_status(server: &ArcosServer) {
    let st = server.stats();
    let p = server.robot().true_pose();
    info!(
        state = ?server.state(),
        sips = st.sips,
        commands = st.commands,
        bad_commands = st.bad_commands,
        garbage_bytes = st.decoder.garbage_bytes,
        bad_checksums = st.decoder.bad_checksums,
        watchdog_stops = st.watchdog_stops,
        east_m = p.east_m,
        north_m = p.north_m,
        "vtm-sim status"
    );
}
