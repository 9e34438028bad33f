//! The robot link against the independent reference peers in `../shared/peers` (relative to
//! the repository root; see its README):
//! - `vtm-base` against AMRISim over TCP, through a tap that decodes AMRISim's own SIPs (its
//!   reported pose is the ground truth vtm-base's odometry must agree with);
//! - ARIA's `ariaprobe` and `simpleMotionCommands` against `vtm-sim` (TCP and pty) and against
//!   AMRISim: every step vtm-sim gives must be within tolerance of what AMRISim gives the same
//!   program.
//!
//! Peers missing (a clone without `../shared/peers` beside it): each test says
//! `skipped: reference peers not installed (see ...)` and passes, unless the peers are required
//! (`CI=true` or `VTM_REQUIRE_PEERS=1`): then it fails saying what is missing. `VTM_SKIP_PEERS=1`
//! skips them where they are installed. How to get them: `launch/README.md`, "Reference peers".
//! Measured figures are printed (`--nocapture`), never asserted as wall-clock deadlines; every
//! wait is bounded.

use crate::common::{bin, root, scratch, unique_ns, wait_for};
use crate::robot_link::{drive, log_file, spawn_sim, wait_connected, Proc, TestPorts, Track};
use std::io::{BufRead, BufReader, Read, Write};
use std::net::{Shutdown, TcpListener, TcpStream};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use vtm_shared::payloads::odometry_flags;

const SYNC0: &[u8] = &[0xFA, 0xFB, 0x03, 0x00, 0x00, 0x00];

/// Where a person reads how to get the peers.
const HOW_TO_GET: &str = "launch/README.md, \"Reference peers\"";

/// The peers directory, checked; `None` (the test skipped, with a message) when the peers or
/// their runtime are missing, or with `VTM_SKIP_PEERS=1`, unless they are required
/// (`CI=true` or `VTM_REQUIRE_PEERS=1`): then a failure that says what is missing.
fn peers_dir() -> Option<PathBuf> {
    let required = crate::common::required("VTM_REQUIRE_PEERS");
    let missing = |what: &str, detail: String| {
        if required {
            panic!(
                "{what} ({detail}; see {HOW_TO_GET}); CI=true or VTM_REQUIRE_PEERS=1 makes this \
                 a failure"
            );
        }
        crate::common::skip(&format!("{what} (see {HOW_TO_GET})"), &detail);
        None
    };
    if std::env::var("VTM_SKIP_PEERS").as_deref() == Ok("1")
        && std::env::var("VTM_REQUIRE_PEERS").as_deref() != Ok("1")
    {
        crate::common::skip("reference peers not wanted", "VTM_SKIP_PEERS=1");
        return None;
    }
    let d = locate_peers();
    let absent: Vec<String> = [
        "amrisim/run",
        "amrisim/AMRISim",
        "aria/ariaprobe",
        "aria/simpleMotionCommands",
    ]
    .iter()
    .map(|f| d.join(f))
    .filter(|p| !p.exists())
    .map(|p| p.display().to_string())
    .collect();
    if !absent.is_empty() {
        return missing(
            "reference peers not installed",
            format!(
                "{} not found; the peers are looked for in $VTM_PEERS_DIR, else in ../shared/peers \
                 beside the repository root {} or beside the main checkout of a git worktree",
                absent.join(", "),
                root().display()
            ),
        );
    }
    if !xvfb() {
        // The peers' runtime packages (libgtk2.0-0, xvfb, xauth): installed once, as their
        // README asks of a test that uses AMRISim.
        static INSTALL: std::sync::Once = std::sync::Once::new();
        INSTALL.call_once(|| {
            eprintln!("peers: Xvfb missing; running launch/install-deps");
            let _ = Command::new(root().join("launch/install-deps"))
                .env("VTM_SKIP_PYTHON", "1")
                .env("VTM_PEERS_DIR", &d)
                .status();
        });
    }
    if !xvfb() {
        return missing(
            "reference peers' runtime not installed",
            "Xvfb is missing (AMRISim runs on it) and launch/install-deps did not install it: \
             apt-get install -y libgtk2.0-0 xvfb xauth"
                .into(),
        );
    }
    Some(d)
}

/// Whether Xvfb (AMRISim's X server) is on the PATH.
fn xvfb() -> bool {
    Command::new("sh")
        .args(["-c", "command -v Xvfb"])
        .stdout(Stdio::null())
        .status()
        .map(|s| s.success())
        .unwrap_or(false)
}

/// `$VTM_PEERS_DIR`, else `../shared/peers` from the repository root, else from the main
/// checkout when this is a git worktree (its common git directory's parent).
fn locate_peers() -> PathBuf {
    if let Some(d) = std::env::var_os("VTM_PEERS_DIR").filter(|d| !d.is_empty()) {
        return PathBuf::from(d);
    }
    let here = root().join("..").join("shared").join("peers");
    if here.exists() {
        return here;
    }
    let common = Command::new("git")
        .args(["rev-parse", "--path-format=absolute", "--git-common-dir"])
        .current_dir(root())
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| PathBuf::from(String::from_utf8_lossy(&o.stdout).trim()));
    match common.as_deref().and_then(Path::parent) {
        Some(main) if main.join("../shared/peers").exists() => main.join("../shared/peers"),
        _ => here,
    }
}

/// A free TCP port other than 8101 (which ARIA tries first, and other runs may use).
fn free_port() -> u16 {
    loop {
        let l = TcpListener::bind("127.0.0.1:0").expect("bind an ephemeral port");
        let p = l.local_addr().unwrap().port();
        if p != 8101 {
            return p;
        }
    }
}

/// AMRISim on `port`, headless, via the peers' `run` script; waits until its port is ready.
fn start_amrisim(peers: &Path, dir: &Path, port: u16, tag: &str) -> Proc {
    let log = dir.join(format!("amrisim-{tag}.log"));
    let f = std::fs::File::create(&log).expect("AMRISim log file");
    let child = Command::new(peers.join("amrisim/run"))
        .arg(port.to_string())
        .env("TMPDIR", dir)
        .stdin(Stdio::null())
        .stdout(Stdio::from(f.try_clone().unwrap()))
        .stderr(Stdio::from(f))
        .spawn()
        .expect("start ../shared/peers/amrisim/run");
    let mut p = Proc {
        child,
        name: "AMRISim run",
    };
    let ready = wait_for(Duration::from_secs(40), || {
        if let Ok(Some(st)) = p.child.try_wait() {
            panic!(
                "AMRISim exited ({st}) before its port was ready:\n{}",
                std::fs::read_to_string(&log).unwrap_or_default()
            );
        }
        std::fs::read_to_string(&log)
            .ok()
            .filter(|s| s.contains(&format!("ready on port {port}")))
    });
    assert!(
        ready.is_some(),
        "AMRISim did not open port {port} within 40 s; log {}",
        log.display()
    );
    p
}

// ------------------------------------------------------------------ a tap decoding AMRISim

/// A pose from one of the peer's SIPs, decoded here from the reference table alone.
#[derive(Debug, Clone, Copy, Default)]
struct PeerSip {
    x_mm: f64,
    y_mm: f64,
    th_deg: f64,
    lvel: i16,
    rvel: i16,
}

#[derive(Default)]
struct TapState {
    /// First bytes the client sent on each connection.
    first_client_bytes: Vec<Vec<u8>>,
    last_sip: Option<PeerSip>,
    sips: u64,
}

/// A transparent TCP proxy in front of the peer: it records what the client sends first and
/// decodes the peer's SIPs. A client connecting while the peer is down is closed at once.
struct Tap {
    port: u16,
    state: Arc<Mutex<TapState>>,
    stop: Arc<AtomicBool>,
}

fn checksum(p: &[u8]) -> u16 {
    let mut c: u16 = 0;
    let mut i = 0;
    while i + 1 < p.len() {
        c = c.wrapping_add(u16::from(p[i]) << 8 | u16::from(p[i + 1]));
        i += 2;
    }
    if i < p.len() {
        c ^= u16::from(p[i]);
    }
    c
}

/// Decodes the SIPs in `buf` (keeping an incomplete tail).
fn decode_sips(buf: &mut Vec<u8>, st: &Mutex<TapState>) {
    loop {
        let Some(s) = buf.windows(2).position(|w| w == [0xFA, 0xFB]) else {
            let keep = usize::from(buf.last() == Some(&0xFA));
            buf.drain(..buf.len() - keep);
            return;
        };
        buf.drain(..s);
        if buf.len() < 3 {
            return;
        }
        let n = usize::from(buf[2]);
        if buf.len() < 3 + n {
            return;
        }
        let pkt: Vec<u8> = buf.drain(..3 + n).collect();
        if n < 3 {
            continue;
        }
        let payload = &pkt[3..3 + n - 2];
        let ck = u16::from(pkt[1 + n]) << 8 | u16::from(pkt[2 + n]);
        if checksum(payload) != ck || !matches!(payload[0], 0x32 | 0x33) || payload.len() < 11 {
            continue;
        }
        let u = |i: usize| u16::from_le_bytes([payload[i], payload[i + 1]]);
        // Offsets count FA as 0: XPOS at 4 = payload[1]; 15 valid bits.
        let s15 = |v: u16| {
            let v = i32::from(v & 0x7FFF);
            f64::from(if v >= 0x4000 { v - 0x8000 } else { v })
        };
        let sip = PeerSip {
            x_mm: s15(u(1)),
            y_mm: s15(u(3)),
            th_deg: f64::from(u(5) as i16) * 360.0 / 4096.0,
            lvel: u(7) as i16,
            rvel: u(9) as i16,
        };
        let mut g = st.lock().unwrap();
        g.last_sip = Some(sip);
        g.sips += 1;
    }
}

impl Tap {
    fn start(upstream: u16) -> Tap {
        let l = TcpListener::bind("127.0.0.1:0").expect("tap listener");
        l.set_nonblocking(true).unwrap();
        let port = l.local_addr().unwrap().port();
        let state = Arc::new(Mutex::new(TapState::default()));
        let stop = Arc::new(AtomicBool::new(false));
        let (st, sp) = (state.clone(), stop.clone());
        std::thread::spawn(move || {
            while !sp.load(Ordering::SeqCst) {
                let c = match l.accept() {
                    Ok((c, _)) => c,
                    Err(_) => {
                        std::thread::sleep(Duration::from_millis(10));
                        continue;
                    }
                };
                c.set_nonblocking(false).unwrap();
                let addr = std::net::SocketAddr::from(([127, 0, 0, 1], upstream));
                let Ok(s) = TcpStream::connect_timeout(&addr, Duration::from_millis(500)) else {
                    let _ = c.shutdown(Shutdown::Both);
                    continue;
                };
                let _ = c.set_nodelay(true);
                let _ = s.set_nodelay(true);
                let conn = {
                    let mut g = st.lock().unwrap();
                    g.first_client_bytes.push(Vec::new());
                    g.last_sip = None;
                    g.first_client_bytes.len() - 1
                };
                for (mut from, mut to, up) in [
                    (c.try_clone().unwrap(), s.try_clone().unwrap(), true),
                    (s, c, false),
                ] {
                    let (st, sp) = (st.clone(), sp.clone());
                    std::thread::spawn(move || {
                        let _ = from.set_read_timeout(Some(Duration::from_millis(100)));
                        let mut b = [0u8; 2048];
                        let mut acc = Vec::new();
                        while !sp.load(Ordering::SeqCst) {
                            let n = match from.read(&mut b) {
                                Ok(0) => break,
                                Ok(n) => n,
                                Err(e)
                                    if matches!(
                                        e.kind(),
                                        std::io::ErrorKind::WouldBlock
                                            | std::io::ErrorKind::TimedOut
                                    ) =>
                                {
                                    continue
                                }
                                Err(_) => break,
                            };
                            if up {
                                let mut g = st.lock().unwrap();
                                let f = &mut g.first_client_bytes[conn];
                                if f.len() < 64 {
                                    f.extend_from_slice(&b[..n.min(64 - f.len())]);
                                }
                            } else {
                                acc.extend_from_slice(&b[..n]);
                                if acc.len() > 4096 {
                                    acc.clear();
                                }
                                decode_sips(&mut acc, &st);
                            }
                            if to.write_all(&b[..n]).is_err() {
                                break;
                            }
                        }
                        let _ = from.shutdown(Shutdown::Both);
                        let _ = to.shutdown(Shutdown::Both);
                    });
                }
            }
        });
        Tap { port, state, stop }
    }

    fn last_sip(&self) -> Option<PeerSip> {
        self.state.lock().unwrap().last_sip
    }
}

impl Drop for Tap {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::SeqCst);
    }
}

fn spawn_base_at(dir: &Path, ns: &str, robot: &str, log: &str) -> Proc {
    let child = Command::new(bin("vtm-base"))
        .args(["--robot", robot])
        .env("VTM_NS", ns)
        .env("VTM_RUN_DIR", dir)
        .env_remove("VTM_TIME_SCALE")
        .env_remove("VTM_CLOCK_EPOCH_NS")
        .stdin(Stdio::null())
        .stdout(log_file(dir, &format!("{log}-out")))
        .stderr(log_file(dir, log))
        .spawn()
        .expect("start vtm-base");
    Proc {
        child,
        name: "vtm-base",
    }
}

/// Waits (bounded) until both vtm-base's odometry and the peer's SIPs show the robot at rest
/// and vtm-base has seen a few more SIPs; returns the time until rest was first seen.
fn wait_at_rest(ports: &TestPorts, t: &mut Track, tap: &Tap, limit: Duration) -> Duration {
    let t0 = Instant::now();
    let mut still_since: Option<(u64, Duration)> = None;
    wait_for(limit, || {
        t.update(ports);
        let o = t.odo?;
        let p = tap.last_sip()?;
        let rest = o.forward_mps == 0.0 && o.turn_rate_radps == 0.0 && p.lvel == 0 && p.rvel == 0;
        if !rest {
            still_since = None;
            return None;
        }
        let (s, at) = *still_since.get_or_insert((o.seq, t0.elapsed()));
        (o.seq >= s + 3).then_some(at)
    })
    .unwrap_or_else(|| panic!("not at rest within {limit:?}: odometry {:?}", t.odo))
}

/// vtm-base against AMRISim: connect, drive, turn, stop, AMRISim restarted, vtm-base
/// restarted. Tolerances: vtm-base's pose against the pose in AMRISim's own SIPs at rest:
/// 5 mm and 0.5 degrees (both read the same packets; the margin covers one SIP of lag).
#[test]
fn base_against_amrisim_over_tcp() {
    let Some(peers) = peers_dir() else { return };
    let dir = scratch("peers_base_amrisim");
    let port = free_port();
    let amri = start_amrisim(&peers, &dir, port, "1");
    let tap = Tap::start(port);
    let ns = unique_ns("pamri");
    let mut ports = TestPorts::new(&ns);
    let robot = format!("tcp:127.0.0.1:{}", tap.port);
    let t_spawn = Instant::now();
    let base = spawn_base_at(&dir, &ns, &robot, "base");
    let mut t = Track::default();
    wait_connected(&ports, &mut t, 1, Duration::from_secs(30)).unwrap_or_else(|| {
        panic!(
            "vtm-base did not connect to AMRISim within 30 s; see {}",
            dir.join("base.log").display()
        )
    });
    println!(
        "[figures] vtm-base -> AMRISim: connected (session 1) {:.2} s after the process started",
        t_spawn.elapsed().as_secs_f64()
    );
    let first = tap.state.lock().unwrap().first_client_bytes[0].clone();
    assert!(
        first.starts_with(SYNC0),
        "vtm-base's first packet must be SYNC0, was {first:02x?}"
    );
    let agree = |t: &Track, tap: &Tap, what: &str| {
        let o = t.odo.unwrap();
        let p = tap.last_sip().expect("a SIP from AMRISim");
        let (dx, dy) = (o.x_m * 1000.0 - p.x_mm, o.y_m * 1000.0 - p.y_mm);
        let dth = (o.heading_rad.to_degrees() - p.th_deg + 540.0).rem_euclid(360.0) - 180.0;
        println!(
            "[figures] {what}: vtm-base ({:.1} mm, {:.1} mm, {:.2} deg), AMRISim ({:.1} mm, {:.1} mm, {:.2} deg)",
            o.x_m * 1000.0,
            o.y_m * 1000.0,
            o.heading_rad.to_degrees(),
            p.x_mm,
            p.y_mm,
            p.th_deg
        );
        assert!(
            dx.abs() <= 5.0 && dy.abs() <= 5.0 && dth.abs() <= 0.5,
            "{what}: vtm-base's odometry differs from AMRISim's pose by ({dx:.1} mm, {dy:.1} mm, {dth:.2} deg)"
        );
        (o, p)
    };
    wait_at_rest(&ports, &mut t, &tap, Duration::from_secs(10));
    let (o0, _) = agree(&t, &tap, "at connection");
    assert!(
        (o0.battery_v - 13.0).abs() < 0.05,
        "battery {} V",
        o0.battery_v
    );

    // 0.3 m/s for 3 s, then no more steering: vtm-base's steering timeout stops the robot.
    drive(&mut ports, &mut t, 0.3, 0.0, 3.0);
    let rest = wait_at_rest(&ports, &mut t, &tap, Duration::from_secs(10));
    println!(
        "[figures] steering stopped: both at rest {:.2} s after the last steering message",
        rest.as_secs_f64()
    );
    let (o1, p1) = agree(&t, &tap, "after 0.3 m/s for 3 s");
    println!(
        "[figures] 0.3 m/s x 3 s: vtm-base {:.3} m, AMRISim {:.3} m",
        o1.x_m,
        p1.x_mm / 1000.0
    );
    // Physics bound: at most 0.3 m/s for the 3 s plus the 0.3 s steering timeout; at least
    // the 3 s less AMRISim's 1 s ramp up.
    assert!(
        (0.6..=1.0).contains(&o1.x_m),
        "0.3 m/s for 3 s gave {:.3} m",
        o1.x_m
    );

    // 30 deg/s for 3 s.
    drive(&mut ports, &mut t, 0.0, 30f64.to_radians(), 3.0);
    wait_at_rest(&ports, &mut t, &tap, Duration::from_secs(10));
    let (o2, p2) = agree(&t, &tap, "after 30 deg/s for 3 s");
    let turned = (o2.heading_rad - o1.heading_rad).to_degrees();
    println!(
        "[figures] 30 deg/s x 3 s: vtm-base {turned:.1} deg, AMRISim {:.1} deg",
        p2.th_deg - p1.th_deg
    );
    assert!((75.0..=100.0).contains(&turned), "turned {turned:.1} deg");

    // AMRISim stopped: vtm-base notices; started again on the same port: session 2.
    let t_kill = Instant::now();
    drop(amri);
    let lost = wait_for(Duration::from_secs(10), || {
        t.update(&ports);
        t.odo
            .filter(|o| o.flags & odometry_flags::CONNECTED == 0)
            .map(|_| t_kill.elapsed())
    })
    .expect("vtm-base did not report the link lost within 10 s of stopping AMRISim");
    println!(
        "[figures] AMRISim stopped: link loss published {:.3} s after SIGTERM to its run script",
        lost.as_secs_f64()
    );
    let amri = start_amrisim(&peers, &dir, port, "2");
    let back = wait_connected(&ports, &mut t, 2, Duration::from_secs(30))
        .expect("vtm-base did not reconnect (session 2) within 30 s of AMRISim's port reopening");
    println!(
        "[figures] AMRISim restarted: vtm-base reconnected {:.2} s after its port was ready (session {})",
        back.as_secs_f64(),
        t.odo.unwrap().session
    );
    assert_eq!(t.odo.unwrap().session, 2);
    wait_at_rest(&ports, &mut t, &tap, Duration::from_secs(10));
    agree(&t, &tap, "new AMRISim robot");

    // vtm-base itself restarted: the session number goes on (3), not back to 1.
    drop(base);
    let _base = spawn_base_at(&dir, &ns, &robot, "base2");
    let again = wait_connected(&ports, &mut t, 3, Duration::from_secs(30))
        .expect("restarted vtm-base did not connect as session 3 within 30 s");
    println!(
        "[figures] vtm-base restarted: session {} after {:.2} s",
        t.odo.unwrap().session,
        again.as_secs_f64()
    );
    let saved = std::fs::read_to_string(dir.join("base-session.json")).unwrap_or_default();
    assert!(saved.contains("\"session\": 3"), "state file: {saved:?}");
    for (i, f) in tap
        .state
        .lock()
        .unwrap()
        .first_client_bytes
        .iter()
        .enumerate()
    {
        assert!(
            f.is_empty() || f.starts_with(SYNC0),
            "connection {i}: first bytes {f:02x?}"
        );
    }
    drop(amri);
}

// ------------------------------------------------------------------ ARIA against vtm-sim

/// Output lines of a program, each with the time since it started.
struct Run {
    lines: Vec<(Duration, String)>,
    status: Option<std::process::ExitStatus>,
}

impl Run {
    fn text(&self) -> String {
        self.lines
            .iter()
            .map(|(t, l)| format!("{:7.3} {l}\n", t.as_secs_f64()))
            .collect()
    }
    fn has(&self, s: &str) -> bool {
        self.lines.iter().any(|(_, l)| l.contains(s))
    }
}

/// Runs an ARIA program with `args` (killed after `limit`), saving its output in `dir`.
fn run_aria(prog: &Path, args: &[String], dir: &Path, tag: &str, limit: Duration) -> Run {
    let mut child = Command::new(prog)
        .args(args)
        .current_dir(dir)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap_or_else(|e| panic!("cannot run {}: {e}", prog.display()));
    let t0 = Instant::now();
    let lines = Arc::new(Mutex::new(Vec::new()));
    let mut readers = Vec::new();
    let out: Box<dyn Read + Send> = Box::new(child.stdout.take().unwrap());
    let err: Box<dyn Read + Send> = Box::new(child.stderr.take().unwrap());
    for r in [out, err] {
        let lines = lines.clone();
        readers.push(std::thread::spawn(move || {
            for l in BufReader::new(r).lines().map_while(Result::ok) {
                lines.lock().unwrap().push((t0.elapsed(), l));
            }
        }));
    }
    let status = wait_for(limit, || child.try_wait().ok().flatten());
    if status.is_none() {
        let _ = child.kill();
        let _ = child.wait();
    }
    for r in readers {
        let _ = r.join();
    }
    let mut lines = std::mem::take(&mut *lines.lock().unwrap());
    lines.sort_by_key(|(t, _)| *t);
    let run = Run { lines, status };
    let _ = std::fs::write(dir.join(format!("{tag}.out")), run.text());
    run
}

/// `ariaprobe: <step>: pose=(X mm, Y mm, TH deg) ... motors=M batt=BV ...` lines.
#[derive(Debug, Clone)]
struct Step {
    name: String,
    x: f64,
    y: f64,
    th: f64,
    motors: i64,
    batt: f64,
}

fn num_after(l: &str, key: &str) -> Option<f64> {
    let rest = &l[l.find(key)? + key.len()..];
    let end = rest
        .find(|c: char| !(c.is_ascii_digit() || c == '.' || c == '-'))
        .unwrap_or(rest.len());
    rest[..end].parse().ok()
}

fn probe_steps(r: &Run) -> Vec<Step> {
    r.lines
        .iter()
        .filter_map(|(_, l)| {
            let l = &l[l.find("ariaprobe: ")? + 11..];
            let (name, rest) = l.split_once(": pose=(")?;
            let mut it = rest.split(',');
            let x = num_after(it.next()?, "")?;
            let y = num_after(it.next()?.trim(), "")?;
            let th = num_after(it.next()?.trim(), "")?;
            Some(Step {
                name: name.to_string(),
                x,
                y,
                th,
                motors: num_after(l, "motors=")? as i64,
                batt: num_after(l, "batt=")?,
            })
        })
        .collect()
}

/// `simpleMotionCommands: Pose=(x,y,th), Trans. Vel=..., Rot. Vel=..., Battery=B V` lines.
fn smc_poses(r: &Run) -> Vec<Step> {
    r.lines
        .iter()
        .filter_map(|(_, l)| {
            let rest = &l[l.find("Pose=(")? + 6..];
            let mut it = rest.split(',');
            Some(Step {
                name: "pose".into(),
                x: num_after(it.next()?, "")?,
                y: num_after(it.next()?, "")?,
                th: num_after(it.next()?, "")?,
                motors: 1,
                batt: num_after(l, "Battery=")?,
            })
        })
        .collect()
}

fn angle_diff(a: f64, b: f64) -> f64 {
    (a - b + 540.0).rem_euclid(360.0) - 180.0
}

/// Compares each step's motion (displacement and turn since the previous printed pose)
/// with AMRISim's for the same step. Tolerance: 100 mm + 10 % of AMRISim's displacement, and
/// 5 degrees + 10 % of its turn. AMRISim steps its simulation on wall time, so its own results
/// vary under load, and its ramps lag behind vtm-sim's (how much: `docs/reliability.md`,
/// "The robot link").
fn compare_steps(what: &str, amri: &[Step], ours: &[Step]) {
    assert_eq!(
        amri.iter().map(|s| &s.name).collect::<Vec<_>>(),
        ours.iter().map(|s| &s.name).collect::<Vec<_>>(),
        "{what}: not the same steps as against AMRISim"
    );
    let origin = Step {
        name: String::new(),
        x: 0.0,
        y: 0.0,
        th: 0.0,
        motors: 1,
        batt: 0.0,
    };
    for i in 0..amri.len() {
        let (a, o) = (&amri[i], &ours[i]);
        let (pa, po) = if i == 0 {
            (&origin, &origin)
        } else {
            (&amri[i - 1], &ours[i - 1])
        };
        let (ax, ay, ath) = (a.x - pa.x, a.y - pa.y, angle_diff(a.th, pa.th));
        let (ox, oy, oth) = (o.x - po.x, o.y - po.y, angle_diff(o.th, po.th));
        let tol = 100.0 + 0.1 * ax.hypot(ay);
        let tol_th = 5.0 + 0.1 * ath.abs();
        let (dd, dth) = ((ox - ax).hypot(oy - ay), oth - ath);
        println!(
            "[figures] {what} '{}': vtm-sim pose ({:.0}, {:.0}, {:.1}) step ({ox:.0} mm, {oy:.0} mm, {oth:.1} deg); AMRISim pose ({:.0}, {:.0}, {:.1}) step ({ax:.0} mm, {ay:.0} mm, {ath:.1} deg); batt {:.2}/{:.2} V",
            a.name, o.x, o.y, o.th, a.x, a.y, a.th, o.batt, a.batt
        );
        assert!(
            dd <= tol && dth.abs() <= tol_th,
            "{what} '{}': vtm-sim's step differs from AMRISim's by {dd:.0} mm and {dth:.1} deg \
             (tolerance {tol:.0} mm, {tol_th:.1} deg): vtm-sim {o:?} after {po:?}, AMRISim {a:?} after {pa:?}",
            a.name
        );
        assert_eq!(o.motors, a.motors, "{what} '{}': motors", a.name);
        assert!(
            (o.batt - a.batt).abs() < 0.05,
            "{what} '{}': battery {} V vs AMRISim {} V",
            a.name,
            o.batt,
            a.batt
        );
    }
}

/// Which way an ARIA program reaches vtm-sim.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Via {
    Tcp,
    Pty,
}

/// Runs `prog` against AMRISim and against vtm-sim over TCP and the pty, in parallel.
fn aria_three_ways(prog: &str, limit: Duration) -> (Run, Vec<(Via, Run)>) {
    let peers = peers_dir().expect("checked by the caller");
    let exe = peers.join("aria").join(prog);
    let dir = scratch(&format!("peers_{prog}"));
    let amri_dir = dir.join("amrisim");
    std::fs::create_dir_all(&amri_dir).unwrap();
    let port = free_port();
    let (e2, d2, p2) = (exe.clone(), amri_dir.clone(), peers.clone());
    let amri = std::thread::spawn(move || {
        let _a = start_amrisim(&p2, &d2, port, "1");
        let args = vec![
            "-rh".to_string(),
            "127.0.0.1".into(),
            "-rrtp".into(),
            port.to_string(),
        ];
        run_aria(&e2, &args, &d2, "amrisim", limit)
    });
    let mut ours = Vec::new();
    for via in [Via::Tcp, Via::Pty] {
        let exe = exe.clone();
        let tag = format!("{prog}_{via:?}");
        ours.push(std::thread::spawn(move || {
            let ns = unique_ns("paria");
            let sim = spawn_sim(&tag, &ns, false);
            let args: Vec<String> = match via {
                Via::Tcp => {
                    let (h, p) = sim.tcp.rsplit_once(':').unwrap();
                    vec!["-rh".into(), h.into(), "-rrtp".into(), p.into()]
                }
                Via::Pty => {
                    // ARIA tries a simulator on localhost:8101 before the serial device.
                    assert!(
                        TcpStream::connect_timeout(
                            &"127.0.0.1:8101".parse().unwrap(),
                            Duration::from_millis(200)
                        )
                        .is_err(),
                        "something listens on 127.0.0.1:8101: ARIA would connect to it instead \
                         of vtm-sim's pty; stop it and run again"
                    );
                    let pty = std::fs::read_to_string(&sim.pty_file).unwrap();
                    vec!["-rp".into(), pty.trim().to_string()]
                }
            };
            let r = run_aria(&exe, &args, &sim.dir, "aria", limit);
            (via, r)
        }));
    }
    let amri = amri.join().expect("AMRISim run");
    let ours = ours
        .into_iter()
        .map(|h| h.join().expect("vtm-sim run"))
        .collect();
    (amri, ours)
}

fn check_connected(what: &str, r: &Run, amri: &Run) {
    assert!(
        r.status.is_some_and(|s| s.success()),
        "{what} did not finish cleanly ({:?}):\n{}",
        r.status,
        r.text()
    );
    assert!(r.has("Name: vtm-sim"), "{what}: identity:\n{}", r.text());
    for l in ["Type: Pioneer", "Subtype: p3at-sh"] {
        assert!(r.has(l) && amri.has(l), "{what}: '{l}' missing");
    }
    // No CONFIG wait: no warning about a lateral maximum ARIA takes from CONFIG, and no
    // probing for what CONFIG would have said.
    assert!(
        !r.has("setAbsoluteMaxLatVel"),
        "{what}: ARIA had no CONFIG packet:\n{}",
        r.text()
    );
}

#[test]
fn ariaprobe_against_vtm_sim_matches_amrisim() {
    if peers_dir().is_none() {
        return;
    }
    let (amri, ours) = aria_three_ways("ariaprobe", Duration::from_secs(120));
    assert!(
        amri.status.is_some_and(|s| s.success()) && amri.has("CONFIG packet arrived"),
        "ariaprobe against AMRISim failed:\n{}",
        amri.text()
    );
    let a_steps = probe_steps(&amri);
    assert!(a_steps.len() >= 7, "AMRISim steps: {a_steps:?}");
    let connect_time = |r: &Run| {
        r.lines
            .iter()
            .find(|(_, l)| l.contains("ariaprobe: connected"))
            .map(|(t, _)| t.as_secs_f64())
    };
    for (via, r) in &ours {
        let what = format!("ariaprobe via {via:?}");
        check_connected(&what, r, &amri);
        assert!(r.has("CONFIG packet arrived"), "{what}:\n{}", r.text());
        println!(
            "[figures] {what}: connected after {:?} s (AMRISim {:?} s)",
            connect_time(r),
            connect_time(&amri)
        );
        let steps = probe_steps(r);
        compare_steps(&what, &a_steps, &steps);
        // The acceptance: move(500) within 5 % of 500 mm, setHeading(0) within 3
        // degrees, 13.0 V from getRealBatteryVoltage().
        let find = |n: &str| steps.iter().find(|s| s.name.starts_with(n)).unwrap();
        let (before, after) = (find("after 30 deg/s"), find("after move(500)"));
        let moved = (after.x - before.x).hypot(after.y - before.y);
        println!(
            "[figures] {what}: move(500) moved {moved:.1} mm; setHeading(0) -> {:.2} deg",
            find("after setHeading").th
        );
        assert!(
            (moved - 500.0).abs() <= 25.0,
            "{what}: move(500) moved {moved:.1} mm"
        );
        assert!(
            find("after setHeading").th.abs() <= 3.0,
            "{what}: setHeading(0)"
        );
        assert!(steps.iter().all(|s| (s.batt - 13.0).abs() < 0.05));
    }
}

#[test]
fn simple_motion_commands_against_vtm_sim_matches_amrisim() {
    if peers_dir().is_none() {
        return;
    }
    let (amri, ours) = aria_three_ways("simpleMotionCommands", Duration::from_secs(120));
    assert!(
        amri.status.is_some_and(|s| s.success()),
        "simpleMotionCommands against AMRISim failed:\n{}",
        amri.text()
    );
    let a = smc_poses(&amri);
    assert_eq!(a.len(), 2, "AMRISim poses: {a:?}\n{}", amri.text());
    for (via, r) in &ours {
        let what = format!("simpleMotionCommands via {via:?}");
        check_connected(&what, r, &amri);
        let o = smc_poses(r);
        // Start and end pose: the whole program is one step (~2.5 m of driving, three turns).
        compare_steps(&what, &a, &o);
        // getBatteryVoltage() reads 13.0 V as from AMRISim.
        assert!(
            o.iter().all(|s| (s.batt - 13.0).abs() < 0.05),
            "{what}: {o:?}"
        );
    }
}
