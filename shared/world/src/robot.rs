//! The one simulated robot, a Pioneer 3-AT: skid-steer kinematics with acceleration limits and
//! its onboard motion controller (velocity, MOVE, HEAD), the true pose, wheel odometry with a
//! configurable, seeded error model ([`OdometryErrorModel`]), and the compass error model
//! ([`CompassErrorModel`]). The ARCOS simulator (`vtm-sim`), the vision closed loop and the
//! stepped pipeline (`vtm-lab`) all drive this one type; every noise is drawn by [`gaussian`]
//! from `rand_distr` out of an injected, seeded generator.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use std::f64::consts::PI;

use crate::geometry::{wrap_deg, wrap_pi};
use crate::Pose2;

/// Hardware limits and defaults of the platform (P3AT parameter file values).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RobotLimits {
    /// Hardware cap on translational speed, m/s (MaxVelocity 1200 mm/s).
    pub max_vel_mps: f64,
    /// Hardware cap on rotational speed, rad/s (MaxRVelocity 300 deg/s).
    pub max_rot_vel_rad_s: f64,
    /// Default translational acceleration and deceleration, m/s².
    pub accel_mps2: f64,
    pub decel_mps2: f64,
    /// Default rotational acceleration and deceleration, rad/s².
    pub rot_accel_rad_s2: f64,
    pub rot_decel_rad_s2: f64,
    /// Deceleration used by E-STOP, m/s² and rad/s².
    pub estop_decel_mps2: f64,
    pub estop_rot_decel_rad_s2: f64,
    /// Effective track width of the skid-steer base (2 / DiffConvFactor 0.0034 per mm), m.
    pub track_m: f64,
}

impl Default for RobotLimits {
    fn default() -> Self {
        RobotLimits {
            max_vel_mps: 1.2,
            max_rot_vel_rad_s: 300f64.to_radians(),
            accel_mps2: 0.3,
            decel_mps2: 0.3,
            rot_accel_rad_s2: 100f64.to_radians(),
            rot_decel_rad_s2: 100f64.to_radians(),
            estop_decel_mps2: 2.0,
            estop_rot_decel_rad_s2: 600f64.to_radians(),
            track_m: 2.0 / 0.0034 / 1000.0,
        }
    }
}

/// How the wheel odometry departs from the true motion.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OdometryErrorModel {
    /// Relative error of travelled distance (0.01 = odometry reports 1 % more).
    pub scale_error: f64,
    /// Relative error of turned angle.
    pub rot_scale_error: f64,
    /// Systematic heading drift per metre travelled, rad/m (positive = CCW).
    pub heading_drift_rad_per_m: f64,
    /// Standard deviation of distance noise, m per sqrt(m) travelled.
    pub dist_noise_m_per_sqrt_m: f64,
    /// Standard deviation of heading noise, rad per sqrt(m + rad) of motion.
    pub heading_noise_rad_per_sqrt_m: f64,
}

impl Default for OdometryErrorModel {
    fn default() -> Self {
        OdometryErrorModel {
            scale_error: 0.01,
            rot_scale_error: 0.01,
            heading_drift_rad_per_m: 0.2f64.to_radians(),
            dist_noise_m_per_sqrt_m: 0.002,
            heading_noise_rad_per_sqrt_m: 0.1f64.to_radians(),
        }
    }
}

impl OdometryErrorModel {
    /// No error at all.
    pub fn exact() -> Self {
        OdometryErrorModel {
            scale_error: 0.0,
            rot_scale_error: 0.0,
            heading_drift_rad_per_m: 0.0,
            dist_noise_m_per_sqrt_m: 0.0,
            heading_noise_rad_per_sqrt_m: 0.0,
        }
    }

    /// A conservative bound on the odometry heading error after travelling `dist_m` and turning
    /// `turned_rad` in total: systematic part plus 4 sigma of the noise.
    pub fn heading_error_bound_rad(&self, dist_m: f64, turned_rad: f64) -> f64 {
        self.rot_scale_error.abs() * turned_rad
            + self.heading_drift_rad_per_m.abs() * dist_m
            + 4.0 * self.heading_noise_rad_per_sqrt_m * (dist_m + turned_rad).sqrt()
    }

    /// A conservative bound on the odometry position error after `dist_m` travelled with total
    /// turning `turned_rad`: the distance error plus the lever arm of the heading error.
    pub fn position_error_bound_m(&self, dist_m: f64, turned_rad: f64) -> f64 {
        self.scale_error.abs() * dist_m
            + 4.0 * self.dist_noise_m_per_sqrt_m * dist_m.sqrt()
            + self.heading_error_bound_rad(dist_m, turned_rad) * dist_m
    }
}

/// A sample of the normal distribution N(0, `sigma`²) (`rand_distr`); `sigma == 0` draws nothing.
pub fn gaussian<R: Rng + ?Sized>(rng: &mut R, sigma: f64) -> f64 {
    if sigma == 0.0 {
        return 0.0;
    }
    sigma * rng.sample::<f64, _>(StandardNormal)
}

/// How a compass reading departs from the true azimuth: a constant bias (an
/// uncorrected magnetic declination), a local magnetic distortion that
/// varies with the heading (one cycle per turn, as a hard iron gives) and
/// white Gaussian noise. The one compass model: the TCM2 emulator
/// (`vtm_sim::Tcm2Config`) builds its readings from it, and so do the vision
/// harness and the stepped pipeline.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CompassErrorModel {
    /// Standard deviation of the heading noise, degrees.
    pub noise_deg: f64,
    /// Added to the true azimuth before the distortion, degrees.
    pub bias_deg: f64,
    /// The reading is off by `amplitude * sin(h + phase)`, `h` the biased
    /// heading, degrees.
    pub distortion_amplitude_deg: f64,
    pub distortion_phase_deg: f64,
}

impl CompassErrorModel {
    /// White noise alone, no systematic error.
    pub const fn noise(noise_deg: f64) -> CompassErrorModel {
        CompassErrorModel {
            noise_deg,
            bias_deg: 0.0,
            distortion_amplitude_deg: 0.0,
            distortion_phase_deg: 0.0,
        }
    }

    /// The distortion at biased heading `h`, degrees.
    pub fn distortion_deg(&self, h_deg: f64) -> f64 {
        self.distortion_amplitude_deg * (h_deg + self.distortion_phase_deg).to_radians().sin()
    }

    /// The noiseless reading for a true azimuth, degrees in `[0, 360)`.
    pub fn expected_deg(&self, true_azimuth_deg: f64) -> f64 {
        let h = wrap_deg(true_azimuth_deg + self.bias_deg);
        wrap_deg(h + self.distortion_deg(h))
    }

    /// The compass azimuth read for a true azimuth, degrees in `[0, 360)`.
    pub fn read_deg<R: Rng + ?Sized>(&self, true_azimuth_deg: f64, rng: &mut R) -> f64 {
        wrap_deg(self.expected_deg(true_azimuth_deg) + gaussian(rng, self.noise_deg))
    }
}

/// What the velocity controller is tracking.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Target {
    /// Translational and rotational velocity (VEL / RVEL).
    VelRot { v: f64, w: f64 },
    /// Left and right wheel velocities (VEL2).
    Wheels { left: f64, right: f64 },
}

/// The simulated robot.
#[derive(Debug, Clone)]
pub struct SimRobot {
    limits: RobotLimits,
    err: OdometryErrorModel,
    rng: ChaCha8Rng,
    truth: Pose2,
    /// Odometry pose in the odometry frame (metres, rad), reset by SETO / OPEN.
    odo: Pose2,
    v: f64,
    w: f64,
    target: Target,
    max_v: f64,
    max_w: f64,
    accel: f64,
    decel: f64,
    rot_accel: f64,
    rot_decel: f64,
    estop: bool,
    motors: bool,
    /// MOVE in progress: distance still to go along the heading, m (odometry-measured, as the
    /// firmware counts encoder ticks).
    move_left_m: Option<f64>,
    /// HEAD / DHEAD in progress: the odometry heading to turn to and hold, rad.
    head_target_rad: Option<f64>,
    distance_m: f64,
    turned_rad: f64,
    time_s: f64,
}

impl SimRobot {
    /// A robot at `start` (true pose), motors disabled, odometry at the origin.
    pub fn new(start: Pose2, limits: RobotLimits, err: OdometryErrorModel, seed: u64) -> Self {
        SimRobot {
            limits,
            err,
            rng: ChaCha8Rng::seed_from_u64(seed),
            truth: start,
            odo: Pose2::default(),
            v: 0.0,
            w: 0.0,
            target: Target::VelRot { v: 0.0, w: 0.0 },
            max_v: 0.75f64.min(limits.max_vel_mps),
            max_w: 100f64.to_radians().min(limits.max_rot_vel_rad_s),
            accel: limits.accel_mps2,
            decel: limits.decel_mps2,
            rot_accel: limits.rot_accel_rad_s2,
            rot_decel: limits.rot_decel_rad_s2,
            estop: false,
            motors: false,
            move_left_m: None,
            head_target_rad: None,
            distance_m: 0.0,
            turned_rad: 0.0,
            time_s: 0.0,
        }
    }

    pub fn limits(&self) -> &RobotLimits {
        &self.limits
    }
    pub fn error_model(&self) -> &OdometryErrorModel {
        &self.err
    }
    /// The true pose in the world.
    pub fn true_pose(&self) -> Pose2 {
        self.truth
    }
    /// Moves the robot (teleport), e.g. to a world's start pose.
    pub fn set_true_pose(&mut self, p: Pose2) {
        self.truth = p;
    }
    /// The odometry pose the wheels measure (odometry frame).
    pub fn odometry_pose(&self) -> Pose2 {
        self.odo
    }
    /// Actual translational (m/s) and rotational (rad/s) velocity.
    pub fn velocity(&self) -> (f64, f64) {
        (self.v, self.w)
    }
    /// Left and right wheel speeds as the encoders measure them, m/s.
    pub fn wheel_speeds(&self) -> (f64, f64) {
        let half = self.limits.track_m / 2.0;
        let s = 1.0 + self.err.scale_error;
        ((self.v - self.w * half) * s, (self.v + self.w * half) * s)
    }
    pub fn motors_enabled(&self) -> bool {
        self.motors
    }
    /// Total distance travelled and angle turned (true), for error bounds.
    pub fn travelled(&self) -> (f64, f64) {
        (self.distance_m, self.turned_rad)
    }
    /// Simulated time since creation, s.
    pub fn time_s(&self) -> f64 {
        self.time_s
    }
    /// Current speed caps (SETV / SETRV), m/s and rad/s.
    pub fn speed_caps(&self) -> (f64, f64) {
        (self.max_v, self.max_w)
    }
    pub fn is_moving(&self) -> bool {
        self.v.abs() > 1e-4 || self.w.abs() > 1e-4
    }

    /// Current acceleration and deceleration settings (SETA / SETRA), m/s² and rad/s².
    pub fn ramps(&self) -> (f64, f64, f64, f64) {
        (self.accel, self.decel, self.rot_accel, self.rot_decel)
    }
    /// The heading setpoint of HEAD / DHEAD while one is held (odometry frame, rad).
    pub fn heading_setpoint(&self) -> Option<f64> {
        self.head_target_rad
    }

    /// ENABLE: motors on or off. Off stops the robot at once (it coasts to a halt under
    /// E-STOP deceleration).
    pub fn enable_motors(&mut self, on: bool) {
        self.motors = on;
        if !on {
            self.target = Target::VelRot { v: 0.0, w: 0.0 };
            self.move_left_m = None;
            self.head_target_rad = None;
            self.estop = true;
        }
    }
    /// MOVE: travel `d_m` (signed) along the current heading with the current speed cap and
    /// ramps, then stop. Replaces a VEL in progress.
    pub fn move_by(&mut self, d_m: f64) {
        if !d_m.is_finite() {
            return;
        }
        self.estop = false;
        if let Target::Wheels { .. } = self.target {
            self.target = Target::VelRot { v: 0.0, w: 0.0 };
        }
        self.move_left_m = Some(d_m);
    }
    /// HEAD: turn to the odometry heading `rad` (CCW) and hold it. Replaces an RVEL.
    pub fn head_to(&mut self, rad: f64) {
        if !rad.is_finite() {
            return;
        }
        self.estop = false;
        if let Target::Wheels { .. } = self.target {
            self.target = Target::VelRot { v: 0.0, w: 0.0 };
        }
        self.head_target_rad = Some(wrap_pi(rad));
    }
    /// DHEAD: turn by `rad` from the current heading setpoint (or heading, when none is held).
    pub fn head_by(&mut self, rad: f64) {
        let base = self.head_target_rad.unwrap_or(self.odo.yaw_rad);
        self.head_to(base + rad);
    }
    /// VEL, mm/s.
    pub fn set_vel(&mut self, v_mps: f64) {
        self.estop = false;
        self.move_left_m = None;
        let w = match self.target {
            Target::VelRot { w, .. } => w,
            Target::Wheels { .. } => 0.0,
        };
        self.target = Target::VelRot { v: v_mps, w };
    }
    /// RVEL.
    pub fn set_rot_vel(&mut self, w_rad_s: f64) {
        self.estop = false;
        self.head_target_rad = None;
        let v = match self.target {
            Target::VelRot { v, .. } => v,
            Target::Wheels { .. } => 0.0,
        };
        self.target = Target::VelRot { v, w: w_rad_s };
    }
    /// VEL2, wheel speeds in m/s.
    pub fn set_wheels(&mut self, left_mps: f64, right_mps: f64) {
        self.estop = false;
        self.move_left_m = None;
        self.head_target_rad = None;
        self.target = Target::Wheels {
            left: left_mps,
            right: right_mps,
        };
    }
    /// SETV, m/s (capped by the hardware limit).
    pub fn set_max_vel(&mut self, v: f64) {
        self.max_v = v.abs().min(self.limits.max_vel_mps);
    }
    /// SETRV, rad/s.
    pub fn set_max_rot_vel(&mut self, w: f64) {
        self.max_w = w.abs().min(self.limits.max_rot_vel_rad_s);
    }
    /// SETA: positive sets acceleration, negative deceleration, m/s²; zero is ignored.
    pub fn set_accel(&mut self, a: f64) {
        if a > 0.0 {
            self.accel = a;
        } else if a < 0.0 {
            self.decel = -a;
        }
    }
    /// SETRA, rad/s².
    pub fn set_rot_accel(&mut self, a: f64) {
        if a > 0.0 {
            self.rot_accel = a;
        } else if a < 0.0 {
            self.rot_decel = -a;
        }
    }
    /// STOP: decelerate to zero with the normal deceleration.
    pub fn stop(&mut self) {
        self.target = Target::VelRot { v: 0.0, w: 0.0 };
        self.move_left_m = None;
        self.head_target_rad = None;
    }
    /// E-STOP: stop at maximum deceleration.
    pub fn estop(&mut self) {
        self.stop();
        self.estop = true;
    }
    /// SETO: odometry to 0, 0, 0.
    pub fn reset_odometry(&mut self) {
        self.odo = Pose2::default();
    }

    /// Speed towards a position goal `left` away: the largest that can still stop in time
    /// with deceleration `dec`, capped at `cap`; zero inside the dead band.
    fn approach(left: f64, cap: f64, dec: f64, dead_band: f64) -> f64 {
        if left.abs() <= dead_band {
            0.0
        } else {
            left.signum() * cap.min((2.0 * dec * (left.abs() - dead_band)).sqrt())
        }
    }

    fn targets(&self) -> (f64, f64) {
        let (mut v, mut w) = match self.target {
            Target::VelRot { v, w } => (v, w),
            Target::Wheels { left, right } => {
                ((left + right) / 2.0, (right - left) / self.limits.track_m)
            }
        };
        if let Some(left) = self.move_left_m {
            v = Self::approach(left, self.max_v, self.decel, 0.0005);
        }
        if let Some(h) = self.head_target_rad {
            let left = wrap_pi(h - self.odo.yaw_rad);
            w = Self::approach(left, self.max_w, self.rot_decel, 0.2f64.to_radians());
        }
        if !self.motors {
            return (0.0, 0.0);
        }
        (
            v.clamp(-self.max_v, self.max_v),
            w.clamp(-self.max_w, self.max_w),
        )
    }

    fn targets_w(&self) -> f64 {
        match self.target {
            Target::VelRot { w, .. } => w,
            Target::Wheels { .. } => 0.0,
        }
    }

    fn slew(cur: f64, target: f64, acc: f64, dec: f64, dt: f64) -> f64 {
        let speeding_up = target.abs() > cur.abs() && target * cur >= 0.0;
        let rate = if speeding_up { acc } else { dec };
        let step = rate * dt;
        if (target - cur).abs() <= step {
            target
        } else {
            cur + step * (target - cur).signum()
        }
    }

    /// Advances the simulation by `dt_s` seconds (negative or non-finite steps are ignored).
    pub fn step(&mut self, dt_s: f64) {
        if !(dt_s.is_finite() && dt_s > 0.0) {
            return;
        }
        let (tv, tw) = self.targets();
        let (dec, rdec) = if self.estop {
            (
                self.limits.estop_decel_mps2,
                self.limits.estop_rot_decel_rad_s2,
            )
        } else {
            (self.decel, self.rot_decel)
        };
        let v0 = self.v;
        let w0 = self.w;
        self.v = Self::slew(self.v, tv, self.accel, dec, dt_s);
        self.w = Self::slew(self.w, tw, self.rot_accel, rdec, dt_s);
        let d = 0.5 * (v0 + self.v) * dt_s;
        let dth = 0.5 * (w0 + self.w) * dt_s;
        // True pose, midpoint heading.
        let mid = self.truth.yaw_rad + dth / 2.0;
        self.truth.east_m += d * mid.cos();
        self.truth.north_m += d * mid.sin();
        self.truth.yaw_rad = wrap_pi(self.truth.yaw_rad + dth);
        // Odometry.
        let e = self.err;
        let motion = d.abs() + dth.abs();
        let d_o = d * (1.0 + e.scale_error)
            + gaussian(&mut self.rng, e.dist_noise_m_per_sqrt_m * d.abs().sqrt());
        let dth_o = dth * (1.0 + e.rot_scale_error)
            + e.heading_drift_rad_per_m * d.abs()
            + gaussian(
                &mut self.rng,
                e.heading_noise_rad_per_sqrt_m * motion.sqrt(),
            );
        if let Some(left) = self.move_left_m {
            let rest = left - d_o;
            // Done when the goal is reached or passed and the robot has stopped.
            if (rest.abs() <= 0.0005 || rest * left < 0.0) && self.v.abs() < 1e-3 {
                self.move_left_m = None;
                self.target = Target::VelRot {
                    v: 0.0,
                    w: self.targets_w(),
                };
            } else {
                self.move_left_m = Some(rest);
            }
        }
        let mid_o = self.odo.yaw_rad + dth_o / 2.0;
        self.odo.east_m += d_o * mid_o.cos();
        self.odo.north_m += d_o * mid_o.sin();
        self.odo.yaw_rad = wrap_pi(self.odo.yaw_rad + dth_o);
        self.distance_m += d.abs();
        self.turned_rad += dth.abs();
        self.time_s += dt_s;
        debug_assert!(self.truth.yaw_rad.abs() <= PI + 1e-9);
    }
}
