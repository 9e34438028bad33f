//! [`Genav`]: the whole GeNav behaviour (paper, section 3) as a pure state
//! machine: path traversing, crossing recognition, crossing passage.
//! No I/O and no clock: each [`Genav::step`] gets one frame and the latest
//! sensor values with the time.

use nalgebra::Vector2;
use std::collections::VecDeque;
use vtm_shared::payloads::behaviour;
use vtm_world::geometry::{azimuth_diff_deg, wrap_deg};
use vtm_world::CameraModel;

use crate::adapt::ColorAdapter;
use crate::color::ColorLut;
use crate::config::VisionConfig;
use crate::crossing::{
    analyze_frame, AnalysisParams, CrossingFrame, CrossingMeasurement, CrossingTracker, ExitParams,
    GroundGrid, OdomPose, Scratch,
};
use crate::filter::AdaptiveFilter2;
use crate::traverse::{features, traverse, PathFeatures, Traversal, ViewGeometry};

/// The explorer's answer to a crossing report.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Decision {
    /// Leave the crossing reported as `seq` by `azimuth_deg`.
    Exit { seq: u64, azimuth_deg: f64 },
    /// Exploration is complete: stop.
    Complete { seq: u64 },
}

/// The sensor values that go with one frame.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct StepInput {
    /// Launch time of the frame, ns.
    pub now_ns: u64,
    /// The latest compass azimuth, `None` when the compass is silent or invalid.
    pub compass_deg: Option<f64>,
    /// The latest odometry pose, `None` when odometry is missing.
    pub odom: Option<OdomPose>,
}

/// A velocity command.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SteeringCmd {
    pub forward_mps: f64,
    /// Counter-clockwise positive.
    pub turn_rate_radps: f64,
    /// One of `vtm_shared::payloads::behaviour`.
    pub mode: u32,
}

impl SteeringCmd {
    pub fn stop(mode: u32) -> Self {
        SteeringCmd {
            forward_mps: 0.0,
            turn_rate_radps: 0.0,
            mode,
        }
    }
}

/// A crossing description for the explorer.
#[derive(Debug, Clone, PartialEq)]
pub struct CrossingReport {
    /// Counts reports of this Genav, from 1.
    pub seq: u64,
    pub time_ns: u64,
    /// Exits, degrees clockwise from north, excluding the way back.
    pub exits_azimuth_deg: Vec<f64>,
    /// Azimuth (seen from the crossing) of the path the robot arrived by.
    pub entry_azimuth_deg: Option<f64>,
    pub base_seen: bool,
    pub dead_end: bool,
    /// The exit the robot was sent to but could not find.
    pub unavailable_azimuth_deg: Option<f64>,
    /// Odometry pose at the crossing centre.
    pub odom: OdomPose,
    /// Dead-reckoned position of the crossing centre, `[east, north]` m from
    /// where this Genav started: odometry distance increments along the compass.
    pub dr_east_m: f64,
    pub dr_north_m: f64,
    /// Compass azimuth when the exits were last measured, degrees.
    pub compass_azimuth_deg: f64,
}

/// Why a frame could not be used; the output is then a stop.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum InputFault {
    /// The frame does not have `width * height * 3` bytes.
    FrameSize { got: usize, want: usize },
    /// Almost black frame (mean brightness given).
    Dark { mean: f64 },
    /// Almost white frame.
    Saturated { mean: f64 },
    /// Pixel noise without image structure (mean neighbour difference given).
    Noise { neighbour_diff: f64 },
    /// No path in front of the robot.
    NoPath,
    /// No compass reading.
    CompassSilent,
    /// No odometry.
    OdometryMissing,
}

impl std::fmt::Display for InputFault {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            InputFault::FrameSize { got, want } => write!(
                f,
                "frame has {got} bytes, expected {want} (640x480 RGB8): check the camera format"
            ),
            InputFault::Dark { mean } => {
                write!(f, "frame is black (mean {mean:.1}): camera covered or off?")
            }
            InputFault::Saturated { mean } => {
                write!(f, "frame is white (mean {mean:.1}): overexposed?")
            }
            InputFault::Noise { neighbour_diff } => write!(
                f,
                "frame is noise (neighbour difference {neighbour_diff:.1}): camera signal broken?"
            ),
            InputFault::NoPath => write!(f, "no path colour in front of the robot: stopped"),
            InputFault::CompassSilent => write!(f, "no compass reading: stopped until it is back"),
            InputFault::OdometryMissing => write!(f, "no odometry: stopped until it is back"),
        }
    }
}

/// The result of one step.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct StepOutput {
    pub steering: SteeringCmd,
    /// A new crossing report to send (then re-send [`Genav::pending_report`] until decided).
    pub crossing: Option<CrossingReport>,
    /// Set when the input was unusable and the robot was stopped.
    pub fault: Option<InputFault>,
}

/// What the last frame showed, for debugging pictures ([`crate::annotate`]).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct FrameAnalysis {
    pub traversal: Traversal,
    pub features: PathFeatures,
    pub crossing: Option<CrossingFrame>,
    /// Current crossing centre estimate, robot frame.
    pub centre_robot: Option<Vector2<f64>>,
    /// Exits of the last report, as bearings relative to the heading (degrees, CCW positive).
    pub exit_bearings_deg: Vec<f64>,
    pub mode: u32,
}

#[derive(Debug, Clone)]
enum State {
    Traverse {
        inhibit_until_ns: u64,
        inhibit_centre: Option<Vector2<f64>>,
    },
    Approach {
        tracker: Box<CrossingTracker>,
        start: Vector2<f64>,
        measuring: bool,
    },
    Wait {
        report: CrossingReport,
    },
    Turn {
        target_deg: f64,
        started_ns: Option<u64>,
        settle: u32,
        report: CrossingReport,
    },
    Depart {
        start: Vector2<f64>,
        centre: Vector2<f64>,
        target_deg: f64,
        report: CrossingReport,
    },
    /// The path was lost: rotate on the spot to find it again.
    Search(Box<Search>),
    /// The chosen exit was not found after leaving the centre: drive back to
    /// the centre, then report it unavailable.
    Return {
        report: CrossingReport,
        target_deg: f64,
        start: Vector2<f64>,
    },
    Complete,
}

/// The crossing the robot is leaving, for the recovery.
#[derive(Debug, Clone)]
struct Leaving {
    report: CrossingReport,
    target_deg: f64,
    /// Crossing centre, odometry frame.
    centre: Vector2<f64>,
}

/// The search for a lost path: sweeps on the compass, counted as the
/// accumulated counter-clockwise rotation since the search began.
#[derive(Debug, Clone)]
struct Search {
    /// +1: the path was last seen to the left (counter-clockwise first).
    side: f64,
    leg: usize,
    cycle: u32,
    found: u32,
    swept_deg: f64,
    prev_compass_deg: f64,
    /// Set when lost near the crossing just left with its exit pending.
    leaving: Option<Leaving>,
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
}

/// The GeNav behaviour. See the crate documentation.
pub struct Genav {
    cfg: VisionConfig,
    geo: ViewGeometry,
    grid: GroundGrid,
    lut: ColorLut,
    scratch: Scratch,
    trav: Traversal,
    width_f: AdaptiveFilter2,
    middle_f: AdaptiveFilter2,
    departures: u32,
    ends: u32,
    state: State,
    seq: u64,
    trail: VecDeque<Vector2<f64>>,
    session: Option<u32>,
    analysis: FrameAnalysis,
    adapter: Option<ColorAdapter>,
    frames: u64,
    last_measurement: Option<CrossingMeasurement>,
    /// Dead reckoning: last odometry pose used and the position so far.
    dr_last: Option<OdomPose>,
    dr: Vector2<f64>,
    measured_compass_deg: f64,
    /// Consecutive frames without a path while traversing or departing.
    lost: u32,
    /// Side the path was last seen on (+1 left, -1 right).
    last_side: f64,
    /// The crossing left last (cleared when a new one is approached).
    last_departure: Option<Leaving>,
    /// Recent odometry headings (time ns, rad) for the turn-rate estimate.
    heading_hist: VecDeque<(u64, f64)>,
    /// Odometry turn rate over the last ~0.3 s, degrees/s (infinite: unknown).
    turn_rate_degps: f64,
    searches: u64,
}

impl Genav {
    /// Builds the behaviour; `cfg` should have passed [`VisionConfig::validate`].
    pub fn new(cfg: VisionConfig, camera: CameraModel) -> Genav {
        let geo = ViewGeometry::new(&camera, cfg.max_range_m);
        let grid = GroundGrid::new(&camera, &geo);
        let lut = ColorLut::compile(&cfg.path_hsv, &cfg.base_hsv);
        let adapter = cfg.adaptive_color.then(|| ColorAdapter::new(&cfg));
        Genav {
            width_f: AdaptiveFilter2::new(cfg.width_process_noise, 0.01, cfg.filter_adapt_rate),
            middle_f: AdaptiveFilter2::new(cfg.middle_process_noise, 25.0, cfg.filter_adapt_rate),
            cfg,
            geo,
            grid,
            lut,
            scratch: Scratch::default(),
            trav: Traversal::default(),
            departures: 0,
            ends: 0,
            state: State::Traverse {
                inhibit_until_ns: 0,
                inhibit_centre: None,
            },
            seq: 0,
            trail: VecDeque::new(),
            session: None,
            analysis: FrameAnalysis::default(),
            adapter,
            frames: 0,
            last_measurement: None,
            dr_last: None,
            dr: Vector2::zeros(),
            measured_compass_deg: 0.0,
            lost: 0,
            last_side: 1.0,
            last_departure: None,
            heading_hist: VecDeque::new(),
            turn_rate_degps: f64::INFINITY,
            searches: 0,
        }
    }

    pub fn config(&self) -> &VisionConfig {
        &self.cfg
    }

    /// The colour table in use.
    pub fn lut(&self) -> &ColorLut {
        &self.lut
    }

    pub fn geometry(&self) -> &ViewGeometry {
        &self.geo
    }

    /// What the last frame showed.
    pub fn analysis(&self) -> &FrameAnalysis {
        &self.analysis
    }

    /// The report waiting for a decision (re-send it until one arrives).
    pub fn pending_report(&self) -> Option<&CrossingReport> {
        match &self.state {
            State::Wait { report } => Some(report),
            _ => None,
        }
    }

    /// The last crossing measurement (for the harness and debugging).
    pub fn last_measurement(&self) -> Option<&CrossingMeasurement> {
        self.last_measurement.as_ref()
    }

    /// The behaviour mode now (one of `behaviour`).
    pub fn mode(&self) -> u32 {
        match self.state {
            State::Traverse { .. } => behaviour::TRAVERSE,
            State::Approach { .. } => behaviour::APPROACH,
            State::Wait { .. } => behaviour::WAIT_DECISION,
            State::Turn { .. } => behaviour::TURN,
            State::Depart { .. } => behaviour::DEPART,
            State::Search(_) => behaviour::TURN,
            State::Return { .. } => behaviour::APPROACH,
            State::Complete => behaviour::COMPLETE,
        }
    }

    /// Whether the robot is searching for a lost path.
    pub fn searching(&self) -> bool {
        matches!(self.state, State::Search(_))
    }

    /// How many searches for a lost path have started.
    pub fn searches(&self) -> u64 {
        self.searches
    }

    /// Takes the explorer's decision. Decisions for another report than the
    /// pending one (duplicates, stale re-sends) are ignored.
    pub fn on_decision(&mut self, d: &Decision) {
        let State::Wait { report } = &self.state else {
            return;
        };
        match *d {
            Decision::Exit { seq, azimuth_deg } if seq == report.seq && azimuth_deg.is_finite() => {
                self.state = State::Turn {
                    target_deg: wrap_deg(azimuth_deg),
                    started_ns: None,
                    settle: 0,
                    report: report.clone(),
                };
            }
            Decision::Complete { seq } if seq == report.seq => self.state = State::Complete,
            _ => {}
        }
    }

    fn fault(&mut self, f: InputFault) -> StepOutput {
        self.analysis.mode = behaviour::FAULT;
        let mode = match self.state {
            State::Wait { .. } => behaviour::WAIT_DECISION,
            State::Complete => behaviour::COMPLETE,
            _ => behaviour::FAULT,
        };
        StepOutput {
            steering: SteeringCmd::stop(mode),
            crossing: None,
            fault: Some(f),
        }
    }

    /// Cheap whole-frame plausibility on a sparse sample.
    fn plausibility(&self, frame: &[u8]) -> Option<InputFault> {
        let (w, h) = (self.geo.width, self.geo.height);
        let mut sum = 0u64;
        let mut diff = 0u64;
        let mut n = 0u64;
        for v in (8..h).step_by(24) {
            for u in (8..w - 1).step_by(24) {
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

    fn steer_traverse(&mut self, f: &PathFeatures, max_v: f64, mode: u32) -> SteeringCmd {
        let h = self.geo.height as f64;
        let rows = self.trav.rows_followed(self.geo.height as u32) as f64;
        self.middle_f.step(f.mean_offset_px, None);
        // Equation (2): v = alpha (h - r), turn = beta * sum_{i=r}^{h} (w/2 - m_i).
        let v = (self.cfg.alpha_mps_per_row * rows.min(h)).min(max_v);
        let turn = (self.cfg.beta_radps_per_px_row * rows * self.middle_f.value())
            .clamp(-self.cfg.max_turn_radps, self.cfg.max_turn_radps);
        SteeringCmd {
            forward_mps: v.max(0.0),
            turn_rate_radps: turn,
            mode,
        }
    }

    fn path_width(&self, f: &PathFeatures) -> f64 {
        let w = if self.width_f.updates() >= 3 {
            self.width_f.value()
        } else {
            f.median_width_m
        };
        if w.is_finite() {
            w.clamp(0.8, 3.0)
        } else {
            1.5
        }
    }

    fn reset_detection(&mut self) {
        self.width_f.reset();
        self.middle_f.reset();
        self.departures = 0;
        self.ends = 0;
    }

    /// One camera frame with the latest sensor values.
    pub fn step(&mut self, frame: &[u8], inp: &StepInput) -> StepOutput {
        self.frames += 1;
        let want = self.geo.width * self.geo.height * 3;
        if frame.len() != want || self.geo.width < 16 || self.geo.height < 16 {
            return self.fault(InputFault::FrameSize {
                got: frame.len(),
                want,
            });
        }
        if let Some(f) = self.plausibility(frame) {
            return self.fault(f);
        }
        if matches!(self.state, State::Complete) {
            return StepOutput {
                steering: SteeringCmd::stop(behaviour::COMPLETE),
                ..Default::default()
            };
        }
        let Some(compass) = inp.compass_deg.filter(|c| c.is_finite()) else {
            return self.fault(InputFault::CompassSilent);
        };
        let Some(odom) = inp
            .odom
            .filter(|o| o.x_m.is_finite() && o.y_m.is_finite() && o.heading_rad.is_finite())
        else {
            return self.fault(InputFault::OdometryMissing);
        };
        if self.session != Some(odom.session) {
            if self.session.is_some() {
                tracing::warn!(
                    session = odom.session,
                    "odometry restarted: crossing tracking reset"
                );
                self.trail.clear();
                self.last_departure = None;
                self.heading_hist.clear();
                if matches!(
                    self.state,
                    State::Approach { .. } | State::Depart { .. } | State::Return { .. }
                ) {
                    self.state = State::Traverse {
                        inhibit_until_ns: 0,
                        inhibit_centre: None,
                    };
                    self.reset_detection();
                }
            }
            self.session = Some(odom.session);
        }
        // Dead reckoning: the forward odometry increment along the compass.
        if let Some(last) = self.dr_last.filter(|l| l.session == odom.session) {
            let d = odom.position() - last.position();
            let fwd = d.x * last.heading_rad.cos() + d.y * last.heading_rad.sin();
            if fwd.is_finite() && fwd.abs() < 5.0 {
                let az = compass.to_radians();
                self.dr += Vector2::new(az.sin(), az.cos()) * fwd;
            }
        }
        self.dr_last = Some(odom);
        // Turn rate on odometry over the last 0.3 s or more (the compass is too
        // noisy frame to frame): the turn is settled only when it is small.
        let now = inp.now_ns;
        if self.heading_hist.back().is_some_and(|b| b.0 > now) {
            self.heading_hist.clear();
        }
        self.heading_hist.push_back((now, odom.heading_rad));
        while self.heading_hist.len() > 64
            || self
                .heading_hist
                .get(1)
                .is_some_and(|e| now - e.0 >= 300_000_000)
        {
            self.heading_hist.pop_front();
        }
        self.turn_rate_degps = match self.heading_hist.front() {
            Some(&(t0, h0)) if now - t0 >= 200_000_000 => {
                vtm_world::geometry::wrap_pi(odom.heading_rad - h0).to_degrees()
                    / ((now - t0) as f64 * 1e-9)
            }
            _ => f64::INFINITY,
        };
        let pos = odom.position();
        if self.trail.back().is_none_or(|q| (q - pos).norm() > 0.05) {
            self.trail.push_back(pos);
            if self.trail.len() > 400 {
                self.trail.pop_front();
            }
        }

        let mut trav = std::mem::take(&mut self.trav);
        traverse(
            frame,
            &self.lut,
            &self.geo,
            self.cfg.row_step_px,
            self.cfg.min_width_px,
            self.cfg.boundary_gap_px,
            self.cfg.min_bottom_path_px,
            &mut trav,
        );
        self.trav = trav;
        let feats = features(&self.trav, &self.geo);
        self.analysis.traversal.clone_from(&self.trav);
        self.analysis.features = feats;
        self.analysis.crossing = None;
        self.analysis.centre_robot = None;

        let out = self.run_state(frame, inp.now_ns, compass, &odom, &feats);
        self.analysis.mode = out.steering.mode;
        if let Some(r) = &out.crossing {
            self.analysis.exit_bearings_deg = r
                .exits_azimuth_deg
                .iter()
                .map(|a| azimuth_diff_deg(compass, *a))
                .collect();
        }
        out
    }

    fn run_state(
        &mut self,
        frame: &[u8],
        now: u64,
        compass: f64,
        odom: &OdomPose,
        feats: &PathFeatures,
    ) -> StepOutput {
        let pos = odom.position();
        let state = std::mem::replace(&mut self.state, State::Complete);
        let (next, out) = match state {
            State::Traverse {
                inhibit_until_ns,
                inhibit_centre,
            } => {
                if self.trav.rows.is_empty() {
                    let leaving = self.last_departure.clone();
                    return self.path_lost(
                        State::Traverse {
                            inhibit_until_ns,
                            inhibit_centre,
                        },
                        compass,
                        pos,
                        leaving,
                    );
                }
                self.lost = 0;
                if feats.mean_offset_px.abs() > 20.0 {
                    self.last_side = feats.mean_offset_px.signum();
                }
                if let Some(a) = self.adapter.as_mut() {
                    if let Some(lut) = a.observe(frame, &self.trav, &self.geo) {
                        self.lut = lut;
                    }
                }
                let inhibited = now < inhibit_until_ns
                    || inhibit_centre.is_some_and(|c| (pos - c).norm() < self.cfg.inhibit_m);
                let armed = !inhibited && self.width_f.updates() >= self.cfg.arm_frames;
                // The widest row against the predicted (filtered typical) width.
                let z = feats.width_m;
                let pred = self.width_f.predict_value();
                let gate =
                    (self.cfg.width_departure_ratio * pred).max(self.cfg.width_departure_min_m);
                let departs = armed && z.is_finite() && z - pred > gate;
                if departs {
                    self.departures += 1;
                } else {
                    self.departures = 0;
                    if feats.median_width_m.is_finite() {
                        self.width_f.step(feats.median_width_m, None);
                    }
                }
                tracing::trace!(
                    now_s = now as f64 * 1e-9,
                    x = pos.x,
                    y = pos.y,
                    z,
                    pred,
                    gate,
                    armed,
                    departures = self.departures,
                    reach = feats.reach_m,
                    ends_inside = feats.ends_inside,
                    rows = self.trav.rows.len(),
                    "traverse"
                );
                let ends = armed
                    && feats.ends_inside
                    && feats.reach_m < self.geo.far_m - self.cfg.end_margin_m;
                self.ends = if ends { self.ends + 1 } else { 0 };
                if self.departures >= self.cfg.departure_frames || self.ends >= self.cfg.end_frames
                {
                    let w = self.path_width(feats);
                    let mut tracker = CrossingTracker::new(self.trail.iter().copied());
                    let fx = if self.ends >= self.cfg.end_frames {
                        feats.reach_m - 0.75 * w
                    } else {
                        self.geo.far_m.min(feats.reach_m + 1.0) - 0.5
                    };
                    let (a, b) = if feats.line_ok {
                        (feats.line_a_m, feats.line_b)
                    } else {
                        (0.0, 0.0)
                    };
                    tracker.set_fallback_centre(odom.to_odom(Vector2::new(fx, a + b * fx)), w);
                    tracing::debug!(
                        departures = self.departures,
                        ends = self.ends,
                        "crossing detected"
                    );
                    self.last_departure = None;
                    let st = State::Approach {
                        tracker: Box::new(tracker),
                        start: pos,
                        measuring: true,
                    };
                    self.state = st;
                    return self.run_state(frame, now, compass, odom, feats);
                }
                let steer =
                    self.steer_traverse(feats, self.cfg.max_forward_mps, behaviour::TRAVERSE);
                (
                    State::Traverse {
                        inhibit_until_ns,
                        inhibit_centre,
                    },
                    StepOutput {
                        steering: steer,
                        ..Default::default()
                    },
                )
            }
            State::Approach {
                mut tracker,
                start,
                mut measuring,
            } => {
                if measuring {
                    let (a, b) = if feats.line_ok {
                        (feats.line_a_m, feats.line_b)
                    } else {
                        (0.0, 0.0)
                    };
                    let params = AnalysisParams {
                        line_a_m: a,
                        line_b: b,
                        path_width_m: self.path_width(feats),
                        template_ratio: self.cfg.centre_template_ratio,
                    };
                    let cf = analyze_frame(
                        frame,
                        &self.lut,
                        &self.geo,
                        &mut self.grid,
                        &params,
                        &mut self.scratch,
                    );
                    tracing::trace!(
                        x = pos.x,
                        y = pos.y,
                        a,
                        b,
                        w = params.path_width_m,
                        centre = ?cf.centre.map(|c| odom.to_odom(c)),
                        regions = cf.regions.len(),
                        "approach analysis"
                    );
                    tracker.add(&cf, odom, compass, self.cfg.base_min_area_m2);
                    self.measured_compass_deg = compass;
                    self.analysis.crossing = Some(cf);
                } else {
                    tracker.note_position(pos);
                }
                let params = self.exit_params();
                let centre = tracker.refined_centre(&params).unwrap_or(pos);
                let c = odom.to_robot(centre);
                self.analysis.centre_robot = Some(c);
                if measuring
                    && (c.x < self.cfg.measure_min_ahead_m
                        || tracker.frames() >= self.cfg.measure_frames)
                {
                    measuring = false;
                }
                let dist = c.norm();
                let travelled = (pos - start).norm();
                if dist <= self.cfg.centre_tolerance_m
                    || c.x <= 0.0
                    || travelled > self.cfg.approach_max_m
                {
                    match tracker.finish(&params) {
                        Some(m) => {
                            self.seq += 1;
                            let report = CrossingReport {
                                seq: self.seq,
                                time_ns: now,
                                dead_end: m.exits_azimuth_deg.is_empty(),
                                exits_azimuth_deg: m
                                    .exits_azimuth_deg
                                    .iter()
                                    .copied()
                                    .take(vtm_shared::payloads::MAX_EXITS)
                                    .collect(),
                                entry_azimuth_deg: Some(m.entry_azimuth_deg),
                                base_seen: m.base_seen,
                                unavailable_azimuth_deg: None,
                                odom: *odom,
                                dr_east_m: self.dr.x,
                                dr_north_m: self.dr.y,
                                compass_azimuth_deg: self.measured_compass_deg,
                            };
                            self.last_measurement = Some(m);
                            (
                                State::Wait {
                                    report: report.clone(),
                                },
                                StepOutput {
                                    steering: SteeringCmd::stop(behaviour::WAIT_DECISION),
                                    crossing: Some(report),
                                    fault: None,
                                },
                            )
                        }
                        None => {
                            tracing::info!("crossing not confirmed: resuming path traversing");
                            self.reset_detection();
                            (
                                State::Traverse {
                                    inhibit_until_ns: 0,
                                    inhibit_centre: None,
                                },
                                StepOutput {
                                    steering: SteeringCmd::stop(behaviour::TRAVERSE),
                                    ..Default::default()
                                },
                            )
                        }
                    }
                } else {
                    let ang = c.y.atan2(c.x);
                    let v = (self.cfg.approach_mps).min(0.8 * dist + 0.03) * ang.cos().max(0.0);
                    let turn = (1.5 * ang).clamp(-self.cfg.max_turn_radps, self.cfg.max_turn_radps);
                    (
                        State::Approach {
                            tracker,
                            start,
                            measuring,
                        },
                        StepOutput {
                            steering: SteeringCmd {
                                forward_mps: v,
                                turn_rate_radps: turn,
                                mode: behaviour::APPROACH,
                            },
                            ..Default::default()
                        },
                    )
                }
            }
            State::Wait { report } => (
                State::Wait { report },
                StepOutput {
                    steering: SteeringCmd::stop(behaviour::WAIT_DECISION),
                    ..Default::default()
                },
            ),
            State::Turn {
                target_deg,
                started_ns,
                mut settle,
                report,
            } => {
                let started = started_ns.unwrap_or(now);
                let diff = azimuth_diff_deg(target_deg, compass);
                // Settled: on the azimuth and no longer turning (the base
                // decelerates with a lag; passing through is not arriving).
                if diff.abs() <= self.cfg.turn_tolerance_deg
                    && self.turn_rate_degps.abs() <= self.cfg.turn_settle_rate_degps
                {
                    settle += 1;
                } else {
                    settle = 0;
                }
                let timed_out = now.saturating_sub(started) as f64 * 1e-9 > self.cfg.turn_timeout_s;
                if settle >= self.cfg.turn_settle_frames || timed_out {
                    if !timed_out && self.exit_ahead(feats) {
                        let centre = report.odom.position();
                        (
                            State::Depart {
                                start: pos,
                                centre,
                                target_deg,
                                report,
                            },
                            StepOutput {
                                steering: SteeringCmd::stop(behaviour::DEPART),
                                ..Default::default()
                            },
                        )
                    } else {
                        // Report the missing exit back instead of guessing.
                        self.seq += 1;
                        let mut r = report.clone();
                        r.seq = self.seq;
                        r.time_ns = now;
                        r.exits_azimuth_deg.retain(|a| {
                            azimuth_diff_deg(*a, target_deg).abs() > self.cfg.exit_merge_deg
                        });
                        r.unavailable_azimuth_deg = Some(target_deg);
                        tracing::info!(
                            azimuth = target_deg,
                            "exit not found after turning: reported unavailable"
                        );
                        (
                            State::Wait { report: r.clone() },
                            StepOutput {
                                steering: SteeringCmd::stop(behaviour::WAIT_DECISION),
                                crossing: Some(r),
                                fault: None,
                            },
                        )
                    }
                } else {
                    // Clockwise (positive azimuth error) is a negative CCW rate.
                    let mag = (self.cfg.turn_gain_radps_per_deg * diff.abs())
                        .clamp(self.cfg.turn_min_radps, self.cfg.turn_max_radps);
                    let rate = if diff.abs() <= self.cfg.turn_tolerance_deg {
                        0.0
                    } else {
                        -diff.signum() * mag
                    };
                    (
                        State::Turn {
                            target_deg,
                            started_ns: Some(started),
                            settle,
                            report,
                        },
                        StepOutput {
                            steering: SteeringCmd {
                                forward_mps: 0.0,
                                turn_rate_radps: rate,
                                mode: behaviour::TURN,
                            },
                            ..Default::default()
                        },
                    )
                }
            }
            State::Depart {
                start,
                centre,
                target_deg,
                report,
            } => {
                if (pos - start).norm() >= self.cfg.depart_m {
                    if self.trav.rows.is_empty() {
                        let leaving = Leaving {
                            report: report.clone(),
                            target_deg,
                            centre,
                        };
                        return self.path_lost(
                            State::Depart {
                                start,
                                centre,
                                target_deg,
                                report,
                            },
                            compass,
                            pos,
                            Some(leaving),
                        );
                    }
                    self.lost = 0;
                    self.last_departure = Some(Leaving {
                        report,
                        target_deg,
                        centre,
                    });
                    self.reset_detection();
                    let steer =
                        self.steer_traverse(feats, self.cfg.max_forward_mps, behaviour::TRAVERSE);
                    (
                        State::Traverse {
                            inhibit_until_ns: now.saturating_add((self.cfg.inhibit_s * 1e9) as u64),
                            inhibit_centre: Some(centre),
                        },
                        StepOutput {
                            steering: steer,
                            ..Default::default()
                        },
                    )
                } else {
                    // Leave the crossing straight along the chosen azimuth (the
                    // crossing disc and the other exits would pull the
                    // traversing aside), holding the heading on the compass.
                    let diff = azimuth_diff_deg(target_deg, compass);
                    let turn = (-self.cfg.turn_gain_radps_per_deg * diff)
                        .clamp(-self.cfg.turn_max_radps, self.cfg.turn_max_radps);
                    (
                        State::Depart {
                            start,
                            centre,
                            target_deg,
                            report,
                        },
                        StepOutput {
                            steering: SteeringCmd {
                                forward_mps: self.cfg.depart_mps,
                                turn_rate_radps: turn,
                                mode: behaviour::DEPART,
                            },
                            ..Default::default()
                        },
                    )
                }
            }
            State::Search(search) => return self.run_search(*search, now, compass, odom, feats),
            State::Return {
                report,
                target_deg,
                start,
            } => {
                let centre = report.odom.position();
                let c = odom.to_robot(centre);
                let dist = c.norm();
                if dist <= 2.0 * self.cfg.centre_tolerance_m
                    || (c.x <= 0.0 && dist <= 0.4)
                    || (pos - start).norm() > self.cfg.approach_max_m
                {
                    let r = self.unavailable_report(&report, target_deg, now, odom);
                    tracing::info!(
                        azimuth = target_deg,
                        "back at the crossing centre: exit reported unavailable"
                    );
                    (
                        State::Wait { report: r.clone() },
                        StepOutput {
                            steering: SteeringCmd::stop(behaviour::WAIT_DECISION),
                            crossing: Some(r),
                            fault: None,
                        },
                    )
                } else {
                    let ang = c.y.atan2(c.x);
                    // Turn on the spot toward the centre first, then drive.
                    let v = if ang.abs() < 0.5 {
                        self.cfg.approach_mps.min(0.8 * dist + 0.03) * ang.cos()
                    } else {
                        0.0
                    };
                    let turn = (1.5 * ang).clamp(-self.cfg.turn_max_radps, self.cfg.turn_max_radps);
                    (
                        State::Return {
                            report,
                            target_deg,
                            start,
                        },
                        StepOutput {
                            steering: SteeringCmd {
                                forward_mps: v,
                                turn_rate_radps: turn,
                                mode: behaviour::APPROACH,
                            },
                            ..Default::default()
                        },
                    )
                }
            }
            State::Complete => (
                State::Complete,
                StepOutput {
                    steering: SteeringCmd::stop(behaviour::COMPLETE),
                    ..Default::default()
                },
            ),
        };
        self.state = next;
        out
    }

    /// A new report of `report`'s crossing without the exit at `target_deg`,
    /// which is flagged unavailable.
    fn unavailable_report(
        &mut self,
        report: &CrossingReport,
        target_deg: f64,
        now: u64,
        odom: &OdomPose,
    ) -> CrossingReport {
        self.seq += 1;
        let mut r = report.clone();
        r.seq = self.seq;
        r.time_ns = now;
        r.odom = *odom;
        r.dr_east_m = self.dr.x;
        r.dr_north_m = self.dr.y;
        r.exits_azimuth_deg
            .retain(|a| azimuth_diff_deg(*a, target_deg).abs() > self.cfg.exit_merge_deg);
        r.unavailable_azimuth_deg = Some(target_deg);
        r
    }

    /// No path in front while traversing or departing: stand still (`resume`
    /// stays the state) for `lost_frames`, then start a search.
    fn path_lost(
        &mut self,
        resume: State,
        compass: f64,
        pos: Vector2<f64>,
        leaving: Option<Leaving>,
    ) -> StepOutput {
        self.lost += 1;
        if self.lost < self.cfg.lost_frames {
            self.state = resume;
            return self.fault(InputFault::NoPath);
        }
        self.lost = 0;
        self.searches += 1;
        let leaving =
            leaving.filter(|l| (pos - l.centre).norm() <= self.cfg.search_near_crossing_m);
        // Near the crossing just left, sweep around the chosen exit.
        let start_off = leaving
            .as_ref()
            .map(|l| -azimuth_diff_deg(l.target_deg, compass))
            .unwrap_or(0.0);
        let side = if start_off.abs() > 5.0 {
            start_off.signum()
        } else {
            self.last_side
        };
        tracing::warn!(
            side = if side > 0.0 { "left" } else { "right" },
            near_crossing = leaving.is_some(),
            target = leaving.as_ref().map(|l| l.target_deg),
            "no path in front: searching on the spot"
        );
        self.state = State::Search(Box::new(Search {
            side,
            leg: 0,
            cycle: 0,
            found: 0,
            // The sweep is around the chosen exit when leaving a crossing,
            // else around the heading where the path was lost.
            swept_deg: -start_off,
            prev_compass_deg: compass,
            leaving,
        }));
        StepOutput {
            steering: SteeringCmd::stop(behaviour::TURN),
            ..Default::default()
        }
    }

    fn run_search(
        &mut self,
        mut s: Search,
        now: u64,
        compass: f64,
        odom: &OdomPose,
        feats: &PathFeatures,
    ) -> StepOutput {
        s.swept_deg -= azimuth_diff_deg(compass, s.prev_compass_deg);
        s.prev_compass_deg = compass;
        let ahead = !self.trav.rows.is_empty()
            && feats.reach_m >= self.cfg.search_found_reach_m
            && self.path_leads_ahead()
            && s.leaving.as_ref().is_none_or(|l| {
                azimuth_diff_deg(l.target_deg, compass).abs() <= self.cfg.search_exit_window_deg
            });
        s.found = if ahead { s.found + 1 } else { 0 };
        if s.found >= self.cfg.search_found_frames {
            tracing::info!(
                azimuth = compass,
                swept = s.swept_deg,
                "path found again: traversing"
            );
            self.reset_detection();
            self.state = match &s.leaving {
                Some(l) => State::Traverse {
                    inhibit_until_ns: now.saturating_add((self.cfg.inhibit_s * 1e9) as u64),
                    inhibit_centre: Some(l.centre),
                },
                None => State::Traverse {
                    inhibit_until_ns: 0,
                    inhibit_centre: None,
                },
            };
            let steering = self.steer_traverse(feats, self.cfg.search_radps, behaviour::TRAVERSE);
            return StepOutput {
                steering,
                ..Default::default()
            };
        }
        let legs = s.legs(self.cfg.search_sweep_deg);
        let mut err = legs.get(s.leg).copied().unwrap_or(0.0) - s.swept_deg;
        if err.abs() <= self.cfg.turn_tolerance_deg + 1.0 {
            s.leg += 1;
            if s.leg >= legs.len() {
                if let Some(l) = s.leaving.take() {
                    tracing::info!(
                        azimuth = l.target_deg,
                        "exit not found by the search: back to the centre to report it unavailable"
                    );
                    self.state = State::Return {
                        report: l.report,
                        target_deg: l.target_deg,
                        start: odom.position(),
                    };
                    return StepOutput {
                        steering: SteeringCmd::stop(behaviour::APPROACH),
                        ..Default::default()
                    };
                }
                s.cycle += 1;
                s.leg = 0;
                tracing::warn!(
                    cycle = s.cycle,
                    azimuth = compass,
                    "path not found by the search: turning on, slowly, a full circle"
                );
            }
            let legs = s.legs(self.cfg.search_sweep_deg);
            err = legs[s.leg.min(legs.len() - 1)] - s.swept_deg;
        }
        let mag = (self.cfg.turn_gain_radps_per_deg * err.abs()).clamp(
            self.cfg.turn_min_radps,
            self.cfg.search_radps.max(self.cfg.turn_min_radps),
        );
        let rate = err.signum() * mag;
        self.state = State::Search(Box::new(s));
        StepOutput {
            steering: SteeringCmd {
                forward_mps: 0.0,
                turn_rate_radps: rate,
                mode: behaviour::TURN,
            },
            ..Default::default()
        }
    }

    /// The far end of the traversed path lies in a cone ahead.
    fn path_leads_ahead(&self) -> bool {
        let Some(last) = self.trav.rows.last() else {
            return false;
        };
        let Some(g) = self.geo.ground(last.middle(), last.v as usize) else {
            return false;
        };
        g.y.abs() <= 0.35 * g.x + 0.3
    }

    fn exit_params(&self) -> ExitParams {
        ExitParams {
            back_exclusion_deg: self.cfg.back_exclusion_deg,
            merge_deg: self.cfg.exit_merge_deg,
            min_frames: self.cfg.exit_min_frames,
            base_min_area_m2: self.cfg.base_min_area_m2,
            base_min_frame_ratio: self.cfg.base_min_frame_ratio,
            beyond_disc_m: self.cfg.beyond_disc_m,
            line_min_spread_m: self.cfg.line_min_spread_m,
            line_max_scatter_m: self.cfg.line_max_scatter_m,
            line_max_disagreement_deg: self.cfg.line_max_disagreement_deg,
        }
    }

    /// After turning at a crossing centre: is there a path leading away in front?
    fn exit_ahead(&self, f: &PathFeatures) -> bool {
        let Some(last) = self.trav.rows.last() else {
            return false;
        };
        let Some(g) = self.geo.ground(last.middle(), last.v as usize) else {
            return false;
        };
        f.reach_m >= self.cfg.exit_check_reach_m && g.y.abs() <= 0.35 * g.x + 0.3
    }
}

#[cfg(test)]
mod tests {
    //! The recovery on synthetic frames (plain grass: no path anywhere; a
    //! straight gravel band: a path ahead) with a robot that executes the
    //! commands exactly; the pose is the ground truth.
    use super::*;

    const DT: f64 = 1.0 / 15.0;

    fn camera() -> CameraModel {
        let p = format!(
            "{}/../../launch/config/camera.toml",
            env!("CARGO_MANIFEST_DIR")
        );
        CameraModel::load(std::path::Path::new(&p)).expect("shipped camera loads")
    }

    /// Grass everywhere, or with a gravel band in the middle columns.
    fn frame(path: bool, seq: u32) -> Vec<u8> {
        let mut f = vec![0u8; 640 * 480 * 3];
        for (k, px) in f.chunks_exact_mut(3).enumerate() {
            let u = k % 640;
            let n = ((k as u32).wrapping_mul(2654435761) ^ seq.wrapping_mul(40503)) >> 28;
            let c = if path && (220..420).contains(&u) {
                [165, 145, 115]
            } else {
                [75, 125, 55]
            };
            for (p, c) in px.iter_mut().zip(c) {
                *p = (c + n as i32 - 8).clamp(0, 255) as u8;
            }
        }
        f
    }

    /// The true robot: azimuth (degrees) and position (odometry = truth).
    struct Robot {
        az: f64,
        x: f64,
        y: f64,
        t: f64,
    }

    impl Robot {
        fn step(&mut self, g: &mut Genav, f: &[u8]) -> StepOutput {
            let yaw = (90.0 - self.az).to_radians();
            let out = g.step(
                f,
                &StepInput {
                    now_ns: (self.t * 1e9) as u64,
                    compass_deg: Some(wrap_deg(self.az)),
                    odom: Some(OdomPose {
                        x_m: self.x,
                        y_m: self.y,
                        heading_rad: yaw,
                        session: 1,
                    }),
                },
            );
            let yaw = yaw + out.steering.turn_rate_radps * DT;
            self.az = 90.0 - yaw.to_degrees();
            self.x += out.steering.forward_mps * DT * yaw.cos();
            self.y += out.steering.forward_mps * DT * yaw.sin();
            self.t += DT;
            out
        }
    }

    #[test]
    fn lost_path_stands_then_sweeps_both_sides_keeps_searching_and_resumes_when_found() {
        let cfg = VisionConfig::default();
        let mut g = Genav::new(cfg.clone(), camera());
        let mut r = Robot {
            az: 0.0,
            x: 0.0,
            y: 0.0,
            t: 0.0,
        };
        let grass = frame(false, 1);
        for _ in 1..cfg.lost_frames {
            let out = r.step(&mut g, &grass);
            assert_eq!(out.fault, Some(InputFault::NoPath));
            assert_eq!(out.steering, SteeringCmd::stop(behaviour::FAULT));
        }
        let (mut ccw, mut cw) = (0.0f64, 0.0f64);
        for _ in 0..600 {
            let out = r.step(&mut g, &grass);
            assert!(g.searching(), "still searching");
            assert_eq!(out.fault, None);
            assert_eq!(out.steering.forward_mps, 0.0, "turns on the spot");
            assert!(out.steering.turn_rate_radps.abs() <= cfg.search_radps + 1e-9);
            let rot = -azimuth_diff_deg(r.az, 0.0);
            ccw = ccw.max(rot);
            cw = cw.min(rot);
        }
        assert!(
            ccw >= cfg.search_sweep_deg - 5.0 && cw <= -(cfg.search_sweep_deg - 5.0),
            "swept {cw}..{ccw}"
        );
        assert_eq!(g.searches(), 1);
        let path = frame(true, 2);
        let mut resumed = None;
        for k in 0..=cfg.search_found_frames {
            let out = r.step(&mut g, &path);
            if out.steering.mode == behaviour::TRAVERSE {
                resumed = Some(k);
                assert!(out.steering.forward_mps > 0.0);
                break;
            }
        }
        assert_eq!(
            resumed,
            Some(cfg.search_found_frames - 1),
            "resumes on the path"
        );
        assert!(!g.searching());
    }

    #[test]
    fn chosen_exit_lost_after_departing_is_searched_then_reported_unavailable_from_the_centre() {
        let cfg = VisionConfig::default();
        let mut g = Genav::new(cfg.clone(), camera());
        let centre = OdomPose {
            x_m: 0.0,
            y_m: 0.0,
            heading_rad: 0.0,
            session: 1,
        };
        let report = CrossingReport {
            seq: 1,
            time_ns: 0,
            exits_azimuth_deg: vec![90.0, 180.0],
            entry_azimuth_deg: Some(270.0),
            base_seen: false,
            dead_end: false,
            unavailable_azimuth_deg: None,
            odom: centre,
            dr_east_m: 0.0,
            dr_north_m: 0.0,
            compass_azimuth_deg: 90.0,
        };
        g.seq = 1;
        g.state = State::Wait { report };
        g.on_decision(&Decision::Exit {
            seq: 1,
            azimuth_deg: 90.0,
        });
        // Facing east already; the base stops short of the compass target.
        let mut r = Robot {
            az: 89.0,
            x: 0.0,
            y: 0.0,
            t: 0.0,
        };
        // A path ahead for the turn's exit check, then grass only.
        let path = frame(true, 3);
        let grass = frame(false, 4);
        let mut modes = Vec::new();
        let mut got = None;
        for k in 0..2000 {
            let f = if g.mode() == behaviour::TURN && !g.searching() && k < 100 {
                &path
            } else {
                &grass
            };
            let out = r.step(&mut g, f);
            if modes.last() != Some(&out.steering.mode) {
                modes.push(out.steering.mode);
            }
            if let Some(rep) = out.crossing {
                got = Some(rep);
                break;
            }
        }
        let rep = got.expect("a new report");
        assert!(g.searches() >= 1);
        assert_eq!(rep.seq, 2);
        assert_eq!(rep.unavailable_azimuth_deg, Some(90.0));
        assert_eq!(rep.exits_azimuth_deg, vec![180.0]);
        assert_eq!(g.pending_report().map(|p| p.seq), Some(2));
        // It departed, searched (TURN) and came back (APPROACH) to the centre.
        assert!(modes.contains(&behaviour::DEPART), "{modes:?}");
        assert!(
            modes.ends_with(&[
                behaviour::TURN,
                behaviour::APPROACH,
                behaviour::WAIT_DECISION
            ]),
            "{modes:?}"
        );
        assert!(
            (r.x * r.x + r.y * r.y).sqrt() < 0.3,
            "reported from ({:.2}, {:.2}), not the centre",
            r.x,
            r.y
        );
    }
}
