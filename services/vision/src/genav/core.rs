//! [`Core`]: what a phase step works on, the three kinds of
//! [`super::Genav`]'s state borrowed for one frame (the fixed
//! [`super::setup::Setup`], the [`super::state::Persisted`] state, the
//! [`super::scratch::PerFrame`] scratch), with the helpers the phases
//! share: steering along the path, the odometry intake, the unavailable
//! report.

use nalgebra::Vector2;
use vtm_geom::geometry::azimuth_diff_deg;
use vtm_shared::payloads::behaviour;

use super::io::{CrossingReport, InputFault, SteeringCmd, StepOutput};
use super::phase::Phase;
use super::scratch::PerFrame;
use super::setup::Setup;
use super::state::Persisted;
use crate::color::ColorLut;
use crate::crossing::{
    analyze_frame, clear_along, AnalysisParams, CrossingFrame, ExitParams, OdomPose,
};
use crate::traverse::PathFeatures;

/// One frame as the phases see it: the frame, its time and the sensor values
/// (the odometry already in the continuous frame), and the path features.
pub(crate) struct Tick<'a> {
    pub frame: &'a [u8],
    pub now: u64,
    pub compass: f64,
    pub odom: OdomPose,
    pub feats: PathFeatures,
}

impl Tick<'_> {
    pub fn pos(&self) -> Vector2<f64> {
        self.odom.position()
    }
}

/// What a phase step works on: the three kinds of [`super::Genav`]'s
/// state, borrowed for one frame ([`super::setup::Setup`] fixed,
/// [`super::state::Persisted`] saved across restarts,
/// [`super::scratch::PerFrame`] never saved).
pub(crate) struct Core<'a> {
    pub setup: &'a Setup,
    pub kept: &'a mut Persisted,
    pub scratch: &'a mut PerFrame,
}

/// The colour table in use: the adapted one when adaptive colour learnt
/// one, else the configuration's.
pub(crate) fn lut_in_use<'a>(setup: &'a Setup, adapted: &'a Option<ColorLut>) -> &'a ColorLut {
    adapted.as_ref().unwrap_or(&setup.lut)
}

impl Core<'_> {
    /// What `frame` shows of a crossing, analysed with `params`
    /// ([`analyze_frame`], the colour table in use).
    pub fn analyze_crossing(&mut self, frame: &[u8], params: &AnalysisParams) -> CrossingFrame {
        analyze_frame(
            frame,
            lut_in_use(self.setup, &self.scratch.adapted_lut),
            &self.setup.geo,
            &self.setup.grid,
            params,
            &mut self.scratch.crossing,
        )
    }

    /// The dead-reckoned position, `[east, north]` m.
    pub fn dr_m(&self) -> Vector2<f64> {
        self.kept.dr_m()
    }

    /// Takes one raw odometry pose with the compass: re-anchors it into the
    /// continuous frame, then updates the dead reckoning, the turn rate and
    /// the trail. Returns the continuous pose.
    pub fn take_odometry(&mut self, raw: &OdomPose, compass: f64, now: u64) -> OdomPose {
        // One continuous frame across odometry restarts: what is kept in the
        // odometry frame (trail, crossing centres) stays valid, and a restart
        // is never a jump (no arrival, no dead end, no dead-reckoned leap).
        let (odom, restart) = self.kept.anchor.apply(raw, now);
        if let Some(r) = restart {
            tracing::warn!(
                ?r,
                restarts = self.kept.anchor.restarts(),
                "odometry restarted: re-anchored where the robot was"
            );
            self.scratch.turn_rate.clear();
        }
        self.kept.session = Some(odom.session);
        // Dead reckoning: the forward odometry increment along the compass.
        self.kept
            .dr
            .0
            .update(odom.x_m, odom.y_m, odom.heading_rad, odom.session, compass);
        self.scratch.turn_rate.update(now, odom.heading_rad);
        let pos = odom.position();
        if self
            .kept
            .trail
            .back()
            .is_none_or(|q| (q - pos).norm() > 0.05)
        {
            self.kept.trail.push_back(pos);
            if self.kept.trail.len() > 400 {
                self.kept.trail.pop_front();
            }
        }
        odom
    }

    /// A stop for an unusable input, in `phase`.
    pub fn fault(&mut self, phase: &Phase, f: InputFault) -> StepOutput {
        self.scratch.analysis.mode = behaviour::FAULT;
        StepOutput {
            steering: SteeringCmd::stop(phase.fault_mode()),
            crossing: None,
            fault: Some(f),
        }
    }

    /// Equation (2): reactive path following at up to `max_v`.
    pub fn steer_traverse(&mut self, f: &PathFeatures, max_v: f64, mode: u32) -> SteeringCmd {
        let h = self.setup.geo.height as f64;
        let rows = self
            .scratch
            .trav
            .rows_followed(self.setup.geo.height as u32) as f64;
        self.kept.middle_f.step(f.mean_offset_px, None);
        // Equation (2): v = alpha (h - r), turn = beta * sum_{i=r}^{h} (w/2 - m_i).
        let v = (self.setup.cfg.traverse.alpha_mps_per_row * rows.min(h)).min(max_v);
        let turn =
            (self.setup.cfg.traverse.beta_radps_per_px_row * rows * self.kept.middle_f.value())
                .clamp(
                    -self.setup.cfg.traverse.max_turn_radps,
                    self.setup.cfg.traverse.max_turn_radps,
                );
        SteeringCmd {
            forward_mps: v.max(0.0),
            turn_rate_radps: turn,
            mode,
        }
    }

    /// Path traversing at full speed.
    pub fn traverse_output(&mut self, f: &PathFeatures) -> StepOutput {
        let steering = self.steer_traverse(
            f,
            self.setup.cfg.traverse.max_forward_mps,
            behaviour::TRAVERSE,
        );
        StepOutput {
            steering,
            ..Default::default()
        }
    }

    /// Starts crossing detection afresh (after a crossing or a search).
    pub fn reset_detection(&mut self) {
        self.kept.detect.reset();
        self.kept.middle_f.reset();
    }

    /// The exit-measurement constants of the configuration.
    pub fn exit_params(&self) -> ExitParams {
        self.setup.exit_params()
    }

    /// The far end of the traversed path lies in a cone ahead.
    pub fn path_leads_ahead(&self) -> bool {
        let Some(last) = self.scratch.trav.rows.last() else {
            return false;
        };
        let Some(g) = self.setup.geo.ground(last.middle(), last.v as usize) else {
            return false;
        };
        g.y.abs() <= 0.35 * g.x + 0.3
    }

    /// After turning at a crossing centre to `t`'s heading: is there a path
    /// leading away in front? Either the traversing's rows reach
    /// `passage.exit_check_reach_m` and lead ahead, or the connected path
    /// runs on straight for `passage.exit_check_line_m` along a line within
    /// twice `passage.turn_tolerance_deg` of the heading (a crossing
    /// analysis of the frame). On a wide disc, or beside a wider
    /// neighbour, the rows can follow the disc's rim or that neighbour out
    /// of the view's side while a narrow exit lies ahead.
    pub(crate) fn exit_ahead(&mut self, t: &Tick) -> bool {
        let passage = &self.setup.cfg.passage;
        let (reach, line) = (passage.exit_check_reach_m, passage.exit_check_line_m);
        if t.feats.reach_m >= reach && self.path_leads_ahead() {
            return true;
        }
        let params = AnalysisParams {
            line_a_m: 0.0,
            line_b: 0.0,
            path_width_m: self.kept.detect.path_width(&t.feats),
            template_ratio: self.setup.cfg.crossing.centre_template_ratio,
            centre_guess: None,
        };
        if self.analyze_crossing(t.frame, &params).clear_ahead_m >= line {
            return true;
        }
        let fan_deg = 2.0 * passage.turn_tolerance_deg;
        let (grid, scratch) = (&self.setup.grid, &self.scratch.crossing);
        (1..=fan_deg.ceil() as i32)
            .flat_map(|k| [k, -k])
            .map(|k| (f64::from(k).min(fan_deg)).to_radians().tan())
            .any(|b| clear_along(grid, scratch, 0.0, b) >= line)
    }

    /// A new report of `report`'s crossing without the exit at `target_deg`,
    /// which is flagged unavailable; from `odom` (`None`: where it was).
    pub fn unavailable_report(
        &mut self,
        report: &CrossingReport,
        target_deg: f64,
        now: u64,
        odom: Option<&OdomPose>,
    ) -> CrossingReport {
        self.kept.seq += 1;
        let mut r = report.clone();
        r.seq = self.kept.seq;
        r.time_ns = now;
        if let Some(odom) = odom {
            r.odom = *odom;
            let dr = self.dr_m();
            r.dr_east_m = dr.x;
            r.dr_north_m = dr.y;
        }
        r.exits_azimuth_deg.retain(|a| {
            azimuth_diff_deg(*a, target_deg).abs() > self.setup.cfg.crossing.exit_merge_deg
        });
        r.unavailable_azimuth_deg = Some(target_deg);
        r
    }
}
