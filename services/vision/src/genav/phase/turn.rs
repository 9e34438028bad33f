//! [`Turn`]: on the spot at the crossing centre to the chosen exit's
//! azimuth, on the compass; settled on it with a path ahead, the robot
//! [`super::Depart`]s, else the exit is reported unavailable.

use serde::{Deserialize, Serialize};
use vtm_geom::geometry::azimuth_diff_deg;
use vtm_shared::payloads::behaviour;

use super::{drive, stop, Depart, Phase, Wait};
use crate::genav::core::{Core, Tick};
use crate::genav::io::{CrossingReport, StepOutput};

/// Turning to `target_deg` since `started_ns`, settled for `settle` frames,
/// at the crossing of `report`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Turn {
    pub target_deg: f64,
    pub started_ns: Option<u64>,
    pub settle: u32,
    pub report: CrossingReport,
}

impl Turn {
    pub(crate) fn step(mut self, core: &mut Core, t: &Tick) -> (Phase, StepOutput) {
        let cfg = &core.setup.cfg;
        let started = self.started_ns.unwrap_or(t.now);
        let diff = azimuth_diff_deg(self.target_deg, t.compass);
        // Settled: on the azimuth and no longer turning (the base
        // decelerates with a lag; passing through is not arriving).
        if diff.abs() <= cfg.passage.turn_tolerance_deg
            && core.scratch.turn_rate.degps.abs() <= cfg.passage.turn_settle_rate_degps
        {
            self.settle += 1;
        } else {
            self.settle = 0;
        }
        let timed_out = t.now.saturating_sub(started) as f64 * 1e-9 > cfg.passage.turn_timeout_s;
        if self.settle >= cfg.passage.turn_settle_frames || timed_out {
            if !timed_out && core.exit_ahead(t) {
                let depart = Depart {
                    start: t.pos(),
                    centre: self.report.odom.position(),
                    target_deg: self.target_deg,
                    report: self.report,
                };
                return (Phase::Depart(depart), stop(behaviour::DEPART));
            }
            // Report the missing exit back instead of guessing.
            let r = core.unavailable_report(&self.report, self.target_deg, t.now, None);
            tracing::info!(
                azimuth = self.target_deg,
                "exit not found after turning: reported unavailable"
            );
            return Wait::report(r);
        }
        // Clockwise (positive azimuth error) is a negative CCW rate.
        let mag = (cfg.passage.turn_gain_radps_per_deg * diff.abs())
            .clamp(cfg.passage.turn_min_radps, cfg.passage.turn_max_radps);
        let rate = if diff.abs() <= cfg.passage.turn_tolerance_deg {
            0.0
        } else {
            -diff.signum() * mag
        };
        self.started_ns = Some(started);
        (Phase::Turn(self), drive(0.0, rate, behaviour::TURN))
    }
}
