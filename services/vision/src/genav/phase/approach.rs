//! [`Approach`]: to the centre of a detected crossing, measuring it on the
//! way ([`crate::crossing`]); at the centre the crossing is reported and the
//! robot [`super::Wait`]s (a wide one after a [`super::Scan`]), or, not
//! confirmed, traverses on.

use nalgebra::Vector2;
use serde::{Deserialize, Serialize};
use std::collections::VecDeque;
use vtm_geom::geometry::azimuth_diff_deg;
use vtm_shared::payloads::{behaviour, MAX_EXITS};

use super::{drive, stop, Phase, Scan, Traverse, Wait};
use crate::config::Discless;
use crate::crossing::tracker::principal_axis;
use crate::crossing::{AnalysisParams, CrossingMeasurement, CrossingTracker, OdomPose};
use crate::genav::core::{Core, Tick};
use crate::genav::io::{CrossingReport, StepOutput};

/// Approaching a crossing: the measurements so far, where the approach
/// started, and whether frames are still being measured.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Approach {
    pub tracker: Box<CrossingTracker>,
    pub start: Vector2<f64>,
    pub measuring: bool,
    /// The approach centreline in the odometry frame (a point, a unit
    /// direction) when it comes from the path driven rather than the frame.
    #[serde(default)]
    pub line: Option<(Vector2<f64>, Vector2<f64>)>,
}

impl Approach {
    /// A crossing was just detected in `t`'s frame: the tracker starts from
    /// the trail, with a first guess of the centre ahead.
    pub(crate) fn detected(core: &Core, t: &Tick) -> Approach {
        let feats = &t.feats;
        let w = core.kept.detect.path_width(feats);
        let mut tracker = CrossingTracker::new(core.kept.trail.iter().copied());
        let fx = if core.kept.detect.by_end(&core.setup.cfg) {
            feats.reach_m - 0.75 * w
        } else {
            core.setup.geo.far_m.min(feats.reach_m + 1.0) - 0.5
        };
        // Detected again just after an approach that ended unconfirmed: at
        // the crossing's mouth, where a branch can pull the frame's
        // centreline aside. The path driven up to here is the way in.
        let line = core
            .kept
            .unconfirmed
            .filter(|u| (u - t.pos()).norm() < core.setup.cfg.passage.redetect_within_m)
            .and_then(|_| trail_line(&core.kept.trail, core.setup.cfg.passage.redetect_line_m));
        let (a, b) = line
            .and_then(|l| line_in_robot(&t.odom, l))
            .unwrap_or_else(|| centreline(t));
        tracker.set_fallback_centre(t.odom.to_odom(Vector2::new(fx, a + b * fx)), w);
        tracing::debug!(
            departures = core.kept.detect.departures,
            ends = core.kept.detect.ends,
            "crossing detected"
        );
        Approach {
            tracker: Box::new(tracker),
            start: t.pos(),
            measuring: true,
            line,
        }
    }

    pub(crate) fn step(mut self, core: &mut Core, t: &Tick) -> (Phase, StepOutput) {
        let pos = t.pos();
        if self.measuring {
            self.measure(core, t);
        } else {
            self.tracker.note_position(pos);
        }
        if self.line.is_some()
            && core.setup.cfg.passage.redetect_disc_frames > 0
            && self.measuring
            && self.tracker.centre_frames() == 0
            && self.tracker.frames() >= core.setup.cfg.passage.redetect_disc_frames
        {
            // Detected again where an approach ended unconfirmed, and no
            // frame finds a disc along the path driven: the robot is in
            // the crossing that approach could not resolve, not at its
            // mouth. Driving on to the centre guessed ahead would report
            // a place between its branches; traverse on instead (the
            // explorer takes the crossing as driven through unreported).
            tracing::info!("crossing detected again, no disc along the way in: traversing on");
            core.kept.unconfirmed = None;
            core.reset_detection();
            let on = Traverse {
                inhibit_until_ns: 0,
                inhibit_centre: Some(pos),
            };
            return (Phase::Traverse(on), stop(behaviour::TRAVERSE));
        }
        let params = core.exit_params();
        let centre = self.tracker.refined_centre(&params).unwrap_or(pos);
        let c = t.odom.to_robot(centre);
        core.scratch.analysis.centre_robot = Some(c);
        if self.measuring
            && (c.x < core.setup.cfg.crossing.measure_min_ahead_m
                || self.tracker.frames() >= core.setup.cfg.crossing.measure_frames)
        {
            self.measuring = false;
        }
        let dist = c.norm();
        let travelled = (pos - self.start).norm();
        if dist <= core.setup.cfg.passage.centre_tolerance_m
            || c.x <= 0.0
            || travelled > core.setup.cfg.passage.approach_max_m
        {
            if Scan::wanted(core, &self.tracker) {
                return Scan::start(self.tracker, t);
            }
            return conclude(core, t, &self.tracker, None);
        }
        let ang = c.y.atan2(c.x);
        let v = (core.setup.cfg.passage.approach_mps).min(0.8 * dist + 0.03) * ang.cos().max(0.0);
        let turn = (1.5 * ang).clamp(
            -core.setup.cfg.traverse.max_turn_radps,
            core.setup.cfg.traverse.max_turn_radps,
        );
        (Phase::Approach(self), drive(v, turn, behaviour::APPROACH))
    }

    /// Analyses `t`'s frame for the crossing and adds it to the measurements.
    fn measure(&mut self, core: &mut Core, t: &Tick) {
        let (a, b) = self
            .line
            .and_then(|l| line_in_robot(&t.odom, l))
            .unwrap_or_else(|| centreline(t));
        let params = AnalysisParams {
            line_a_m: a,
            line_b: b,
            path_width_m: core.kept.detect.path_width(&t.feats),
            template_ratio: core.setup.cfg.crossing.centre_template_ratio,
            centre_guess: self.tracker.centre().map(|c| t.odom.to_robot(c)),
        };
        let cf = core.analyze_crossing(t.frame, &params);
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
        self.tracker.add(
            &cf,
            &t.odom,
            t.compass,
            core.setup.cfg.crossing.base_min_area_m2,
        );
        core.kept.measured_compass_deg = t.compass;
        core.scratch.analysis.crossing = Some(cf);
    }
}

/// At the centre, the crossing measured by `tracker`: reported, then
/// waiting; or, when only the way on was measured, no crossing to report
/// (the explorer would drive on), and often a crossing several metres ahead
/// whose disc, first seen at the top of the view, put the centre short of
/// it. Traversing then resumes with detection armed again, so that
/// crossing is detected and measured in full.
/// `centre`: the crossing centre when measured otherwise than on the
/// approach (odometry frame): by a look round there, whose exits are then
/// measured as [`crate::crossing::ExitParams::look_round`] says.
pub(crate) fn conclude(
    core: &mut Core,
    t: &Tick,
    tracker: &CrossingTracker,
    centre: Option<Vector2<f64>>,
) -> (Phase, StepOutput) {
    let params = core.exit_params();
    let crossing = |m: &CrossingMeasurement| m.base_seen || !straight_on(core, m);
    let measured = match centre {
        Some(c) => tracker.finish_at(c, &params.look_round()),
        None => tracker.finish(&params),
    };
    // No frame found the disc, yet exits were measured: what
    // `passage.discless` says is done with the report.
    let discless = |m: &CrossingMeasurement| {
        centre.is_none() && tracker.centre_frames() == 0 && !m.exits_azimuth_deg.is_empty()
    };
    let rule = core.setup.cfg.passage.discless;
    let measured = measured.filter(|m| {
        let drop = rule == Discless::Traverse && discless(m);
        if drop {
            tracing::info!("no frame found the crossing disc: not confirmed");
        }
        !drop
    });
    match measured.filter(crossing) {
        Some(m) => {
            let uncertain = rule == Discless::Uncertain && discless(&m);
            if uncertain {
                tracing::info!("no frame found the crossing disc: reported uncertain");
            }
            report(core, t, m, uncertain)
        }
        None => {
            tracing::info!("crossing not confirmed: resuming path traversing");
            core.kept.unconfirmed = Some(t.pos());
            core.reset_detection();
            (
                Phase::Traverse(Traverse::default()),
                stop(behaviour::TRAVERSE),
            )
        }
    }
}

/// Whether `m` shows one exit besides the way in, straight on (within
/// `through_tol_deg`).
pub(super) fn straight_on(core: &Core, m: &CrossingMeasurement) -> bool {
    matches!(m.exits_azimuth_deg[..], [only]
        if azimuth_diff_deg(only, m.entry_azimuth_deg + 180.0).abs() < core.setup.cfg.passage.through_tol_deg)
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

/// The line `(point, unit direction)` of the last `reach_m` of `trail`
/// (odometry frame), directed the way it was driven, when it is straight.
fn trail_line(
    trail: &VecDeque<Vector2<f64>>,
    reach_m: f64,
) -> Option<(Vector2<f64>, Vector2<f64>)> {
    let last = *trail.back()?;
    let mut pts = Vec::new();
    for q in trail.iter().rev() {
        pts.push(*q);
        if (q - last).norm() >= reach_m {
            break;
        }
    }
    let first = *pts.last()?;
    if (first - last).norm() < 0.5 * reach_m {
        return None;
    }
    let (axis, along, across, mean) = principal_axis(&pts)?;
    if across > 0.25 * along {
        return None;
    }
    let dir = if axis.dot(&(last - first)) >= 0.0 {
        axis
    } else {
        -axis
    };
    Some((mean, dir))
}

/// Line `(point, direction)` of the odometry frame as `y = a + b x` in the
/// robot frame at `odom`, when it runs ahead (not across the view).
fn line_in_robot(odom: &OdomPose, (p, d): (Vector2<f64>, Vector2<f64>)) -> Option<(f64, f64)> {
    let pr = odom.to_robot(p);
    let dr = odom.to_robot(p + d) - pr;
    if dr.x < 0.5 {
        return None;
    }
    let b = dr.y / dr.x;
    Some((pr.y - b * pr.x, b))
}

/// At the centre: the crossing report of measurement `m`, then waiting.
/// `uncertain`: the measurement rests on a guess (no frame found the disc).
fn report(
    core: &mut Core,
    t: &Tick,
    m: CrossingMeasurement,
    uncertain: bool,
) -> (Phase, StepOutput) {
    core.kept.seq += 1;
    let dr = core.dr_m();
    let report = CrossingReport {
        seq: core.kept.seq,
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
        compass_azimuth_deg: core.kept.measured_compass_deg,
        uncertain,
    };
    core.scratch.last_measurement = Some(m);
    Wait::report(report)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Points every 5 cm from `a` to `b`.
    fn driven(a: Vector2<f64>, b: Vector2<f64>) -> VecDeque<Vector2<f64>> {
        let n = ((b - a).norm() / 0.05).round() as usize;
        (0..=n)
            .map(|k| a + (b - a) * (k as f64 / n as f64))
            .collect()
    }

    #[test]
    fn the_path_driven_gives_the_centreline_ahead_in_the_robot_frame() {
        // Driven east along y = 1 to x = 8; the robot there has turned 20
        // degrees left (toward a branch), so the way on lies 20 degrees to
        // its right: y = -tan(20 deg) x through the robot.
        let trail = driven(Vector2::new(0.0, 1.0), Vector2::new(8.0, 1.0));
        let (p, d) = trail_line(&trail, 5.0).expect("a straight trail");
        assert!((p.y - 1.0).abs() < 1e-9 && p.x > 3.0 && p.x < 8.0, "{p:?}");
        assert!((d - Vector2::new(1.0, 0.0)).norm() < 1e-9, "{d:?}");
        let odom = OdomPose {
            x_m: 8.0,
            y_m: 1.0,
            heading_rad: 20f64.to_radians(),
            session: 1,
        };
        let (a, b) = line_in_robot(&odom, (p, d)).expect("ahead");
        assert!(a.abs() < 1e-9, "{a}");
        assert!((b + 20f64.to_radians().tan()).abs() < 1e-9, "{b}");
        // Facing back along it, the line is not ahead.
        let back = OdomPose {
            heading_rad: std::f64::consts::PI,
            ..odom
        };
        assert_eq!(line_in_robot(&back, (p, d)), None);
    }

    #[test]
    fn a_bent_or_short_trail_gives_no_line() {
        // 2.5 m east, then 2.5 m north: no straight way in.
        let mut trail = driven(Vector2::new(0.0, 0.0), Vector2::new(2.5, 0.0));
        trail.extend(driven(Vector2::new(2.5, 0.0), Vector2::new(2.5, 2.5)));
        assert_eq!(trail_line(&trail, 5.0), None);
        let short = driven(Vector2::new(0.0, 0.0), Vector2::new(2.0, 0.0));
        assert_eq!(trail_line(&short, 5.0), None);
        assert_eq!(trail_line(&VecDeque::new(), 5.0), None);
    }
}
