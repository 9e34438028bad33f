//! Quick closed-loop accuracy in CI: GeNav drives the simulated robot on the
//! shipped `minimal` world and every crossing report is checked against the
//! world's ground truth (`World::exits`, the base, dead ends). The full run
//! over every shipped world is `examples/accuracy.rs`.

use vtm_lab::harness::{run, FrameSource, GtRenderer, HarnessOptions, HarnessReport, Rendered};
use vtm_vision::VisionConfig;
use vtm_world::{CameraModel, Pose2, World};

fn world(name: &str) -> World {
    let p = format!("{}/../worlds/{name}.toml", env!("CARGO_MANIFEST_DIR"));
    World::load(std::path::Path::new(&p)).expect("shipped world loads")
}

fn camera() -> CameraModel {
    let p = format!(
        "{}/../launch/config/camera.toml",
        env!("CARGO_MANIFEST_DIR")
    );
    CameraModel::load(std::path::Path::new(&p)).expect("shipped camera loads")
}

/// Every report true to the world: recall, no false reports, exits present
/// and within 15 degrees, dead ends and the base, stopped near the centre.
fn assert_reports_true(r: &HarnessReport, min_reports: usize) {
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
    }
}

/// [`assert_reports_true`], and the entry azimuth within 15 degrees too.
fn assert_accurate(r: &HarnessReport, min_reports: usize) {
    assert_reports_true(r, min_reports);
    for c in &r.checks {
        assert!(
            c.entry_error_deg <= 15.0,
            "entry off by {}",
            c.entry_error_deg
        );
    }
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
    assert_accurate(&r, 2);
    assert_eq!(r.checks[0].crossing, w.crossing_index("A"));
    assert_eq!(r.checks[0].truth.len(), 2);
}

/// The real renderer, whole frames, as the harness's camera.
fn sim(r: vtm_render::Renderer) -> Rendered {
    Rendered::whole(r)
}

#[test]
fn minimal_world_first_crossing_with_the_simulator_renderer() {
    let w = world("minimal");
    let cam = camera();
    let mut src = sim(vtm_render::Renderer::new(&w, &cam, 11));
    let opts = HarnessOptions {
        max_time_s: 50.0,
        ..Default::default()
    };
    let r = run(&w, &cam, &VisionConfig::default(), &mut src, &opts);
    assert_accurate(&r, 1);
    assert_eq!(r.checks[0].crossing, w.crossing_index("A"));
}

/// Drives `genav` on the true pose until it reports (or `max_s` passes).
fn drive_until_report(
    genav: &mut vtm_vision::Genav,
    src: &mut GtRenderer,
    pose: &mut Pose2,
    t: &mut f64,
    max_s: f64,
) -> Option<vtm_vision::CrossingReport> {
    let dt = 1.0 / 15.0;
    let mut frame = vec![0u8; 640 * 480 * 3];
    let end = *t + max_s;
    while *t < end {
        src.render(pose, (*t * 15.0) as u64, &mut frame);
        let out = genav.step(
            &frame,
            &vtm_vision::StepInput {
                now_ns: (*t * 1e9) as u64,
                compass_deg: Some(pose.azimuth_deg()),
                odom: Some(vtm_vision::OdomPose {
                    x_m: pose.east_m,
                    y_m: pose.north_m,
                    heading_rad: pose.yaw_rad,
                    session: 1,
                }),
            },
        );
        pose.yaw_rad =
            vtm_world::geometry::wrap_pi(pose.yaw_rad + out.steering.turn_rate_radps * dt);
        pose.east_m += out.steering.forward_mps * dt * pose.yaw_rad.cos();
        pose.north_m += out.steering.forward_mps * dt * pose.yaw_rad.sin();
        *t += dt;
        if out.crossing.is_some() {
            return out.crossing;
        }
    }
    None
}

#[test]
fn an_exit_that_is_not_there_is_reported_unavailable_not_guessed() {
    use vtm_world::geometry::azimuth_diff_deg;
    let w = world("minimal");
    let cam = camera();
    let mut src = GtRenderer::new(&w, &cam, 9);
    let mut genav = vtm_vision::Genav::new(VisionConfig::default(), cam);
    let mut pose = w.start_pose();
    let mut t = 0.0;
    let r = drive_until_report(&mut genav, &mut src, &mut pose, &mut t, 40.0)
        .expect("crossing A reported");
    assert_eq!(genav.pending_report().map(|p| p.seq), Some(r.seq));
    // Ask for a direction 90 degrees away from every exit and the way back.
    let exits = w.exits(w.crossing_index("A").unwrap());
    let bogus = (0..36)
        .map(|k| k as f64 * 10.0)
        .max_by(|a, b| {
            let d = |x: f64| {
                exits
                    .iter()
                    .map(|e| azimuth_diff_deg(e.azimuth_deg, x).abs())
                    .fold(f64::INFINITY, f64::min)
            };
            d(*a).total_cmp(&d(*b))
        })
        .unwrap();
    // A decision for another report is ignored.
    genav.on_decision(&vtm_vision::Decision::Exit {
        seq: r.seq + 7,
        azimuth_deg: bogus,
    });
    assert!(genav.pending_report().is_some());
    genav.on_decision(&vtm_vision::Decision::Exit {
        seq: r.seq,
        azimuth_deg: bogus,
    });
    assert!(genav.pending_report().is_none());
    let u =
        drive_until_report(&mut genav, &mut src, &mut pose, &mut t, 40.0).expect("a second report");
    assert_eq!(u.seq, r.seq + 1);
    assert_eq!(u.unavailable_azimuth_deg, Some(bogus));
    assert!(
        azimuth_diff_deg(pose.azimuth_deg(), bogus).abs() < 5.0,
        "it did turn there"
    );
    assert_eq!(
        u.exits_azimuth_deg, r.exits_azimuth_deg,
        "the real exits are kept"
    );
    // Robot did not leave the crossing.
    assert!((pose.position() - w.crossings[w.crossing_index("A").unwrap()].at).norm() < 0.8);
    // Complete: the robot stops for good.
    genav.on_decision(&vtm_vision::Decision::Complete { seq: u.seq });
    assert_eq!(genav.mode(), vtm_shared::payloads::behaviour::COMPLETE);
}

/// A crossing detected where there is none, 9 m before minimal's A (seen
/// on generated worlds: a disc first seen at the top of the view put the
/// centre 4-5 m short of the crossing, so the approach stopped there having
/// measured only the path going on): GeNav must not report it, and must
/// then detect A in time to measure it, stopping at A's centre with A's
/// true exits (the world's). Before, it reported the crossing that was not
/// there; the explorer drove on with detection inhibited for 3 m, and the
/// robot stopped 3 m past the real one (generated lattice-50, world seed 4,
/// run seed 3, given up; tree-30, the same seeds, a vertex too many when
/// that inhibition was lifted).
#[test]
fn an_approach_that_measures_only_the_way_on_reports_the_crossing_beyond() {
    use vtm_vision::crossing::CrossingTracker;
    use vtm_vision::genav::phase::{Approach, Phase};
    use vtm_world::geometry::{azimuth_diff_deg, wrap_pi};
    let w = world("minimal");
    let cam = camera();
    let a = w.crossing_index("A").unwrap();
    let d = w.crossing_index("D").unwrap();
    let ad = w
        .paths
        .iter()
        .position(|p| (p.a, p.b) == (a, d) || (p.a, p.b) == (d, a))
        .unwrap();
    // 9 m out from A toward D, facing A; the false centre 4 m ahead.
    let (at, away_yaw) = w.point_along(ad, a, 9.0);
    let (ghost, _) = w.point_along(ad, a, 5.0);
    let mut pose = Pose2 {
        east_m: at.x,
        north_m: at.y,
        yaw_rad: wrap_pi(away_yaw + std::f64::consts::PI),
    };
    let mut tracker = CrossingTracker::new([at]);
    tracker.set_fallback_centre(ghost, 1.4);
    let mut genav = vtm_vision::Genav::new(VisionConfig::default(), cam);
    genav.set_phase(Phase::Approach(Approach {
        tracker: Box::new(tracker),
        start: at,
        measuring: true,
        line: None,
    }));
    let mut src = GtRenderer::new(&w, &cam, 5);
    let mut t = 0.0;
    let r = drive_until_report(&mut genav, &mut src, &mut pose, &mut t, 60.0)
        .expect("crossing A reported");
    let off = (pose.position() - w.crossings[a].at).norm();
    assert!(off < 0.8, "reported {off:.2} m from A's centre: {r:?}");
    let mut want: Vec<f64> = w
        .exits(a)
        .iter()
        .filter(|e| e.to != d)
        .map(|e| e.azimuth_deg)
        .collect();
    want.sort_by(f64::total_cmp);
    assert_eq!(
        r.exits_azimuth_deg.len(),
        want.len(),
        "{r:?}, want {want:?}"
    );
    for e in &want {
        let near = r
            .exits_azimuth_deg
            .iter()
            .map(|x| azimuth_diff_deg(*x, *e).abs())
            .fold(f64::INFINITY, f64::min);
        assert!(
            near <= 15.0,
            "exit {e:.0} reported {near:.0} deg off: {r:?}"
        );
    }
}

#[path = "closed_loop/discless.rs"]
mod discless;
#[path = "closed_loop/quality.rs"]
mod quality;
/// Recovery in the stepped closed loop, checked against the world's ground
/// truth: a robot that starts off the path searches for it and then traverses
/// to the first crossing and reports it correctly; with actuator lag, sensor
/// latency and a sluggish base the turns at crossings still settle on the
/// chosen azimuth (true heading) without oscillating.
#[path = "closed_loop/textures.rs"]
mod textures;
#[path = "closed_loop/wide.rs"]
mod wide;
#[path = "closed_loop/wide_exits.rs"]
mod wide_exits;

mod recovery {
    use super::*;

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
                *e <= cfg.passage.turn_tolerance_deg + 3.0,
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
}

/// A restarted vision carries on: GeNav is stopped in a phase, its state
/// serialised and restored into a new `Genav` (with a gap in which the robot
/// brakes), and the run goes on. Checked against the world: the same
/// crossings reported in the same order as without the restart, every report
/// true, and the dead-reckoned positions where the crossings are. Likewise
/// for odometry restarting at zero under a new or the same session.
mod resume {
    use super::*;
    use vtm_shared::payloads::behaviour;

    const MAX_REPORTS: usize = 4;

    fn opts() -> HarnessOptions {
        HarnessOptions {
            max_time_s: 300.0,
            max_reports: MAX_REPORTS,
            ..Default::default()
        }
    }

    fn crossings(r: &HarnessReport) -> Vec<Option<usize>> {
        r.checks.iter().map(|c| c.crossing).collect()
    }

    fn check_against(r: &HarnessReport, baseline: &HarnessReport, what: &str) {
        assert_reports_true(r, MAX_REPORTS);
        assert_eq!(
            crossings(r),
            crossings(baseline),
            "{what}: other crossings than without it"
        );
        for c in &r.checks {
            assert!(
                c.dr_error_m < 2.0,
                "{what}: dead-reckoned position {:.2} m off at t={:.0}s: {:?}",
                c.dr_error_m,
                c.time_s,
                r.checks.iter().map(|c| c.dr_error_m).collect::<Vec<_>>()
            );
        }
    }

    fn baseline() -> HarnessReport {
        let w = world("minimal");
        let cam = camera();
        let r = run(
            &w,
            &cam,
            &VisionConfig::default(),
            &mut GtRenderer::new(&w, &cam, 5),
            &opts(),
        );
        assert_reports_true(&r, MAX_REPORTS);
        r
    }

    #[test]
    fn restored_in_each_phase_it_reports_the_same_crossings_and_positions() {
        let w = world("minimal");
        let cam = camera();
        let base = baseline();
        // Every episode of every phase: traversing, approaching, waiting for
        // a decision, turning, departing.
        const PHASES: &[(u32, u32)] = &[
            (behaviour::TRAVERSE, 60),
            (behaviour::APPROACH, 6),
            (behaviour::WAIT_DECISION, 1),
            (behaviour::TURN, 8),
            (behaviour::DEPART, 4),
        ];
        let o = HarnessOptions {
            restart_in_modes: PHASES,
            ..opts()
        };
        let r = run(
            &w,
            &cam,
            &VisionConfig::default(),
            &mut GtRenderer::new(&w, &cam, 5),
            &o,
        );
        assert!(
            r.restarts as usize >= 4 * MAX_REPORTS,
            "only {} restarts",
            r.restarts
        );
        check_against(&r, &base, "restarted in every phase");
    }

    #[test]
    fn odometry_restarting_at_zero_is_neither_an_arrival_nor_a_jump() {
        let w = world("minimal");
        let cam = camera();
        let base = baseline();
        for new_session in [true, false] {
            let o = HarnessOptions {
                // Every 17 s: in every phase over the run.
                odom_reset_every_frames: 255,
                odom_reset_new_session: new_session,
                ..opts()
            };
            let r = run(
                &w,
                &cam,
                &VisionConfig::default(),
                &mut GtRenderer::new(&w, &cam, 5),
                &o,
            );
            assert!(r.odom_resets >= 5, "{}", r.odom_resets);
            check_against(
                &r,
                &base,
                &format!("odometry reset (new session {new_session})"),
            );
        }
    }
}
