//! [`Search`]: the path was lost while traversing or departing: after
//! `lost_frames` standing still, sweep on the spot to either side (around
//! the chosen exit when just leaving a crossing), then turn full circles
//! slowly until the path is found. An exit not found by the search is
//! reported unavailable from the centre ([`super::Return`]).

use nalgebra::Vector2;
use serde::{Deserialize, Serialize};
use vtm_geom::geometry::azimuth_diff_deg;
use vtm_shared::payloads::behaviour;

use super::{drive, stop, Phase, Return, Traverse};
use crate::genav::core::{Core, Tick};
use crate::genav::io::{CrossingReport, InputFault, StepOutput};

/// The crossing the robot is leaving, for the recovery.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Leaving {
    pub report: CrossingReport,
    pub target_deg: f64,
    /// Crossing centre, odometry frame.
    pub centre: Vector2<f64>,
}

/// The search for a lost path: sweeps on the compass, counted as the
/// accumulated counter-clockwise rotation since the search began.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Search {
    /// +1: the path was last seen to the left (counter-clockwise first).
    pub side: f64,
    pub leg: usize,
    pub cycle: u32,
    pub found: u32,
    pub swept_deg: f64,
    pub prev_compass_deg: f64,
    /// Set when lost near the crossing just left with its exit pending.
    pub leaving: Option<Leaving>,
}

impl Search {
    /// The rotation (CCW, degrees from the start) the current cycle's legs turn to.
    fn legs(&self, sweep_deg: f64) -> Vec<f64> {
        match self.cycle {
            0 => vec![self.side * sweep_deg, -self.side * sweep_deg, 0.0],
            c if c % 2 == 1 => vec![self.side * 360.0],
            _ => vec![0.0],
        }
    }

    /// No path in front while traversing or departing: stand still (`resume`
    /// stays the phase) for `lost_frames`, then start a search.
    pub(crate) fn path_lost(
        core: &mut Core,
        resume: Phase,
        t: &Tick,
        leaving: Option<Leaving>,
    ) -> (Phase, StepOutput) {
        core.kept.lost += 1;
        if core.kept.lost < core.setup.cfg.recovery.lost_frames {
            let out = core.fault(&resume, InputFault::NoPath);
            return (resume, out);
        }
        core.kept.lost = 0;
        core.kept.searches += 1;
        let pos = t.pos();
        let leaving = leaving
            .filter(|l| (pos - l.centre).norm() <= core.setup.cfg.recovery.search_near_crossing_m);
        // Near the crossing just left, sweep around the chosen exit.
        let start_off = leaving
            .as_ref()
            .map(|l| -azimuth_diff_deg(l.target_deg, t.compass))
            .unwrap_or(0.0);
        let side = if start_off.abs() > 5.0 {
            start_off.signum()
        } else {
            core.kept.last_side
        };
        tracing::warn!(
            side = if side > 0.0 { "left" } else { "right" },
            near_crossing = leaving.is_some(),
            target = leaving.as_ref().map(|l| l.target_deg),
            "no path in front: searching on the spot"
        );
        let search = Search {
            side,
            leg: 0,
            cycle: 0,
            found: 0,
            // The sweep is around the chosen exit when leaving a crossing,
            // else around the heading where the path was lost.
            swept_deg: -start_off,
            prev_compass_deg: t.compass,
            leaving,
        };
        (Phase::Search(Box::new(search)), stop(behaviour::TURN))
    }

    pub(crate) fn step(mut self: Box<Self>, core: &mut Core, t: &Tick) -> (Phase, StepOutput) {
        let compass = t.compass;
        self.swept_deg -= azimuth_diff_deg(compass, self.prev_compass_deg);
        self.prev_compass_deg = compass;
        let ahead = !core.scratch.trav.rows.is_empty()
            && t.feats.reach_m >= core.setup.cfg.recovery.search_found_reach_m
            && core.path_leads_ahead()
            && self.leaving.as_ref().is_none_or(|l| {
                azimuth_diff_deg(l.target_deg, compass).abs()
                    <= core.setup.cfg.recovery.search_exit_window_deg
            });
        self.found = if ahead { self.found + 1 } else { 0 };
        if self.found >= core.setup.cfg.recovery.search_found_frames {
            tracing::info!(
                azimuth = compass,
                swept = self.swept_deg,
                "path found again: traversing"
            );
            core.reset_detection();
            let next = match &self.leaving {
                Some(l) => Traverse::after_crossing(core, t.now, l.centre),
                None => Traverse::default(),
            };
            let steering = core.steer_traverse(
                &t.feats,
                core.setup.cfg.recovery.search_radps,
                behaviour::TRAVERSE,
            );
            let out = StepOutput {
                steering,
                ..Default::default()
            };
            return (Phase::Traverse(next), out);
        }
        let sweep = core.setup.cfg.recovery.search_sweep_deg;
        let legs = self.legs(sweep);
        let mut err = legs.get(self.leg).copied().unwrap_or(0.0) - self.swept_deg;
        if err.abs() <= core.setup.cfg.passage.turn_tolerance_deg + 1.0 {
            self.leg += 1;
            if self.leg >= legs.len() {
                if let Some(l) = self.leaving.take() {
                    tracing::info!(
                        azimuth = l.target_deg,
                        "exit not found by the search: back to the centre to report it unavailable"
                    );
                    let back = Return {
                        report: l.report,
                        target_deg: l.target_deg,
                        start: t.pos(),
                    };
                    return (Phase::Return(back), stop(behaviour::APPROACH));
                }
                self.cycle += 1;
                self.leg = 0;
                tracing::warn!(
                    cycle = self.cycle,
                    azimuth = compass,
                    "path not found by the search: turning on, slowly, a full circle"
                );
            }
            let legs = self.legs(sweep);
            err = legs[self.leg.min(legs.len() - 1)] - self.swept_deg;
        }
        let mag = (core.setup.cfg.passage.turn_gain_radps_per_deg * err.abs()).clamp(
            core.setup.cfg.passage.turn_min_radps,
            core.setup
                .cfg
                .recovery
                .search_radps
                .max(core.setup.cfg.passage.turn_min_radps),
        );
        let rate = err.signum() * mag;
        (Phase::Search(self), drive(0.0, rate, behaviour::TURN))
    }
}
