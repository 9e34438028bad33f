//! `vtm-record --profile ros2`, read by an independent peer: the pure-Python
//! ROS 2 bag reader (PyPI `rosbags`, `tests/python/rosbags_read.py`; no ROS 2
//! installed), with a type store that starts empty, so every message is
//! deserialized with the `ros2msg` schemas the recording declares.
//!
//! - Payloads this test publishes (odometry, frames, steering) recorded by
//!   `vtm-record --profile ros2` alone: the decoded `nav_msgs/msg/Odometry`,
//!   `sensor_msgs/msg/Image` and `geometry_msgs/msg/Twist` carry exactly the
//!   published values.
//! - A live run of `launch/sim.toml` on `minimal` with `record_profile =
//!   "ros2"` (JPEG frames): every topic there under its ROS 2 type, every
//!   message deserialized, the first odometry at the origin, the images JPEG.
//!
//! Python packages missing: skipped with a message, unless `CI=true` or
//! `VTM_REQUIRE_PYTHON=1` (then a failure). Every wait is bounded.

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::Duration;

use serde_json::Value;
use vtm_runtime::ports::{CopyFrame, FramePublisher, Publisher};
use vtm_shared::payloads::{source_kind, FrameHeader, Odometry, Steering, FRAME_BYTES};
use vtm_shared::topics::{CAMERA_FRAME, ODOMETRY, STEERING};

use crate::common::{
    bin, collect, python, python_ready, root, scratch, unique_ns, wait_child, SimRun,
};

fn rosbags_ready() -> bool {
    python_ready(
        "tests/python/rosbags_read.py",
        "the Python rosbags reader",
        "VTM_REQUIRE_PYTHON",
    )
}

/// What `rosbags_read.py` says of `file`.
fn read_with_rosbags(file: &Path) -> Value {
    let out = Command::new(python().expect("checked by python_ready"))
        .arg(root().join("tests/python/rosbags_read.py"))
        .arg(file)
        .output()
        .expect("run the tests' Python");
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "rosbags_read.py failed: {text}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: Value = serde_json::from_str(&text).unwrap();
    eprintln!("rosbags {}", v["rosbags"]);
    for (topic, t) in v["topics"].as_object().unwrap() {
        eprintln!("{topic}: {} ({} messages)", t["type"], t["count"]);
        assert_eq!(t["count"], t["read"], "{topic}: indexed and read differ");
    }
    v
}

fn f(v: &Value) -> f64 {
    v.as_f64().unwrap_or_else(|| panic!("{v} is not a number"))
}

fn stamp_ns(header: &Value) -> u64 {
    header["stamp"]["sec"].as_u64().unwrap() * 1_000_000_000
        + header["stamp"]["nanosec"].as_u64().unwrap()
}

fn close(a: f64, b: f64, what: &str) {
    assert!(
        (a - b).abs() <= 1e-12 * b.abs().max(1.0),
        "{what}: {a} != {b}"
    );
}

// The published values, by sequence number (times: seq * 0.1 s plus an
// offset per topic, so a decoded stamp gives the seq back).
fn odometry(seq: u64) -> Odometry {
    Odometry {
        seq,
        time_ns: seq * 100_000_000 + 7,
        x_m: seq as f64 * 0.25,
        y_m: seq as f64 * -0.5,
        heading_rad: seq as f64 * 0.1,
        forward_mps: 0.4,
        turn_rate_radps: seq as f64 * 0.05,
        ..Default::default()
    }
}

fn frame(seq: u64) -> (FrameHeader, Vec<u8>) {
    let px = (0..FRAME_BYTES)
        .map(|i| ((i as u64 + seq) % 251) as u8)
        .collect();
    (
        FrameHeader::rgb8(seq, seq * 100_000_000 + 3, source_kind::SIM),
        px,
    )
}

fn steering(seq: u64) -> Steering {
    Steering {
        seq,
        time_ns: seq * 100_000_000 + 5,
        forward_mps: 0.3,
        turn_rate_radps: seq as f64 * -0.01,
        ..Default::default()
    }
}

/// Publishes odometry, frames and steering in namespace `ns` for about
/// three seconds (the recorder subscribes meanwhile).
fn publish(ns: &str) {
    let node = vtm_runtime::runtime::create_node("ros2-record-test").unwrap();
    let odo = Publisher::new_in(&node, &ODOMETRY, ns).unwrap();
    let ste = Publisher::new_in(&node, &STEERING, ns).unwrap();
    let frames = FramePublisher::new_in(&node, &CAMERA_FRAME, ns).unwrap();
    for seq in 1..=45 {
        odo.send(&odometry(seq)).unwrap();
        ste.send(&steering(seq)).unwrap();
        let (h, px) = frame(seq);
        frames.publish_filled(h, CopyFrame(&px)).unwrap().unwrap();
        std::thread::sleep(Duration::from_millis(66));
    }
}

fn check_odometry(m: &Value) {
    let seq = (stamp_ns(&m["header"]) - 7) / 100_000_000;
    let o = odometry(seq);
    assert_eq!(stamp_ns(&m["header"]), o.time_ns);
    assert_eq!(
        (
            m["header"]["frame_id"].as_str(),
            m["child_frame_id"].as_str()
        ),
        (Some("odom"), Some("base_link"))
    );
    let p = &m["pose"]["pose"];
    close(f(&p["position"]["x"]), o.x_m, "x");
    close(f(&p["position"]["y"]), o.y_m, "y");
    close(f(&p["orientation"]["z"]), (o.heading_rad / 2.0).sin(), "qz");
    close(f(&p["orientation"]["w"]), (o.heading_rad / 2.0).cos(), "qw");
    let t = &m["twist"]["twist"];
    close(f(&t["linear"]["x"]), o.forward_mps, "forward");
    close(f(&t["angular"]["z"]), o.turn_rate_radps, "turn rate");
    assert_eq!(m["pose"]["covariance"].as_array().unwrap().len(), 36);
}

fn check_image(m: &Value) {
    let seq = (stamp_ns(&m["header"]) - 3) / 100_000_000;
    let (h, px) = frame(seq);
    assert_eq!(stamp_ns(&m["header"]), h.capture_time_ns);
    assert_eq!(m["header"]["frame_id"], "camera_optical_frame");
    assert_eq!(
        (
            m["width"].as_u64(),
            m["height"].as_u64(),
            m["step"].as_u64()
        ),
        (Some(640), Some(480), Some(1920))
    );
    assert_eq!(m["encoding"], "rgb8");
    let d = &m["data"];
    assert_eq!(d["len"].as_u64(), Some(FRAME_BYTES as u64));
    let head: Vec<u64> = px[..16].iter().map(|&b| b as u64).collect();
    assert_eq!(d["head"], serde_json::json!(head));
    let sum = px.iter().map(|&b| b as u64).sum::<u64>() % (1 << 32);
    assert_eq!(d["sum"].as_u64(), Some(sum));
}

/// `vtm-record --profile ros2` in namespace `ns` into `file` while this
/// test publishes, stopped by SIGTERM.
fn record_published(ns: &str, file: &Path) {
    let mut rec = Command::new(bin("vtm-record"))
        .args(["--out", file.to_str().unwrap(), "--profile", "ros2"])
        .env("VTM_NS", ns)
        .env("VTM_LOG", "warn")
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start vtm-record");
    let err = collect(rec.stderr.take().unwrap());
    publish(ns);
    std::thread::sleep(Duration::from_millis(300));
    crate::common::signal(rec.id() as i32, nix::sys::signal::Signal::SIGTERM);
    let status = wait_child(
        &mut rec,
        Duration::from_secs(30),
        Duration::from_millis(20),
        "vtm-record after SIGTERM",
        || {},
    );
    let err = err.join().unwrap();
    assert!(status.success(), "vtm-record exited with {status}: {err}");
}

/// Steering and `/tf` at `end` (first or last) are what was published.
fn check_steering_and_tf(t: &Value, end: &str) {
    let s = &t["/vision/steering"][end]["msg"];
    close(f(&s["linear"]["x"]), 0.3, "steering forward");
    let turn = f(&s["angular"]["z"]);
    assert!(
        (1..=45).any(|q| (steering(q).turn_rate_radps - turn).abs() < 1e-12),
        "turn {turn}"
    );
    let tf = &t["/tf"][end]["msg"]["transforms"][0];
    let o = odometry((stamp_ns(&tf["header"]) - 7) / 100_000_000);
    close(f(&tf["transform"]["translation"]["x"]), o.x_m, "tf x");
    close(f(&tf["transform"]["translation"]["y"]), o.y_m, "tf y");
}

/// The camera of the shipped calibration, and its mount.
fn check_camera(t: &Value) {
    let info = &t["/camera/camera_info"]["first"]["msg"];
    assert_eq!(
        info["k"],
        serde_json::json!([400.0, 0.0, 319.5, 0.0, 400.0, 239.5, 0.0, 0.0, 1.0])
    );
    let mount = &t["/tf_static"]["first"]["msg"]["transforms"][0];
    assert_eq!(
        (
            mount["header"]["frame_id"].as_str(),
            mount["child_frame_id"].as_str()
        ),
        (Some("base_link"), Some("camera_link"))
    );
    close(
        f(&mount["transform"]["translation"]["z"]),
        1.4,
        "camera height",
    );
    let pitch = (16f64.to_radians() / 2.0).sin();
    close(
        f(&mount["transform"]["rotation"]["y"]),
        pitch,
        "camera pitch",
    );
}

#[test]
fn published_payloads_read_back_exactly_with_rosbags() {
    if !rosbags_ready() {
        return;
    }
    let ns = unique_ns("ros2rec");
    let file = scratch(&ns).join("ros2.mcap");
    record_published(&ns, &file);
    let v = read_with_rosbags(&file);
    let t = &v["topics"];
    for (topic, ty) in [
        ("/odom", "nav_msgs/msg/Odometry"),
        ("/camera/image_raw", "sensor_msgs/msg/Image"),
        ("/camera/camera_info", "sensor_msgs/msg/CameraInfo"),
        ("/vision/steering", "geometry_msgs/msg/Twist"),
        ("/tf", "tf2_msgs/msg/TFMessage"),
        ("/tf_static", "tf2_msgs/msg/TFMessage"),
    ] {
        assert_eq!(t[topic]["type"], ty, "{topic}");
        assert!(t[topic]["count"].as_u64().unwrap() > 0, "{topic}: none");
    }
    assert_eq!(t["/tf_static"]["count"], 1);
    let frames = &t["/camera/image_raw"]["count"];
    assert_eq!(&t["/camera/camera_info"]["count"], frames);
    assert_eq!(t["/tf"]["count"], t["/odom"]["count"]);
    for end in ["first", "last"] {
        check_odometry(&t["/odom"][end]["msg"]);
        check_image(&t["/camera/image_raw"][end]["msg"]);
        check_steering_and_tf(t, end);
    }
    check_camera(t);
}

/// The first odometry (at the origin, a unit quaternion about z) and the
/// first image (JPEG, stamped as its camera info) of the live run.
fn check_live_messages(t: &Value, frames: &str) {
    let o = &t["/odom"]["first"]["msg"];
    let p = &o["pose"]["pose"];
    let frame_ids = (
        o["header"]["frame_id"].as_str(),
        o["child_frame_id"].as_str(),
    );
    assert_eq!(frame_ids, (Some("odom"), Some("base_link")));
    let (x, y) = (f(&p["position"]["x"]), f(&p["position"]["y"]));
    assert!(x.abs() < 0.05 && y.abs() < 0.05, "{p}");
    let q = &p["orientation"];
    let c = [f(&q["x"]), f(&q["y"]), f(&q["z"]), f(&q["w"])];
    let norm = c.iter().map(|c| c * c).sum::<f64>();
    assert!(
        (norm - 1.0).abs() < 1e-9 && c[0] == 0.0 && c[1] == 0.0,
        "{q}"
    );
    assert!(f(&o["twist"]["twist"]["linear"]["x"]).abs() < 1.5);
    let img = &t[frames]["first"]["msg"];
    assert_eq!(img["format"], "jpeg");
    assert_eq!(img["header"]["frame_id"], "camera_optical_frame");
    let head = &img["data"]["head"];
    let magic = (head[0].as_u64(), head[1].as_u64());
    assert_eq!(magic, (Some(255), Some(216)), "{img}");
    let n = img["data"]["len"].as_u64().unwrap();
    assert!(n > 1000 && n < 300_000, "{n} bytes");
    let info = &t["/camera/camera_info"]["first"]["msg"];
    assert_eq!(img["header"], info["header"]);
}

#[test]
fn a_ros2_recording_of_minimal_reads_with_rosbags() {
    if !rosbags_ready() {
        return;
    }
    bin("vtm-record");
    let (_run, mut cmd) = SimRun::new("ros2live", "worlds/minimal.toml");
    let file = scratch("record-ros2-live").join("live.mcap");
    cmd.args(["--time-scale", "2"])
        .args(["--set", &format!("record={}", file.display())])
        .args(["--set", "record_profile=ros2", "--set", "record_jpeg=80"]);
    crate::record::run_launch(cmd, "live run, recorded as ros2", || {});
    let v = read_with_rosbags(&file);
    let t = &v["topics"];
    let string = "std_msgs/msg/String";
    let frames = "/camera/image_raw/compressed";
    let expect = [
        (frames, "sensor_msgs/msg/CompressedImage"),
        ("/camera/camera_info", "sensor_msgs/msg/CameraInfo"),
        ("/odom", "nav_msgs/msg/Odometry"),
        ("/tf", "tf2_msgs/msg/TFMessage"),
        ("/tf_static", "tf2_msgs/msg/TFMessage"),
        ("/vision/steering", "geometry_msgs/msg/Twist"),
        ("/base/compass", string),
        ("/vision/crossing", string),
        ("/explorer/decision", string),
        ("/sim/ground_truth", string),
        ("/explorer/map", string),
        ("/vision/overlay", string),
    ];
    assert_eq!(t.as_object().unwrap().len(), expect.len(), "{t}");
    let count = |topic: &str| t[topic]["count"].as_u64().unwrap_or(0);
    for (topic, ty) in expect {
        assert_eq!(t[topic]["type"], ty, "{topic}");
        assert!(count(topic) > 0, "{topic}: no messages");
    }
    assert_eq!(count("/tf_static"), 1);
    assert_eq!(count("/camera/camera_info"), count(frames));
    assert_eq!(count("/tf"), count("/odom") + count("/sim/ground_truth"));
    check_live_messages(t, frames);
    // String channels: the foxglove profile's JSON.
    let crossing = &t["/vision/crossing"]["first"]["msg"]["data"];
    assert!(crossing["exits_azimuth_deg"].is_array(), "{crossing}");
    assert_eq!(
        t["/explorer/map"]["first"]["msg"]["data"]["format"],
        "vtm-map/1"
    );
}
