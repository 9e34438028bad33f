//! [`Wait`]: stopped at the crossing centre until the explorer decides on
//! the report (re-sent meanwhile by the binary).

use serde::{Deserialize, Serialize};
use vtm_geom::geometry::wrap_deg;
use vtm_shared::payloads::behaviour;

use super::{stop, Phase, Turn};
use crate::genav::io::{CrossingReport, Decision, SteeringCmd, StepOutput};

/// Waiting for the decision on `report`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Wait {
    pub report: CrossingReport,
}

impl Wait {
    /// Sends `report` and waits for the decision on it.
    pub(crate) fn report(report: CrossingReport) -> (Phase, StepOutput) {
        let out = StepOutput {
            steering: SteeringCmd::stop(behaviour::WAIT_DECISION),
            crossing: Some(report.clone()),
            fault: None,
        };
        (Phase::Wait(Wait { report }), out)
    }

    pub(crate) fn step(self) -> (Phase, StepOutput) {
        (Phase::Wait(self), stop(behaviour::WAIT_DECISION))
    }

    /// The phase the decision `d` leads to; `None` for a decision on another
    /// report than this one (duplicates, stale re-sends), which is ignored.
    pub(crate) fn decide(&self, d: &Decision) -> Option<Phase> {
        match *d {
            Decision::Exit { seq, azimuth_deg }
                if seq == self.report.seq && azimuth_deg.is_finite() =>
            {
                Some(Phase::Turn(Turn {
                    target_deg: wrap_deg(azimuth_deg),
                    started_ns: None,
                    settle: 0,
                    report: self.report.clone(),
                }))
            }
            Decision::Complete { seq } if seq == self.report.seq => Some(Phase::Complete),
            _ => None,
        }
    }
}
