//! The whole pipeline stepped in one process, without iceoryx2: the
//! simulated P3AT ([`SimRobot`], the one robot model, with its odometry and
//! compass error models), the renderer, GeNav ([`vtm_vision::Genav`]) and
//! the explorer, wired exactly as the processes wire them but driven by a
//! simulated clock, with the process pipeline's compass and odometry
//! ([`crate::sensors`]: `vtm-sim`'s TCM2 emulator read as `vtm-base` reads
//! it, odometry at the SIP rate, their messages taken by vision's own
//! input policy, [`vtm_vision::intake::Intake`], which also numbers the
//! steering messages that drive the robot): a report goes through the
//! payloads the processes exchange, converted by the services' own library functions
//! (`vtm_vision::service::description`, `vtm_explorer::service::handle`,
//! `DecisionRecord::to_payload`, `vtm_vision::service::decision`), so the
//! explorer is placed by vision's dead reckoning exactly as the process
//! is. Same libraries, same decisions; only the transport is missing. Used by the experiments
//! (`vtm-experiment`) and by end-to-end tests that need many runs.

use std::time::Instant;

use vtm_explorer::service::{handle, ServiceState};
use vtm_explorer::{Explorer, ExplorerConfig, StrategyKind, VertexId};
use vtm_shared::payloads::decision_kind;
use vtm_vision::{CrossingReport, Decision, VisionConfig};
use vtm_world::geometry::azimuth_diff_deg;
use vtm_world::map::TopoMap;
use vtm_world::robot::{OdometryErrorModel, SimRobot};
use vtm_world::score::Score;
use vtm_world::{CameraModel, World};

use crate::graphsim::VisionErrors;
use crate::inject::InjectedCounts;
use crate::sensors::SensorConfig;
use pipeline::Pipeline;

mod pipeline;

/// What to run.
#[derive(Debug, Clone)]
pub struct RunConfig {
    /// The explorer's strategy and its tunables.
    pub explorer: ExplorerConfig,
    pub seed: u64,
    /// Camera frames per simulated second.
    pub fps: f64,
    /// Kinematics sub-steps per frame.
    pub substeps: u32,
    /// Give up after this much simulated time.
    pub max_sim_s: f64,
    /// The compass (the TCM2 emulator's configuration) and how often
    /// odometry is sampled: the process pipeline's, with the run's seed.
    pub sensors: SensorConfig,
    /// The robot's odometry error model (`vtm-sim`'s default).
    pub odometry: OdometryErrorModel,
    pub vision: VisionConfig,
    /// Vision errors injected between GeNav and the explorer
    /// ([`crate::inject`]); none by default.
    pub errors: VisionErrors,
    /// Render whole frames, as `vtm-camera` does (the reference). Off by
    /// default: only the pixels vision reads
    /// ([`Genav::pixels_read`](vtm_vision::Genav::pixels_read)) are
    /// rendered, the same values, far cheaper (`docs/speed.md`, "Lockstep
    /// speed").
    pub full_frames: bool,
}

impl RunConfig {
    /// The strategy `strategy` with its default tunables.
    pub fn new(strategy: StrategyKind, seed: u64) -> Self {
        RunConfig {
            explorer: ExplorerConfig::new(strategy),
            seed,
            fps: 15.0,
            substeps: 4,
            max_sim_s: 3600.0,
            sensors: SensorConfig::process(seed),
            odometry: OdometryErrorModel::default(),
            vision: VisionConfig::default(),
            errors: VisionErrors::NONE,
            full_frames: false,
        }
    }
}

/// One crossing report compared with the world.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct ReportCheck {
    /// Simulated time of the report, seconds.
    pub time_s: f64,
    /// What vision reported: exits, the way in, its dead-reckoned position.
    pub exits_deg: Vec<f64>,
    pub entry_deg: Option<f64>,
    pub odom_m: [f64; 2],
    /// The explorer's vertex after the report (its internal id; `None`
    /// before the first placement or when injection kept it from the explorer).
    pub vertex: Option<VertexId>,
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

/// One crossing report as the explorer got it, in order. Unlike
/// [`ReportCheck`] these include vision's exit-unavailable answers and the
/// false crossings injection made, and leave out the reports injection
/// kept from the explorer: fed in order to a fresh explorer with the run's
/// seed and strategy ([`replay_input`]), they repeat the run's decisions
/// exactly (the `replay` example).
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct ExplorerInput {
    /// Simulated time the explorer got it, ns.
    pub now_ns: u64,
    pub report: CrossingReport,
    /// The explorer's vertex after it (its internal id).
    pub vertex: Option<VertexId>,
}

/// Gives `input` to `explorer` as the run gave it (the same payload
/// conversions and service shell): the decision, and whether it says the
/// exploration is complete.
pub fn replay_input(
    explorer: &mut Explorer,
    shell: &mut ServiceState,
    input: &ExplorerInput,
) -> (Option<Decision>, bool) {
    exchange(explorer, shell, &input.report, input.now_ns)
}

/// The outcome of one stepped run.
#[derive(Debug, Clone)]
pub struct RunOutcome {
    /// The explorer ended the exploration and did not give it up.
    pub complete: bool,
    /// Why the explorer gave the exploration up, when it did.
    pub given_up: Option<String>,
    pub map: TopoMap,
    pub score: Score,
    /// Crossing reports answered (crossings traversed).
    pub traversals: u64,
    pub sim_s: f64,
    pub wall_s: f64,
    pub frames: u64,
    /// A hash of everything vision output, frame by frame (steering and
    /// reports): two runs with the same digest made the same decisions.
    pub vision_digest: u64,
    /// Wall time spent rendering frames and in GeNav (`Genav::step`).
    pub render_s: f64,
    pub vision_s: f64,
    pub reports: Vec<ReportCheck>,
    /// Every report the explorer got, in order.
    pub inputs: Vec<ExplorerInput>,
    /// The vision errors injected.
    pub injected: InjectedCounts,
}

/// The vision session stamped on the stepped pipeline's reports.
const VISION_SESSION: u64 = 1;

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
        time_s: 0.0,
        exits_deg: exits.to_vec(),
        entry_deg: entry,
        odom_m: [f64::NAN; 2],
        vertex: None,
        crossing,
        distance_m,
        exits_reported: reported.len(),
        exits_true: truth.len(),
        max_azimuth_error_deg: max_err,
        base_seen: base,
    }
}

/// FNV-1a over vision's outputs.
struct Digest(u64);

impl Default for Digest {
    fn default() -> Self {
        Digest(0xcbf2_9ce4_8422_2325)
    }
}

impl Digest {
    fn word(&mut self, x: u64) {
        for b in x.to_le_bytes() {
            self.0 = (self.0 ^ b as u64).wrapping_mul(0x0100_0000_01b3);
        }
    }

    fn step(&mut self, out: &vtm_vision::genav::StepOutput) {
        let s = &out.steering;
        self.word(s.forward_mps.to_bits());
        self.word(s.turn_rate_radps.to_bits());
        self.word(s.mode as u64);
        if let Some(r) = &out.crossing {
            for a in r.exits_azimuth_deg.iter().chain(&r.entry_azimuth_deg) {
                self.word(a.to_bits());
            }
            self.word(r.base_seen as u64 | (r.dead_end as u64) << 1);
            self.word(r.dr_east_m.to_bits());
            self.word(r.dr_north_m.to_bits());
            self.word(r.unavailable_azimuth_deg.map_or(u64::MAX, f64::to_bits));
        }
        self.word(out.fault.is_some() as u64);
    }
}

/// Runs one exploration of `world` to completion (or the time limit).
pub fn run(world: &World, camera: &CameraModel, cfg: &RunConfig) -> RunOutcome {
    let wall = Instant::now();
    let mut pipeline = Pipeline::new(world, camera, cfg);
    let dt = 1.0 / cfg.fps;
    let mut t_s = 0.0;
    while t_s < cfg.max_sim_s && !pipeline.complete {
        pipeline.step(world, cfg, t_s);
        t_s += dt;
    }
    pipeline.outcome(world, t_s, wall)
}

/// The file beside a trace that holds the run's [`ExplorerInput`]s:
/// `NAME.inputs.json` for `NAME.json`.
pub fn inputs_file(trace: &std::path::Path) -> std::path::PathBuf {
    trace.with_extension("inputs.json")
}

/// What the processes exchange: vision's payload in, the explorer's payload
/// out, converted by the services' own functions. The decision for vision
/// (both kinds the explorer sends are ones vision knows), and whether it
/// says the exploration is complete.
fn exchange(
    explorer: &mut Explorer,
    shell: &mut ServiceState,
    rep: &CrossingReport,
    now_ns: u64,
) -> (Option<Decision>, bool) {
    let description = vtm_vision::service::description(rep, VISION_SESSION);
    let Some(record) = handle(explorer, shell, &description) else {
        return (None, false);
    };
    let payload = record.to_payload(now_ns);
    let complete = payload.kind == decision_kind::COMPLETE;
    (vtm_vision::service::decision(&payload).ok(), complete)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The whole stepped pipeline maps the smallest shipped world correctly
    /// (checked by the scorer against the world's ground truth).
    #[test]
    fn the_stepped_pipeline_maps_the_minimal_world() {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../worlds/minimal.toml");
        let world = World::load(std::path::Path::new(path)).unwrap();
        let mut cfg = RunConfig::new(StrategyKind::Default, 1);
        cfg.max_sim_s = 900.0;
        let out = run(&world, &CameraModel::default(), &cfg);
        assert!(out.complete, "not complete after {} s", out.sim_s);
        assert!(out.score.correct, "{:?}", out.score.reasons);
        assert!(
            out.reports.iter().all(|r| r.distance_m < 1.5),
            "{:?}",
            out.reports
        );
    }

    /// Two paths between one pair of crossings (issue 30): the tuning world
    /// `tests/worlds/parallel-bed.toml`, C and D joined by a straight path
    /// and one curving round a bed, with real vision (run seed 3, as
    /// `vtm-experiment` runs it) maps each path as its own edge, exits
    /// of its own at both ends, by the scorer.
    #[test]
    fn the_stepped_pipeline_maps_two_paths_between_one_pair_of_crossings() {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../worlds/parallel-bed.toml");
        let world = World::load(std::path::Path::new(path)).unwrap();
        let mut cfg = RunConfig::new(StrategyKind::Default, 3);
        cfg.max_sim_s = 960.0;
        let out = run(&world, &CameraModel::default(), &cfg);
        assert!(out.complete, "not complete after {} s", out.sim_s);
        let s = vtm_world::score::score(&out.map, &world);
        assert!(s.correct, "{:?}", s.reasons);
    }

    /// A crossing detected again at its mouth, after an approach that saw
    /// its disc short of it and drove on, is approached along the path
    /// driven, not along the frame's centreline that a branch pulls aside
    /// (generated grid, 50 crossings, world seed 6, run seed 1, the second
    /// crossing: before, the approach drove 5 m toward a centre guessed 2 m
    /// off the path, reported three wrong exits 2.8 m from the crossing,
    /// found none of them, and the run ended there). Every report is made
    /// at a crossing and claims no exit the crossing lacks.
    ///
    /// It was an expected failure from the stepped pipeline reading the
    /// process pipeline's compass (the second crossing reported 1.4 m from
    /// its centre with one exit 36 degrees off, `docs/history.md`,
    /// 2026-12-23) until vision's segmentation-quality gate (issue 31,
    /// 943a284): under the built-in look this generated world has frames
    /// below `supervision.min_segmentation_quality`, on which vision now
    /// decides nothing, and the run reports every crossing right. Why those
    /// frames are low, and whether that fixed the fault or only moved it,
    /// is not yet looked into.
    #[test]
    fn a_crossing_detected_again_at_its_mouth_is_reported_at_its_centre() {
        let world = vtm_worldgen::generate(vtm_worldgen::Kind::Grid, 50, 6)
            .unwrap()
            .world;
        let mut cfg = RunConfig::new(StrategyKind::Default, 1);
        cfg.max_sim_s = 150.0;
        let out = run(&world, &CameraModel::default(), &cfg);
        assert!(out.reports.len() >= 3, "{:?}", out.reports);
        for r in &out.reports {
            assert!(r.distance_m < 1.0, "{r:?}");
            assert!(r.exits_reported <= r.exits_true, "{r:?}");
            assert!(r.max_azimuth_error_deg < 10.0, "{r:?}");
        }
    }

    /// A fork whose two branches both run within 30 degrees of straight on
    /// (generated garden, 50 crossings, world seed 5, crossing H
    /// entered from I: branches 26 degrees left and 21 right) is measured
    /// as one path, the approach ends unconfirmed at its centre, and
    /// detection fires again at once. That second approach finds no disc
    /// along the path driven and is dropped: the robot traverses on into
    /// a branch and reports the next crossing at its centre (before: it
    /// drove 5 m on between the branches and reported two wrong exits
    /// there, 5.0 m from H, which made a wrong map on world seed 5).
    #[test]
    fn a_crossing_detected_again_inside_a_fork_is_not_reported_between_its_branches() {
        let mut world = vtm_worldgen::generate(vtm_worldgen::Kind::Garden, 50, 5)
            .unwrap()
            .world;
        let (i, h) = (8, 7);
        let path = world
            .paths
            .iter()
            .position(|p| (p.a, p.b) == (i, h) || (p.a, p.b) == (h, i))
            .expect("the path from I to H");
        world.start = vtm_world::Start {
            path,
            from: i,
            toward: h,
            fraction: 0.2,
        };
        let mut cfg = RunConfig::new(StrategyKind::Default, 1);
        cfg.max_sim_s = 70.0;
        let out = run(&world, &CameraModel::default(), &cfg);
        assert!(!out.reports.is_empty(), "no report in 70 s");
        for r in &out.reports {
            assert!(r.distance_m < 1.0, "{r:?}");
            assert!(r.exits_reported <= r.exits_true, "{r:?}");
        }
    }

    /// A run's recorded inputs are all the explorer got: fed in order to a
    /// fresh explorer with the run's seed, through a fresh service shell,
    /// they place it at the recorded vertex after each and end in the
    /// run's map and traversals, on `default` (its first 300 s) with missed and false
    /// crossings injected (which a trace of vision's reports misses), false
    /// ones of every shape, among them those vision stops for.
    #[test]
    fn a_runs_inputs_replay_it_exactly_with_injected_errors() {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../worlds/default.toml");
        let world = World::load(std::path::Path::new(path)).unwrap();
        let mut cfg = RunConfig::new(StrategyKind::Default, 3);
        cfg.max_sim_s = 300.0;
        cfg.errors = VisionErrors {
            miss_p: 0.3,
            spurious_p: 0.4,
            spurious_branch_p: 0.3,
            spurious_end_p: 0.1,
            wrong_angle_p: 0.2,
            repeat_p: 0.2,
            ..VisionErrors::NONE
        };
        let out = run(&world, &CameraModel::default(), &cfg);
        let n = out.injected;
        assert!(n.missed > 0 && n.spurious > 0, "{n:?}");
        assert!(
            n.spurious_branches + n.spurious_ends + n.repeated > 0,
            "{n:?}"
        );
        // Missed reports never reached the explorer; false ones did.
        let given = out.reports.iter().filter(|r| r.vertex.is_some()).count();
        assert!(out.inputs.len() > given, "{} inputs", out.inputs.len());
        let mut explorer = Explorer::new(cfg.explorer, cfg.seed);
        let mut shell = ServiceState::new("replay", &explorer).unwrap();
        for (i, input) in out.inputs.iter().enumerate() {
            replay_input(&mut explorer, &mut shell, input);
            assert_eq!(explorer.at_vertex(), input.vertex, "input {i}");
        }
        assert_eq!(explorer.progress().traversals, out.traversals);
        assert_eq!(
            serde_json::to_string(&explorer.map()).unwrap(),
            serde_json::to_string(&out.map).unwrap()
        );
    }

    /// Rendering only the pixels vision reads changes nothing vision does:
    /// the same steering and reports, frame by frame, as with whole frames
    /// (the reference, what `vtm-camera` publishes), on every shipped world
    /// (`worlds/*.toml`) and generated worlds (a garden, a ring and a
    /// random network of 10 crossings, world seed 7), each for
    /// [`STRETCH_S`] from 4 m short of the crossing its start path leads
    /// to: the approach, the report, the turn and the departure.
    #[test]
    fn partial_frames_drive_vision_exactly_as_whole_frames() {
        let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../../worlds");
        let mut worlds: Vec<(String, World)> = std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| p.extension().is_some_and(|x| x == "toml"))
            .map(|p| (p.display().to_string(), World::load(&p).unwrap()))
            .collect();
        assert!(worlds.len() >= 6, "{} shipped worlds", worlds.len());
        use vtm_worldgen::Kind;
        for kind in [Kind::Garden, Kind::Ring, Kind::Random] {
            let g = vtm_worldgen::generate(kind, 10, 7).unwrap();
            worlds.push((format!("{}-10 world seed 7", kind.name()), g.world));
        }
        for (name, mut world) in worlds {
            let s = &mut world.start;
            let len = world.paths[s.path].length_m;
            s.fraction = (1.0 - 4.0 / len).max(0.0);
            let mut cfg = RunConfig::new(StrategyKind::Default, 2);
            cfg.max_sim_s = STRETCH_S;
            let part = run(&world, &CameraModel::default(), &cfg);
            cfg.full_frames = true;
            let full = run(&world, &CameraModel::default(), &cfg);
            assert!(!part.reports.is_empty(), "{name}: no report");
            assert_eq!(part.frames, full.frames, "{name}");
            assert_eq!(part.traversals, full.traversals, "{name}");
            assert_eq!(part.reports.len(), full.reports.len(), "{name}");
            assert_eq!(
                part.vision_digest, full.vision_digest,
                "{name}: vision read a pixel that Genav::pixels_read does not list"
            );
        }
    }

    /// How long each world of the partial-frame check runs, simulated s.
    const STRETCH_S: f64 = 40.0;
}

#[cfg(test)]
mod bend_tests;

#[cfg(test)]
mod intake_tests;
