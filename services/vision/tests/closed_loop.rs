//! Quick closed-loop accuracy in CI: GeNav drives the simulated robot on the
//! shipped `minimal` world and every crossing report is checked against the
//! world's ground truth (`World::exits`, the base, dead ends). The full run
//! over every shipped world is `examples/accuracy.rs`.

use vtm_vision::harness::{run, FrameSource, GtRenderer, HarnessOptions, HarnessReport};
use vtm_vision::VisionConfig;
use vtm_world::{CameraModel, Pose2, World};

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

fn assert_accurate(r: &HarnessReport, w: &World, min_reports: usize) {
    assert!(r.lost.is_none(), "{:?}", r.lost);
    assert!(
        r.checks.len() >= min_reports,
        "only {} reports: {:?}",
        r.checks.len(),
        r.checks
    );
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
        assert!(
            c.centre_error_m < 0.8,
            "stopped {} m from the centre",
            c.centre_error_m
        );
        assert!(
            c.entry_error_deg <= 15.0,
            "entry off by {}",
            c.entry_error_deg
        );
    }
    let _ = w;
}

#[test]
fn minimal_world_first_crossings_with_ground_truth_frames() {
    let w = world("minimal");
    let cam = camera();
    let mut src = GtRenderer::new(&w, &cam, 5);
    let opts = HarnessOptions {
        max_time_s: 72.0,
        ..Default::default()
    };
    let r = run(&w, &cam, &VisionConfig::default(), &mut src, &opts);
    // A (two exits besides the way back) at ~24 s, then the bend C at ~68 s.
    assert_accurate(&r, &w, 2);
    assert_eq!(r.checks[0].crossing, w.crossing_index("A"));
    assert_eq!(r.checks[0].truth.len(), 2);
}

struct Sim(vtm_render::Renderer);
impl FrameSource for Sim {
    fn render(&mut self, pose: &Pose2, seq: u64, out: &mut [u8]) {
        self.0.render_into(pose, seq, out);
    }
}

#[test]
fn minimal_world_first_crossing_with_the_simulator_renderer() {
    let w = world("minimal");
    let cam = camera();
    let mut src = Sim(vtm_render::Renderer::new(&w, &cam, 11));
    let opts = HarnessOptions {
        max_time_s: 28.0,
        ..Default::default()
    };
    let r = run(&w, &cam, &VisionConfig::default(), &mut src, &opts);
    assert_accurate(&r, &w, 1);
    assert_eq!(r.checks[0].crossing, w.crossing_index("A"));
}
