//! Old vision state files still load and resume as they did: the fixture
//! `tests/fixtures/vision-state-1.json` was written by the vision of
//! commit 3cc4efd (before the state was regrouped, issue 32) from a run on
//! `worlds/minimal.toml` stopped while waiting for a decision at the first
//! crossing; `vision-state-1.continuation.json` holds the robot's pose then
//! and the digest of what that vision did after resuming the file (the
//! explorer's decision for the first exit, then 200 frames). The vision of
//! today must resume the same file and do exactly the same.

use std::path::{Path, PathBuf};

use vtm_geom::geometry::{yaw_to_azimuth, Pose2};
use vtm_geom::Decision;
use vtm_render::Renderer;
use vtm_vision::service::{parse_state, state_file, SavedState};
use vtm_vision::{Genav, OdomPose, StepInput, StepOutput, VisionConfig};
use vtm_world::{CameraModel, World};

const DT_NS: u64 = 66_666_667;
const RUN: &str = "launch:fixture";
const AFTER_FRAMES: u64 = 200;

fn fixtures() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures")
}

fn world() -> World {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../worlds/minimal.toml");
    World::load(&p).expect("shipped world loads")
}

/// A robot that executes the commands exactly; odometry and compass are
/// its true pose.
#[derive(Debug, Clone, Copy, serde::Serialize, serde::Deserialize)]
struct Robot {
    east_m: f64,
    north_m: f64,
    yaw_rad: f64,
    t_ns: u64,
    frame: u64,
}

/// FNV-1a over the steering and reports.
struct Fnv(u64);

impl Fnv {
    fn word(&mut self, x: u64) {
        for b in x.to_le_bytes() {
            self.0 = (self.0 ^ b as u64).wrapping_mul(0x0100_0000_01b3);
        }
    }
    fn out(&mut self, o: &StepOutput) {
        self.word(o.steering.forward_mps.to_bits());
        self.word(o.steering.turn_rate_radps.to_bits());
        self.word(o.steering.mode as u64);
        if let Some(r) = &o.crossing {
            self.word(r.seq);
            for a in r.exits_azimuth_deg.iter().chain(&r.entry_azimuth_deg) {
                self.word(a.to_bits());
            }
            self.word(r.dr_east_m.to_bits());
            self.word(r.dr_north_m.to_bits());
        }
        self.word(o.fault.is_some() as u64);
    }
}

struct Sim {
    renderer: Renderer,
    runs: vtm_render::PixelRuns,
    frame: Vec<u8>,
    robot: Robot,
}

impl Sim {
    fn new(genav: &Genav, robot: Robot) -> Sim {
        let world = world();
        let renderer = Renderer::new(&world, &CameraModel::default(), 1);
        let runs = renderer.pixel_runs(&genav.pixels_read());
        Sim {
            renderer,
            runs,
            frame: vec![0u8; 640 * 480 * 3],
            robot,
        }
    }

    fn step(&mut self, g: &mut Genav) -> StepOutput {
        let r = &mut self.robot;
        let pose = Pose2::new(r.east_m, r.north_m, r.yaw_rad);
        self.renderer
            .render_pixels_into(&pose, r.frame, &self.runs, &mut self.frame)
            .expect("one camera");
        let out = g.step(
            &self.frame,
            &StepInput {
                now_ns: r.t_ns,
                compass_deg: Some(yaw_to_azimuth(r.yaw_rad)),
                odom: Some(OdomPose {
                    x_m: r.east_m,
                    y_m: r.north_m,
                    heading_rad: r.yaw_rad,
                    session: 1,
                }),
            },
        );
        let dt = DT_NS as f64 * 1e-9;
        r.yaw_rad += out.steering.turn_rate_radps * dt;
        r.east_m += out.steering.forward_mps * dt * r.yaw_rad.cos();
        r.north_m += out.steering.forward_mps * dt * r.yaw_rad.sin();
        r.t_ns += DT_NS;
        r.frame += 1;
        out
    }
}

/// Resumes `bytes` in a fresh vision and carries on from `robot`: the
/// decision for the pending report's first exit, then [`AFTER_FRAMES`]
/// frames. The digest of every output.
fn resume_and_run(bytes: &[u8], robot: Robot) -> u64 {
    let SavedState::Resume(st) = parse_state(bytes, RUN) else {
        panic!("the fixture is not resumed");
    };
    assert_eq!(st.vision_session, 42);
    let mut g = Genav::new(VisionConfig::default(), CameraModel::default());
    g.restore(st.genav);
    let report = g.pending_report().expect("waiting for a decision").clone();
    g.on_decision(&Decision::Exit {
        seq: report.seq,
        azimuth_deg: report.exits_azimuth_deg[0],
    });
    let mut sim = Sim::new(&g, robot);
    let mut digest = Fnv(0xcbf2_9ce4_8422_2325);
    for _ in 0..AFTER_FRAMES {
        digest.out(&sim.step(&mut g));
    }
    digest.0
}

#[derive(Debug, serde::Serialize, serde::Deserialize)]
struct Continuation {
    robot: Robot,
    /// [`resume_and_run`]'s digest, hex.
    digest: String,
}

/// The fixture resumes and drives exactly as it did when it was written.
#[test]
fn a_state_file_of_the_first_format_resumes_as_it_did() {
    let bytes = std::fs::read(fixtures().join("vision-state-1.json")).unwrap();
    let cont: Continuation = serde_json::from_slice(
        &std::fs::read(fixtures().join("vision-state-1.continuation.json")).unwrap(),
    )
    .unwrap();
    let digest = resume_and_run(&bytes, cont.robot);
    assert_eq!(format!("{digest:016x}"), cont.digest);
}

/// Writes the fixture into `$VTM_WRITE_STATE_FIXTURE` (a directory): run
/// once, at the commit the module docs name, with
/// `VTM_WRITE_STATE_FIXTURE=services/vision/tests/fixtures cargo test -p
/// vtm-vision --test state_compat -- --ignored`.
#[test]
#[ignore = "writes the fixture; run once by hand"]
fn write_the_fixture() {
    let dir = PathBuf::from(std::env::var("VTM_WRITE_STATE_FIXTURE").expect("a directory"));
    let world = world();
    let start = world.start_pose();
    let mut g = Genav::new(VisionConfig::default(), CameraModel::default());
    let robot = Robot {
        east_m: start.east_m,
        north_m: start.north_m,
        yaw_rad: start.yaw_rad,
        t_ns: 0,
        frame: 0,
    };
    let mut sim = Sim::new(&g, robot);
    for _ in 0..3000 {
        sim.step(&mut g);
        if g.pending_report().is_some() {
            break;
        }
    }
    assert!(g.pending_report().is_some(), "no report in 3000 frames");
    let bytes = serde_json::to_vec_pretty(&state_file(&g, RUN, 42)).unwrap();
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("vision-state-1.json"), &bytes).unwrap();
    let digest = resume_and_run(&bytes, sim.robot);
    let cont = Continuation {
        robot: sim.robot,
        digest: format!("{digest:016x}"),
    };
    std::fs::write(
        dir.join("vision-state-1.continuation.json"),
        serde_json::to_vec_pretty(&cont).unwrap(),
    )
    .unwrap();
}
