//! The robot link across real processes: the independent `soar` client against `vtm-sim`
//! (TCP and pty), and `vtm-base` against `vtm-sim` over TCP and over the pseudo-terminals,
//! through a byte-mangling, link-cutting proxy, checked against the simulator's ground truth.
//!
//! Every wait is bounded. soar missing (the tests' virtual environment that
//! `launch/install-deps` makes): skipped with a message, unless
//! `VTM_REQUIRE_SOAR=1` (or `CI=true`), which turns the skip into a failure.

use crate::common::{bin, root, scratch, unique_ns, wait_for};
use std::io::{Read, Write};
use std::net::{TcpListener, TcpStream};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use vtm_runtime::clock::LaunchClock;
use vtm_runtime::ports::{Publisher, Subscriber, VtmNode};
use vtm_runtime::runtime;
use vtm_shared::payloads::{odometry_flags, CompassHeading, GroundTruthPose, Odometry, Steering};
use vtm_shared::topics;
use vtm_sim::OdometryErrorModel;
use vtm_world::geometry::{azimuth_diff_deg, wrap_pi, yaw_to_azimuth};
use vtm_world::Pose2;

/// A child process killed on drop.
pub(crate) struct Proc {
    pub(crate) child: Child,
    pub(crate) name: &'static str,
}

impl Drop for Proc {
    fn drop(&mut self) {
        // SIGTERM first so the services shut down cleanly, then make sure.
        crate::common::signal(self.child.id() as i32, nix::sys::signal::Signal::SIGTERM);
        let deadline = Instant::now() + Duration::from_secs(3);
        while Instant::now() < deadline {
            if let Ok(Some(_)) = self.child.try_wait() {
                return;
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        eprintln!("{} did not stop on SIGTERM; killing", self.name);
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

pub(crate) fn log_file(dir: &Path, name: &str) -> Stdio {
    Stdio::from(std::fs::File::create(dir.join(format!("{name}.log"))).expect("log file"))
}

pub(crate) struct Sim {
    _proc: Proc,
    pub(crate) tcp: String,
    pub(crate) pty_file: PathBuf,
    tcm2_file: PathBuf,
    pub(crate) dir: PathBuf,
}

pub(crate) fn read_file_when_ready(p: &Path) -> String {
    wait_for(Duration::from_secs(20), || {
        std::fs::read_to_string(p)
            .ok()
            .map(|s| s.trim().to_string())
            .filter(|s| !s.is_empty())
    })
    .unwrap_or_else(|| panic!("{} was not written within 20 s", p.display()))
}

pub(crate) fn spawn_sim(tag: &str, ns: &str, ipc: bool) -> Sim {
    let dir = scratch(&format!("robot_link_{tag}"));
    let mut cmd = Command::new(bin("vtm-sim"));
    cmd.arg("--world")
        .arg(root().join("worlds/minimal.toml"))
        .args(["--tcp", "127.0.0.1:0", "--seed", "5"])
        .arg("--tcp-file")
        .arg(dir.join("tcp"))
        .arg("--pty-file")
        .arg(dir.join("arcos.pty"))
        .arg("--compass-pty-file")
        .arg(dir.join("tcm2.pty"))
        .env("VTM_NS", ns)
        .env("VTM_RUN_DIR", &dir)
        .env_remove("VTM_TIME_SCALE")
        .env_remove("VTM_CLOCK_EPOCH_NS")
        .stdin(Stdio::null())
        .stdout(log_file(&dir, "sim-out"))
        .stderr(log_file(&dir, "sim"));
    if !ipc {
        cmd.arg("--no-ipc");
    }
    let child = cmd.spawn().expect("start vtm-sim");
    let proc_ = Proc {
        child,
        name: "vtm-sim",
    };
    let tcp = read_file_when_ready(&dir.join("tcp"));
    read_file_when_ready(&dir.join("arcos.pty"));
    read_file_when_ready(&dir.join("tcm2.pty"));
    Sim {
        _proc: proc_,
        tcp,
        pty_file: dir.join("arcos.pty"),
        tcm2_file: dir.join("tcm2.pty"),
        dir,
    }
}

fn spawn_base(sim: &Sim, ns: &str, robot: &str, compass: Option<&Path>) -> Proc {
    let mut cmd = Command::new(bin("vtm-base"));
    cmd.args(["--robot", robot])
        .env("VTM_NS", ns)
        .env("VTM_RUN_DIR", &sim.dir)
        .env_remove("VTM_TIME_SCALE")
        .env_remove("VTM_CLOCK_EPOCH_NS")
        .stdin(Stdio::null())
        .stdout(log_file(&sim.dir, "base-out"))
        .stderr(log_file(&sim.dir, "base"));
    if let Some(c) = compass {
        cmd.arg("--compass").arg(format!("@{}", c.display()));
    }
    Proc {
        child: cmd.spawn().expect("start vtm-base"),
        name: "vtm-base",
    }
}

// ---------------------------------------------------------------- soar (independent client)

/// True if the tests' Python can load soar's ARCOS client and pyserial (`soar_drive.py --check`);
/// otherwise skips (false) or fails, as configured.
fn soar_ready() -> bool {
    crate::common::python_ready(
        "tests/python/soar_drive.py",
        "soar ARCOS client",
        "VTM_REQUIRE_SOAR",
    )
}

fn run_soar(url: &str) -> serde_json::Value {
    let script = root().join("tests/python/soar_drive.py");
    let mut child = Command::new(crate::common::python().expect("checked by soar_ready"))
        .arg(&script)
        .arg(url)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start the tests' Python");
    let deadline = Instant::now() + Duration::from_secs(60);
    let status = loop {
        if let Some(s) = child.try_wait().expect("wait python") {
            break s;
        }
        if Instant::now() >= deadline {
            let _ = child.kill();
            let _ = child.wait();
            panic!("soar_drive.py did not finish within 60 s");
        }
        std::thread::sleep(Duration::from_millis(50));
    };
    let mut out = String::new();
    child
        .stdout
        .take()
        .unwrap()
        .read_to_string(&mut out)
        .unwrap();
    let mut err = String::new();
    child
        .stderr
        .take()
        .unwrap()
        .read_to_string(&mut err)
        .unwrap();
    let v: serde_json::Value = serde_json::from_str(out.trim())
        .unwrap_or_else(|e| panic!("soar output is not JSON ({e}): {out}\n{err}"));
    assert!(status.success(), "soar_drive.py failed: {v}\n{err}");
    v
}

fn check_soar_motion(v: &serde_json::Value) {
    let id: Vec<&str> = v["identity"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s.as_str().unwrap())
        .collect();
    assert_eq!(id, ["vtm-sim", "Pioneer", "p3at-sh"]);
    let s = &v["samples"];
    let f = |k: &str, f: &str| s[k][f].as_f64().unwrap_or_else(|| panic!("{k}.{f} in {v}"));
    // Motors: FLAGS bit 0 on after OPEN (as AMRISim has them) and after ENABLE.
    assert_eq!(s["start"]["flags"].as_u64().unwrap() & 1, 1);
    assert_eq!(s["enabled"]["flags"].as_u64().unwrap() & 1, 1);
    // VEL 300 mm/s held for T s (measured by the client) with the P3AT's symmetric 300 mm/s²
    // ramps covers 300 * T mm once the robot has stopped; the turn likewise 30 * T' degrees
    // (symmetric 100 deg/s² ramps). A Python client's command latency jitters: +-100 mm, +-10 deg.
    let t_vel = v["timing"]["vel_s"].as_f64().unwrap();
    let t_rvel = v["timing"]["rvel_s"].as_f64().unwrap();
    assert!(
        f("straight", "x_mm") - f("start", "x_mm") > 200.0,
        "not moving under VEL: {v}"
    );
    let travelled = f("stopped", "x_mm") - f("start", "x_mm");
    assert!(
        (travelled - 300.0 * t_vel).abs() < 100.0,
        "travelled {travelled} mm in {t_vel} s: {v}"
    );
    assert!(
        f("stopped", "y_mm").abs() < 30.0 && f("stopped", "th_deg").abs() < 3.0,
        "{v}"
    );
    let turned = f("end", "th_deg") - f("stopped", "th_deg");
    assert!(
        (turned - 30.0 * t_rvel).abs() < 10.0,
        "turned {turned} deg in {t_rvel} s: {v}"
    );
    assert!(
        (f("end", "x_mm") - f("stopped", "x_mm")).abs() < 20.0,
        "{v}"
    );
}

#[test]
fn soar_drives_vtm_sim_over_tcp() {
    if !soar_ready() {
        return;
    }
    let sim = spawn_sim("soar_tcp", &unique_ns("soart"), false);
    let v = run_soar(&format!("socket://{}", sim.tcp));
    check_soar_motion(&v);
}

#[test]
fn soar_drives_vtm_sim_over_pty() {
    if !soar_ready() {
        return;
    }
    let sim = spawn_sim("soar_pty", &unique_ns("soarp"), false);
    let pty = std::fs::read_to_string(&sim.pty_file)
        .unwrap()
        .trim()
        .to_string();
    let v = run_soar(&pty);
    check_soar_motion(&v);
}

// ---------------------------------------------------------------- vtm-base against vtm-sim

/// `VTM_NS` is read when ports are created; the test process creates its ports under this lock.
static NS_LOCK: Mutex<()> = Mutex::new(());

pub(crate) struct TestPorts {
    _node: VtmNode,
    steer: Publisher<Steering>,
    odo: Subscriber<Odometry>,
    compass: Subscriber<CompassHeading>,
    gt: Subscriber<GroundTruthPose>,
    seq: u64,
    clock: LaunchClock,
}

impl TestPorts {
    pub(crate) fn new(ns: &str) -> TestPorts {
        let _g = NS_LOCK.lock().unwrap_or_else(|e| e.into_inner());
        let old = std::env::var("VTM_NS").ok();
        std::env::set_var("VTM_NS", ns);
        let node = runtime::create_node("it-robot-link").expect("node");
        let p = TestPorts {
            steer: Publisher::new(&node, &topics::STEERING).expect("steering publisher"),
            odo: Subscriber::new(&node, &topics::ODOMETRY).expect("odometry subscriber"),
            compass: Subscriber::new(&node, &topics::COMPASS).expect("compass subscriber"),
            gt: Subscriber::new(&node, &topics::GROUND_TRUTH).expect("ground truth subscriber"),
            _node: node,
            seq: 0,
            clock: LaunchClock::real(),
        };
        match old {
            Some(v) => std::env::set_var("VTM_NS", v),
            None => std::env::remove_var("VTM_NS"),
        }
        p
    }

    fn steer(&mut self, v: f64, w: f64) {
        self.seq += 1;
        let m = Steering {
            seq: self.seq,
            time_ns: self.clock.now_ns(),
            forward_mps: v,
            turn_rate_radps: w,
            mode: 1,
            ..Default::default()
        };
        self.steer.send(&m).expect("send steering");
    }
}

/// Tracks the newest odometry and ground truth, and the true path length.
#[derive(Default)]
pub(crate) struct Track {
    pub(crate) odo: Option<Odometry>,
    gt: Option<GroundTruthPose>,
    start: Option<Pose2>,
    dist_m: f64,
    turned_rad: f64,
    headings: Vec<(f64, f64)>,
}

impl Track {
    pub(crate) fn update(&mut self, p: &TestPorts) {
        p.odo.drain(|o| self.odo = Some(*o)).unwrap();
        let mut gts = Vec::new();
        p.gt.drain(|g| gts.push(*g)).unwrap();
        for g in gts {
            if let Some(prev) = self.gt {
                self.dist_m += (g.east_m - prev.east_m).hypot(g.north_m - prev.north_m);
                self.turned_rad += wrap_pi(g.yaw_rad - prev.yaw_rad).abs();
            }
            self.gt = Some(g);
        }
        let mut cs = Vec::new();
        p.compass.drain(|c| cs.push(*c)).unwrap();
        if let Some(g) = self.gt {
            for c in cs {
                if c.flags & 1 == 1 {
                    self.headings
                        .push((c.azimuth_deg, yaw_to_azimuth(g.yaw_rad)));
                }
            }
        }
    }

    fn connected(&self, session: u32) -> bool {
        self.odo
            .is_some_and(|o| o.session == session && o.flags & odometry_flags::CONNECTED != 0)
    }
}

/// Publishes steering at 50 Hz for `secs`, keeping the track updated.
pub(crate) fn drive(p: &mut TestPorts, t: &mut Track, v: f64, w: f64, secs: f64) {
    let end = Instant::now() + Duration::from_secs_f64(secs);
    while Instant::now() < end {
        p.steer(v, w);
        t.update(p);
        std::thread::sleep(Duration::from_millis(20));
    }
}

pub(crate) fn idle(p: &TestPorts, t: &mut Track, secs: f64) {
    let end = Instant::now() + Duration::from_secs_f64(secs);
    while Instant::now() < end {
        t.update(p);
        std::thread::sleep(Duration::from_millis(20));
    }
}

pub(crate) fn wait_connected(
    p: &TestPorts,
    t: &mut Track,
    session: u32,
    limit: Duration,
) -> Option<Duration> {
    let t0 = Instant::now();
    wait_for(limit, || {
        t.update(p);
        t.connected(session).then(|| t0.elapsed())
    })
}

fn square_against_sim(tag: &str, use_pty: bool) {
    let ns = unique_ns(tag);
    let sim = spawn_sim(tag, &ns, true);
    let mut ports = TestPorts::new(&ns);
    let robot = if use_pty {
        format!("@{}", sim.pty_file.display())
    } else {
        format!("tcp:{}", sim.tcp)
    };
    let _base = spawn_base(&sim, &ns, &robot, Some(&sim.tcm2_file));
    let mut t = Track::default();
    wait_connected(&ports, &mut t, 1, Duration::from_secs(15)).unwrap_or_else(|| {
        panic!(
            "vtm-base did not connect over {robot}; logs in {}",
            sim.dir.display()
        )
    });
    idle(&ports, &mut t, 0.5);
    let g = t.gt.expect("ground truth");
    t.start = Some(Pose2::new(g.east_m, g.north_m, g.yaw_rad));
    t.dist_m = 0.0;
    t.turned_rad = 0.0;
    for _ in 0..4 {
        drive(&mut ports, &mut t, 0.5, 0.0, 1.6);
        drive(&mut ports, &mut t, 0.0, 90f64.to_radians(), 1.0);
    }
    drive(&mut ports, &mut t, 0.0, 0.0, 0.5);
    idle(&ports, &mut t, 1.5);
    let o = t.odo.expect("odometry");
    assert_eq!(o.session, 1, "the link dropped during the square");
    let s = t.start.unwrap();
    let g = t.gt.unwrap();
    // The true pose in the odometry frame (x forward, y left at the start).
    let (de, dn) = (g.east_m - s.east_m, g.north_m - s.north_m);
    let (sn, cs) = s.yaw_rad.sin_cos();
    let truth = Pose2::new(
        cs * de + sn * dn,
        -sn * de + cs * dn,
        wrap_pi(g.yaw_rad - s.yaw_rad),
    );
    assert!(
        t.dist_m > 2.0 && t.turned_rad > 1.2 * std::f64::consts::PI,
        "square not driven: {} m {} rad",
        t.dist_m,
        t.turned_rad
    );
    // vtm-sim's default odometry model (its CLI defaults) bounds the odometry error.
    let model = OdometryErrorModel::default();
    let pos_err = (o.x_m - truth.east_m).hypot(o.y_m - truth.north_m);
    let hdg_err = wrap_pi(o.heading_rad - truth.yaw_rad).abs();
    let pos_bound = model.position_error_bound_m(t.dist_m, t.turned_rad) + 0.01;
    let hdg_bound = model.heading_error_bound_rad(t.dist_m, t.turned_rad) + 0.003;
    assert!(
        pos_err <= pos_bound,
        "odometry {o:?} vs truth {truth:?}: {pos_err} m > {pos_bound} m"
    );
    assert!(
        hdg_err <= hdg_bound,
        "heading error {hdg_err} rad > {hdg_bound} rad"
    );
    // The compass followed the true heading within its distortion (3 deg) and noise (0.5 deg).
    assert!(
        t.headings.len() >= 40,
        "only {} compass readings",
        t.headings.len()
    );
    let worst = t
        .headings
        .iter()
        .map(|(c, truth)| azimuth_diff_deg(*c, *truth).abs())
        .fold(0.0, f64::max);
    // Readings are compared with the truth at receipt; at 90 deg/s a 45 ms lag is 4 deg.
    assert!(
        worst < 3.0 + 4.0 * 0.5 + 4.0,
        "compass off the true heading by {worst} deg"
    );
}

#[test]
fn base_drives_square_against_sim_over_tcp() {
    square_against_sim("sqtcp", false);
}

#[test]
fn base_drives_square_against_sim_over_pty() {
    square_against_sim("sqpty", true);
}

// ---------------------------------------------------------------- faults through a proxy

/// A TCP proxy between vtm-base and vtm-sim that flips bits, injects garbage bursts and can
/// cut the link (closing both sides and refusing new connections while cut).
struct Proxy {
    addr: String,
    cut: Arc<AtomicBool>,
    stop: Arc<AtomicBool>,
    mangled: Arc<AtomicU64>,
    accepted: Arc<AtomicU64>,
}

struct XorShift(u64);
impl XorShift {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        self.0
    }
    fn chance(&mut self, one_in: u64) -> bool {
        self.next().is_multiple_of(one_in)
    }
}

fn pump(
    mut from: TcpStream,
    mut to: TcpStream,
    seed: u64,
    cut: Arc<AtomicBool>,
    stop: Arc<AtomicBool>,
    mangled: Arc<AtomicU64>,
) {
    from.set_read_timeout(Some(Duration::from_millis(20)))
        .unwrap();
    let mut rng = XorShift(seed);
    let mut buf = [0u8; 512];
    while !cut.load(Ordering::SeqCst) && !stop.load(Ordering::SeqCst) {
        match from.read(&mut buf) {
            Ok(0) => break,
            Ok(n) => {
                let mut b = buf[..n].to_vec();
                for byte in b.iter_mut() {
                    if rng.chance(400) {
                        *byte ^= 1 << (rng.next() % 8);
                        mangled.fetch_add(1, Ordering::SeqCst);
                    }
                }
                if rng.chance(25) {
                    let junk: Vec<u8> =
                        (0..1 + rng.next() % 30).map(|_| rng.next() as u8).collect();
                    b.extend_from_slice(&junk);
                    mangled.fetch_add(1, Ordering::SeqCst);
                }
                if to.write_all(&b).is_err() {
                    break;
                }
            }
            Err(e)
                if matches!(
                    e.kind(),
                    std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                ) => {}
            Err(_) => break,
        }
    }
    let _ = from.shutdown(std::net::Shutdown::Both);
    let _ = to.shutdown(std::net::Shutdown::Both);
}

impl Proxy {
    fn start(upstream: String) -> Proxy {
        let listener = TcpListener::bind("127.0.0.1:0").unwrap();
        listener.set_nonblocking(true).unwrap();
        let addr = listener.local_addr().unwrap().to_string();
        let cut = Arc::new(AtomicBool::new(false));
        let stop = Arc::new(AtomicBool::new(false));
        let mangled = Arc::new(AtomicU64::new(0));
        let accepted = Arc::new(AtomicU64::new(0));
        let (c, s, m, a) = (cut.clone(), stop.clone(), mangled.clone(), accepted.clone());
        std::thread::spawn(move || {
            let mut seed = 0x9E37_79B9_7F4A_7C15u64;
            while !s.load(Ordering::SeqCst) {
                match listener.accept() {
                    Ok((down, _)) => {
                        if c.load(Ordering::SeqCst) {
                            drop(down);
                            continue;
                        }
                        let Ok(up) = TcpStream::connect(&upstream) else {
                            continue;
                        };
                        down.set_nonblocking(false).unwrap();
                        a.fetch_add(1, Ordering::SeqCst);
                        seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1);
                        let (d2, u2) = (down.try_clone().unwrap(), up.try_clone().unwrap());
                        let (c1, s1, m1) = (c.clone(), s.clone(), m.clone());
                        let (c2, s2, m2) = (c.clone(), s.clone(), m.clone());
                        std::thread::spawn(move || pump(down, up, seed, c1, s1, m1));
                        std::thread::spawn(move || pump(u2, d2, seed ^ 0xABCDEF, c2, s2, m2));
                    }
                    Err(_) => std::thread::sleep(Duration::from_millis(10)),
                }
            }
        });
        Proxy {
            addr,
            cut,
            stop,
            mangled,
            accepted,
        }
    }
}

impl Drop for Proxy {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::SeqCst);
    }
}

#[test]
fn base_survives_mangled_link_cut_and_steering_stop() {
    let ns = unique_ns("fault");
    let sim = spawn_sim("fault", &ns, true);
    let proxy = Proxy::start(sim.tcp.clone());
    let mut ports = TestPorts::new(&ns);
    let _base = spawn_base(&sim, &ns, &format!("tcp:{}", proxy.addr), None);
    let mut t = Track::default();
    wait_connected(&ports, &mut t, 1, Duration::from_secs(15)).unwrap_or_else(|| {
        panic!(
            "no connection through the proxy; logs in {}",
            sim.dir.display()
        )
    });

    // 1. Drive through the noisy link: the robot follows the steering.
    drive(&mut ports, &mut t, 0.4, 0.0, 3.0);
    let g = t.gt.unwrap();
    assert!(
        g.forward_mps > 0.3,
        "robot not moving through the mangled link: {g:?}"
    );
    assert!(proxy.mangled.load(Ordering::SeqCst) > 0);

    // 2. Steering stops arriving: the robot is stopped (the figure is printed; the bound only
    //    keeps the wait finite under any load).
    let t_last = Instant::now();
    let stopped = wait_for(Duration::from_secs(10), || {
        t.update(&ports);
        t.gt.filter(|g| g.forward_mps.abs() < 1e-6)
            .map(|_| t_last.elapsed())
    })
    .expect("the robot did not stop after steering stopped");
    println!("[figures] robot at rest {stopped:?} after the last steering (real processes; design: 0.3 s timeout + E-STOP ramp)");

    // 3. The link is cut: the loss is noticed (odometry without CONNECTED); the link comes
    //    back after 3 s and the driver reconnects, in a new session. Times are printed.
    let session = t.odo.unwrap().session;
    proxy.cut.store(true, Ordering::SeqCst);
    let t_cut = Instant::now();
    let lost = wait_for(Duration::from_secs(15), || {
        t.update(&ports);
        t.odo
            .filter(|o| o.flags & odometry_flags::CONNECTED == 0)
            .map(|_| t_cut.elapsed())
    })
    .expect("link loss not reported");
    println!(
        "[figures] link loss reported after {lost:?} (real processes; design: 0.8 s without a SIP)"
    );
    // The cut lasts 3 s of wall time whatever the detection took (this is the scenario, not
    // a synchronisation).
    idle(&ports, &mut t, 3.0 - t_cut.elapsed().as_secs_f64().min(3.0));
    proxy.cut.store(false, Ordering::SeqCst);
    let back =
        wait_connected(&ports, &mut t, session + 1, Duration::from_secs(30)).unwrap_or_else(|| {
            panic!(
                "no reconnect after the link came back; logs in {}",
                sim.dir.display()
            )
        });
    println!("[figures] reconnected {back:?} after the link returned (real processes)");
    assert!(proxy.accepted.load(Ordering::SeqCst) >= 2);

    // 4. And it drives again in the new session.
    drive(&mut ports, &mut t, 0.3, 0.0, 2.0);
    assert!(t.gt.unwrap().forward_mps > 0.2);
    let o = t.odo.unwrap();
    assert_eq!(o.session, session + 1);
    assert!(
        o.x_m > 0.1,
        "odometry did not restart and follow in the new session: {o:?}"
    );
}
