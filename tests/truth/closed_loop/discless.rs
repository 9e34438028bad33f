//! A crossing whose disc no frame of the approach finds
//! (`passage.discless`). Cut from a generated tree of 25 crossings (world
//! seed 3105, a tuning world): a path 3.1 m wide ends at N in a disc of
//! 2.3 m radius, and a 1.3 m path leaves it 71 degrees to the right and
//! curves on. With the simulated robot's sensors the approach found no
//! disc in any of its 101 frames, stopped 1.9 m short of N at the centre
//! guessed at detection and reported the exit 283 degrees, 33 off; both
//! run seeds of the exploration ended with a wrong map. Such an approach
//! now looks round where it stopped, and the look round finds N. And
//! the base is looked for where the approach put the centre when no frame
//! found the disc.

use super::camera;
use vtm_lab::harness::{run, HarnessOptions, Rendered};
use vtm_sim::{Tcm2Config, Tcm2Emulator};
use vtm_vision::VisionConfig;
use vtm_world::robot::OdometryErrorModel;
use vtm_world::World;

const WORLD: &str = r#"format = "vtm-world/1"
name = "discless"
[[crossing]]
id = "J"
at = [-80.24, 10.54]
[[crossing]]
id = "M"
at = [-98.01, 14.98]
[[crossing]]
id = "Y"
at = [-100.92, 4.82]
[[crossing]]
id = "N"
at = [-102.41, -4.31]
[[crossing]]
id = "P"
at = [-122.83, -5.47]
[[path]]
between = ["J", "M"]
width_m = 3.6
[[path]]
between = ["M", "Y"]
width_m = 1.1
via = [[-98.12, 13.64], [-98.28, 12.31], [-98.51, 11.0], [-98.82, 9.71], [-99.23, 8.46], [-99.74, 7.23], [-100.31, 6.02]]
[[path]]
between = ["N", "P"]
width_m = 1.3
via = [[-103.84, -4.89], [-105.28, -5.37], [-106.72, -5.67], [-108.18, -5.75], [-109.65, -5.62], [-111.13, -5.3], [-112.62, -4.89], [-114.11, -4.48], [-115.59, -4.16], [-117.06, -4.03], [-118.52, -4.11], [-119.96, -4.41], [-121.4, -4.9]]
[[path]]
between = ["Y", "N"]
width_m = 3.1
via = [[-101.42, 3.56], [-101.86, 2.3], [-102.2, 1.01], [-102.41, -0.29], [-102.5, -1.61], [-102.48, -2.96]]
[base]
crossing = "J"
[start]
from = "J"
toward = "M"
fraction = 0.4
"#;

/// The simulated robot's sensors, as `examples/accuracy --sensors sim`.
fn sensors_and_lag(max_time_s: f64, max_reports: usize, seed: u64) -> HarnessOptions {
    HarnessOptions {
        max_time_s,
        max_reports,
        seed,
        odometry: OdometryErrorModel::default(),
        compass: Tcm2Emulator::new(Tcm2Config::default()).model(),
        sensor_delay_frames: 2,
        ..Default::default()
    }
}

#[test]
fn a_crossing_whose_disc_no_frame_found_is_looked_round_at_and_reported_there() {
    let w = World::from_toml_str(WORLD).expect("the test world loads");
    let cam = camera();
    let mut src = Rendered::whole(vtm_render::Renderer::new(&w, &cam, 1));
    let opts = sensors_and_lag(260.0, 2, 1);
    let r = run(&w, &cam, &VisionConfig::default(), &mut src, &opts);
    assert!(r.lost.is_none(), "{:?}", r.lost);
    let [m, n] = &r.checks[..] else {
        panic!("two reports, M and N: {:?}", r.checks);
    };
    assert_eq!(m.crossing, w.crossing_index("M"), "{m:?}");
    assert_eq!(n.crossing, w.crossing_index("N"), "reported off N: {n:?}");
    assert!(n.centre_error_m < 0.5, "{n:?}");
    assert_eq!((n.missing, n.extra), (0, 0), "{n:?}");
    assert!(n.errors_deg.iter().all(|e| *e <= 15.0), "{n:?}");
}

/// The base at a dead end of a 1 m path (cut from a generated corridor of
/// 32 crossings, world seed 3105, a tuning world: its map had no base).
/// With actuator lag, run seed 1, no frame of the approach found the disc
/// (the base fills most of it) and the dead end was reported without the
/// base.
#[test]
fn the_base_at_a_dead_end_whose_disc_no_frame_found_is_seen() {
    let w = World::from_toml_str(
        r#"format = "vtm-world/1"
name = "base-dead-end"
[[crossing]]
id = "S"
at = [90.4, 138.18]
[[crossing]]
id = "T"
at = [100.24, 147.22]
[[path]]
between = ["S", "T"]
width_m = 1.0
[base]
crossing = "T"
[start]
from = "S"
toward = "T"
fraction = 0.3
"#,
    )
    .expect("the test world loads");
    let cam = camera();
    let mut src = Rendered::whole(vtm_render::Renderer::new(&w, &cam, 1));
    let opts = HarnessOptions {
        command_delay_frames: 3,
        accel_mps2: 0.3,
        rot_accel_radps2: 0.5,
        ..sensors_and_lag(60.0, 1, 1)
    };
    let r = run(&w, &cam, &VisionConfig::default(), &mut src, &opts);
    let t = r.checks.first().expect("T reported");
    assert_eq!(t.crossing, w.crossing_index("T"), "{t:?}");
    assert!(t.dead_end_ok && t.base_ok, "{t:?}");
}
