//! `vtm-vision` as a real process: it reads frames in place, compass and
//! odometry, publishes steering, stops when frames go stale, reports a
//! crossing (re-sent until decided) whose exits match the world, carries out
//! the decision, and publishes a stop on SIGTERM. The test plays camera, base
//! and explorer, closing the loop with unicycle kinematics on the true pose.

use crate::common::{bin, root, scratch, unique_ns, wait_for};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};
use vtm_runtime::ports::{FramePublisher, Publisher, Subscriber};
use vtm_runtime::runtime;
use vtm_shared::payloads::{
    behaviour, compass_flags, decision_kind, source_kind, CompassHeading, CrossingDescription,
    ExitDecision, FrameHeader, Odometry, Steering,
};
use vtm_shared::topics;
use vtm_world::geometry::{azimuth_diff_deg, wrap_pi};
use vtm_world::{CameraModel, Pose2, World};

struct Vision(Child);

impl Drop for Vision {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

struct Rig {
    frames: FramePublisher,
    compass: Publisher<CompassHeading>,
    odom: Publisher<Odometry>,
    decisions: Publisher<ExitDecision>,
    steering: Subscriber<Steering>,
    crossings: Subscriber<CrossingDescription>,
    renderer: vtm_render::Renderer,
    seq: u64,
}

impl Rig {
    fn publish(&mut self, pose: &Pose2) {
        self.seq += 1;
        // Vision times itself by the capture time (and the compass by its
        // own stamp): both on its launch clock, here real time.
        let now = vtm_runtime::clock::monotonic_ns();
        let header = FrameHeader::rgb8(self.seq, now, source_kind::SIM);
        let frame = vtm_camera::RenderedFrame {
            renderer: &self.renderer,
            pose: *pose,
            seq: header.seq,
            // The shipped worlds have no auto-exposure: ignored.
            exposure: vtm_render::Exposure::NEUTRAL,
        };
        self.frames.publish_filled(header, frame).unwrap().unwrap();
        self.compass
            .send(&CompassHeading {
                seq: self.seq,
                time_ns: now,
                azimuth_deg: pose.azimuth_deg(),
                flags: compass_flags::VALID,
                ..Default::default()
            })
            .unwrap();
        self.odom
            .send(&Odometry {
                seq: self.seq,
                x_m: pose.east_m,
                y_m: pose.north_m,
                heading_rad: pose.yaw_rad,
                session: 1,
                time_ns: now,
                ..Default::default()
            })
            .unwrap();
    }

    /// Publishes one frame and waits (bounded) for the steering it produces.
    fn step(&mut self, pose: &Pose2) -> Steering {
        self.publish(pose);
        wait_for(Duration::from_secs(5), || {
            self.steering
                .latest()
                .unwrap()
                .filter(|s| s.mode != behaviour::STOP || s.forward_mps == 0.0)
        })
        .expect("vision answers every frame within 5 s")
    }
}

#[test]
fn vision_process_traverses_reports_a_crossing_and_obeys_the_decision() {
    let ns = unique_ns("vis");
    std::env::set_var("VTM_NS", &ns);
    let dir = scratch("vision");
    let log = std::fs::File::create(dir.join("vision.log")).unwrap();
    let mut child = Vision(
        Command::new(bin("vtm-vision"))
            .args([
                "--config",
                "launch/config/vision.toml",
                "--camera-config",
                "launch/config/camera.toml",
                "--debug-every",
                "50",
            ])
            .arg("--debug-png")
            .arg(dir.join("png"))
            .current_dir(root())
            .env("VTM_NS", &ns)
            .env("VTM_TIME_SCALE", "2")
            .stdout(Stdio::null())
            .stderr(Stdio::from(log))
            .spawn()
            .expect("start vtm-vision"),
    );
    let world = World::load(&root().join("worlds/minimal.toml")).unwrap();
    let camera = CameraModel::load(&root().join("launch/config/camera.toml")).unwrap();
    let node = runtime::create_node("it-vision").unwrap();
    let mut rig = Rig {
        frames: FramePublisher::new(&node, &topics::CAMERA_FRAME).unwrap(),
        compass: Publisher::new(&node, &topics::COMPASS).unwrap(),
        odom: Publisher::new(&node, &topics::ODOMETRY).unwrap(),
        decisions: Publisher::new(&node, &topics::DECISION).unwrap(),
        steering: Subscriber::new(&node, &topics::STEERING).unwrap(),
        crossings: Subscriber::new(&node, &topics::CROSSING).unwrap(),
        renderer: vtm_render::Renderer::new(&world, &camera, 3),
        seq: 0,
    };
    // Start 8 m before crossing A on the path from the dead end D.
    let a = world.crossing_index("A").unwrap();
    let d = world.crossing_index("D").unwrap();
    let path = world
        .paths
        .iter()
        .position(|p| (p.a == a && p.b == d) || (p.a == d && p.b == a))
        .unwrap();
    let len = world.paths[path].length_m;
    let (p0, yaw0) = world.point_along(path, d, len - 8.0);
    let mut pose = Pose2::new(p0.x, p0.y, yaw0);

    // Wait until vision is up and steers along the path.
    let first = wait_for(Duration::from_secs(20), || {
        rig.publish(&pose);
        std::thread::sleep(Duration::from_millis(50));
        rig.steering
            .latest()
            .unwrap()
            .filter(|s| s.mode == behaviour::TRAVERSE)
    })
    .expect("vision traverses the path");
    assert!(first.forward_mps > 0.1, "{first:?}");

    // Frames stop: vision sends STOP once they are 0.5 s (launch clock, 2x)
    // stale. The wait is a generous bound for a loaded machine; the time
    // taken is a figure, not an assertion.
    let t0 = Instant::now();
    let stop = wait_for(Duration::from_secs(15), || {
        rig.steering
            .latest()
            .unwrap()
            .filter(|s| s.mode == behaviour::STOP)
    })
    .expect("stale frames stop the robot");
    assert_eq!(stop.forward_mps, 0.0);
    eprintln!(
        "STOP {:.0} ms after the last frame (wall clock)",
        t0.elapsed().as_secs_f64() * 1e3
    );

    // Closed loop at 15 Hz of simulated time (the launch clock runs at 2x).
    let dt = 1.0 / 15.0;
    let mut report: Option<CrossingDescription> = None;
    let mut answered = 0;
    let deadline = Instant::now() + Duration::from_secs(90);
    while report.is_none() && Instant::now() < deadline {
        let s = rig.step(&pose);
        // The steering names the frame it answers (0: a stop answering
        // none), and no decision was taken yet.
        if s.frame_seq != 0 {
            assert_eq!(s.frame_seq, rig.seq, "{s:?}");
            assert_eq!(s.frame_capture_ns, s.time_ns, "{s:?}");
            assert!(s.vision_done_ns >= s.frame_received_ns, "{s:?}");
            answered += 1;
        }
        assert_eq!(s.crossing_seq, 0, "{s:?}");
        pose.yaw_rad = wrap_pi(pose.yaw_rad + s.turn_rate_radps * dt);
        pose.east_m += s.forward_mps * dt * pose.yaw_rad.cos();
        pose.north_m += s.forward_mps * dt * pose.yaw_rad.sin();
        report = rig.crossings.latest().unwrap();
        std::thread::sleep(Duration::from_millis(33));
    }
    let r = report.expect("a crossing report within 90 s");
    assert!(answered > 0, "no steering named its frame");
    let truth: Vec<f64> = world
        .exits(a)
        .iter()
        .filter(|e| e.path != path)
        .map(|e| e.azimuth_deg)
        .collect();
    assert_eq!(r.exits().len(), truth.len(), "{:?} vs {truth:?}", r.exits());
    for t in &truth {
        let best = r
            .exits()
            .iter()
            .map(|e| azimuth_diff_deg(*e, *t).abs())
            .fold(f64::INFINITY, f64::min);
        assert!(best <= 15.0, "exit {t} measured {:?}", r.exits());
    }
    assert!(
        (world.crossings[a].at - pose.position()).norm() < 0.8,
        "stopped at {pose:?}"
    );

    // Re-sent until decided.
    let again = wait_for(Duration::from_secs(3), || rig.crossings.latest().unwrap())
        .expect("report re-sent");
    assert_eq!((again.seq, again.vision_session), (r.seq, r.vision_session));

    // The decision: leave by the first exit; vision turns toward it.
    let target = r.exits()[0];
    rig.decisions
        .send(&ExitDecision {
            crossing_seq: r.seq,
            vision_session: r.vision_session,
            kind: decision_kind::EXIT,
            azimuth_deg: target,
            ..Default::default()
        })
        .unwrap();
    let mut turned = false;
    let deadline = Instant::now() + Duration::from_secs(60);
    while Instant::now() < deadline {
        let s = rig.step(&pose);
        pose.yaw_rad = wrap_pi(pose.yaw_rad + s.turn_rate_radps * dt);
        pose.east_m += s.forward_mps * dt * pose.yaw_rad.cos();
        pose.north_m += s.forward_mps * dt * pose.yaw_rad.sin();
        if s.mode == behaviour::DEPART || s.mode == behaviour::TRAVERSE {
            // Leaving carries out the decision for that crossing.
            assert_eq!(s.crossing_seq, r.seq, "{s:?}");
            turned = true;
            break;
        }
    }
    assert!(turned, "vision turned and departed");
    assert!(
        azimuth_diff_deg(pose.azimuth_deg(), target).abs() < 10.0,
        "heading {} vs {target}",
        pose.azimuth_deg()
    );
    // No more re-sends once decided.
    while rig.crossings.latest().unwrap().is_some() {}
    std::thread::sleep(Duration::from_millis(500));
    assert!(
        rig.crossings.latest().unwrap().is_none(),
        "report still re-sent after the decision"
    );

    // SIGTERM: a final STOP, a clean exit.
    crate::common::signal(child.0.id() as i32, nix::sys::signal::Signal::SIGTERM);
    let status = wait_for(Duration::from_secs(5), || child.0.try_wait().unwrap())
        .expect("vision exits on SIGTERM");
    assert!(status.success(), "{status:?}");
    let last = rig.steering.latest().unwrap().expect("a final steering");
    // Debug pictures: every 50th frame and one at the crossing report.
    let pngs = std::fs::read_dir(dir.join("png")).unwrap().count();
    assert!(pngs >= 2, "{pngs} debug pictures");
    assert_eq!(
        (last.mode, last.forward_mps, last.turn_rate_radps),
        (behaviour::STOP, 0.0, 0.0)
    );
}
