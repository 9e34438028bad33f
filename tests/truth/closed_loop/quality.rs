//! Vision that knows when it cannot see (issue 31): GeNav's segmentation
//! quality (`vtm_vision::quality`) over closed-loop drives with the real
//! renderer, under the built-in look and under one the accuracy sweep
//! (`docs/vision-accuracy.md`, "One factor at a time") found vision
//! failing on: the camera's fixed exposure 60% too bright.

use super::{camera, world};
use vtm_lab::harness::{run, HarnessOptions, Rendered};
use vtm_vision::VisionConfig;
use vtm_world::world::Look;
use vtm_world::World;

/// `world` under the look file `docs/vision/looks-sweep/NAME.toml`.
fn under(world: &World, name: &str) -> World {
    let p = format!(
        "{}/../docs/vision/looks-sweep/{name}.toml",
        env!("CARGO_MANIFEST_DIR")
    );
    let looks = Look::parse_list(&p).unwrap_or_else(|e| panic!("{e}"));
    looks[0].apply(world).unwrap_or_else(|e| panic!("{e}"))
}

/// Under the built-in look the quality never falls to the threshold: no
/// frame is below it, the robot never stops for it, and every report of
/// the drive is true to the world (none uncertain).
#[test]
fn under_the_built_in_look_the_quality_stays_above_the_threshold() {
    let w = world("minimal");
    let cam = camera();
    let cfg = VisionConfig::default();
    let mut src = Rendered::whole(vtm_render::Renderer::new(&w, &cam, 11));
    let opts = HarnessOptions {
        max_time_s: 120.0,
        ..Default::default()
    };
    let r = run(&w, &cam, &cfg, &mut src, &opts);
    assert!(r.lost.is_none(), "{:?}", r.lost);
    assert!(r.checks.len() >= 2, "{:?}", r.checks);
    assert_eq!(r.false_reports, 0);
    assert_eq!(r.quality.len() as u64, r.frames);
    let min = r.quality.iter().copied().fold(f32::INFINITY, f32::min);
    let threshold = cfg.supervision.min_segmentation_quality as f32;
    assert!(min > threshold, "min quality {min} <= {threshold}");
    assert_eq!((r.low_quality_stops, r.wait_see_frames), (0, 0));
    assert_eq!(r.uncertain_reports, 0);
}

/// Under the camera's exposure 60% too bright the classes fray: the
/// quality falls below the threshold, the robot stops there, and while
/// it is stopped (or creeping) it never turns more than holding its
/// heading needs; nothing is decided on those frames.
#[test]
fn under_an_overexposed_camera_the_robot_stops_instead_of_turning() {
    let w = under(&world("minimal"), "gain-1.6");
    let cam = camera();
    let cfg = VisionConfig::default();
    let mut src = Rendered::whole(vtm_render::Renderer::new(&w, &cam, 11));
    let opts = HarnessOptions {
        max_time_s: 60.0,
        ..Default::default()
    };
    let r = run(&w, &cam, &cfg, &mut src, &opts);
    let threshold = cfg.supervision.min_segmentation_quality as f32;
    let below = r.quality.iter().filter(|&&q| q < threshold).count();
    assert!(
        below * 2 > r.quality.len(),
        "{below} of {} frames below",
        r.quality.len()
    );
    assert!(r.low_quality_stops >= 1, "{} stops", r.low_quality_stops);
    assert!(r.wait_see_frames > 0);
    assert!(
        r.wait_see_max_turn_radps <= 0.05,
        "turned at {} rad/s while it could not see",
        r.wait_see_max_turn_radps
    );
}
