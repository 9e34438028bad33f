//! The recovery on synthetic frames (plain grass: no path anywhere; a
//! straight gravel band: a path ahead) with a robot that executes the
//! commands exactly; the pose is the ground truth.
use super::*;
use crate::crossing::OdomPose;
use vtm_geom::geometry::wrap_deg;

const DT: f64 = 1.0 / 15.0;

pub(super) fn camera() -> CameraModel {
    let p = format!(
        "{}/../../launch/config/camera.toml",
        env!("CARGO_MANIFEST_DIR")
    );
    CameraModel::load(std::path::Path::new(&p)).expect("shipped camera loads")
}

/// Grass everywhere, or with a gravel band in the middle columns.
fn frame(path: bool, seq: u32) -> Vec<u8> {
    let mut f = vec![0u8; 640 * 480 * 3];
    for (k, px) in f.chunks_exact_mut(3).enumerate() {
        let u = k % 640;
        let n = ((k as u32).wrapping_mul(2654435761) ^ seq.wrapping_mul(40503)) >> 28;
        let c = if path && (220..420).contains(&u) {
            [165, 145, 115]
        } else {
            [75, 125, 55]
        };
        for (p, c) in px.iter_mut().zip(c) {
            *p = (c + n as i32 - 8).clamp(0, 255) as u8;
        }
    }
    f
}

/// The true robot: azimuth (degrees) and position (odometry = truth).
pub(super) struct Robot {
    pub az: f64,
    pub x: f64,
    pub y: f64,
    pub t: f64,
}

impl Robot {
    pub(super) fn step(&mut self, g: &mut Genav, f: &[u8]) -> StepOutput {
        let yaw = (90.0 - self.az).to_radians();
        let out = g.step(
            f,
            &StepInput {
                now_ns: (self.t * 1e9) as u64,
                compass_deg: Some(wrap_deg(self.az)),
                odom: Some(OdomPose {
                    x_m: self.x,
                    y_m: self.y,
                    heading_rad: yaw,
                    session: 1,
                }),
            },
        );
        let yaw = yaw + out.steering.turn_rate_radps * DT;
        self.az = 90.0 - yaw.to_degrees();
        self.x += out.steering.forward_mps * DT * yaw.cos();
        self.y += out.steering.forward_mps * DT * yaw.sin();
        self.t += DT;
        out
    }
}

#[test]
fn lost_path_stands_then_sweeps_both_sides_keeps_searching_and_resumes_when_found() {
    let cfg = VisionConfig::default();
    let mut g = Genav::new(cfg.clone(), camera());
    let mut r = Robot {
        az: 0.0,
        x: 0.0,
        y: 0.0,
        t: 0.0,
    };
    let grass = frame(false, 1);
    for _ in 1..cfg.recovery.lost_frames {
        let out = r.step(&mut g, &grass);
        assert_eq!(out.fault, Some(InputFault::NoPath));
        assert_eq!(out.steering, SteeringCmd::stop(behaviour::FAULT));
    }
    let (mut ccw, mut cw) = (0.0f64, 0.0f64);
    for _ in 0..600 {
        let out = r.step(&mut g, &grass);
        assert!(g.searching(), "still searching");
        assert_eq!(out.fault, None);
        assert_eq!(out.steering.forward_mps, 0.0, "turns on the spot");
        assert!(out.steering.turn_rate_radps.abs() <= cfg.recovery.search_radps + 1e-9);
        let rot = -azimuth_diff_deg(r.az, 0.0);
        ccw = ccw.max(rot);
        cw = cw.min(rot);
    }
    assert!(
        ccw >= cfg.recovery.search_sweep_deg - 5.0 && cw <= -(cfg.recovery.search_sweep_deg - 5.0),
        "swept {cw}..{ccw}"
    );
    assert_eq!(g.searches(), 1);
    let path = frame(true, 2);
    let mut resumed = None;
    for k in 0..=cfg.recovery.search_found_frames {
        let out = r.step(&mut g, &path);
        if out.steering.mode == behaviour::TRAVERSE {
            resumed = Some(k);
            assert!(out.steering.forward_mps > 0.0);
            break;
        }
    }
    assert_eq!(
        resumed,
        Some(cfg.recovery.search_found_frames - 1),
        "resumes on the path"
    );
    assert!(!g.searching());
}

#[test]
fn chosen_exit_lost_after_departing_is_searched_then_reported_unavailable_from_the_centre() {
    let cfg = VisionConfig::default();
    let mut g = Genav::new(cfg.clone(), camera());
    let centre = OdomPose {
        x_m: 0.0,
        y_m: 0.0,
        heading_rad: 0.0,
        session: 1,
    };
    let report = CrossingReport {
        seq: 1,
        time_ns: 0,
        exits_azimuth_deg: vec![90.0, 180.0],
        entry_azimuth_deg: Some(270.0),
        base_seen: false,
        dead_end: false,
        unavailable_azimuth_deg: None,
        odom: centre,
        dr_east_m: 0.0,
        dr_north_m: 0.0,
        compass_azimuth_deg: 90.0,
        uncertain: false,
    };
    g.state.kept.seq = 1;
    g.set_phase(Phase::Wait(phase::Wait { report }));
    g.on_decision(&Decision::Exit {
        seq: 1,
        azimuth_deg: 90.0,
    });
    // Facing east already; the base stops short of the compass target.
    let mut r = Robot {
        az: 89.0,
        x: 0.0,
        y: 0.0,
        t: 0.0,
    };
    // A path ahead for the turn's exit check, then grass only.
    let path = frame(true, 3);
    let grass = frame(false, 4);
    let mut modes = Vec::new();
    let mut got = None;
    for k in 0..2000 {
        let f = if g.mode() == behaviour::TURN && !g.searching() && k < 100 {
            &path
        } else {
            &grass
        };
        let out = r.step(&mut g, f);
        if modes.last() != Some(&out.steering.mode) {
            modes.push(out.steering.mode);
        }
        if let Some(rep) = out.crossing {
            got = Some(rep);
            break;
        }
    }
    let rep = got.expect("a new report");
    assert!(g.searches() >= 1);
    assert_eq!(rep.seq, 2);
    assert_eq!(rep.unavailable_azimuth_deg, Some(90.0));
    assert_eq!(rep.exits_azimuth_deg, vec![180.0]);
    assert_eq!(g.pending_report().map(|p| p.seq), Some(2));
    // It departed, searched (TURN) and came back (APPROACH) to the centre.
    assert!(modes.contains(&behaviour::DEPART), "{modes:?}");
    assert!(
        modes.ends_with(&[
            behaviour::TURN,
            behaviour::APPROACH,
            behaviour::WAIT_DECISION
        ]),
        "{modes:?}"
    );
    assert!(
        (r.x * r.x + r.y * r.y).sqrt() < 0.3,
        "reported from ({:.2}, {:.2}), not the centre",
        r.x,
        r.y
    );
}

/// The state file names the phase by its variant (`tests/it/recovery.rs`
/// reads it) with the fields it had as a struct variant: a state written
/// before the phases were types of their own still loads.
#[test]
fn the_phase_keeps_the_state_file_format() {
    use serde_json::json;
    assert_eq!(
        serde_json::to_value(Phase::default()).unwrap(),
        json!({"Traverse": {"inhibit_until_ns": 0, "inhibit_centre": null}})
    );
    assert_eq!(
        serde_json::to_value(Phase::Complete).unwrap(),
        json!("Complete")
    );
    let report = CrossingReport {
        seq: 3,
        time_ns: 7,
        exits_azimuth_deg: vec![90.0],
        entry_azimuth_deg: Some(270.0),
        base_seen: false,
        dead_end: false,
        unavailable_azimuth_deg: None,
        odom: OdomPose::default(),
        dr_east_m: 1.0,
        dr_north_m: 2.0,
        compass_azimuth_deg: 90.0,
        uncertain: false,
    };
    let g = Genav::new(VisionConfig::default(), camera());
    let mut saved = serde_json::to_value(g.snapshot()).unwrap();
    saved["state"] = json!({"Turn": {
        "target_deg": 90.0, "started_ns": null, "settle": 2, "report": report
    }});
    saved["seq"] = json!(3);
    // Kept since: where the last approach ended unconfirmed, the count of
    // narrower frames.
    let obj = saved.as_object_mut().unwrap();
    assert!(obj.remove("unconfirmed").is_some() && obj.remove("narrowings").is_some());
    let st: GenavState = serde_json::from_value(saved).expect("old state loads");
    assert_eq!(st.mode(), behaviour::TURN);
    let mut g = Genav::new(VisionConfig::default(), camera());
    g.restore(st);
    assert_eq!(
        g.phase(),
        &Phase::Turn(phase::Turn {
            target_deg: 90.0,
            started_ns: None,
            settle: 2,
            report
        })
    );
    assert_eq!(g.seq(), 3);
}
