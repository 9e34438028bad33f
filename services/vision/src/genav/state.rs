//! The persisted kind of [`super::Genav`]'s state: [`Persisted`], what must
//! outlive the process for a restarted vision to carry on where it was,
//! and [`GenavState`], that with the phase: the value saved in
//! `vision-state.json`. One serde value, held as it is by the running
//! [`super::Genav`], so saving is a clone and resuming a move.
//!
//! The serialised form is the first one's (`vtm-vision-state/1`), flat:
//! `state` (the phase), then every field of [`Persisted`], with the dead
//! reckoning as `dr` and `dr_last` and the crossing detection's fields
//! (`width_f`, `departures`, `ends`, `narrowings`) inline. Fields added
//! since have serde defaults, so a file of an older vision still loads
//! (checked by `tests/state_compat.rs` with a file the vision before the
//! regrouping wrote).

use nalgebra::Vector2;
use serde::{Deserialize, Serialize};
use std::collections::VecDeque;
use vtm_geom::geometry::DeadReckoner;

use super::blind::Blind;
use super::phase::{Detection, Leaving, Phase};
use crate::anchor::OdomAnchor;
use crate::config::VisionConfig;
use crate::crossing::OdomPose;
use crate::filter::AdaptiveFilter2;

/// Everything of a [`super::Genav`] that must outlive the process for a
/// restarted vision to carry on where it was (besides the phase): the
/// report counter, the dead reckoning with the odometry sample it last
/// used, the odometry anchor, the path filters and crossing detection, the
/// recovery's memory, the odometry trail, the low-quality state, and the
/// run's counts (searches; the anchor's restarts; stops for low quality). Not kept: what [`super::scratch::PerFrame`]
/// holds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub(crate) struct Persisted {
    /// The last report's sequence number (0: none yet).
    pub seq: u64,
    /// The odometry session last seen.
    pub session: Option<u32>,
    /// Compass-aided dead reckoning on the continuous odometry.
    #[serde(flatten)]
    pub dr: Reckoning,
    /// Raw odometry to one continuous frame across odometry restarts.
    pub anchor: OdomAnchor,
    /// The width filter and the crossing-detection counters.
    #[serde(flatten)]
    pub detect: Detection,
    pub middle_f: AdaptiveFilter2,
    /// Consecutive frames without a path while traversing or departing.
    pub lost: u32,
    /// Side the path was last seen on (+1 left, -1 right).
    pub last_side: f64,
    /// The crossing left last (cleared when a new one is approached).
    pub last_departure: Option<Leaving>,
    /// The compass when the exits were last measured, degrees.
    pub measured_compass_deg: f64,
    /// How many searches for a lost path have started.
    pub searches: u64,
    /// The odometry trail (continuous frame), newest last.
    pub trail: VecDeque<Vector2<f64>>,
    /// Where the last approach ended with no crossing to report (absent
    /// in a state written before it was kept).
    #[serde(default)]
    pub unconfirmed: Option<Vector2<f64>>,
    /// The low-quality state and its counts (absent in a state written
    /// before it was kept).
    #[serde(default)]
    pub blind: Blind,
}

impl Persisted {
    /// The state of a vision that has seen nothing yet.
    pub fn new(cfg: &VisionConfig) -> Persisted {
        Persisted {
            seq: 0,
            session: None,
            dr: Reckoning(DeadReckoner::new()),
            anchor: OdomAnchor::new(),
            detect: Detection::new(cfg),
            middle_f: AdaptiveFilter2::new(
                cfg.traverse.middle_process_noise,
                25.0,
                cfg.traverse.filter_adapt_rate,
            ),
            lost: 0,
            last_side: 1.0,
            last_departure: None,
            measured_compass_deg: 0.0,
            searches: 0,
            trail: VecDeque::new(),
            unconfirmed: None,
            blind: Blind::default(),
        }
    }

    /// The dead-reckoned position, `[east, north]` m.
    pub fn dr_m(&self) -> Vector2<f64> {
        self.dr.0.position()
    }
}

/// The dead reckoning, saved as its position (`dr`) and the odometry
/// sample it last used (`dr_last`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(from = "ReckoningFields", into = "ReckoningFields")]
pub(crate) struct Reckoning(pub DeadReckoner);

#[derive(Serialize, Deserialize)]
struct ReckoningFields {
    dr_last: Option<OdomPose>,
    dr: Vector2<f64>,
}

impl From<ReckoningFields> for Reckoning {
    fn from(f: ReckoningFields) -> Self {
        let last = f.dr_last.map(|o| (o.x_m, o.y_m, o.heading_rad, o.session));
        Reckoning(DeadReckoner::resume(f.dr.x, f.dr.y, last))
    }
}

impl From<Reckoning> for ReckoningFields {
    fn from(r: Reckoning) -> Self {
        ReckoningFields {
            dr_last: r
                .0
                .last_sample()
                .map(|(x_m, y_m, heading_rad, session)| OdomPose {
                    x_m,
                    y_m,
                    heading_rad,
                    session,
                }),
            dr: r.0.position(),
        }
    }
}

/// Everything of a [`super::Genav`] that must outlive the process: the
/// phase (traversing, approaching with the crossing measured so far,
/// waiting for a decision with the report, turning, departing, searching,
/// returning) and the [`Persisted`] state. Plain data, serde-serialisable;
/// see [`super::Genav::snapshot`] and [`super::Genav::restore`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GenavState {
    /// The phase (named `state` in the state file).
    #[serde(rename = "state")]
    pub(crate) phase: Phase,
    #[serde(flatten)]
    pub(crate) kept: Persisted,
}

impl GenavState {
    /// The state of a vision that has seen nothing yet.
    pub(crate) fn new(cfg: &VisionConfig) -> GenavState {
        GenavState {
            phase: Phase::default(),
            kept: Persisted::new(cfg),
        }
    }
    /// The behaviour mode of this state (one of `behaviour`).
    pub fn mode(&self) -> u32 {
        self.phase.mode()
    }
    /// The phase.
    pub fn phase(&self) -> &Phase {
        &self.phase
    }
    /// The last report's sequence number.
    pub fn seq(&self) -> u64 {
        self.kept.seq
    }
    /// The dead-reckoned position, `[east, north]` m.
    pub fn dead_reckoning_m(&self) -> [f64; 2] {
        let v = self.kept.dr_m();
        [v.x, v.y]
    }
}
