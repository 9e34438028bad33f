//! Record, replay and the live view, across real processes.
//!
//! One live run of `launch/sim.toml` on `minimal` with `record=FILE`
//! (shared by the tests below; the first to need it starts it) is
//! - read with the official Python MCAP reader (PyPI `mcap`): every topic
//!   there, frames at about 15 Hz of simulated time, the schemas named;
//! - replayed twice by `launch/replay.toml` with `replace = "camera,base"`
//!   and `pace = "step"` (no simulator, no robot): vision's crossings are the
//!   same both times, and match the live run's within 5 degrees per exit
//!   azimuth (the live vision skips frames when loaded) with the same exit
//!   counts.
//!
//! The live view: `launch/vtm view` on frames this test publishes, a
//! Foxglove WebSocket client (`tests/python/foxglove_client.py`, PyPI
//! `websockets`) receives the advertisement and a frame.
//!
//! Python packages missing (the tests' virtual environment that
//! `launch/install-deps` makes, [`crate::common::python`]): skipped with a
//! message, unless `CI=true` or `VTM_REQUIRE_PYTHON=1` (then a failure).
//! Every wait is bounded.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::OnceLock;
use std::time::{Duration, Instant};

use serde_json::Value;
use vtm_record::reader::Replayed;
use vtm_record::recording::Recording;
use vtm_shared::payloads::CrossingDescription;

use crate::common::{
    bin, bin_dir, collect, python, python_ready, root, scratch, unique_ns, wait_child, SimRun,
};

/// Wall-clock bound of each launch (ten times what a run takes here).
const TIME_LIMIT_S: u64 = 1200;

/// The live run: its recording and the crossings vision reported in it.
struct Live {
    file: PathBuf,
    crossings: Vec<CrossingDescription>,
}

/// Runs a launcher command to its end (bounded by its own time limit),
/// calling `tick` every 100 ms meanwhile.
pub(crate) fn run_launch(mut cmd: Command, what: &str, tick: impl FnMut()) {
    let mut child = cmd
        .args(["--time-limit", &TIME_LIMIT_S.to_string()])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start vtm-launch");
    let log = collect(child.stderr.take().unwrap());
    let t0 = Instant::now();
    let status = wait_child(
        &mut child,
        Duration::from_secs(TIME_LIMIT_S + 120),
        Duration::from_millis(100),
        &format!("{what}: vtm-launch (time limit plus 120 s)"),
        tick,
    );
    let log = log.join().unwrap();
    eprintln!("{what}: {:.0} s wall", t0.elapsed().as_secs_f64());
    assert!(
        status.success(),
        "{what}: vtm-launch exited with {status}; log tail:\n{}",
        log.lines().rev().take(40).collect::<Vec<_>>().join("\n")
    );
}

/// What vision did in a recording.
struct Seen {
    /// Its crossing reports, each once (re-sends dropped), in the order
    /// reported.
    crossings: Vec<CrossingDescription>,
    frames: usize,
    /// Steering messages: one per frame vision processed (and stops).
    steering: usize,
}

fn crossings(file: &Path) -> Vec<CrossingDescription> {
    seen(file).crossings
}

fn seen(file: &Path) -> Seen {
    let mut seen = BTreeSet::new();
    let mut out = Seen {
        crossings: Vec::new(),
        frames: 0,
        steering: 0,
    };
    for r in Recording::open(file).unwrap() {
        match r {
            Ok(i) => match i.msg {
                // Re-sends of a report (same session and seq) skipped.
                Replayed::Crossing(c) if seen.insert((c.vision_session, c.seq)) => {
                    out.crossings.push(c)
                }
                Replayed::Frame(..) => out.frames += 1,
                Replayed::Steering(_) => out.steering += 1,
                _ => {}
            },
            Err(e) if !e.is_fatal() => eprintln!("{e}"),
            Err(e) => panic!("{}: {e}", file.display()),
        }
    }
    out
}

fn live() -> &'static Live {
    static LIVE: OnceLock<Result<Live, String>> = OnceLock::new();
    let r = LIVE.get_or_init(|| {
        std::panic::catch_unwind(|| {
            bin("vtm-record");
            let (run, mut cmd) = SimRun::new("rec", "worlds/minimal.toml");
            // In a scratch directory of its own, emptied by the next run
            // (the raw recording is about 2 GB).
            let file = scratch("record-live").join("live.mcap");
            cmd.args(["--time-scale", "2"])
                .args(["--set", &format!("record={}", file.display())]);
            // The recorder's memory is bounded: its peak resident size.
            let status_file = run.run_dir.join("launch-status.json");
            let mut peak_kib = 0;
            run_launch(cmd, "live run, recorded", || {
                for (name, pid) in crate::pipeline::services(&status_file) {
                    if name == "record" {
                        peak_kib = peak_kib.max(crate::pipeline::rss_kib(pid).unwrap_or(0));
                    }
                }
            });
            eprintln!(
                "peak resident memory of the recorder: {:.1} MiB",
                peak_kib as f64 / 1024.0
            );
            assert!(peak_kib > 0, "the recorder was not seen running");
            assert!(peak_kib < 100 * 1024, "the recorder used {peak_kib} KiB");
            run.assert_map_correct();
            let Seen {
                crossings,
                frames,
                steering,
            } = seen(&file);
            let mb = std::fs::metadata(&file).unwrap().len() as f64 / 1e6;
            eprintln!(
                "live recording {}: {mb:.0} MB, {} crossings, {frames} frames, {steering} steering messages",
                file.display(),
                crossings.len()
            );
            Live { file, crossings }
        })
        .map_err(|e| {
            e.downcast_ref::<String>()
                .cloned()
                .or_else(|| e.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_default()
        })
    });
    match r {
        Ok(l) => l,
        Err(e) => panic!("the recorded live run failed: {e}"),
    }
}

fn python_mcap_ready() -> bool {
    python_ready(
        "tests/python/mcap_summary.py",
        "the Python MCAP reader",
        "VTM_REQUIRE_PYTHON",
    )
}

#[test]
fn a_recorded_exploration_reads_with_the_official_python_reader() {
    if !python_mcap_ready() {
        return;
    }
    let live = live();
    let out = Command::new(python().expect("checked by python_ready"))
        .arg(root().join("tests/python/mcap_summary.py"))
        .arg(&live.file)
        .output()
        .expect("run the tests' Python");
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "mcap_summary.py failed: {text}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: Value = serde_json::from_str(&text).unwrap();
    let t = &v["topics"];
    let count = |topic: &str| t[topic]["count"].as_u64().unwrap_or(0);
    let schema = |topic: &str| t[topic]["schema"].as_str().unwrap_or("").to_string();
    for topic in v["topics"].as_object().unwrap().keys() {
        eprintln!(
            "{topic}: {} messages, schema {}",
            count(topic),
            schema(topic)
        );
    }
    eprintln!(
        "chunks: {} ({}), profile {}, library {}",
        v["chunks"], v["compression"], v["profile"], v["library"]
    );
    assert_eq!(v["profile"], "vtm");
    assert_eq!(v["compression"], serde_json::json!(["zstd"]));
    // Every topic, under the schemas Foxglove shows.
    let expect = [
        ("camera/frame", "foxglove.RawImage"),
        ("base/odometry", "vtm.Odometry.v1"),
        ("base/odometry/pose", "foxglove.PoseInFrame"),
        ("base/compass", "vtm.CompassHeading.v1"),
        ("vision/steering", "vtm.Steering.v2"),
        ("vision/crossing", "vtm.CrossingDescription.v1"),
        ("explorer/decision", "vtm.ExitDecision.v1"),
        ("sim/ground_truth", "vtm.GroundTruthPose.v1"),
        ("sim/ground_truth/pose", "foxglove.PoseInFrame"),
        ("/tf", "foxglove.FrameTransform"),
        ("explorer/map", "vtm-map/1"),
        ("explorer/map/scene", "foxglove.SceneUpdate"),
        ("vision/overlay", "vtm.VisionOverlay.v2"),
        ("camera/frame/annotations", "foxglove.ImageAnnotations"),
    ];
    for (topic, s) in expect {
        assert!(count(topic) > 0, "{topic}: no messages in {text}");
        assert_eq!(schema(topic), s, "{topic}");
        if t[topic]["schema_encoding"] == "jsonschema" {
            assert_eq!(t[topic]["schema_title"], s, "{topic}");
            assert_eq!(t[topic]["message_encoding"], "json", "{topic}");
        }
    }
    // The summary's statistics agree with what the reader found.
    for (topic, n) in v["summary_counts"].as_object().unwrap() {
        assert_eq!(n.as_u64().unwrap(), count(topic), "{topic}");
    }
    // Frames at about 15 Hz of simulated time (log time is the launch
    // clock); the recorder may miss a frame on a loaded machine.
    let f = &t["camera/frame"];
    let span_s =
        (f["last_log_ns"].as_u64().unwrap() - f["first_log_ns"].as_u64().unwrap()) as f64 / 1e9;
    let hz = count("camera/frame") as f64 / span_s;
    eprintln!(
        "frames: {} over {span_s:.0} s simulated: {hz:.1} Hz",
        count("camera/frame")
    );
    assert!((12.0..=16.0).contains(&hz), "frames at {hz:.1} Hz");
    // Odometry at the SIP rate (10 Hz); poses and transforms with it.
    let odo = count("base/odometry") as f64 / span_s;
    assert!((7.0..=11.0).contains(&odo), "odometry at {odo:.1} Hz");
    assert_eq!(count("base/odometry"), count("base/odometry/pose"));
    // Steering once per processed frame (and stops): about the frame rate.
    assert!(count("vision/steering") as f64 > 0.5 * count("camera/frame") as f64);
    // Each crossing is reported (re-sent until decided), and decided.
    assert!(count("vision/crossing") >= live.crossings.len() as u64);
    assert!(
        live.crossings.len() >= 4,
        "{} crossings",
        live.crossings.len()
    );
    // What vision saw, once per frame it processed, drawn over the frames:
    // on the path at the start, it saw path rows.
    assert_eq!(count("vision/overlay"), count("camera/frame/annotations"));
    assert!(count("vision/overlay") as f64 > 0.5 * count("camera/frame") as f64);
    assert!(t["vision/overlay"]["first"]["row_count"].as_u64().unwrap() > 0);
    // JSON messages are the payloads, every field.
    assert!(t["vision/crossing"]["first"]["exits_azimuth_deg"].is_array());
    assert_eq!(t["explorer/map"]["first"]["format"], "vtm-map/1");
    the_last_scene_draws_the_last_map(t);
}

/// The recording's last `foxglove.SceneUpdate`, decoded by the protobuf
/// runtime from the recording's own descriptors, draws the last map it
/// recorded: the run's final map (scored correct), or one it grew into.
fn the_last_scene_draws_the_last_map(t: &Value) {
    let map = vtm_world::map::TopoMap::from_json_str(&t["explorer/map"]["last"].to_string())
        .expect("the last recorded map is a vtm-map/1 map");
    let scene = &t["explorer/map/scene"]["last_scene"];
    eprintln!("last scene: {scene}");
    assert_eq!(scene["deletions"], 1, "{scene}");
    let e = &scene["entities"];
    let placed: Vec<_> = map
        .vertices
        .iter()
        .filter(|v| v.position_m.is_some())
        .collect();
    assert!(placed.len() >= 3, "{} placed vertices", placed.len());
    assert_eq!(e["vertices"]["spheres"], placed.len(), "{scene}");
    assert_eq!(e["vertices"]["frame_id"], "map");
    let exits = map
        .edges
        .iter()
        .filter(|x| placed.iter().any(|v| v.id == x.from))
        .count();
    assert_eq!(e["exits"]["arrows"], exits, "{scene}");
    let labels = e["vertices"]["texts"].as_array().unwrap();
    let base = map.base.expect("the base in the last map");
    assert!(
        labels.iter().any(|l| l == &format!("v{base} base")),
        "{labels:?}"
    );
    assert_eq!(
        e["vertices"]["metadata"]["complete"],
        map.complete.to_string()
    );
    assert_eq!(
        e["vertices"]["metadata"]["vertices"],
        map.vertices.len().to_string()
    );
}

/// A replay of the live recording with `--replace camera,base --step`, the
/// replay's own crossings and decisions recorded; its crossings.
fn replay_step(tag: &str, file: &Path) -> Vec<CrossingDescription> {
    for b in ["vtm-replay", "vtm-vision", "vtm-explorer", "vtm-record"] {
        bin(b);
    }
    let ns = unique_ns(tag);
    let dir = scratch(&ns);
    let rec = dir.join("replay.mcap");
    let mut cmd = Command::new(bin("vtm-launch"));
    cmd.arg(root().join("launch/replay.toml"))
        .args(["--bin-dir", bin_dir().to_str().unwrap()])
        .args(["--namespace", &ns])
        .args(["--run-dir", dir.join("run").to_str().unwrap()])
        .args(["--set", &format!("file={}", file.display())])
        .args(["--set", "replace=camera,base", "--set", "pace=step"])
        .args(["--set", "live_base="])
        .args(["--set", &format!("out={}", dir.join("out").display())])
        .args(["--set", &format!("record={}", rec.display())])
        .args(["--set", "record_topics=vision/crossing,explorer/decision"])
        .env("VTM_LOG", "warn")
        .current_dir(root());
    run_launch(cmd, &format!("replay {tag}"), || {});
    crossings(&rec)
}

fn angle_diff(a: f64, b: f64) -> f64 {
    let d = (a - b).rem_euclid(360.0);
    d.min(360.0 - d)
}

/// A crossing without what differs between vision processes by design (its
/// random session).
fn content(c: &CrossingDescription) -> CrossingDescription {
    CrossingDescription {
        vision_session: 0,
        ..*c
    }
}

#[test]
fn a_stepped_replay_without_robot_or_simulator_is_deterministic() {
    let live = live();
    let a = replay_step("repa", &live.file);
    let b = replay_step("repb", &live.file);
    for (i, c) in a.iter().enumerate() {
        eprintln!(
            "crossing {i}: exits {:?} (live {:?})",
            c.exits(),
            live.crossings.get(i).map(|l| l.exits())
        );
    }
    // The same crossings both times, field for field.
    assert_eq!(a.len(), b.len(), "{a:?}\n{b:?}");
    for (x, y) in a.iter().zip(&b) {
        assert_eq!(content(x), content(y));
    }
    // The live run's within tolerance: the same exit counts, exit
    // azimuths within 5 degrees. A stepped replay processes every
    // recorded frame; the live vision (2x on a machine running other
    // tests) only those it had time for, and an exit's azimuth is
    // measured over the frames processed at the crossing: 0.06 degrees
    // apart on an idle machine, 2.24 in a loaded CI run (the curved
    // path's end at C of `minimal`, where the replay was the nearer to
    // the world). The explorer matches exits within 35 degrees.
    assert_eq!(a.len(), live.crossings.len(), "{a:?}\n{:?}", live.crossings);
    let mut worst = 0.0f64;
    for (r, l) in a.iter().zip(&live.crossings) {
        assert_eq!(r.exit_count, l.exit_count, "replay {r:?}\nlive {l:?}");
        for (x, y) in r.exits().iter().zip(l.exits()) {
            worst = worst.max(angle_diff(*x, *y));
        }
    }
    eprintln!(
        "{} crossings, replayed twice identically; worst exit azimuth difference to the live run {worst:.2} degrees",
        a.len()
    );
    assert!(
        worst <= 5.0,
        "exit azimuths {worst:.2} degrees from the live run's"
    );
}

#[test]
fn launch_vtm_view_serves_frames_to_a_foxglove_client() {
    if !python_ready(
        "tests/python/foxglove_client.py",
        "the Python WebSocket client",
        "VTM_REQUIRE_PYTHON",
    ) {
        return;
    }
    bin("vtm-view");
    let ns = unique_ns("view");
    let mut view = Command::new("bash")
        .arg(root().join("launch/vtm"))
        .args(["view", "--namespace", &ns, "--port", "0"])
        .env("VTM_BIN_DIR", bin_dir())
        .env("VTM_LOG", "warn")
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start launch/vtm view");
    let err = collect(view.stderr.take().unwrap());
    // The bound port, from its first line (at most 60 s).
    let (tx, rx) = std::sync::mpsc::channel();
    let stdout = view.stdout.take().unwrap();
    std::thread::spawn(move || {
        use std::io::BufRead;
        for line in std::io::BufReader::new(stdout)
            .lines()
            .map_while(Result::ok)
        {
            let _ = tx.send(line);
        }
    });
    let line = rx.recv_timeout(Duration::from_secs(60));
    let Ok(line) = line else {
        let _ = view.kill();
        let _ = view.wait();
        panic!(
            "launch/vtm view printed no address: {}",
            err.join().unwrap()
        );
    };
    let url = line
        .split_whitespace()
        .find(|w| w.starts_with("ws://"))
        .unwrap_or_else(|| panic!("no address in {line:?}"))
        .to_string();
    assert!(
        url.starts_with("ws://127.0.0.1:"),
        "{url}: not bound to 127.0.0.1"
    );
    // Frames on a timer while the client connects, subscribes and waits.
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let publisher = {
        let (ns, stop) = (ns.clone(), stop.clone());
        std::thread::spawn(move || {
            use vtm_shared::payloads::{source_kind, FrameHeader, FRAME_BYTES};
            let node = vtm_runtime::runtime::create_node("view-test").unwrap();
            let p = vtm_runtime::ports::FramePublisher::new_in(
                &node,
                &vtm_shared::topics::CAMERA_FRAME,
                &ns,
            )
            .unwrap();
            let px = vec![90u8; FRAME_BYTES];
            let mut seq = 0;
            while !stop.load(std::sync::atomic::Ordering::SeqCst) {
                seq += 1;
                let h = FrameHeader::rgb8(seq, seq * 66_000_000, source_kind::SIM);
                p.publish_filled(h, vtm_runtime::ports::CopyFrame(&px))
                    .unwrap()
                    .unwrap();
                std::thread::sleep(Duration::from_millis(66));
            }
        })
    };
    let out = Command::new(python().expect("checked by python_ready"))
        .arg(root().join("tests/python/foxglove_client.py"))
        .args([&url, "camera/frame", "30"])
        .output()
        .expect("run the tests' Python");
    stop.store(true, std::sync::atomic::Ordering::SeqCst);
    publisher.join().unwrap();
    crate::common::signal(view.id() as i32, nix::sys::signal::Signal::SIGTERM);
    let status = wait_child(
        &mut view,
        Duration::from_secs(30),
        Duration::from_millis(20),
        "vtm-view after SIGTERM",
        || {},
    );
    let text = String::from_utf8_lossy(&out.stdout);
    eprintln!("client: {text}");
    assert!(
        out.status.success(),
        "foxglove_client.py: {text}{}\nview: {}",
        String::from_utf8_lossy(&out.stderr),
        err.join().unwrap()
    );
    let v: Value = serde_json::from_str(&text).unwrap();
    let adv = &v["advertised"];
    assert_eq!(adv["camera/frame"], "foxglove.CompressedImage");
    for t in [
        "base/odometry/pose",
        "/tf",
        "vision/steering",
        "vision/crossing",
        "explorer/map",
        "explorer/map/scene",
        "camera/frame/annotations",
    ] {
        assert!(adv.get(t).is_some(), "{t} not advertised: {adv}");
    }
    // A JPEG of a 640x480 frame, far below the raw 921,600 bytes.
    let n = v["message_bytes"].as_u64().unwrap();
    assert!(n > 1000 && n < 300_000, "{n} bytes");
    assert!(status.success(), "vtm-view exited with {status} on SIGTERM");
}
