//! [`Return`]: the chosen exit was not found after leaving the crossing:
//! back to the centre (turning toward it on the spot first), then report the
//! exit unavailable and [`super::Wait`].

use nalgebra::Vector2;
use serde::{Deserialize, Serialize};

use super::{drive_toward, Phase, Toward, Wait};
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
        let max_m = core.setup.cfg.passage.approach_max_m;
        match drive_toward(core, t, self.report.odom.position(), self.start, max_m) {
            Toward::Driving(out) => (Phase::Return(self), out),
            Toward::There => {
                let r =
                    core.unavailable_report(&self.report, self.target_deg, t.now, Some(&t.odom));
                tracing::info!(
                    azimuth = self.target_deg,
                    "back at the crossing centre: exit reported unavailable"
                );
                Wait::report(r)
            }
        }
    }
}
