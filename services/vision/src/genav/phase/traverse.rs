//! [`Traverse`]: path traversing (equation (2)) until crossing detection
//! ([`super::detect`]) sees a crossing ahead; a lost path starts a
//! [`super::Search`].

use nalgebra::Vector2;
use serde::{Deserialize, Serialize};

use super::search::Search;
use super::{Approach, Phase};
use crate::genav::core::{Core, Tick};
use crate::genav::io::StepOutput;

/// Following the path. Just after a crossing, detection is inhibited until
/// a time and while within `inhibit_m` of the crossing left.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Traverse {
    pub inhibit_until_ns: u64,
    pub inhibit_centre: Option<Vector2<f64>>,
}

impl Traverse {
    /// Traversing again after leaving the crossing at `centre` at `now`.
    pub(crate) fn after_crossing(core: &Core, now: u64, centre: Vector2<f64>) -> Traverse {
        Traverse {
            inhibit_until_ns: now.saturating_add((core.setup.cfg.passage.inhibit_s * 1e9) as u64),
            inhibit_centre: Some(centre),
        }
    }

    pub(crate) fn step(self, core: &mut Core, t: &Tick) -> (Phase, StepOutput) {
        let pos = t.pos();
        if core.scratch.trav.rows.is_empty() {
            let leaving = core.kept.last_departure.clone();
            return Search::path_lost(core, Phase::Traverse(self), t, leaving);
        }
        core.kept.lost = 0;
        let feats = &t.feats;
        if feats.mean_offset_px.abs() > 20.0 {
            core.kept.last_side = feats.mean_offset_px.signum();
        }
        if let Some(a) = core.scratch.adapter.as_mut() {
            if let Some(lut) = a.observe(t.frame, &core.scratch.trav, &core.setup.geo) {
                core.scratch.adapted_lut = Some(lut);
            }
        }
        let inhibited = t.now < self.inhibit_until_ns
            || self
                .inhibit_centre
                .is_some_and(|c| (pos - c).norm() < core.setup.cfg.passage.inhibit_m);
        let rows = core.scratch.trav.rows.len();
        if core
            .kept
            .detect
            .observe(&core.setup.cfg, &core.setup.geo, t, !inhibited, rows)
        {
            core.kept.last_departure = None;
            let approach = Approach::detected(core, t);
            core.kept.unconfirmed = None;
            return approach.step(core, t);
        }
        let out = core.traverse_output(feats);
        (Phase::Traverse(self), out)
    }
}
