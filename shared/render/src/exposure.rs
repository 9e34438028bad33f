//! Auto-exposure: the camera meters the ground it sees and steers its gain
//! so that the mean level is the look's `exposure_gain` times
//! [`AUTO_EXPOSURE_REF`], following the scene with a first-order lag. The
//! lag's state is an explicit value ([`Exposure`]) the caller carries from
//! frame to frame, so the renderer stays a pure function.

use vtm_world::Pose2;

use crate::Renderer;

/// Mean ground level (of `(r + g + b) / 3`) auto-exposure steers to at
/// `exposure_gain = 1`.
pub const AUTO_EXPOSURE_REF: f64 = 100.0;
/// Gains auto-exposure stays within.
const GAIN_RANGE: (f64, f64) = (0.25, 4.0);
/// Metering grid: rows and columns of ground pixels no further than
/// `METER_MAX_M` ahead.
const METER_ROWS: usize = 12;
const METER_COLS: usize = 16;
const METER_MAX_M: f64 = 12.0;

/// The auto-exposure state between frames: the gain it has reached (1 = the
/// look's fixed exposure).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Exposure {
    pub gain: f64,
}

impl Exposure {
    /// The look's fixed exposure.
    pub const NEUTRAL: Exposure = Exposure { gain: 1.0 };
}

/// A camera's auto-exposure as it runs frame after frame: the state
/// carried from one frame to the next, with the time of the frame it was
/// reached on. Every camera the project simulates (`vtm-camera --source
/// sim`, the stepped pipeline, the closed-loop harness) runs one, so the
/// look's lag is the same everywhere.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct AutoExposure {
    last: Option<(Exposure, u64)>,
}

impl AutoExposure {
    /// No frame yet: the first is exposed as settled on its scene.
    pub fn new() -> Self {
        AutoExposure::default()
    }

    /// The exposure of the frame captured at `time_ns` from `pose`: the
    /// target for the first frame, then [`Renderer::exposure_after`] the
    /// time since the last ([`Exposure::NEUTRAL`] without auto-exposure).
    pub fn at(&mut self, r: &Renderer, pose: &Pose2, time_ns: u64) -> Exposure {
        let e = match self.last {
            None => r.exposure_target(pose),
            Some((prev, t)) => {
                r.exposure_after(prev, pose, time_ns.saturating_sub(t) as f64 * 1e-9)
            }
        };
        self.last = Some((e, time_ns));
        e
    }
}

impl Renderer {
    /// Whether the world's appearance has auto-exposure
    /// (`auto_exposure_lag_s > 0`).
    pub fn auto_exposure(&self) -> bool {
        self.look.ae_lag_s > 0.0
    }

    /// The gain auto-exposure settles on looking from `pose`
    /// ([`Exposure::NEUTRAL`] without auto-exposure).
    pub fn exposure_target(&self, pose: &Pose2) -> Exposure {
        if !self.auto_exposure() {
            return Exposure::NEUTRAL;
        }
        let fc = self.metering_consts(pose);
        let ground: Vec<usize> = (0..self.height)
            .filter(|&v| self.rows[self.row_margin + v].is_some_and(|r| r.x_m <= METER_MAX_M))
            .collect();
        let rows = METER_ROWS.min(ground.len());
        let (mut sum, mut n) = (0.0, 0usize);
        let mut px = [0u8; 3];
        for i in 0..rows {
            let v = ground[i * ground.len() / rows];
            for j in 0..METER_COLS {
                let u = (2 * j + 1) * self.width / (2 * METER_COLS);
                self.render_span(&fc, v, u, &mut px, |b| b);
                sum += px.iter().map(|&c| c as f64).sum::<f64>() / 3.0;
                n += 1;
            }
        }
        if n == 0 || sum <= 0.0 {
            return Exposure { gain: GAIN_RANGE.1 };
        }
        let want = AUTO_EXPOSURE_REF * self.look.exposure_gain;
        Exposure {
            gain: (want * n as f64 / sum).clamp(GAIN_RANGE.0, GAIN_RANGE.1),
        }
    }

    /// The state `dt_s` seconds after `prev`, looking from `pose`: a
    /// first-order step toward [`Renderer::exposure_target`] with the look's
    /// time constant ([`Exposure::NEUTRAL`] without auto-exposure).
    pub fn exposure_after(&self, prev: Exposure, pose: &Pose2, dt_s: f64) -> Exposure {
        if !self.auto_exposure() {
            return Exposure::NEUTRAL;
        }
        let target = self.exposure_target(pose).gain;
        let dt = if dt_s.is_finite() { dt_s.max(0.0) } else { 0.0 };
        let k = 1.0 - (-dt / self.look.ae_lag_s).exp();
        let gain = if prev.gain.is_finite() {
            prev.gain + (target - prev.gain) * k
        } else {
            target
        };
        Exposure {
            gain: gain.clamp(GAIN_RANGE.0, GAIN_RANGE.1),
        }
    }
}
