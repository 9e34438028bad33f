//! [`Blind`]: what GeNav does when it cannot see. Each frame's
//! segmentation quality ([`crate::quality`]) is held against
//! `supervision.min_segmentation_quality`. On a frame below it the phases
//! that follow the path by sight (traverse, approach, the look round,
//! depart, search, return) are not stepped: nothing is detected, measured
//! or decided on it, and the robot coasts straight on at its last speed.
//! After `supervision.low_quality_frames` such frames in a row the robot
//! stops (mode `behaviour::WAIT_SEE`) for `low_quality_wait_s`, then creeps
//! at `low_quality_creep_mps` along the compass heading of its last good
//! frame, never turning more than holding that heading needs, until
//! `good_quality_frames` good frames in a row end it; the phase then goes
//! on where it was. A crossing report made after a low frame, before the
//! robot traversed good frames again, is uncertain
//! (`crossing_flags::UNCERTAIN`). Entering and leaving are logged; the
//! episodes and the low frames are counted and persisted.

use serde::{Deserialize, Serialize};
use vtm_geom::geometry::azimuth_diff_deg;
use vtm_shared::payloads::behaviour;

use super::io::{SteeringCmd, StepOutput};
use super::phase::Phase;
use crate::config::SupervisionConfig;

/// The heading hold's gain while creeping, rad/s per degree off.
const HOLD_GAIN_RADPS_PER_DEG: f64 = 0.01;
/// The heading hold's largest turn rate, rad/s.
const HOLD_MAX_RADPS: f64 = 0.05;

/// The low-quality state and its counts; see the module documentation.
/// Persisted (a state written before it was kept has none: all zero).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Blind {
    /// Consecutive frames below the threshold, and at or above it.
    pub low_run: u32,
    pub good_run: u32,
    /// Since when the robot is stopped for low quality (launch ns); `None`
    /// when it is not.
    pub since_ns: Option<u64>,
    /// The compass heading of the last good frame, degrees.
    pub heading_deg: Option<f64>,
    /// The last forward speed commanded on a good frame, m/s.
    pub last_forward_mps: f64,
    /// A low frame since the robot last traversed good frames: the next
    /// report is uncertain.
    pub tainted: bool,
    /// Stops for low quality so far, and low frames so far.
    pub episodes: u64,
    pub low_frames: u64,
}

/// Whether `phase` follows the path by sight (held on a low frame).
fn by_sight(phase: &Phase) -> bool {
    matches!(
        phase,
        Phase::Traverse(_)
            | Phase::Approach(_)
            | Phase::Scan(_)
            | Phase::Depart(_)
            | Phase::Search(_)
            | Phase::Return(_)
    )
}

impl Blind {
    /// Takes one frame's quality `q` in `phase` at `now` with the compass;
    /// `Some` output when the phase must not be stepped on this frame.
    pub(crate) fn observe(
        &mut self,
        cfg: &SupervisionConfig,
        phase: &Phase,
        q: f64,
        now: u64,
        compass_deg: f64,
    ) -> Option<StepOutput> {
        let low = q < cfg.min_segmentation_quality;
        if low {
            self.low_run += 1;
            self.good_run = 0;
            self.low_frames += 1;
            self.tainted = true;
        } else {
            self.good_run += 1;
            self.low_run = 0;
        }
        if self.since_ns.is_none() && self.low_run >= cfg.low_quality_frames && by_sight(phase) {
            self.since_ns = Some(now);
            self.episodes += 1;
            tracing::warn!(
                quality = q,
                threshold = cfg.min_segmentation_quality,
                episodes = self.episodes,
                "segmentation quality low: vision cannot see the path, stopping"
            );
        }
        if let Some(since) = self.since_ns {
            if self.good_run >= cfg.good_quality_frames || !by_sight(phase) {
                self.since_ns = None;
                tracing::warn!(
                    quality = q,
                    stopped_s = now.saturating_sub(since) as f64 * 1e-9,
                    "segmentation quality good again: vision goes on"
                );
            } else {
                return Some(self.creep(cfg, now, since, compass_deg));
            }
        }
        if !by_sight(phase) {
            return None;
        }
        if low {
            // Not yet stopped: coast on straight, decide nothing.
            let steering = SteeringCmd {
                forward_mps: self.last_forward_mps,
                turn_rate_radps: 0.0,
                mode: behaviour::WAIT_SEE,
            };
            return Some(StepOutput {
                steering,
                ..Default::default()
            });
        }
        self.heading_deg = Some(compass_deg);
        if matches!(phase, Phase::Traverse(_)) && self.good_run >= cfg.good_quality_frames {
            self.tainted = false;
        }
        None
    }

    /// The steering while stopped for low quality: standing for
    /// `low_quality_wait_s`, then creeping along the last good heading.
    fn creep(&self, cfg: &SupervisionConfig, now: u64, since: u64, compass: f64) -> StepOutput {
        let waited_s = now.saturating_sub(since) as f64 * 1e-9;
        let mut steering = SteeringCmd::stop(behaviour::WAIT_SEE);
        if waited_s >= cfg.low_quality_wait_s && cfg.low_quality_creep_mps > 0.0 {
            steering.forward_mps = cfg.low_quality_creep_mps;
            if let Some(h) = self.heading_deg {
                // Clockwise (a positive azimuth error) is a negative
                // counter-clockwise rate.
                let diff = azimuth_diff_deg(h, compass);
                steering.turn_rate_radps =
                    (-HOLD_GAIN_RADPS_PER_DEG * diff).clamp(-HOLD_MAX_RADPS, HOLD_MAX_RADPS);
            }
        }
        StepOutput {
            steering,
            ..Default::default()
        }
    }

    /// Remembers the speed of a good frame's steering (coasted on at the
    /// next low frames).
    pub(crate) fn took(&mut self, steering: &SteeringCmd) {
        self.last_forward_mps = steering.forward_mps;
    }
}
