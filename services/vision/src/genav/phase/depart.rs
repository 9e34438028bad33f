//! [`Depart`]: straight out of the crossing along the chosen azimuth on the
//! compass for `depart_m`, then [`super::Traverse`] again; a lost path
//! starts a [`super::Search`] around the chosen exit.

use nalgebra::Vector2;
use serde::{Deserialize, Serialize};
use vtm_geom::geometry::azimuth_diff_deg;
use vtm_shared::payloads::behaviour;

use super::search::{Leaving, Search};
use super::{drive, Phase, Traverse};
use crate::genav::core::{Core, Tick};
use crate::genav::io::{CrossingReport, StepOutput};

/// Leaving the crossing at `centre` (of `report`) by `target_deg`, from `start`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Depart {
    pub start: Vector2<f64>,
    pub centre: Vector2<f64>,
    pub target_deg: f64,
    pub report: CrossingReport,
}

impl Depart {
    pub(crate) fn step(self, core: &mut Core, t: &Tick) -> (Phase, StepOutput) {
        if (t.pos() - self.start).norm() < core.setup.cfg.passage.depart_m {
            // Leave the crossing straight along the chosen azimuth (the
            // crossing disc and the other exits would pull the
            // traversing aside), holding the heading on the compass.
            let diff = azimuth_diff_deg(self.target_deg, t.compass);
            let turn = (-core.setup.cfg.passage.turn_gain_radps_per_deg * diff).clamp(
                -core.setup.cfg.passage.turn_max_radps,
                core.setup.cfg.passage.turn_max_radps,
            );
            let out = drive(core.setup.cfg.passage.depart_mps, turn, behaviour::DEPART);
            return (Phase::Depart(self), out);
        }
        let leaving = Leaving {
            report: self.report.clone(),
            target_deg: self.target_deg,
            centre: self.centre,
        };
        if core.scratch.trav.rows.is_empty() {
            return Search::path_lost(core, Phase::Depart(self), t, Some(leaving));
        }
        core.kept.lost = 0;
        core.kept.last_departure = Some(leaving);
        core.reset_detection();
        let out = core.traverse_output(&t.feats);
        let next = Traverse::after_crossing(core, t.now, self.centre);
        (Phase::Traverse(next), out)
    }
}
