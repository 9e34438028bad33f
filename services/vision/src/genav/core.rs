//! [`Core`]: what every phase of [`super::Genav`] reads and updates (the
//! configuration, the view geometry, the colour table, the path traversal of
//! the frame, the path filters and crossing detection, the report counter,
//! the dead reckoning and the odometry trail), with the helpers the phases
//! share: steering along the path, the input checks, the odometry intake.

use nalgebra::Vector2;
use std::collections::VecDeque;
use vtm_geom::geometry::{azimuth_diff_deg, wrap_pi, DeadReckoner};
use vtm_geom::CameraModel;
use vtm_shared::payloads::behaviour;

use super::io::{CrossingReport, FrameAnalysis, InputFault, SteeringCmd, StepOutput};
use super::phase::{Detection, Leaving, Phase};
use crate::adapt::ColorAdapter;
use crate::anchor::OdomAnchor;
use crate::color::ColorLut;
use crate::config::VisionConfig;
use crate::crossing::{
    periphery_pixels, CrossingMeasurement, ExitParams, GroundGrid, OdomPose, Scratch,
};
use crate::filter::AdaptiveFilter2;
use crate::traverse::{traversed_rows, PathFeatures, Traversal, ViewGeometry};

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

/// The odometry turn rate over the last ~0.3 s (the compass is too noisy
/// frame to frame): a turn is settled only when it is small.
#[derive(Debug, Clone)]
pub(crate) struct TurnRate {
    /// Recent odometry headings (time ns, rad).
    hist: VecDeque<(u64, f64)>,
    /// Degrees/s (infinite: unknown).
    pub degps: f64,
}

impl Default for TurnRate {
    fn default() -> Self {
        TurnRate {
            hist: VecDeque::new(),
            degps: f64::INFINITY,
        }
    }
}

impl TurnRate {
    pub fn clear(&mut self) {
        *self = TurnRate::default();
    }

    fn update(&mut self, now: u64, heading_rad: f64) {
        if self.hist.back().is_some_and(|b| b.0 > now) {
            self.hist.clear();
        }
        self.hist.push_back((now, heading_rad));
        while self.hist.len() > 64 || self.hist.get(1).is_some_and(|e| now - e.0 >= 300_000_000) {
            self.hist.pop_front();
        }
        self.degps = match self.hist.front() {
            Some(&(t0, h0)) if now - t0 >= 200_000_000 => {
                wrap_pi(heading_rad - h0).to_degrees() / ((now - t0) as f64 * 1e-9)
            }
            _ => f64::INFINITY,
        };
    }
}

/// The pixels `(u, v)` of the plausibility sample: each is read with its
/// right neighbour.
fn plausibility_samples(w: usize, h: usize) -> impl Iterator<Item = (usize, usize)> {
    (8..h)
        .step_by(24)
        .flat_map(move |v| (8..w.saturating_sub(1)).step_by(24).map(move |u| (u, v)))
}

/// The state every phase shares. See the module documentation.
pub(crate) struct Core {
    pub cfg: VisionConfig,
    pub geo: ViewGeometry,
    pub grid: GroundGrid,
    pub lut: ColorLut,
    pub scratch: Scratch,
    pub trav: Traversal,
    /// The width filter and the crossing-detection counters.
    pub detect: Detection,
    pub middle_f: AdaptiveFilter2,
    pub seq: u64,
    pub trail: VecDeque<Vector2<f64>>,
    pub session: Option<u32>,
    pub analysis: FrameAnalysis,
    pub adapter: Option<ColorAdapter>,
    pub frames: u64,
    pub last_measurement: Option<CrossingMeasurement>,
    /// Compass-aided dead reckoning on the continuous odometry.
    pub dr: DeadReckoner,
    pub measured_compass_deg: f64,
    /// Consecutive frames without a path while traversing or departing.
    pub lost: u32,
    /// Side the path was last seen on (+1 left, -1 right).
    pub last_side: f64,
    /// The crossing left last (cleared when a new one is approached).
    pub last_departure: Option<Leaving>,
    pub turn_rate: TurnRate,
    pub searches: u64,
    /// Raw odometry to one continuous frame across odometry restarts.
    pub anchor: OdomAnchor,
    /// Where the last approach ended without a crossing to report
    /// (odometry frame).
    pub unconfirmed: Option<Vector2<f64>>,
}

impl Core {
    pub fn new(cfg: VisionConfig, camera: CameraModel) -> Core {
        let geo = ViewGeometry::new(&camera, cfg.traverse.max_range_m);
        let grid = GroundGrid::new(&camera, &geo);
        let lut = ColorLut::compile(&cfg.colour.path_hsv, &cfg.colour.base_hsv);
        let adapter = cfg.colour.adaptive_color.then(|| ColorAdapter::new(&cfg));
        Core {
            detect: Detection::new(&cfg),
            middle_f: AdaptiveFilter2::new(
                cfg.traverse.middle_process_noise,
                25.0,
                cfg.traverse.filter_adapt_rate,
            ),
            cfg,
            geo,
            grid,
            lut,
            scratch: Scratch::default(),
            trav: Traversal::default(),
            seq: 0,
            trail: VecDeque::new(),
            session: None,
            analysis: FrameAnalysis::default(),
            adapter,
            frames: 0,
            last_measurement: None,
            dr: DeadReckoner::new(),
            measured_compass_deg: 0.0,
            lost: 0,
            last_side: 1.0,
            last_departure: None,
            turn_rate: TurnRate::default(),
            searches: 0,
            anchor: OdomAnchor::new(),
            unconfirmed: None,
        }
    }

    /// The dead-reckoned position, `[east, north]` m.
    pub fn dr_m(&self) -> Vector2<f64> {
        self.dr.position()
    }

    /// Takes one raw odometry pose with the compass: re-anchors it into the
    /// continuous frame, then updates the dead reckoning, the turn rate and
    /// the trail. Returns the continuous pose.
    pub fn take_odometry(&mut self, raw: &OdomPose, compass: f64, now: u64) -> OdomPose {
        // One continuous frame across odometry restarts: what is kept in the
        // odometry frame (trail, crossing centres) stays valid, and a restart
        // is never a jump (no arrival, no dead end, no dead-reckoned leap).
        let (odom, restart) = self.anchor.apply(raw, now);
        if let Some(r) = restart {
            tracing::warn!(
                ?r,
                restarts = self.anchor.restarts(),
                "odometry restarted: re-anchored where the robot was"
            );
            self.turn_rate.clear();
        }
        self.session = Some(odom.session);
        // Dead reckoning: the forward odometry increment along the compass.
        self.dr
            .update(odom.x_m, odom.y_m, odom.heading_rad, odom.session, compass);
        self.turn_rate.update(now, odom.heading_rad);
        let pos = odom.position();
        if self.trail.back().is_none_or(|q| (q - pos).norm() > 0.05) {
            self.trail.push_back(pos);
            if self.trail.len() > 400 {
                self.trail.pop_front();
            }
        }
        odom
    }

    /// A stop for an unusable input, in `phase`.
    pub fn fault(&mut self, phase: &Phase, f: InputFault) -> StepOutput {
        self.analysis.mode = behaviour::FAULT;
        StepOutput {
            steering: SteeringCmd::stop(phase.fault_mode()),
            crossing: None,
            fault: Some(f),
        }
    }

    /// Every pixel a step may read, as indices `v * width + u`, sorted and
    /// deduplicated: the plausibility sample, the rows traversal may visit,
    /// the ground grid's samples and the crossing periphery.
    pub fn pixels_read(&self) -> Vec<u32> {
        let (w, h) = (self.geo.width, self.geo.height);
        let mut px: Vec<usize> = plausibility_samples(w, h)
            .flat_map(|(u, v)| [v * w + u, v * w + u + 1])
            .collect();
        for v in traversed_rows(&self.geo, self.cfg.traverse.row_step_px) {
            px.extend(v * w..(v + 1) * w);
        }
        px.extend(self.grid.sample_pixels());
        px.extend(
            periphery_pixels(w, h, self.geo.top_row)
                .into_iter()
                .map(|(u, v)| v * w + u),
        );
        px.retain(|&i| i < w * h);
        px.sort_unstable();
        px.dedup();
        px.into_iter().map(|i| i as u32).collect()
    }

    /// Cheap whole-frame plausibility on a sparse sample.
    pub fn plausibility(&self, frame: &[u8]) -> Option<InputFault> {
        let (w, h) = (self.geo.width, self.geo.height);
        let mut sum = 0u64;
        let mut diff = 0u64;
        let mut n = 0u64;
        for (u, v) in plausibility_samples(w, h) {
            let i = (v * w + u) * 3;
            let (a, b) = (&frame[i..i + 3], &frame[i + 3..i + 6]);
            sum += a.iter().map(|&x| x as u64).sum::<u64>();
            diff += a
                .iter()
                .zip(b)
                .map(|(&x, &y)| (x as i32 - y as i32).unsigned_abs() as u64)
                .sum::<u64>();
            n += 3;
        }
        if n == 0 {
            return None;
        }
        let mean = sum as f64 / n as f64;
        let nd = diff as f64 / n as f64;
        if mean < 12.0 {
            Some(InputFault::Dark { mean })
        } else if mean > 243.0 {
            Some(InputFault::Saturated { mean })
        } else if nd > 60.0 {
            Some(InputFault::Noise { neighbour_diff: nd })
        } else {
            None
        }
    }

    /// Equation (2): reactive path following at up to `max_v`.
    pub fn steer_traverse(&mut self, f: &PathFeatures, max_v: f64, mode: u32) -> SteeringCmd {
        let h = self.geo.height as f64;
        let rows = self.trav.rows_followed(self.geo.height as u32) as f64;
        self.middle_f.step(f.mean_offset_px, None);
        // Equation (2): v = alpha (h - r), turn = beta * sum_{i=r}^{h} (w/2 - m_i).
        let v = (self.cfg.traverse.alpha_mps_per_row * rows.min(h)).min(max_v);
        let turn = (self.cfg.traverse.beta_radps_per_px_row * rows * self.middle_f.value()).clamp(
            -self.cfg.traverse.max_turn_radps,
            self.cfg.traverse.max_turn_radps,
        );
        SteeringCmd {
            forward_mps: v.max(0.0),
            turn_rate_radps: turn,
            mode,
        }
    }

    /// Path traversing at full speed.
    pub fn traverse_output(&mut self, f: &PathFeatures) -> StepOutput {
        let steering =
            self.steer_traverse(f, self.cfg.traverse.max_forward_mps, behaviour::TRAVERSE);
        StepOutput {
            steering,
            ..Default::default()
        }
    }

    /// Starts crossing detection afresh (after a crossing or a search).
    pub fn reset_detection(&mut self) {
        self.detect.reset();
        self.middle_f.reset();
    }

    /// The exit-measurement constants of the configuration.
    pub fn exit_params(&self) -> ExitParams {
        ExitParams {
            back_exclusion_deg: self.cfg.crossing.back_exclusion_deg,
            merge_deg: self.cfg.crossing.exit_merge_deg,
            min_frames: self.cfg.crossing.exit_min_frames,
            base_min_area_m2: self.cfg.crossing.base_min_area_m2,
            base_min_frame_ratio: self.cfg.crossing.base_min_frame_ratio,
            beyond_disc_m: self.cfg.crossing.beyond_disc_m,
            line_min_spread_m: self.cfg.crossing.line_min_spread_m,
            line_max_scatter_m: self.cfg.crossing.line_max_scatter_m,
            line_max_disagreement_deg: self.cfg.crossing.line_max_disagreement_deg,
        }
    }

    /// The far end of the traversed path lies in a cone ahead.
    pub fn path_leads_ahead(&self) -> bool {
        let Some(last) = self.trav.rows.last() else {
            return false;
        };
        let Some(g) = self.geo.ground(last.middle(), last.v as usize) else {
            return false;
        };
        g.y.abs() <= 0.35 * g.x + 0.3
    }

    /// After turning at a crossing centre: is there a path leading away in front?
    pub fn exit_ahead(&self, f: &PathFeatures) -> bool {
        f.reach_m >= self.cfg.passage.exit_check_reach_m && self.path_leads_ahead()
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
        self.seq += 1;
        let mut r = report.clone();
        r.seq = self.seq;
        r.time_ns = now;
        if let Some(odom) = odom {
            r.odom = *odom;
            let dr = self.dr_m();
            r.dr_east_m = dr.x;
            r.dr_north_m = dr.y;
        }
        r.exits_azimuth_deg
            .retain(|a| azimuth_diff_deg(*a, target_deg).abs() > self.cfg.crossing.exit_merge_deg);
        r.unavailable_azimuth_deg = Some(target_deg);
        r
    }
}
