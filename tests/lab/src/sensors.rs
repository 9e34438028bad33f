//! The process pipeline's compass and odometry for the stepped pipeline,
//! through the same code and at the same rates:
//! - the compass is `vtm-sim`'s TCM2 emulator ([`Tcm2Emulator`], whose
//!   readings come from [`vtm_world::robot::CompassErrorModel`]: bias, local
//!   distortion, noise, 0.1 degree words) with the simulator's default
//!   configuration ([`process_compass`]), polled after every physics step
//!   as `vtm-sim`'s loop polls it, its words parsed by `vtm-base`'s
//!   [`Tcm2Client`] and made into the `base/compass` payload by
//!   `vtm_base::driver::tcm2_compass_msg`, every reading handed on as the
//!   base publishes it (vision's [`vtm_vision::intake::Intake`] keeps the
//!   last valid one, so a reading is up to one word period old);
//! - the odometry is the robot's own ([`SimRobot`] with `vtm-sim`'s
//!   [`OdometryErrorModel`], the default), sampled once per SIP period
//!   ([`SIP_PERIOD_NS`]) as the base publishes it, and converted by
//!   handed on as the `base/odometry` payload. Not modelled: the SIP's 1 mm and
//!   4096-per-turn quantisation and the transport's own delays (well under
//!   a physics step on one machine).

use vtm_base::driver::tcm2_compass_msg;
use vtm_base::{CompassEvent, Tcm2Client, Tcm2ClientConfig};
use vtm_shared::payloads::{CompassHeading, Odometry};
use vtm_sim::{Tcm2Config, Tcm2Emulator, SIP_PERIOD_NS};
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

/// A message the base publishes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Sensed {
    /// `base/compass`: one reading, valid or not.
    Compass(CompassHeading),
    /// `base/odometry`: one sample.
    Odometry(Odometry),
}

/// The compass and the odometry, as the base reads and publishes them.
#[derive(Debug)]
pub struct Sensors {
    emu: Tcm2Emulator,
    client: Tcm2Client,
    compass_seq: u64,
    odometry_seq: u64,
    odometry_period_ns: u64,
    next_odometry_ns: u64,
}

impl Sensors {
    pub fn new(cfg: SensorConfig) -> Self {
        Sensors {
            emu: Tcm2Emulator::new(cfg.compass),
            client: Tcm2Client::new(Tcm2ClientConfig::default()),
            compass_seq: 0,
            odometry_seq: 0,
            odometry_period_ns: cfg.odometry_period_ns.max(1),
            next_odometry_ns: 0,
        }
    }

    /// After a physics step ending at `now_ns`: the compass readings and
    /// the odometry sample that are due, of `robot` as it is now, each
    /// given to `publish` in the order the base publishes them.
    pub fn sample(&mut self, now_ns: u64, robot: &SimRobot, mut publish: impl FnMut(Sensed)) {
        let word = self.emu.poll(now_ns, robot.true_pose().yaw_rad);
        if !word.is_empty() {
            self.client.handle_bytes(&word, now_ns);
        }
        while let Some(ev) = self.client.poll_event() {
            let CompassEvent::Reading(r) = ev else {
                continue;
            };
            self.compass_seq += 1;
            publish(Sensed::Compass(tcm2_compass_msg(self.compass_seq, &r)));
        }
        if now_ns >= self.next_odometry_ns {
            let o = robot.odometry_pose();
            self.odometry_seq += 1;
            publish(Sensed::Odometry(Odometry {
                seq: self.odometry_seq,
                time_ns: now_ns,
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
}

#[cfg(test)]
mod tests {
    use super::*;
    use vtm_shared::payloads::compass_flags;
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
    /// words; odometry comes once per SIP period, numbered from 1.
    #[test]
    fn readings_come_at_the_process_rates_with_the_emulators_errors() {
        let cfg = SensorConfig::process(3);
        let model = Tcm2Emulator::new(cfg.compass).model();
        assert!(model.distortion_amplitude_deg > 0.0 && model.noise_deg > 0.0);
        let mut s = Sensors::new(cfg);
        let mut r = robot();
        r.set_rot_vel(0.5);
        let (mut readings, mut odoms) = (0u64, 0u64);
        let step_ns = 10_000_000;
        for k in 0..=100u64 {
            if k > 0 {
                r.step(step_ns as f64 * 1e-9);
            }
            let expected = model.expected_deg(r.true_pose().azimuth_deg());
            s.sample(k * step_ns, &r, |m| match m {
                Sensed::Compass(c) => {
                    readings += 1;
                    assert_eq!(c.seq, readings);
                    assert_eq!(c.flags, compass_flags::VALID, "{c:?}");
                    let err = azimuth_diff_deg(c.azimuth_deg, expected).abs();
                    assert!(err < 5.0 * model.noise_deg + 0.1, "{c:?} vs {expected}");
                }
                Sensed::Odometry(o) => {
                    odoms += 1;
                    assert_eq!((o.seq, o.time_ns), (odoms, k * step_ns));
                }
            });
        }
        // 1 s: words at 8 Hz, SIPs at 10 Hz (each counted from t = 0).
        let words = (1e9 / cfg.compass.rate_hz) as u64;
        assert_eq!(readings, 1_000_000_000 / words + 1);
        assert_eq!(odoms, 1_000_000_000 / SIP_PERIOD_NS + 1);
    }
}
