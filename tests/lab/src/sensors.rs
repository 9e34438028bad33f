//! The process pipeline's compass and odometry for the stepped pipeline,
//! through the same code and at the same rates:
//! - the compass is `vtm-sim`'s TCM2 emulator ([`Tcm2Emulator`], whose
//!   readings come from [`vtm_world::robot::CompassErrorModel`]: bias, local
//!   distortion, noise, 0.1 degree words) with the simulator's default
//!   configuration ([`process_compass`]), polled after every physics step
//!   as `vtm-sim`'s loop polls it, its words parsed by `vtm-base`'s
//!   [`Tcm2Client`] and made into the `base/compass` payload by
//!   `vtm_base::driver::tcm2_compass_msg`; vision gets the last valid one,
//!   as `vtm-vision` keeps it, so a reading is up to one word period old;
//! - the odometry is the robot's own ([`SimRobot`] with `vtm-sim`'s
//!   [`OdometryErrorModel`], the default), sampled once per SIP period
//!   ([`SIP_PERIOD_NS`]) as the base publishes it, and converted by
//!   `vtm_vision::service::odom_pose`. Not modelled: the SIP's 1 mm and
//!   4096-per-turn quantisation and the transport's own delays (well under
//!   a physics step on one machine).

use vtm_base::driver::tcm2_compass_msg;
use vtm_base::{CompassEvent, Tcm2Client, Tcm2ClientConfig};
use vtm_shared::payloads::{compass_flags, Odometry};
use vtm_sim::{Tcm2Config, Tcm2Emulator, SIP_PERIOD_NS};
use vtm_vision::OdomPose;
use vtm_world::robot::SimRobot;

/// The compass of `vtm-sim` run with seed `seed` and its default
/// arguments (the same values as [`Tcm2Config::default`]; the seed mixed as
/// `vtm-sim` mixes it).
pub fn process_compass(seed: u64) -> Tcm2Config {
    Tcm2Config {
        seed: seed ^ 0x7c32,
        ..Tcm2Config::default()
    }
}

/// How the stepped pipeline's sensors behave.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SensorConfig {
    /// The TCM2 emulator's configuration.
    pub compass: Tcm2Config,
    /// The odometry is sampled this often, ns (the SIP period).
    pub odometry_period_ns: u64,
}

impl SensorConfig {
    /// As the process pipeline (`launch/sim.toml`) runs them with `seed`.
    pub fn process(seed: u64) -> Self {
        SensorConfig {
            compass: process_compass(seed),
            odometry_period_ns: SIP_PERIOD_NS,
        }
    }
}

/// The compass and odometry as vision last got them.
#[derive(Debug)]
pub struct Sensors {
    emu: Tcm2Emulator,
    client: Tcm2Client,
    compass_seq: u64,
    compass_deg: Option<f64>,
    odometry_period_ns: u64,
    next_odometry_ns: u64,
    odom: Option<OdomPose>,
}

impl Sensors {
    pub fn new(cfg: SensorConfig) -> Self {
        Sensors {
            emu: Tcm2Emulator::new(cfg.compass),
            client: Tcm2Client::new(Tcm2ClientConfig::default()),
            compass_seq: 0,
            compass_deg: None,
            odometry_period_ns: cfg.odometry_period_ns.max(1),
            next_odometry_ns: 0,
            odom: None,
        }
    }

    /// After a physics step ending at `now_ns`: the compass word and the
    /// odometry sample that are due, of `robot` as it is now.
    pub fn sample(&mut self, now_ns: u64, robot: &SimRobot) {
        let word = self.emu.poll(now_ns, robot.true_pose().yaw_rad);
        if !word.is_empty() {
            self.client.handle_bytes(&word, now_ns);
        }
        while let Some(ev) = self.client.poll_event() {
            let CompassEvent::Reading(r) = ev else {
                continue;
            };
            self.compass_seq += 1;
            let msg = tcm2_compass_msg(self.compass_seq, &r);
            if msg.flags & compass_flags::VALID != 0 && msg.azimuth_deg.is_finite() {
                self.compass_deg = Some(msg.azimuth_deg);
            }
        }
        if now_ns >= self.next_odometry_ns {
            let o = robot.odometry_pose();
            self.odom = Some(vtm_vision::service::odom_pose(&Odometry {
                x_m: o.east_m,
                y_m: o.north_m,
                heading_rad: o.yaw_rad,
                session: 1,
                ..Default::default()
            }));
            while self.next_odometry_ns <= now_ns {
                self.next_odometry_ns += self.odometry_period_ns;
            }
        }
    }

    /// The last valid compass azimuth, degrees.
    pub fn compass_deg(&self) -> Option<f64> {
        self.compass_deg
    }

    /// The last odometry sample.
    pub fn odom(&self) -> Option<OdomPose> {
        self.odom
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use vtm_world::geometry::{azimuth_diff_deg, Pose2};
    use vtm_world::robot::{OdometryErrorModel, RobotLimits};

    fn robot() -> SimRobot {
        let mut r = SimRobot::new(
            Pose2::default(),
            RobotLimits::default(),
            OdometryErrorModel::default(),
            1,
        );
        r.enable_motors(true);
        r
    }

    /// The compass reads what the emulator's model expects (its distortion
    /// and bias, within its noise), only as often as the emulator sends
    /// words; odometry changes once per SIP period.
    #[test]
    fn readings_come_at_the_process_rates_with_the_emulators_errors() {
        let cfg = SensorConfig::process(3);
        let model = Tcm2Emulator::new(cfg.compass).model();
        assert!(model.distortion_amplitude_deg > 0.0 && model.noise_deg > 0.0);
        let mut s = Sensors::new(cfg);
        let mut r = robot();
        r.set_rot_vel(0.5);
        let (mut changes, mut odoms, mut last_c, mut last_o) = (0, 0, None, None);
        let step_ns = 10_000_000;
        for k in 0..=100u64 {
            if k > 0 {
                r.step(step_ns as f64 * 1e-9);
            }
            s.sample(k * step_ns, &r);
            let c = s.compass_deg().expect("a reading from the first word");
            let expected = model.expected_deg(r.true_pose().azimuth_deg());
            if last_c != Some(c) {
                changes += 1;
                let err = azimuth_diff_deg(c, expected).abs();
                assert!(err < 5.0 * model.noise_deg + 0.1, "{c} vs {expected}");
            }
            if last_o != s.odom() {
                odoms += 1;
            }
            (last_c, last_o) = (Some(c), s.odom());
        }
        // 1 s: words at 8 Hz, SIPs at 10 Hz (each counted from t = 0).
        let words = (1e9 / cfg.compass.rate_hz) as u64;
        assert_eq!(changes, 1_000_000_000 / words + 1);
        assert_eq!(odoms, 1_000_000_000 / SIP_PERIOD_NS + 1);
    }
}
