//! [`Return`]: the chosen exit was not found after leaving the crossing:
//! back to the centre (turning toward it on the spot first), then report the
//! exit unavailable and [`super::Wait`].

use nalgebra::Vector2;
use serde::{Deserialize, Serialize};
use vtm_shared::payloads::behaviour;

use super::{drive, Phase, Wait};
use crate::genav::core::{Core, Tick};
use crate::genav::io::{CrossingReport, StepOutput};

/// Driving back to the centre of `report`'s crossing from `start`, to report
/// `target_deg` unavailable.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Return {
    pub report: CrossingReport,
    pub target_deg: f64,
    pub start: Vector2<f64>,
}

impl Return {
    pub(crate) fn step(self, core: &mut Core, t: &Tick) -> (Phase, StepOutput) {
        let c = t.odom.to_robot(self.report.odom.position());
        let dist = c.norm();
        if dist <= 2.0 * core.setup.cfg.passage.centre_tolerance_m
            || (c.x <= 0.0 && dist <= 0.4)
            || (t.pos() - self.start).norm() > core.setup.cfg.passage.approach_max_m
        {
            let r = core.unavailable_report(&self.report, self.target_deg, t.now, Some(&t.odom));
            tracing::info!(
                azimuth = self.target_deg,
                "back at the crossing centre: exit reported unavailable"
            );
            return Wait::report(r);
        }
        let ang = c.y.atan2(c.x);
        // Turn on the spot toward the centre first, then drive.
        let v = if ang.abs() < 0.5 {
            core.setup.cfg.passage.approach_mps.min(0.8 * dist + 0.03) * ang.cos()
        } else {
            0.0
        };
        let turn = (1.5 * ang).clamp(
            -core.setup.cfg.passage.turn_max_radps,
            core.setup.cfg.passage.turn_max_radps,
        );
        (Phase::Return(self), drive(v, turn, behaviour::APPROACH))
    }
}
