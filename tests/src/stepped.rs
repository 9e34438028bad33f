//! The whole pipeline stepped in one process, without iceoryx2: the
//! simulated P3AT ([`vtm_sim::SimRobot`]), the renderer, GeNav
//! ([`vtm_vision::Genav`]) and the explorer, wired exactly as the processes
//! wire them but driven by a simulated clock. Same libraries, same
//! decisions; only the transport is missing. Used by the experiments
//! (`vtm-experiment`) and by end-to-end tests that need many runs.

use std::time::Instant;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use vtm_explorer::{CrossingObs, Decision, Explorer, ExplorerConfig, StrategyKind};
use vtm_render::Renderer;
use vtm_sim::{OdometryErrorModel, RobotLimits, SimRobot};
use vtm_vision::crossing::OdomPose;
use vtm_vision::genav::{Decision as VisionDecision, StepInput};
use vtm_vision::{Genav, VisionConfig};
use vtm_world::geometry::{azimuth_diff_deg, DeadReckoner};
use vtm_world::map::TopoMap;
use vtm_world::score::{score, Score};
use vtm_world::{CameraModel, World};

/// What to run.
#[derive(Debug, Clone)]
pub struct RunConfig {
    pub strategy: StrategyKind,
    pub seed: u64,
    /// Camera frames per simulated second.
    pub fps: f64,
    /// Kinematics sub-steps per frame.
    pub substeps: u32,
    /// Give up after this much simulated time.
    pub max_sim_s: f64,
    /// Standard deviation of compass noise, degrees.
    pub compass_noise_deg: f64,
    pub odometry: OdometryErrorModel,
    pub vision: VisionConfig,
}

impl RunConfig {
    pub fn new(strategy: StrategyKind, seed: u64) -> Self {
        RunConfig {
            strategy,
            seed,
            fps: 15.0,
            substeps: 4,
            max_sim_s: 3600.0,
            compass_noise_deg: 1.0,
            odometry: OdometryErrorModel::default(),
            vision: VisionConfig::default(),
        }
    }
}

/// One crossing report compared with the world.
#[derive(Debug, Clone)]
pub struct ReportCheck {
    /// The crossing nearest to the true pose when the report was made.
    pub crossing: usize,
    /// Distance from the robot to that crossing, metres.
    pub distance_m: f64,
    /// Reported exits (including the way back) vs the world's: count match
    /// and the largest azimuth error of matched exits.
    pub exits_reported: usize,
    pub exits_true: usize,
    pub max_azimuth_error_deg: f64,
    pub base_seen: bool,
}

/// The outcome of one stepped run.
#[derive(Debug, Clone)]
pub struct RunOutcome {
    pub complete: bool,
    pub map: TopoMap,
    pub score: Score,
    /// Crossing reports answered (crossings traversed).
    pub traversals: u64,
    pub sim_s: f64,
    pub wall_s: f64,
    pub frames: u64,
    pub reports: Vec<ReportCheck>,
}

fn gaussian(rng: &mut ChaCha8Rng) -> f64 {
    // Box-Muller.
    let u1: f64 = rng.gen::<f64>().max(1e-12);
    let u2: f64 = rng.gen();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

/// Compares a report with the world at the true robot position.
fn check_report(
    world: &World,
    robot: &SimRobot,
    exits: &[f64],
    entry: Option<f64>,
    base: bool,
) -> ReportCheck {
    let p = robot.true_pose().position();
    let (crossing, distance_m) = world
        .crossings
        .iter()
        .enumerate()
        .map(|(i, c)| (i, (c.at - p).norm()))
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .unwrap();
    let truth: Vec<f64> = world
        .exits(crossing)
        .iter()
        .map(|e| e.azimuth_deg)
        .collect();
    let mut reported: Vec<f64> = exits.to_vec();
    reported.extend(entry);
    let mut max_err: f64 = 0.0;
    for r in &reported {
        let e = truth
            .iter()
            .map(|t| azimuth_diff_deg(*r, *t).abs())
            .fold(f64::INFINITY, f64::min);
        max_err = max_err.max(e);
    }
    ReportCheck {
        crossing,
        distance_m,
        exits_reported: reported.len(),
        exits_true: truth.len(),
        max_azimuth_error_deg: max_err,
        base_seen: base,
    }
}

/// Runs one exploration of `world` to completion (or the time limit).
pub fn run(world: &World, camera: &CameraModel, cfg: &RunConfig) -> RunOutcome {
    let wall = Instant::now();
    let renderer = Renderer::new(world, camera, cfg.seed);
    let mut robot = SimRobot::new(
        world.start_pose(),
        RobotLimits::default(),
        cfg.odometry,
        cfg.seed,
    );
    robot.enable_motors(true);
    let mut genav = Genav::new(cfg.vision.clone(), *camera);
    let mut explorer = Explorer::new(ExplorerConfig::new(cfg.strategy), cfg.seed);
    let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed ^ 0x5eed);
    let mut dr = DeadReckoner::new();
    let mut frame = vec![0u8; camera.width_px() as usize * camera.height_px() as usize * 3];
    let dt = 1.0 / cfg.fps;
    let sub_dt = dt / cfg.substeps.max(1) as f64;
    let mut frames = 0u64;
    let mut reports = Vec::new();
    let mut complete = false;
    let mut t_s = 0.0;
    let mut seq_map: Vec<u64> = Vec::new(); // explorer seq per vision report
    while t_s < cfg.max_sim_s && !complete {
        let now_ns = (t_s * 1e9) as u64;
        let truth = robot.true_pose();
        renderer.render_into(&truth, frames, &mut frame);
        frames += 1;
        let compass = vtm_world::geometry::wrap_deg(
            truth.azimuth_deg() + cfg.compass_noise_deg * gaussian(&mut rng),
        );
        let odom = robot.odometry_pose();
        let odom = OdomPose {
            x_m: odom.east_m,
            y_m: odom.north_m,
            heading_rad: odom.yaw_rad,
            session: 1,
        };
        dr.update(odom.x_m, odom.y_m, odom.heading_rad, 1, compass);
        let out = genav.step(
            &frame,
            &StepInput {
                now_ns,
                compass_deg: Some(compass),
                odom: Some(odom),
            },
        );
        if let Some(rep) = out.crossing {
            let decision = if let Some(az) = rep.unavailable_azimuth_deg {
                let last = seq_map.last().copied().unwrap_or(0);
                explorer.on_exit_unavailable(last, az)
            } else {
                reports.push(check_report(
                    world,
                    &robot,
                    &rep.exits_azimuth_deg,
                    rep.entry_azimuth_deg,
                    rep.base_seen,
                ));
                let seq = seq_map.len() as u64 + 1;
                seq_map.push(seq);
                explorer.on_crossing(&CrossingObs {
                    seq,
                    exits_deg: rep.exits_azimuth_deg.clone(),
                    entry_deg: rep.entry_azimuth_deg,
                    base_seen: rep.base_seen,
                    odom_m: [dr.east_m, dr.north_m],
                    time_ns: now_ns,
                })
            };
            let vd = match decision {
                Decision::Exit { azimuth_deg, .. } => VisionDecision::Exit {
                    seq: rep.seq,
                    azimuth_deg,
                },
                Decision::Complete { .. } => {
                    complete = true;
                    VisionDecision::Complete { seq: rep.seq }
                }
            };
            genav.on_decision(&vd);
        }
        robot.set_vel(out.steering.forward_mps);
        robot.set_rot_vel(out.steering.turn_rate_radps);
        for _ in 0..cfg.substeps.max(1) {
            robot.step(sub_dt);
        }
        t_s += dt;
    }
    let map = explorer.map();
    let score = score(&map, world);
    RunOutcome {
        complete,
        traversals: explorer.progress().traversals,
        map,
        score,
        sim_s: t_s,
        wall_s: wall.elapsed().as_secs_f64(),
        frames,
        reports,
    }
}
