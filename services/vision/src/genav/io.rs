//! The values [`super::Genav`] takes and gives: the sensor values of a frame,
//! the explorer's decisions, steering, crossing reports, input faults and the
//! debugging analysis of the last frame.

use nalgebra::Vector2;
use serde::{Deserialize, Serialize};

use crate::crossing::{CrossingFrame, OdomPose};
use crate::quality::SegmentationQuality;
use crate::traverse::{PathFeatures, Traversal};

/// The explorer's answer to a crossing report (one type with the explorer's).
pub use vtm_geom::Decision;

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
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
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
    /// Made after a frame vision could not see well in ([`crate::quality`],
    /// `crossing_flags::UNCERTAIN`); absent in an older state file: false.
    #[serde(default)]
    pub uncertain: bool,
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
    /// The frame's segmentation quality ([`crate::quality`]).
    pub quality: SegmentationQuality,
}
