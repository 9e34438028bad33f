//! The stepped pipeline between frames: its parts wired as the processes
//! wire them, and what the run has recorded; [`super::run`] steps it.

use std::time::Instant;

use vtm_explorer::service::ServiceState;
use vtm_explorer::Explorer;
use vtm_render::{AutoExposure, PixelRuns, Renderer};
use vtm_shared::payloads::behaviour;
use vtm_vision::genav::phase::Wait;
use vtm_vision::genav::Phase;
use vtm_vision::intake::{Answers, Intake};
use vtm_vision::{CrossingReport, Decision, Genav, OdomPose, SteeringCmd, StepInput, StepOutput};
use vtm_world::robot::{RobotLimits, SimRobot};
use vtm_world::score::score;
use vtm_world::{CameraModel, World};

use super::{check_report, exchange, Digest, ExplorerInput, ReportCheck, RunConfig, RunOutcome};
use crate::inject::{Injector, Made, Route};
use crate::sensors::{Sensed, Sensors};

/// `vtm-vision`'s default `--frame-timeout-ms`, ns: frames come at every
/// step here, so they never go stale, but the policy is the process's.
const FRAME_TIMEOUT_NS: u64 = 500_000_000;

/// A stepped run between frames: the renderer, the robot and its sensors,
/// vision, the injector and the explorer, and what the run has recorded.
pub(super) struct Pipeline {
    renderer: Renderer,
    /// The pixels vision reads, all that is rendered without `full_frames`.
    runs: PixelRuns,
    frame: Vec<u8>,
    /// The camera's auto-exposure, as `vtm-camera` runs it.
    exposure: AutoExposure,
    robot: SimRobot,
    sensors: Sensors,
    genav: Genav,
    /// Vision's input and output policy, as `vtm-vision` runs it.
    intake: Intake,
    inject: Injector,
    explorer: Explorer,
    shell: ServiceState,
    digest: Digest,
    frames: u64,
    reports: Vec<ReportCheck>,
    inputs: Vec<ExplorerInput>,
    /// The explorer has said the exploration is complete.
    pub(super) complete: bool,
    render_s: f64,
    vision_s: f64,
}

impl Pipeline {
    /// The pipeline at the start of `world`, seeded with the run's seed.
    pub(super) fn new(world: &World, camera: &CameraModel, cfg: &RunConfig) -> Self {
        let renderer = Renderer::new(world, camera, cfg.seed);
        let mut robot = SimRobot::new(
            world.start_pose(),
            RobotLimits::default(),
            cfg.odometry,
            cfg.seed,
        );
        robot.enable_motors(true);
        let genav = Genav::new(cfg.vision.clone(), *camera);
        let explorer = Explorer::new(cfg.explorer, cfg.seed);
        let shell = ServiceState::new("stepped", &explorer).expect("a fresh explorer state");
        let mut intake = Intake::new(&cfg.vision, FRAME_TIMEOUT_NS);
        let mut sensors = Sensors::new(cfg.sensors);
        sensors.sample(0, &robot, |m| take(&mut intake, m));
        let inject = Injector::new(cfg.errors, cfg.seed);
        let frame = vec![0u8; camera.width_px() as usize * camera.height_px() as usize * 3];
        let runs = renderer.pixel_runs(&genav.pixels_read());
        Pipeline {
            renderer,
            runs,
            frame,
            exposure: AutoExposure::new(),
            robot,
            sensors,
            genav,
            intake,
            inject,
            explorer,
            shell,
            digest: Digest::default(),
            frames: 0,
            reports: Vec::new(),
            inputs: Vec::new(),
            complete: false,
            render_s: 0.0,
            vision_s: 0.0,
        }
    }

    /// One frame at simulated time `t_s`: rendered, seen by vision with
    /// the input [`Intake`] gives it, its report (or, without one, the
    /// injector's) handed on, and the robot driven as the steering message
    /// says for the frame's time.
    pub(super) fn step(&mut self, world: &World, cfg: &RunConfig, t_s: f64) {
        let now_ns = (t_s * 1e9) as u64;
        self.render(cfg.full_frames, now_ns);
        self.intake.frame_arrived(now_ns);
        let input = self.intake.step_input(now_ns);
        let out = self.see(&input);
        self.digest.step(&out);
        if let Some(rep) = out.crossing {
            // Waiting for this crossing's decision: none carried out.
            self.intake.reported();
            self.report(world, rep, t_s, now_ns);
        } else if let (Some(compass), Some(odom)) = (input.compass_deg, input.odom) {
            self.poll(compass, odom, now_ns);
        }
        let answers = Answers {
            frame_seq: self.frames,
            capture_ns: now_ns,
            received_ns: now_ns,
        };
        let mut steering = self
            .intake
            .steering(&out.steering, now_ns, Some(answers), now_ns);
        if self.intake.frames_stale(now_ns) {
            let stop = SteeringCmd::stop(behaviour::STOP);
            steering = self.intake.steering(&stop, now_ns, None, now_ns);
        }
        self.drive(cfg, steering.forward_mps, steering.turn_rate_radps, now_ns);
    }

    /// Renders the next frame, captured at `now_ns`, at the robot's true pose.
    fn render(&mut self, full_frames: bool, now_ns: u64) {
        let truth = self.robot.true_pose();
        let t0 = Instant::now();
        let e = self.exposure.at(&self.renderer, &truth, now_ns);
        let (r, seq) = (&self.renderer, self.frames);
        if full_frames {
            r.render_exposed_into(&truth, seq, e, &mut self.frame);
        } else {
            r.render_pixels_exposed_into(&truth, seq, e, &self.runs, &mut self.frame)
                .expect("the renderer and vision share the camera");
        }
        self.render_s += t0.elapsed().as_secs_f64();
        self.frames += 1;
    }

    /// Vision's step on the frame.
    fn see(&mut self, input: &StepInput) -> StepOutput {
        let t0 = Instant::now();
        let out = self.genav.step(&self.frame, input);
        self.vision_s += t0.elapsed().as_secs_f64();
        out
    }

    /// A report vision made: checked against the world (unless it says an
    /// exit is unavailable), then routed by the injector to the explorer,
    /// whose decision goes back to vision, or straight back to vision.
    fn report(&mut self, world: &World, rep: CrossingReport, t_s: f64, now_ns: u64) {
        let checked = rep.unavailable_azimuth_deg.is_none();
        if checked {
            let mut c = check_report(
                world,
                &self.robot,
                &rep.exits_azimuth_deg,
                rep.entry_azimuth_deg,
                rep.base_seen,
            );
            c.time_s = t_s;
            c.odom_m = [rep.dr_east_m, rep.dr_north_m];
            self.reports.push(c);
        }
        match self.inject.on_report(&rep) {
            Route::Vision(d) => self.decide(&d),
            Route::Explorer(rep) => {
                let (d, done) = self.give(rep, now_ns);
                self.complete |= done;
                if let Some(d) = d.and_then(|d| self.inject.to_vision(d)) {
                    self.decide(&d);
                }
                if let (true, Some(c)) = (checked, self.reports.last_mut()) {
                    c.vertex = self.explorer.at_vertex();
                }
            }
        }
    }

    /// A frame without a report: a false one the injector makes, if due.
    fn poll(&mut self, compass: f64, odom: OdomPose, now_ns: u64) {
        let dr = self.genav.dead_reckoning_m();
        if let Some(made) = self
            .inject
            .poll(self.genav.phase(), dr, odom, compass, now_ns)
        {
            self.complete |= self.made(made, now_ns);
        }
    }

    /// Hands a report the injector made to the explorer; for one vision
    /// stops for, vision waits on it and gets the explorer's decision (and
    /// carries on in its phase should none come). Whether the explorer
    /// says the exploration is complete.
    fn made(&mut self, made: Made, now_ns: u64) -> bool {
        let (vision, rep) = match made {
            Made::DriveOn(rep) => (None, rep),
            Made::Stop { vision, explorer } => (Some(vision), explorer),
        };
        let before = vision.map(|report| {
            let before = self.genav.phase().clone();
            self.genav.set_phase(Phase::Wait(Wait { report }));
            before
        });
        let (d, done) = self.give(rep, now_ns);
        let Some(before) = before else {
            return done;
        };
        match d.and_then(|d| self.inject.to_vision(d)) {
            Some(d) => self.decide(&d),
            None => self.genav.set_phase(before),
        }
        done
    }

    /// A decision for vision, taken as `vtm-vision` takes one.
    fn decide(&mut self, d: &Decision) {
        self.intake.take_decision(&mut self.genav, d);
    }

    /// [`exchange`], recording the report in the run's inputs (every report
    /// the explorer gets goes through here, so the inputs are complete).
    fn give(&mut self, report: CrossingReport, now_ns: u64) -> (Option<Decision>, bool) {
        let out = exchange(&mut self.explorer, &mut self.shell, &report, now_ns);
        self.inputs.push(ExplorerInput {
            now_ns,
            report,
            vertex: self.explorer.at_vertex(),
        });
        out
    }

    /// Drives the robot at `forward_mps` and `turn_rate_radps` for one
    /// frame's time, the sensors sampled after each kinematics sub-step
    /// and their messages given to vision's intake.
    fn drive(&mut self, cfg: &RunConfig, forward_mps: f64, turn_rate_radps: f64, now_ns: u64) {
        let sub_dt = 1.0 / cfg.fps / cfg.substeps.max(1) as f64;
        self.robot.set_vel(forward_mps);
        self.robot.set_rot_vel(turn_rate_radps);
        for k in 1..=cfg.substeps.max(1) {
            self.robot.step(sub_dt);
            let t = now_ns + (k as f64 * sub_dt * 1e9) as u64;
            let intake = &mut self.intake;
            self.sensors.sample(t, &self.robot, |m| take(intake, m));
        }
    }

    /// What the run came to after `sim_s` simulated seconds.
    pub(super) fn outcome(self, world: &World, sim_s: f64, wall: Instant) -> RunOutcome {
        let map = self.explorer.map();
        let score = score(&map, world);
        let given_up = self.explorer.failure().map(str::to_string);
        RunOutcome {
            // A given-up exploration's map is not complete.
            complete: self.complete && map.complete,
            given_up,
            traversals: self.explorer.progress().traversals,
            map,
            score,
            sim_s,
            wall_s: wall.elapsed().as_secs_f64(),
            frames: self.frames,
            vision_digest: self.digest.0,
            render_s: self.render_s,
            vision_s: self.vision_s,
            reports: self.reports,
            inputs: self.inputs,
            injected: self.inject.counts,
        }
    }
}

/// A message of the base, given to vision's intake as `vtm-vision` drains
/// `base/compass` and `base/odometry`.
fn take(intake: &mut Intake, m: Sensed) {
    match m {
        Sensed::Compass(c) => intake.compass(&c),
        Sensed::Odometry(o) => intake.odometry(&o),
    }
}
