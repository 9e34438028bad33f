//! [`Genav`]: the whole GeNav behaviour (paper, section 3) as a pure state
//! machine: path traversing, crossing recognition, crossing passage.
//! No I/O and no clock: each [`Genav::step`] gets one frame and the latest
//! sensor values with the time.
//!
//! - [`io`]: the values it takes and gives (re-exported here).
//! - [`blind`]: what it does on frames it cannot see in (segmentation
//!   quality low): stop, wait, creep straight on, decide nothing.
//! - [`phase`]: one module and type per phase; [`Phase`] is the state
//!   between frames.
//! - the three kinds of its state: `setup` (fixed for a configuration and
//!   a camera), [`state`] ([`GenavState`], what a restart resumes) and
//!   `scratch` (never saved: frame buffers, the last frame's diagnostics);
//!   `core` borrows them for a phase step, with the helpers the phases
//!   share.

pub mod blind;
#[cfg(test)]
mod blind_tests;
mod core;
pub mod io;
pub mod phase;
mod scratch;
mod setup;
pub mod state;
#[cfg(test)]
mod tests;

use vtm_geom::geometry::azimuth_diff_deg;
use vtm_geom::CameraModel;
use vtm_shared::payloads::behaviour;

use self::core::{lut_in_use, Core, Tick};
use self::scratch::PerFrame;
use self::setup::Setup;
use crate::color::ColorLut;
use crate::config::VisionConfig;
use crate::crossing::CrossingMeasurement;
use crate::quality::segmentation_quality;
use crate::traverse::{features, traverse, ViewGeometry};

pub use io::{
    CrossingReport, Decision, FrameAnalysis, InputFault, SteeringCmd, StepInput, StepOutput,
};
pub use phase::{Leaving, Phase};
pub use state::GenavState;

/// The GeNav behaviour. See the crate documentation. Its state is of three
/// kinds: [`setup::Setup`], fixed for a configuration and a camera;
/// [`GenavState`], the phase and the [`state::Persisted`] state, saved
/// and resumed as one serde value; [`scratch::PerFrame`], never saved.
pub struct Genav {
    setup: Setup,
    state: GenavState,
    scratch: PerFrame,
}

impl Genav {
    /// Builds the behaviour; `cfg` should have passed [`VisionConfig::validate`].
    pub fn new(cfg: VisionConfig, camera: CameraModel) -> Genav {
        Genav {
            state: GenavState::new(&cfg),
            scratch: PerFrame::new(&cfg),
            setup: Setup::new(cfg, camera),
        }
    }

    /// The state to persist (see [`GenavState`]).
    pub fn snapshot(&self) -> GenavState {
        self.state.clone()
    }

    /// Carries on from a saved state: the same phase, report counter and
    /// dead reckoning. The next odometry sample continues the dead reckoning
    /// from the saved one when its session is the same (the robot's motion
    /// in between is counted), and is re-anchored otherwise.
    pub fn restore(&mut self, s: GenavState) {
        self.state = s;
        self.scratch.turn_rate.clear();
    }

    /// The phase now.
    pub fn phase(&self) -> &Phase {
        &self.state.phase
    }

    /// Puts the behaviour in `phase` (the rest of its state is kept): for a
    /// test that starts in a given phase.
    pub fn set_phase(&mut self, phase: Phase) {
        self.state.phase = phase;
    }

    /// The sequence number of the last crossing report (0: none yet).
    pub fn seq(&self) -> u64 {
        self.state.kept.seq
    }

    /// The dead-reckoned position, `[east, north]` m from where this Genav
    /// started (the frame of its reports' `dr_east_m`, `dr_north_m`).
    pub fn dead_reckoning_m(&self) -> [f64; 2] {
        let v = self.state.kept.dr_m();
        [v.x, v.y]
    }

    /// How many odometry restarts were bridged by re-anchoring.
    pub fn odometry_restarts(&self) -> u64 {
        self.state.kept.anchor.restarts()
    }

    pub fn config(&self) -> &VisionConfig {
        &self.setup.cfg
    }

    /// The colour table in use.
    pub fn lut(&self) -> &ColorLut {
        lut_in_use(&self.setup, &self.scratch.adapted_lut)
    }

    pub fn geometry(&self) -> &ViewGeometry {
        &self.setup.geo
    }

    /// What the last frame showed.
    pub fn analysis(&self) -> &FrameAnalysis {
        &self.scratch.analysis
    }

    /// The report waiting for a decision (re-send it until one arrives).
    pub fn pending_report(&self) -> Option<&CrossingReport> {
        match &self.state.phase {
            Phase::Wait(w) => Some(&w.report),
            _ => None,
        }
    }

    /// The last crossing measurement (for the harness and debugging).
    pub fn last_measurement(&self) -> Option<&CrossingMeasurement> {
        self.scratch.last_measurement.as_ref()
    }

    /// The behaviour mode now (one of `behaviour`).
    pub fn mode(&self) -> u32 {
        self.state.phase.mode()
    }

    /// Whether the robot is searching for a lost path.
    pub fn searching(&self) -> bool {
        matches!(self.state.phase, Phase::Search(_))
    }

    /// How many searches for a lost path have started.
    pub fn searches(&self) -> u64 {
        self.state.kept.searches
    }

    /// The last frame's segmentation quality, `[0, 1]` ([`crate::quality`]).
    pub fn segmentation_quality(&self) -> f64 {
        self.scratch.analysis.quality.quality
    }

    /// How many times the robot stopped because vision could not see
    /// (segmentation quality low for `supervision.low_quality_frames`).
    pub fn low_quality_stops(&self) -> u64 {
        self.state.kept.blind.episodes
    }

    /// How many frames had a segmentation quality below the threshold.
    pub fn low_quality_frames(&self) -> u64 {
        self.state.kept.blind.low_frames
    }

    /// Whether the robot is stopped (or creeping) for low quality now.
    pub fn blind(&self) -> bool {
        self.state.kept.blind.since_ns.is_some()
    }

    /// Takes the explorer's decision. Decisions for another report than the
    /// pending one (duplicates, stale re-sends) are ignored.
    pub fn on_decision(&mut self, d: &Decision) {
        if let Phase::Wait(w) = &self.state.phase {
            if let Some(next) = w.decide(d) {
                self.state.phase = next;
            }
        }
    }

    /// Every pixel [`Genav::step`] may read, whatever the phase and the
    /// frame, as indices `v * width + u`, sorted and deduplicated: fixed
    /// for a configuration and camera. A frame source that only needs to
    /// satisfy vision (the stepped pipeline) can produce just these; the
    /// rest of the frame never changes what vision does.
    pub fn pixels_read(&self) -> Vec<u32> {
        self.setup.pixels_read()
    }

    /// One camera frame with the latest sensor values.
    pub fn step(&mut self, frame: &[u8], inp: &StepInput) -> StepOutput {
        let GenavState { phase: slot, kept } = &mut self.state;
        let mut core = Core {
            setup: &self.setup,
            kept,
            scratch: &mut self.scratch,
        };
        let tick = match checked_tick(&mut core, slot, frame, inp) {
            Ok(tick) => tick,
            Err(out) => return out,
        };
        let q = core.scratch.analysis.quality.quality;
        let sup = &core.setup.cfg.supervision;
        if let Some(out) = core
            .kept
            .blind
            .observe(sup, slot, q, tick.now, tick.compass)
        {
            core.scratch.analysis.mode = out.steering.mode;
            return out;
        }
        let phase = std::mem::take(slot);
        let (mut next, mut out) = phase.step(&mut core, &tick);
        core.kept.blind.took(&out.steering);
        if let Some(r) = out.crossing.as_mut() {
            if std::mem::take(&mut core.kept.blind.tainted) {
                r.uncertain = true;
                if let Phase::Wait(w) = &mut next {
                    w.report.uncertain = true;
                }
            }
        }
        *slot = next;
        let analysis = &mut core.scratch.analysis;
        analysis.mode = out.steering.mode;
        if let Some(r) = &out.crossing {
            analysis.exit_bearings_deg = r
                .exits_azimuth_deg
                .iter()
                .map(|a| azimuth_diff_deg(tick.compass, *a))
                .collect();
        }
        out
    }
}

/// The checks of a frame and its inputs, then the odometry intake and the
/// path traversal: the frame as the phases see it, or the output for an
/// unusable input (or a completed exploration).
// `Err` is the frame's early output, not an error: it is returned once per
// frame by value, as the `Ok` path's output is.
#[allow(clippy::result_large_err)]
fn checked_tick<'f>(
    core: &mut Core,
    phase: &Phase,
    frame: &'f [u8],
    inp: &StepInput,
) -> Result<Tick<'f>, StepOutput> {
    core.scratch.frames += 1;
    let geo = &core.setup.geo;
    let want = geo.width * geo.height * 3;
    if frame.len() != want || geo.width < 16 || geo.height < 16 {
        let got = frame.len();
        return Err(core.fault(phase, InputFault::FrameSize { got, want }));
    }
    if let Some(f) = core.setup.plausibility(frame) {
        return Err(core.fault(phase, f));
    }
    if matches!(phase, Phase::Complete) {
        return Err(StepOutput {
            steering: SteeringCmd::stop(behaviour::COMPLETE),
            ..Default::default()
        });
    }
    let Some(compass) = inp.compass_deg.filter(|c| c.is_finite()) else {
        return Err(core.fault(phase, InputFault::CompassSilent));
    };
    let Some(raw) = inp
        .odom
        .filter(|o| o.x_m.is_finite() && o.y_m.is_finite() && o.heading_rad.is_finite())
    else {
        return Err(core.fault(phase, InputFault::OdometryMissing));
    };
    let odom = core.take_odometry(&raw, compass, inp.now_ns);
    let setup = core.setup;
    let s = &mut *core.scratch;
    let cfg = &setup.cfg.traverse;
    traverse(
        frame,
        lut_in_use(setup, &s.adapted_lut),
        &setup.geo,
        cfg.row_step_px,
        cfg.min_width_px,
        cfg.boundary_gap_px,
        cfg.min_bottom_path_px,
        &mut s.trav,
    );
    let feats = features(&s.trav, &setup.geo);
    s.analysis.quality = segmentation_quality(
        frame,
        lut_in_use(setup, &s.adapted_lut),
        &setup.geo,
        &setup.quality_rows,
    );
    s.analysis.traversal.clone_from(&s.trav);
    s.analysis.features = feats;
    s.analysis.crossing = None;
    s.analysis.centre_robot = None;
    Ok(Tick {
        frame,
        now: inp.now_ns,
        compass,
        odom,
        feats,
    })
}
