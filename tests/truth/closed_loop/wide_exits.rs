//! Exits of wide crossings that a look round at the centre measured or
//! left by wrongly on generated gardens (tuning worlds): a narrow exit
//! beside a wide way in, and an exit that curves away within the view.
//! Both runs use the simulated robot's odometry errors and the TCM2
//! emulator's compass, with 2 frames of sensor latency.

use super::{camera, sim};
use vtm_lab::harness::{run, HarnessOptions, HarnessReport};
use vtm_lab::junction::junction_of;
use vtm_sim::{Tcm2Config, Tcm2Emulator};
use vtm_vision::VisionConfig;
use vtm_world::robot::OdometryErrorModel;
use vtm_world::World;

/// A closed-loop run on `w` until `reports` reports or `max_time_s`,
/// leaving the first crossing by the exit nearest `first_exit_deg`.
fn run_on(
    w: &World,
    seed: u64,
    reports: usize,
    max_time_s: f64,
    first_exit_deg: Option<f64>,
) -> HarnessReport {
    let cam = camera();
    let mut src = sim(vtm_render::Renderer::new(w, &cam, seed));
    let opts = HarnessOptions {
        max_time_s,
        max_reports: reports,
        seed,
        odometry: OdometryErrorModel::default(),
        compass: Tcm2Emulator::new(Tcm2Config::default()).model(),
        sensor_delay_frames: 2,
        first_exit_deg,
        ..Default::default()
    };
    let r = run(w, &cam, &VisionConfig::default(), &mut src, &opts);
    assert!(r.lost.is_none(), "{:?}", r.lost);
    r
}

/// The robot reports X, leaves it by the exit nearest `first_exit_deg`
/// (the first not taken when `None`) and reports the crossing `end` next;
/// no exit reported unavailable.
fn assert_left_by(w: &World, seed: u64, first_exit_deg: Option<f64>, end: &str) {
    let r = run_on(w, seed, 2, 180.0, first_exit_deg);
    let at: Vec<_> = r
        .checks
        .iter()
        .map(|c| (c.crossing, c.unavailable))
        .collect();
    let want = [
        (w.crossing_index("X"), false),
        (w.crossing_index(end), false),
    ];
    assert_eq!(at, want, "seed {seed}: {:?}", r.checks);
}

/// A 1.3 m path leaving a 3.9 m way in, 49 degrees off straight on (a
/// generated garden of 20 crossings, world seed 1, had one at each end of
/// a path). Turned to it at the centre, the traversing's rows ran along
/// the disc's rim out of the view's side, and the exit was reported
/// unavailable: both ends of that path were, and the map lacked it. The
/// path straight ahead counts: the robot leaves by it and reaches its end.
#[test]
fn a_narrow_exit_beside_a_wide_way_in_is_left_by() {
    let w = junction_of(3.9, &[(229.0, 1.3)], false).expect("the test world loads");
    for seed in [1, 2, 3] {
        assert_left_by(&w, seed, None, "E0");
    }
}

/// A 0.8 m exit 69 degrees right of straight on, with a 1.5 m one 51
/// degrees beyond it (a generated tree of 20 crossings, world seed 1):
/// turned to the narrow one, the traversing's rows followed the wider one
/// out of the view, and the narrow one was reported unavailable; the map
/// lacked its subtree. It is left by, and its end reached.
#[test]
fn a_narrow_exit_beside_a_wider_one_is_left_by() {
    let exits = [(300.0, 1.5), (249.3, 0.8), (72.2, 0.8)];
    let w = junction_of(1.4, &exits, false).expect("the test world loads");
    for seed in [1, 2] {
        assert_left_by(&w, seed, Some(249.3), "E1");
    }
}

/// A 1.0 m exit bending from 160 to 143 degrees within 7 m of the centre
/// of a 2.6 m way in (a generated random world of 20 crossings, world seed
/// 1, had one). Looked round at from the centre, the line through the
/// exit's region centres, all seen from that one spot, gave the curve's
/// tangent where the view's range ends: 15-19 degrees off the exit's
/// azimuth (its bearing 3 m along, as the map contract measures it).
const CURVE: &str = r#"
format = "vtm-world/1"
name = "curving exit"

[[crossing]]
id = "X"
at = [0.0, 0.0]

[[crossing]]
id = "S"
at = [11.78, 2.29]

[[crossing]]
id = "A"
at = [8.426, -7.071]

[[crossing]]
id = "B"
at = [-7.713, -9.193]

[[path]]
between = ["S", "X"]
width_m = 2.6

[[path]]
between = ["X", "A"]
width_m = 1.0
via = [[1.026, -2.819], [2.27, -4.455], [4.213, -5.59]]

[[path]]
between = ["X", "B"]
width_m = 1.1

[base]
crossing = "S"

[start]
from = "S"
toward = "X"
fraction = 0.4
"#;

#[test]
fn a_curving_exit_is_measured_by_its_bearing_from_the_centre() {
    let w = World::from_toml_str(CURVE).expect("the test world loads");
    for seed in [1, 2] {
        let r = run_on(&w, seed, 1, 90.0, None);
        let c = r.checks.first().expect("X reported");
        assert_eq!(c.crossing, w.crossing_index("X"), "{c:?}");
        assert_eq!((c.missing, c.extra), (0, 0), "{c:?}");
        assert!(
            c.errors_deg.iter().all(|e| *e <= 15.0),
            "seed {seed}: {c:?}"
        );
    }
}
