//! [`Approach`]: to the centre of a detected crossing, measuring it on the
//! way ([`crate::crossing`]); at the centre the crossing is reported and the
//! robot [`super::Wait`]s, or, not confirmed, traverses on.

use nalgebra::Vector2;
use serde::{Deserialize, Serialize};
use vtm_geom::geometry::azimuth_diff_deg;
use vtm_shared::payloads::{behaviour, MAX_EXITS};

use super::{drive, stop, Phase, Traverse, Wait};
use crate::crossing::{analyze_frame, AnalysisParams, CrossingMeasurement, CrossingTracker};
use crate::genav::core::{Core, Tick};
use crate::genav::io::{CrossingReport, StepOutput};

/// Approaching a crossing: the measurements so far, where the approach
/// started, and whether frames are still being measured.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Approach {
    pub tracker: Box<CrossingTracker>,
    pub start: Vector2<f64>,
    pub measuring: bool,
}

impl Approach {
    /// A crossing was just detected in `t`'s frame: the tracker starts from
    /// the trail, with a first guess of the centre ahead.
    pub(crate) fn detected(core: &Core, t: &Tick) -> Approach {
        let feats = &t.feats;
        let w = core.detect.path_width(feats);
        let mut tracker = CrossingTracker::new(core.trail.iter().copied());
        let fx = if core.detect.by_end(&core.cfg) {
            feats.reach_m - 0.75 * w
        } else {
            core.geo.far_m.min(feats.reach_m + 1.0) - 0.5
        };
        let (a, b) = centreline(t);
        tracker.set_fallback_centre(t.odom.to_odom(Vector2::new(fx, a + b * fx)), w);
        tracing::debug!(
            departures = core.detect.departures,
            ends = core.detect.ends,
            "crossing detected"
        );
        Approach {
            tracker: Box::new(tracker),
            start: t.pos(),
            measuring: true,
        }
    }

    pub(crate) fn step(mut self, core: &mut Core, t: &Tick) -> (Phase, StepOutput) {
        let pos = t.pos();
        if self.measuring {
            self.measure(core, t);
        } else {
            self.tracker.note_position(pos);
        }
        let params = core.exit_params();
        let centre = self.tracker.refined_centre(&params).unwrap_or(pos);
        let c = t.odom.to_robot(centre);
        core.analysis.centre_robot = Some(c);
        if self.measuring
            && (c.x < core.cfg.measure_min_ahead_m
                || self.tracker.frames() >= core.cfg.measure_frames)
        {
            self.measuring = false;
        }
        let dist = c.norm();
        let travelled = (pos - self.start).norm();
        if dist <= core.cfg.centre_tolerance_m || c.x <= 0.0 || travelled > core.cfg.approach_max_m
        {
            // Only the way on measured: no crossing to report (the
            // explorer would drive on), and often a crossing several metres
            // ahead whose disc, first seen at the top of the view, put the
            // centre short of it. Traversing resumes with detection armed
            // again, so that crossing is detected and measured in full.
            let crossing = |m: &CrossingMeasurement| m.base_seen || !straight_on(core, m);
            return match self.tracker.finish(&params).filter(crossing) {
                Some(m) => report(core, t, m),
                None => {
                    tracing::info!("crossing not confirmed: resuming path traversing");
                    core.reset_detection();
                    (
                        Phase::Traverse(Traverse::default()),
                        stop(behaviour::TRAVERSE),
                    )
                }
            };
        }
        let ang = c.y.atan2(c.x);
        let v = (core.cfg.approach_mps).min(0.8 * dist + 0.03) * ang.cos().max(0.0);
        let turn = (1.5 * ang).clamp(-core.cfg.max_turn_radps, core.cfg.max_turn_radps);
        (Phase::Approach(self), drive(v, turn, behaviour::APPROACH))
    }

    /// Analyses `t`'s frame for the crossing and adds it to the measurements.
    fn measure(&mut self, core: &mut Core, t: &Tick) {
        let (a, b) = centreline(t);
        let params = AnalysisParams {
            line_a_m: a,
            line_b: b,
            path_width_m: core.detect.path_width(&t.feats),
            template_ratio: core.cfg.centre_template_ratio,
        };
        let cf = analyze_frame(
            t.frame,
            &core.lut,
            &core.geo,
            &mut core.grid,
            &params,
            &mut core.scratch,
        );
        let pos = t.pos();
        tracing::trace!(
            x = pos.x,
            y = pos.y,
            a,
            b,
            w = params.path_width_m,
            centre = ?cf.centre.map(|c| t.odom.to_odom(c)),
            regions = cf.regions.len(),
            "approach analysis"
        );
        self.tracker
            .add(&cf, &t.odom, t.compass, core.cfg.base_min_area_m2);
        core.measured_compass_deg = t.compass;
        core.analysis.crossing = Some(cf);
    }
}

/// Whether `m` shows one exit besides the way in, straight on (within
/// `through_tol_deg`).
fn straight_on(core: &Core, m: &CrossingMeasurement) -> bool {
    matches!(m.exits_azimuth_deg[..], [only]
        if azimuth_diff_deg(only, m.entry_azimuth_deg + 180.0).abs() < core.cfg.through_tol_deg)
}

/// The approach centreline `y = a + b x` (robot frame) of the frame's path,
/// straight ahead when no line was fitted.
fn centreline(t: &Tick) -> (f64, f64) {
    if t.feats.line_ok {
        (t.feats.line_a_m, t.feats.line_b)
    } else {
        (0.0, 0.0)
    }
}

/// At the centre: the crossing report of measurement `m`, then waiting.
fn report(core: &mut Core, t: &Tick, m: CrossingMeasurement) -> (Phase, StepOutput) {
    core.seq += 1;
    let dr = core.dr_m();
    let report = CrossingReport {
        seq: core.seq,
        time_ns: t.now,
        dead_end: m.exits_azimuth_deg.is_empty(),
        exits_azimuth_deg: m
            .exits_azimuth_deg
            .iter()
            .copied()
            .take(MAX_EXITS)
            .collect(),
        entry_azimuth_deg: Some(m.entry_azimuth_deg),
        base_seen: m.base_seen,
        unavailable_azimuth_deg: None,
        odom: t.odom,
        dr_east_m: dr.x,
        dr_north_m: dr.y,
        compass_azimuth_deg: core.measured_compass_deg,
    };
    core.last_measurement = Some(m);
    Wait::report(report)
}
