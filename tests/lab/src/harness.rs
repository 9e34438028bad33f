//! A stepped closed loop of [`Genav`] against a simulated world, for the
//! accuracy figures: the workspace's one robot ([`SimRobot`], acceleration
//! limits, odometry error model, exact by default) at 15 Hz driven by GeNav's
//! steering, frames rendered from the true pose by a [`FrameSource`], compass
//! = true azimuth plus seeded noise ([`CompassErrorModel`]). At each crossing the
//! harness plays the explorer: it picks, in turn, exits not yet taken from that
//! crossing, and compares every report with the world ([`World::exits`]).
//!
//! [`GtRenderer`] is a small ground-truth renderer (flat colours, texture and
//! sensor noise) for tests that must not depend on the real renderer; the
//! `accuracy` example plugs in `vtm_render` as well.

mod check;
mod frames;

pub use check::{visits, HarnessReport, ReportCheck, Visit, VISIT_ENTER_M, VISIT_LEAVE_M};
pub use frames::{FrameSource, GtRenderer, Rendered};

use check::{check_report, first_step_to_untaken};
use nalgebra::Vector2;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::collections::{HashSet, VecDeque};
use vtm_shared::payloads::behaviour;
use vtm_world::geometry::{azimuth_diff_deg, wrap_deg, wrap_pi, Pose2};
use vtm_world::robot::{CompassErrorModel, OdometryErrorModel, RobotLimits, SimRobot};
use vtm_world::{CameraModel, World};

use vtm_vision::{
    CrossingReport, Decision, Genav, InputFault, OdomPose, SteeringCmd, StepInput, VisionConfig,
};

/// Options of a closed-loop run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HarnessOptions {
    /// Simulated time limit, s.
    pub max_time_s: f64,
    /// Stop after this many crossing reports.
    pub max_reports: usize,
    /// The compass's errors (default: 1 degree of noise, no systematic error).
    pub compass: CompassErrorModel,
    pub seed: u64,
    /// Frames between a report and the harness's decision.
    pub decision_delay_frames: u32,
    /// Actuator lag: a steering command takes effect this many frames later.
    pub command_delay_frames: u32,
    /// Sensor latency: GeNav gets the compass and odometry of this many frames ago.
    pub sensor_delay_frames: u32,
    /// The odometry error model of the simulated base (default: exact).
    pub odometry: OdometryErrorModel,
    /// Acceleration limits of the simulated base, m/s^2 and rad/s^2.
    pub accel_mps2: f64,
    pub rot_accel_radps2: f64,
    /// The robot starts turned by this much from the world's start pose
    /// (counter-clockwise, degrees) and shifted this much to its left (m).
    pub start_yaw_offset_deg: f64,
    pub start_left_offset_m: f64,
    /// Restart GeNav (its [`vtm_vision::GenavState`] through JSON into a new
    /// `Genav`) every this many frames; 0: never.
    pub restart_every_frames: u64,
    /// Restart GeNav this many frames into every episode of these modes
    /// (`behaviour` constants): `(mode, frames)`.
    pub restart_in_modes: &'static [(u32, u32)],
    /// Frames without GeNav at a restart: the robot brakes to a stop meanwhile.
    pub restart_gap_frames: u32,
    /// The odometry restarts at zero every this many frames; 0: never.
    pub odom_reset_every_frames: u64,
    /// With `odom_reset_every_frames`: a new session each time (else the same).
    pub odom_reset_new_session: bool,
    /// Record the robot's true track in [`HarnessReport::track`].
    pub record_track: bool,
    /// At the first report, take the reported exit nearest this azimuth
    /// (degrees) instead of the first not taken.
    pub first_exit_deg: Option<f64>,
}

impl Default for HarnessOptions {
    fn default() -> Self {
        HarnessOptions {
            max_time_s: 3600.0,
            max_reports: 200,
            compass: CompassErrorModel::noise(1.0),
            seed: 1,
            decision_delay_frames: 3,
            command_delay_frames: 0,
            sensor_delay_frames: 0,
            odometry: OdometryErrorModel::exact(),
            accel_mps2: 0.6,
            rot_accel_radps2: 2.0,
            start_yaw_offset_deg: 0.0,
            start_left_offset_m: 0.0,
            restart_every_frames: 0,
            restart_in_modes: &[],
            restart_gap_frames: 5,
            odom_reset_every_frames: 0,
            odom_reset_new_session: true,
            record_track: false,
            first_exit_deg: None,
        }
    }
}

/// The harness's side of a decision: the crossing's report answered after
/// [`HarnessOptions::decision_delay_frames`] frames.
type Pending = Option<(u32, Decision)>;

/// Ground-truth bookkeeping of a run: where the robot is in the world and
/// which (crossing, path) departures it has taken.
struct Truth {
    taken: HashSet<(usize, usize)>,
    /// The crossing being approached or passed: (index, reached within 1 m, reported).
    visit: Option<(usize, bool, bool)>,
    last_reached: Option<usize>,
    current_path: usize,
    /// Stall watch: where the robot was a while ago (position, yaw, time).
    anchor: (Vector2<f64>, f64, f64),
    start_pos: Vector2<f64>,
}

/// Watches GeNav's turns at crossings: reversals of the commanded direction
/// and the heading error when the turn ends.
#[derive(Default)]
struct TurnWatch {
    chosen_az: Option<f64>,
    last_mode: u32,
    reversals: u32,
    last_sign: f64,
}

/// One closed-loop run in progress.
struct Loop<'a> {
    world: &'a World,
    camera: &'a CameraModel,
    cfg: &'a VisionConfig,
    opts: &'a HarnessOptions,
    genav: Genav,
    robot: SimRobot,
    compass: CompassErrorModel,
    rng: ChaCha8Rng,
    /// Actuator lag and sensor latency queues.
    commands: VecDeque<(f64, f64)>,
    sensors: VecDeque<(f64, OdomPose)>,
    odom_session: u32,
    mode_frames: u32,
    t: f64,
    seq: u64,
    pending: Pending,
    turns: TurnWatch,
    truth: Truth,
    rep: HarnessReport,
}

/// The frame period of the closed loop, s (15 Hz).
/// The harness's frame period, s.
pub const DT: f64 = 1.0 / 15.0;

/// Runs GeNav in closed loop on `world` until every exit of every crossing
/// has been taken, the time limit, the report limit, or the robot is lost.
pub fn run(
    world: &World,
    camera: &CameraModel,
    cfg: &VisionConfig,
    source: &mut dyn FrameSource,
    opts: &HarnessOptions,
) -> HarnessReport {
    let mut l = Loop::new(world, camera, cfg, opts);
    let mut frame = vec![0u8; camera.width_px() as usize * camera.height_px() as usize * 3];
    while l.t < opts.max_time_s && l.rep.checks.len() < opts.max_reports {
        if !l.frame(source, &mut frame) {
            break;
        }
    }
    l.finish()
}

impl<'a> Loop<'a> {
    fn new(
        world: &'a World,
        camera: &'a CameraModel,
        cfg: &'a VisionConfig,
        opts: &'a HarnessOptions,
    ) -> Self {
        let mut pose = world.start_pose();
        pose.yaw_rad = wrap_pi(pose.yaw_rad + opts.start_yaw_offset_deg.to_radians());
        pose.east_m -= opts.start_left_offset_m * pose.yaw_rad.sin();
        pose.north_m += opts.start_left_offset_m * pose.yaw_rad.cos();
        let limits = RobotLimits {
            accel_mps2: opts.accel_mps2,
            decel_mps2: opts.accel_mps2,
            rot_accel_rad_s2: opts.rot_accel_radps2,
            rot_decel_rad_s2: opts.rot_accel_radps2,
            ..RobotLimits::default()
        };
        let mut robot = SimRobot::new(pose, limits, opts.odometry, opts.seed ^ 0x0D0_0E7E5);
        robot.set_max_vel(limits.max_vel_mps);
        robot.set_max_rot_vel(limits.max_rot_vel_rad_s);
        robot.enable_motors(true);
        Loop {
            world,
            camera,
            cfg,
            opts,
            genav: Genav::new(cfg.clone(), *camera),
            robot,
            compass: opts.compass,
            rng: ChaCha8Rng::seed_from_u64(opts.seed),
            commands: VecDeque::new(),
            sensors: VecDeque::new(),
            odom_session: 1,
            mode_frames: 0,
            t: 0.0,
            seq: 0,
            pending: None,
            turns: TurnWatch::default(),
            truth: Truth {
                taken: HashSet::new(),
                visit: None,
                last_reached: None,
                current_path: world.start.path,
                anchor: (pose.position(), pose.yaw_rad, 0.0),
                start_pos: pose.position(),
            },
            rep: HarnessReport {
                world: world.name.clone(),
                exits_total: (0..world.crossings.len()).map(|c| world.degree(c)).sum(),
                ..Default::default()
            },
        }
    }

    /// One frame: restarts, sensing, GeNav, the harness's decision, motion
    /// and the ground-truth checks. `false` ends the run.
    fn frame(&mut self, source: &mut dyn FrameSource, frame: &mut [u8]) -> bool {
        self.seq += 1;
        self.maybe_restart();
        let opts = self.opts;
        if opts.odom_reset_every_frames > 0 && self.seq.is_multiple_of(opts.odom_reset_every_frames)
        {
            self.robot.reset_odometry();
            self.odom_session += opts.odom_reset_new_session as u32;
            self.rep.odom_resets += 1;
        }
        let pose = self.robot.true_pose();
        source.render(&pose, self.seq, frame);
        let inp = self.sense();
        let before = self.genav.mode();
        let out = self.genav.step(frame, &inp);
        self.rep
            .quality
            .push(self.genav.segmentation_quality() as f32);
        if out.steering.mode == behaviour::WAIT_SEE {
            self.rep.wait_see_frames += 1;
            let turn = out.steering.turn_rate_radps.abs();
            self.rep.wait_see_max_turn_radps = self.rep.wait_see_max_turn_radps.max(turn);
        }
        self.mode_frames = if self.genav.mode() == before {
            self.mode_frames + 1
        } else {
            0
        };
        self.watch_turn(&out.steering, &pose);
        if let Some(r) = &out.crossing {
            self.rep.uncertain_reports += usize::from(r.uncertain);
            self.on_report(r, &pose);
        }
        if !self.deliver_decision() {
            return false;
        }
        if self.seq.is_multiple_of(5) {
            tracing::debug!(
                t = self.t,
                e = pose.east_m,
                n = pose.north_m,
                az = pose.azimuth_deg(),
                mode = out.steering.mode,
                v = out.steering.forward_mps,
                w = out.steering.turn_rate_radps,
                fault = ?out.fault,
                "harness"
            );
        }
        self.drive(out.steering.forward_mps, out.steering.turn_rate_radps);
        self.rep.frames += 1;
        if self.opts.record_track {
            let p = self.robot.true_pose();
            self.rep.track.push((self.t, [p.east_m, p.north_m]));
        }
        self.track_truth() && self.watch_stall(out.steering.mode, &out.fault)
    }

    /// GeNav restarted from its saved state (through JSON into a new
    /// `Genav`) when the options ask for it; the robot brakes meanwhile.
    fn maybe_restart(&mut self) {
        let opts = self.opts;
        let restart = (opts.restart_every_frames > 0
            && self.seq.is_multiple_of(opts.restart_every_frames))
            || opts
                .restart_in_modes
                .iter()
                .any(|&(m, k)| self.genav.mode() == m && self.mode_frames == k);
        if !restart {
            return;
        }
        let json = serde_json::to_string(&self.genav.snapshot()).expect("GenavState serialises");
        let mut fresh = Genav::new(self.cfg.clone(), *self.camera);
        fresh.restore(serde_json::from_str(&json).expect("GenavState deserialises"));
        self.genav = fresh;
        self.rep.restarts += 1;
        // The process is gone for a while: no commands, the base brakes.
        self.robot.stop();
        for _ in 0..opts.restart_gap_frames {
            self.robot.step(DT);
            self.t += DT;
        }
        self.commands.clear();
    }

    /// The compass and odometry GeNav gets this frame (after the sensor latency).
    fn sense(&mut self) -> StepInput {
        let pose = self.robot.true_pose();
        let compass = self.compass.read_deg(pose.azimuth_deg(), &mut self.rng);
        let odo = self.robot.odometry_pose();
        self.sensors.push_back((
            compass,
            OdomPose {
                x_m: odo.east_m,
                y_m: odo.north_m,
                heading_rad: odo.yaw_rad,
                session: self.odom_session,
            },
        ));
        while self.sensors.len() > self.opts.sensor_delay_frames as usize + 1 {
            self.sensors.pop_front();
        }
        let (compass, odom) = self.sensors[0];
        StepInput {
            now_ns: (self.t * 1e9) as u64,
            compass_deg: Some(compass),
            odom: Some(odom),
        }
    }

    fn watch_turn(&mut self, steering: &SteeringCmd, pose: &Pose2) {
        let w = &mut self.turns;
        let mode = steering.mode;
        if mode == behaviour::TURN && !self.genav.searching() {
            let sign = steering.turn_rate_radps.signum();
            if steering.turn_rate_radps != 0.0 {
                if w.last_sign != 0.0 && sign != w.last_sign {
                    w.reversals += 1;
                    self.rep.max_turn_reversals = self.rep.max_turn_reversals.max(w.reversals);
                }
                w.last_sign = sign;
            }
        } else if mode != behaviour::FAULT {
            w.reversals = 0;
            w.last_sign = 0.0;
        }
        if w.last_mode == behaviour::TURN && mode == behaviour::DEPART {
            if let Some(az) = w.chosen_az {
                self.rep
                    .turn_errors_deg
                    .push(azimuth_diff_deg(pose.azimuth_deg(), az).abs());
            }
        }
        w.last_mode = mode;
    }

    /// A report: checked against the world, answered (after the delay) like
    /// the explorer would, by an exit not yet taken.
    fn on_report(&mut self, r: &CrossingReport, pose: &Pose2) {
        let world = self.world;
        let mut check = check_report(world, pose, self.truth.current_path, r, self.t);
        check.dr_error_m = check.crossing.map_or(f64::NAN, |k| {
            (world.crossings[k].at - self.truth.start_pos - Vector2::new(r.dr_east_m, r.dr_north_m))
                .norm()
        });
        if let Some(m) = self.genav.last_measurement() {
            check.frames = m.frames;
            check.centre_frames = m.centre_frames;
        }
        let d = if let Some(k) = check.crossing {
            if let Some((c, _, seen)) = self.truth.visit.as_mut() {
                if *c == k {
                    *seen = true;
                }
            }
            match self.choose_exit(k, r) {
                Some(az) => Decision::Exit {
                    seq: r.seq,
                    azimuth_deg: az,
                },
                None => Decision::Complete { seq: r.seq },
            }
        } else {
            self.rep.false_reports += 1;
            // A false crossing: send the robot on straight ahead, or, when
            // vision answered that it found no path that way, by the
            // reported way nearest it (before: straight ahead again, for
            // ever; a generated tree's run counted 199 false crossings).
            Decision::Exit {
                seq: r.seq,
                azimuth_deg: on_from_false(r, pose.azimuth_deg()),
            }
        };
        self.pending = Some((self.opts.decision_delay_frames, d));
        self.rep.checks.push(check);
    }

    /// An exit not taken yet from crossing `k`; else the first step toward
    /// the nearest crossing that still has one (breadth-first on the world);
    /// else the next in turn.
    fn choose_exit(&self, k: usize, r: &CrossingReport) -> Option<f64> {
        let mut options: Vec<f64> = r.exits_azimuth_deg.clone();
        options.extend(r.entry_azimuth_deg);
        let exits = self.world.exits(k);
        let path_of = |az: f64| {
            exits
                .iter()
                .min_by(|a, b| {
                    azimuth_diff_deg(a.azimuth_deg, az)
                        .abs()
                        .total_cmp(&azimuth_diff_deg(b.azimuth_deg, az).abs())
                })
                .map(|x| x.path)
        };
        let usable: Vec<f64> = options
            .into_iter()
            .filter(|a| {
                r.unavailable_azimuth_deg
                    .is_none_or(|u| azimuth_diff_deg(*a, u).abs() > 20.0)
            })
            .collect();
        let nearest = |want: f64| {
            usable.iter().copied().min_by(|a, b| {
                azimuth_diff_deg(*a, want)
                    .abs()
                    .total_cmp(&azimuth_diff_deg(*b, want).abs())
            })
        };
        if let Some(want) = self
            .opts
            .first_exit_deg
            .filter(|_| self.rep.checks.is_empty())
        {
            return nearest(want);
        }
        let taken = &self.truth.taken;
        usable
            .iter()
            .copied()
            .find(|a| path_of(*a).is_some_and(|p| !taken.contains(&(k, p))))
            .or_else(|| {
                let step = first_step_to_untaken(self.world, k, taken)?;
                usable.iter().copied().find(|a| path_of(*a) == Some(step))
            })
            .or_else(|| {
                let n = usable.len().max(1);
                usable.get((self.rep.checks.len() * 7 + 3) % n).copied()
            })
    }

    /// Hands a due decision to GeNav; `false` after `Complete`.
    fn deliver_decision(&mut self) -> bool {
        match self.pending {
            Some((0, d)) => {
                self.genav.on_decision(&d);
                if let Decision::Exit { azimuth_deg, .. } = d {
                    self.turns.chosen_az = Some(azimuth_deg);
                }
                self.pending = None;
                !matches!(d, Decision::Complete { .. })
            }
            Some((n, d)) => {
                self.pending = Some((n - 1, d));
                true
            }
            None => true,
        }
    }

    /// The steering command, after the actuator lag, drives the robot one frame.
    fn drive(&mut self, v_mps: f64, w_radps: f64) {
        self.commands.push_back((v_mps, w_radps));
        while self.commands.len() > self.opts.command_delay_frames as usize + 1 {
            self.commands.pop_front();
        }
        let (v, w) = self.commands[0];
        self.robot.set_vel(v);
        self.robot.set_rot_vel(w);
        self.robot.step(DT);
        self.t += DT;
    }

    /// Crossing visits, departures taken, and whether the robot left the
    /// paths; `false` ends the run (lost, or every exit taken).
    fn track_truth(&mut self) -> bool {
        let world = self.world;
        let pose = self.robot.true_pose();
        let p = pose.position();
        let tr = &mut self.truth;
        let (path, dist, _) = world.nearest_path(p);
        let near = world
            .crossings
            .iter()
            .enumerate()
            .map(|(i, c)| (i, (c.at - p).norm()))
            .min_by(|a, b| a.1.total_cmp(&b.1));
        if let Some((ci, d)) = near {
            match tr.visit.as_mut() {
                None if d < VISIT_ENTER_M => tr.visit = Some((ci, d < 1.0, false)),
                Some(v) if v.0 == ci && d < 1.0 => v.1 = true,
                _ => {}
            }
            if let Some((k, reached, reported)) = tr.visit {
                if (world.crossings[k].at - p).norm() > VISIT_LEAVE_M {
                    if reached {
                        self.rep.visits += 1;
                        self.rep.recognised += reported as usize;
                        self.rep.arrivals.push((k, reported));
                        tr.last_reached = Some(k);
                    }
                    tr.visit = None;
                }
            }
            if d > 3.0 {
                if let Some(from) = tr.last_reached.take() {
                    tr.taken.insert((from, path));
                }
                tr.current_path = path;
            }
        }
        if dist > 0.5 * world.paths[path].width_m + 0.6
            && near.is_none_or(|n| n.1 > world.crossing_radius_m(n.0) + 0.6)
        {
            self.rep.lost = Some(format!(
                "left the path at t={:.1}s at ({:.1}, {:.1}), {dist:.2} m from path {path}",
                self.t, pose.east_m, pose.north_m
            ));
            return false;
        }
        self.rep.exits_taken = tr.taken.len();
        tr.taken.len() < self.rep.exits_total
    }

    /// `false` (lost) when the robot has not moved for 60 s with no decision pending.
    fn watch_stall(&mut self, mode: u32, fault: &Option<InputFault>) -> bool {
        let pose = self.robot.true_pose();
        let a = &mut self.truth.anchor;
        if (pose.position() - a.0).norm() > 0.5
            || (pose.yaw_rad - a.1).abs() > 0.5
            || self.pending.is_some()
        {
            *a = (pose.position(), pose.yaw_rad, self.t);
            true
        } else if self.t - a.2 > 60.0 {
            self.rep.lost = Some(format!(
                "stuck for 60 s at t={:.1}s at ({:.1}, {:.1}), mode {mode}, fault {fault:?}",
                self.t, pose.east_m, pose.north_m
            ));
            false
        } else {
            true
        }
    }

    fn finish(mut self) -> HarnessReport {
        if let Some((k, true, reported)) = self.truth.visit {
            self.rep.visits += 1;
            self.rep.recognised += reported as usize;
            self.rep.arrivals.push((k, reported));
        }
        self.rep.sim_time_s = self.t;
        self.rep.exits_taken = self.truth.taken.len();
        self.rep.searches = self.genav.searches();
        self.rep.low_quality_stops = self.genav.low_quality_stops();
        self.rep
    }
}

/// Where to send the robot on from a false crossing reported as `r` when
/// it heads `heading_deg`: straight ahead, unless `r` says vision found no
/// path that way; then the reported way (an exit or the way in) nearest
/// straight ahead of those more than 20 degrees from the one it did not
/// find.
fn on_from_false(r: &CrossingReport, heading_deg: f64) -> f64 {
    let Some(u) = r.unavailable_azimuth_deg else {
        return heading_deg;
    };
    let off = |a: f64| azimuth_diff_deg(a, heading_deg).abs();
    (r.exits_azimuth_deg
        .iter()
        .copied()
        .chain(r.entry_azimuth_deg))
    .filter(|&a| azimuth_diff_deg(a, u).abs() > 20.0)
    .min_by(|&a, &b| off(a).total_cmp(&off(b)))
    .unwrap_or(wrap_deg(u + 180.0))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A false crossing vision answered "no path that way" for: the robot
    /// goes on by the reported way nearest straight ahead, not straight
    /// ahead again (which looped for ever).
    #[test]
    fn a_false_crossing_with_no_path_ahead_goes_on_by_another_way() {
        let mut r = CrossingReport {
            exits_azimuth_deg: vec![0.0, 90.0],
            entry_azimuth_deg: Some(183.0),
            ..CrossingReport::default()
        };
        assert_eq!(on_from_false(&r, 183.0), 183.0);
        r.unavailable_azimuth_deg = Some(183.2);
        assert_eq!(on_from_false(&r, 183.0), 90.0);
        r.exits_azimuth_deg.clear();
        r.entry_azimuth_deg = None;
        assert!((on_from_false(&r, 183.0) - 3.2).abs() < 1e-9);
    }
}
