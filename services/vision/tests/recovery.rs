//! Recovery in the stepped closed loop, checked against the world's ground
//! truth: a robot that starts off the path searches for it and then traverses
//! to the first crossing and reports it correctly; with actuator lag, sensor
//! latency and a sluggish base the turns at crossings still settle on the
//! chosen azimuth (true heading) without oscillating.

use vtm_vision::harness::{run, GtRenderer, HarnessOptions, HarnessReport};
use vtm_vision::VisionConfig;
use vtm_world::{CameraModel, World};

fn world(name: &str) -> World {
    let p = format!("{}/../../worlds/{name}.toml", env!("CARGO_MANIFEST_DIR"));
    World::load(std::path::Path::new(&p)).expect("shipped world loads")
}

fn camera() -> CameraModel {
    let p = format!(
        "{}/../../launch/config/camera.toml",
        env!("CARGO_MANIFEST_DIR")
    );
    CameraModel::load(std::path::Path::new(&p)).expect("shipped camera loads")
}

fn assert_reports_true(r: &HarnessReport, min_reports: usize) {
    assert!(r.lost.is_none(), "{:?}", r.lost);
    assert!(r.checks.len() >= min_reports, "{:?}", r.checks);
    assert_eq!(r.false_reports, 0, "{:?}", r.checks);
    assert_eq!(
        r.recognised, r.visits,
        "recall {}/{}",
        r.recognised, r.visits
    );
    assert_eq!(r.exits_missing(), 0, "{:?}", r.checks);
    assert_eq!(r.exits_extra(), 0, "{:?}", r.checks);
    assert!(r.max_error_deg() <= 15.0, "max error {}", r.max_error_deg());
    for c in &r.checks {
        assert!(c.dead_end_ok && c.base_ok, "{c:?}");
        assert!(c.centre_error_m < 0.8, "{c:?}");
    }
}

#[test]
fn a_robot_started_facing_the_grass_searches_finds_the_path_and_reaches_the_crossing() {
    let w = world("minimal");
    let cam = camera();
    for (yaw, left) in [(-90.0, -0.6), (90.0, 0.6)] {
        let mut src = GtRenderer::new(&w, &cam, 5);
        let opts = HarnessOptions {
            max_time_s: 60.0,
            max_reports: 1,
            start_yaw_offset_deg: yaw,
            start_left_offset_m: left,
            ..Default::default()
        };
        let r = run(&w, &cam, &VisionConfig::default(), &mut src, &opts);
        assert!(
            r.searches >= 1,
            "turned {yaw} deg it saw no path: it must search"
        );
        assert_reports_true(&r, 1);
        // Facing right of the path it first sweeps left and finds it ahead;
        // facing left, the first sweep (left) finds it the other way, toward
        // the dead end D behind the start: either is a true crossing.
        let want = if yaw < 0.0 { "A" } else { "D" };
        assert_eq!(
            r.checks[0].crossing,
            w.crossing_index(want),
            "{yaw}: {:?}",
            r.checks[0]
        );
    }
}

#[test]
fn turns_settle_on_the_true_azimuth_despite_lag_latency_and_slow_acceleration() {
    let w = world("minimal");
    let cam = camera();
    let mut src = GtRenderer::new(&w, &cam, 3);
    let opts = HarnessOptions {
        max_time_s: 200.0,
        max_reports: 3,
        // 0.2 s actuator lag, 0.13 s sensor latency, a base that needs
        // more than a second to reach the top turn rate.
        command_delay_frames: 3,
        sensor_delay_frames: 2,
        rot_accel_radps2: 0.5,
        accel_mps2: 0.3,
        ..Default::default()
    };
    let r = run(&w, &cam, &VisionConfig::default(), &mut src, &opts);
    assert_reports_true(&r, 3);
    assert!(r.turn_errors_deg.len() >= 2, "{:?}", r.turn_errors_deg);
    let cfg = VisionConfig::default();
    for e in &r.turn_errors_deg {
        // Tolerance plus compass noise: the heading had settled, not passed through.
        assert!(
            *e <= cfg.turn_tolerance_deg + 3.0,
            "turn ended {e} deg off: {:?}",
            r.turn_errors_deg
        );
    }
    assert!(
        r.max_turn_reversals <= 2,
        "turn oscillated: {} reversals",
        r.max_turn_reversals
    );
}
