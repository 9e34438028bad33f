//! [`Genav`]: the whole GeNav behaviour (paper, section 3) as a pure state
//! machine: path traversing, crossing recognition, crossing passage.
//! No I/O and no clock: each [`Genav::step`] gets one frame and the latest
//! sensor values with the time.
//!
//! - [`io`]: the values it takes and gives (re-exported here).
//! - [`phase`]: one module and type per phase; [`Phase`] is the state
//!   between frames.
//! - `core`: what the phases share (configuration, filters, dead
//!   reckoning, odometry intake).

mod core;
pub mod io;
pub mod phase;
#[cfg(test)]
mod tests;

use nalgebra::Vector2;
use serde::{Deserialize, Serialize};
use vtm_geom::geometry::{azimuth_diff_deg, DeadReckoner};
use vtm_geom::CameraModel;
use vtm_shared::payloads::behaviour;

use self::core::{Core, Tick};
use crate::anchor::OdomAnchor;
use crate::color::ColorLut;
use crate::config::VisionConfig;
use crate::crossing::{CrossingMeasurement, OdomPose};
use crate::filter::AdaptiveFilter2;
use crate::traverse::{features, traverse, ViewGeometry};

pub use io::{
    CrossingReport, Decision, FrameAnalysis, InputFault, SteeringCmd, StepInput, StepOutput,
};
pub use phase::{Leaving, Phase};

/// The GeNav behaviour. See the crate documentation.
pub struct Genav {
    core: Core,
    phase: Phase,
}

/// Everything of a [`Genav`] that must outlive the process for a restarted
/// vision to carry on where it was: the phase (traversing, approaching with
/// the crossing measured so far, waiting for a decision with the report,
/// turning, departing, searching, returning), the report counter, the dead
/// reckoning with the odometry sample it last used, the odometry anchor and
/// the path filters. Plain data, serde-serialisable; see [`Genav::snapshot`]
/// and [`Genav::restore`]. Not kept: the frame scratch, the debugging
/// analysis, the adaptive colour table and the turn-rate history (rebuilt
/// within a few frames).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GenavState {
    /// The phase (named `state` in the state file).
    state: Phase,
    seq: u64,
    session: Option<u32>,
    dr_last: Option<OdomPose>,
    dr: Vector2<f64>,
    anchor: OdomAnchor,
    width_f: AdaptiveFilter2,
    middle_f: AdaptiveFilter2,
    departures: u32,
    ends: u32,
    lost: u32,
    last_side: f64,
    last_departure: Option<Leaving>,
    measured_compass_deg: f64,
    searches: u64,
    trail: Vec<Vector2<f64>>,
    /// Where the last approach ended with no crossing to report (absent
    /// in a state written before it was kept).
    #[serde(default)]
    unconfirmed: Option<Vector2<f64>>,
    /// Consecutive frames of a narrower path (absent before it was kept).
    #[serde(default)]
    narrowings: u32,
}

impl GenavState {
    /// The behaviour mode of this state (one of `behaviour`).
    pub fn mode(&self) -> u32 {
        self.state.mode()
    }
    /// The phase.
    pub fn phase(&self) -> &Phase {
        &self.state
    }
    /// The last report's sequence number.
    pub fn seq(&self) -> u64 {
        self.seq
    }
    /// The dead-reckoned position, `[east, north]` m.
    pub fn dead_reckoning_m(&self) -> [f64; 2] {
        [self.dr.x, self.dr.y]
    }
}

impl Genav {
    /// Builds the behaviour; `cfg` should have passed [`VisionConfig::validate`].
    pub fn new(cfg: VisionConfig, camera: CameraModel) -> Genav {
        Genav {
            core: Core::new(cfg, camera),
            phase: Phase::default(),
        }
    }

    /// The state to persist (see [`GenavState`]).
    pub fn snapshot(&self) -> GenavState {
        let c = &self.core;
        GenavState {
            state: self.phase.clone(),
            seq: c.seq,
            session: c.session,
            dr_last: c
                .dr
                .last_sample()
                .map(|(x_m, y_m, heading_rad, session)| OdomPose {
                    x_m,
                    y_m,
                    heading_rad,
                    session,
                }),
            dr: c.dr_m(),
            anchor: c.anchor,
            width_f: c.detect.width_f,
            middle_f: c.middle_f,
            departures: c.detect.departures,
            ends: c.detect.ends,
            lost: c.lost,
            last_side: c.last_side,
            last_departure: c.last_departure.clone(),
            measured_compass_deg: c.measured_compass_deg,
            searches: c.searches,
            trail: c.trail.iter().copied().collect(),
            unconfirmed: c.unconfirmed,
            narrowings: c.detect.narrowings,
        }
    }

    /// Carries on from a saved state: the same phase, report counter and
    /// dead reckoning. The next odometry sample continues the dead reckoning
    /// from the saved one when its session is the same (the robot's motion
    /// in between is counted), and is re-anchored otherwise.
    pub fn restore(&mut self, s: GenavState) {
        self.phase = s.state;
        let c = &mut self.core;
        c.seq = s.seq;
        c.session = s.session;
        let last = s.dr_last.map(|o| (o.x_m, o.y_m, o.heading_rad, o.session));
        c.dr = DeadReckoner::resume(s.dr.x, s.dr.y, last);
        c.anchor = s.anchor;
        c.detect.width_f = s.width_f;
        c.middle_f = s.middle_f;
        c.detect.departures = s.departures;
        c.detect.ends = s.ends;
        c.lost = s.lost;
        c.last_side = s.last_side;
        c.last_departure = s.last_departure;
        c.measured_compass_deg = s.measured_compass_deg;
        c.searches = s.searches;
        c.trail = s.trail.into_iter().collect();
        c.unconfirmed = s.unconfirmed;
        c.detect.narrowings = s.narrowings;
        c.turn_rate.clear();
    }

    /// The phase now.
    pub fn phase(&self) -> &Phase {
        &self.phase
    }

    /// Puts the behaviour in `phase` (the rest of its state is kept): for a
    /// test that starts in a given phase.
    pub fn set_phase(&mut self, phase: Phase) {
        self.phase = phase;
    }

    /// The sequence number of the last crossing report (0: none yet).
    pub fn seq(&self) -> u64 {
        self.core.seq
    }

    /// The dead-reckoned position, `[east, north]` m from where this Genav
    /// started (the frame of its reports' `dr_east_m`, `dr_north_m`).
    pub fn dead_reckoning_m(&self) -> [f64; 2] {
        let v = self.core.dr_m();
        [v.x, v.y]
    }

    /// How many odometry restarts were bridged by re-anchoring.
    pub fn odometry_restarts(&self) -> u64 {
        self.core.anchor.restarts()
    }

    pub fn config(&self) -> &VisionConfig {
        &self.core.cfg
    }

    /// The colour table in use.
    pub fn lut(&self) -> &ColorLut {
        &self.core.lut
    }

    pub fn geometry(&self) -> &ViewGeometry {
        &self.core.geo
    }

    /// What the last frame showed.
    pub fn analysis(&self) -> &FrameAnalysis {
        &self.core.analysis
    }

    /// The report waiting for a decision (re-send it until one arrives).
    pub fn pending_report(&self) -> Option<&CrossingReport> {
        match &self.phase {
            Phase::Wait(w) => Some(&w.report),
            _ => None,
        }
    }

    /// The last crossing measurement (for the harness and debugging).
    pub fn last_measurement(&self) -> Option<&CrossingMeasurement> {
        self.core.last_measurement.as_ref()
    }

    /// The behaviour mode now (one of `behaviour`).
    pub fn mode(&self) -> u32 {
        self.phase.mode()
    }

    /// Whether the robot is searching for a lost path.
    pub fn searching(&self) -> bool {
        matches!(self.phase, Phase::Search(_))
    }

    /// How many searches for a lost path have started.
    pub fn searches(&self) -> u64 {
        self.core.searches
    }

    /// Takes the explorer's decision. Decisions for another report than the
    /// pending one (duplicates, stale re-sends) are ignored.
    pub fn on_decision(&mut self, d: &Decision) {
        if let Phase::Wait(w) = &self.phase {
            if let Some(next) = w.decide(d) {
                self.phase = next;
            }
        }
    }

    /// Every pixel [`Genav::step`] may read, whatever the phase and the
    /// frame, as indices `v * width + u`, sorted and deduplicated: fixed
    /// for a configuration and camera. A frame source that only needs to
    /// satisfy vision (the stepped pipeline) can produce just these; the
    /// rest of the frame never changes what vision does.
    pub fn pixels_read(&self) -> Vec<u32> {
        self.core.pixels_read()
    }

    /// One camera frame with the latest sensor values.
    pub fn step(&mut self, frame: &[u8], inp: &StepInput) -> StepOutput {
        let core = &mut self.core;
        core.frames += 1;
        let want = core.geo.width * core.geo.height * 3;
        if frame.len() != want || core.geo.width < 16 || core.geo.height < 16 {
            let got = frame.len();
            return core.fault(&self.phase, InputFault::FrameSize { got, want });
        }
        if let Some(f) = core.plausibility(frame) {
            return core.fault(&self.phase, f);
        }
        if matches!(self.phase, Phase::Complete) {
            return StepOutput {
                steering: SteeringCmd::stop(behaviour::COMPLETE),
                ..Default::default()
            };
        }
        let Some(compass) = inp.compass_deg.filter(|c| c.is_finite()) else {
            return core.fault(&self.phase, InputFault::CompassSilent);
        };
        let Some(raw) = inp
            .odom
            .filter(|o| o.x_m.is_finite() && o.y_m.is_finite() && o.heading_rad.is_finite())
        else {
            return core.fault(&self.phase, InputFault::OdometryMissing);
        };
        let odom = core.take_odometry(&raw, compass, inp.now_ns);

        let mut trav = std::mem::take(&mut core.trav);
        let cfg = &core.cfg;
        traverse(
            frame,
            &core.lut,
            &core.geo,
            cfg.traverse.row_step_px,
            cfg.traverse.min_width_px,
            cfg.traverse.boundary_gap_px,
            cfg.traverse.min_bottom_path_px,
            &mut trav,
        );
        core.trav = trav;
        let feats = features(&core.trav, &core.geo);
        core.analysis.traversal.clone_from(&core.trav);
        core.analysis.features = feats;
        core.analysis.crossing = None;
        core.analysis.centre_robot = None;

        let tick = Tick {
            frame,
            now: inp.now_ns,
            compass,
            odom,
            feats,
        };
        let phase = std::mem::take(&mut self.phase);
        let (next, out) = phase.step(core, &tick);
        self.phase = next;
        core.analysis.mode = out.steering.mode;
        if let Some(r) = &out.crossing {
            core.analysis.exit_bearings_deg = r
                .exits_azimuth_deg
                .iter()
                .map(|a| azimuth_diff_deg(compass, *a))
                .collect();
        }
        out
    }
}
