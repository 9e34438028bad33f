//! [`Scan`]: at the centre of a wide crossing, a look round on the spot
//! before the crossing is reported. On the approach the exits of a wide
//! disc lie beyond the view's sides or range for most of the way (an exit
//! counts only `crossing.beyond_disc_m` beyond the disc); from the centre,
//! turning, every exit passes through the view. The frames' exit regions
//! join the approach's measurement. The look round also sees the disc's
//! edge all round: a circle through it ([`fit_disc`]) gives the centre,
//! which the approach misplaces on a wide disc; the robot drives there, and
//! the exits are measured from it. The centre is the open ground's deepest
//! point ([`clearance_centre`]), or, when the rays show none, the circle
//! through the edge; a centre more than `SECOND_LOOK_M` away is looked round
//! at again once there.

use nalgebra::Vector2;
use serde::{Deserialize, Serialize};
use vtm_shared::payloads::behaviour;

use super::approach::{conclude, straight_on};
use super::{drive, drive_toward, Phase, Toward};
use crate::config::Discless;
use crate::crossing::{clearance_centre, fit_disc, AnalysisParams, CrossingTracker, Ray};
use crate::genav::core::{Core, Tick};
use crate::genav::io::StepOutput;

/// Edge points this near the fitted circle are on it, m.
const FIT_TOL_M: f64 = 0.12;
/// The disc's radius lies in this range, m.
const FIT_RADIUS_M: std::ops::RangeInclusive<f64> = 0.5..=4.0;
/// A fit needs this many edge points on the circle...
const FIT_MIN_POINTS: usize = 20;
/// ...spread round it with no gap wider than this, degrees...
const FIT_MAX_GAP_DEG: f64 = 240.0;
/// ...lying this close to it (sd), m...
const FIT_MAX_SD_M: f64 = 0.2;
/// ...and a centre this near the robot, m.
const FIT_MAX_SHIFT_M: f64 = 3.0;
/// The open ground's deepest point is looked for this far from the robot, m...
const CLEAR_SEARCH_M: f64 = 4.0;
/// ...among this many edge points at least...
const CLEAR_MIN_EDGES: usize = 20;
/// ...and is the centre when it lies this deep at least, m.
const CLEAR_MIN_DEPTH_M: f64 = 0.3;
/// A centre found this far from where the robot looked round is looked
/// round at again from there (once), m.
const SECOND_LOOK_M: f64 = 1.0;
/// A region this far beyond the way-in's half width from the path driven is
/// off it, m.
const TRAIL_CLEARANCE_M: f64 = 0.6;

/// Looking round at the centre of the crossing `tracker` measured on the
/// approach: turned `turned_deg` (odometry, counter-clockwise positive)
/// since `started_ns`, the heading at the last frame `last_heading_rad`,
/// the disc's edge seen so far (`edge`, odometry frame); once turned, the
/// centre fitted to that edge (`centre`), driven to from `turned_at`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Scan {
    pub tracker: Box<CrossingTracker>,
    pub turned_deg: f64,
    pub last_heading_rad: f64,
    pub started_ns: u64,
    #[serde(default)]
    pub edge: Vec<Vector2<f64>>,
    #[serde(default)]
    pub centre: Option<Vector2<f64>>,
    #[serde(default)]
    pub turned_at: Option<Vector2<f64>>,
    /// Every frame's look straight ahead so far (odometry frame).
    #[serde(default)]
    pub rays: Vec<Ray>,
    /// 0 for the first look round at this crossing, 1 for the second.
    #[serde(default)]
    pub round: u32,
}

impl Scan {
    /// Whether the crossing `tracker` measured wants a look round (when
    /// looking round is on): a frame measured its disc at least
    /// `passage.scan_min_disc_m` (the mean over the frames is pulled down by
    /// those that put the centre off it),
    /// or at least `passage.scan_min_disc_ratio` times the way in's width,
    /// or it measures as a dead end and `passage.scan_dead_ends` (a crossing
    /// taken for a dead end turns the exploration back for good).
    pub(crate) fn wanted(core: &Core, tracker: &CrossingTracker) -> bool {
        let p = &core.setup.cfg.passage;
        // Measured once, when a rule below needs it.
        let measured = std::cell::OnceCell::new();
        let measured = || measured.get_or_init(|| tracker.finish(&core.exit_params()));
        let dead_end = || {
            measured()
                .as_ref()
                .is_some_and(|m| m.exits_azimuth_deg.is_empty())
        };
        let wider_than_way_in = || {
            p.scan_min_disc_ratio > 0.0
                && tracker.path_width_m() > 0.0
                && tracker.disc_max_m() >= p.scan_min_disc_ratio * tracker.path_width_m()
        };
        // No frame found the disc, yet exits were measured off the way on:
        // they are seen from a guessed centre.
        let discless = || {
            p.discless == Discless::Scan
                && tracker.centre_frames() == 0
                && measured()
                    .as_ref()
                    .is_some_and(|m| !m.exits_azimuth_deg.is_empty() && !straight_on(core, m))
        };
        p.scan_deg > 0.0
            && (tracker.disc_max_m() >= p.scan_min_disc_m
                || discless()
                || wider_than_way_in()
                || (p.scan_dead_ends && dead_end()))
    }

    /// Starts looking round at `t`, still on the spot.
    pub(crate) fn start(tracker: Box<CrossingTracker>, t: &Tick) -> (Phase, StepOutput) {
        Scan::start_round(tracker, t, 0)
    }

    /// Starts look round number `round` (from 0) at `t`.
    fn start_round(mut tracker: Box<CrossingTracker>, t: &Tick, round: u32) -> (Phase, StepOutput) {
        // The approach's regions of a wide disc are cut by the view's sides
        // and lie between its exits as often as on them: the look round
        // measures the exits alone, each where it crosses the range-limit
        // row whole.
        tracker.clear_regions();
        tracing::info!(
            disc_m = tracker.disc_radius_m(),
            round,
            "wide crossing: looking round at the centre"
        );
        let scan = Scan {
            tracker,
            turned_deg: 0.0,
            last_heading_rad: t.odom.heading_rad,
            started_ns: t.now,
            edge: Vec::new(),
            centre: None,
            turned_at: None,
            rays: Vec::new(),
            round,
        };
        (Phase::Scan(scan), drive(0.0, 0.0, behaviour::TURN))
    }

    pub(crate) fn step(mut self, core: &mut Core, t: &Tick) -> (Phase, StepOutput) {
        if let (Some(c), Some(from)) = (self.centre, self.turned_at) {
            return self.drive_to_centre(core, t, c, from);
        }
        let d = t.odom.heading_rad - self.last_heading_rad;
        self.turned_deg += d.sin().atan2(d.cos()).to_degrees();
        self.last_heading_rad = t.odom.heading_rad;
        self.measure(core, t);
        let p = &core.setup.cfg.passage;
        let limit_s = 3.0 * p.scan_deg.to_radians() / p.scan_radps + 5.0;
        let timed_out = t.now.saturating_sub(self.started_ns) as f64 * 1e-9 > limit_s;
        if self.turned_deg.abs() < p.scan_deg && !timed_out {
            let rate = p.scan_radps;
            return (Phase::Scan(self), drive(0.0, rate, behaviour::TURN));
        }
        if timed_out {
            tracing::warn!(
                turned_deg = self.turned_deg,
                "looking round timed out: reporting what was seen"
            );
        }
        match self.fitted_centre(t) {
            Some(c) => {
                self.centre = Some(c);
                self.turned_at = Some(t.pos());
                self.drive_to_centre(core, t, c, t.pos())
            }
            None => conclude(core, t, &self.tracker, None),
        }
    }

    /// The open ground's deepest point when the rays show one, else the
    /// centre of the circle through the edge seen, when the fit holds.
    fn fitted_centre(&self, t: &Tick) -> Option<Vector2<f64>> {
        if let Some(c) = clearance_centre(&self.rays, CLEAR_SEARCH_M, CLEAR_MIN_EDGES) {
            let holds = c.clearance_m >= CLEAR_MIN_DEPTH_M;
            tracing::info!(
                depth_m = c.clearance_m,
                shift_m = (c.centre - t.pos()).norm(),
                centre_odom = ?(c.centre.x, c.centre.y),
                robot_odom = ?(t.pos().x, t.pos().y),
                edges = c.edges,
                holds,
                "deepest open ground seen looking round"
            );
            if holds {
                return Some(c.centre);
            }
        }
        let f = fit_disc(&self.edge, FIT_RADIUS_M, FIT_TOL_M, FIT_MIN_POINTS)?;
        let shift = (f.centre - t.pos()).norm();
        let holds = f.largest_gap_deg <= FIT_MAX_GAP_DEG
            && f.residual_sd_m <= FIT_MAX_SD_M
            && shift <= FIT_MAX_SHIFT_M;
        tracing::info!(
            radius_m = f.radius_m,
            shift_m = shift,
            sd_m = f.residual_sd_m,
            gap_deg = f.largest_gap_deg,
            points = f.points,
            holds,
            "disc fitted to the edge seen looking round"
        );
        holds.then_some(f.centre)
    }

    /// Drives to the fitted centre `c` (turning toward it on the spot
    /// first), then reports the crossing measured from it.
    fn drive_to_centre(
        self,
        core: &mut Core,
        t: &Tick,
        c: Vector2<f64>,
        from: Vector2<f64>,
    ) -> (Phase, StepOutput) {
        match drive_toward(core, t, c, from, CLEAR_SEARCH_M.max(FIT_MAX_SHIFT_M) + 1.0) {
            Toward::Driving(out) => (Phase::Scan(self), out),
            Toward::There if self.round == 0 && (c - from).norm() > SECOND_LOOK_M => {
                Scan::start_round(self.tracker, t, 1)
            }
            Toward::There => conclude(core, t, &self.tracker, Some(c)),
        }
    }

    /// Analyses `t`'s frame from the spot: the path regions connected to
    /// the ground just ahead (the disc the robot stands in), and where that
    /// ground ends straight ahead.
    fn measure(&mut self, core: &mut Core, t: &Tick) {
        let params = AnalysisParams {
            line_a_m: 0.0,
            line_b: 0.0,
            path_width_m: self.tracker.path_width_m(),
            template_ratio: core.setup.cfg.crossing.centre_template_ratio,
            centre_guess: None,
        };
        let cf = core.analyze_crossing(t.frame, &params);
        // Each exit where it crosses the range-limit row whole; the way in
        // can curve out of `crossing.back_exclusion_deg` within the view's
        // range, and what lies on the path driven is no exit.
        let clear_m = 0.5 * self.tracker.path_width_m() + TRAIL_CLEARANCE_M;
        let mut exits = cf.clone();
        exits.regions.retain(|r| {
            r.whole_on_top && !self.tracker.near_trail(t.odom.to_odom(r.ground), clear_m)
        });
        self.tracker.add_regions(&exits, &t.odom, t.compass);
        if let Some(x) = cf.edge_ahead_m {
            self.edge.push(t.odom.to_odom(Vector2::new(x, 0.0)));
        }
        self.rays.push(Ray {
            from: t.pos(),
            heading_rad: t.odom.heading_rad,
            clear_m: cf.clear_ahead_m,
            edge: cf.ends_ahead,
        });
        if let Some(c) = self.tracker.centre() {
            core.scratch.analysis.centre_robot = Some(t.odom.to_robot(c));
        }
        core.scratch.analysis.crossing = Some(cf);
    }
}
