//! Which profile a recording is written in, and the conversion of every
//! payload under it (pure): `foxglove` (the default: [`crate::channels`],
//! Foxglove protobuf schemas and JSON) or `ros2` ([`crate::ros2`], ROS 2
//! messages in CDR).

use vtm_geom::CameraCalibration;
use vtm_shared::payloads::{
    CompassHeading, CrossingDescription, ExitDecision, FrameHeader, GroundTruthPose, Odometry,
    Steering, VisionOverlay,
};

use crate::channels::{self, ImageMode, Record, RecordError};
use crate::ros2::Ros2;

/// The profile named on the command line (`--profile`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Profile {
    #[default]
    Foxglove,
    Ros2,
}

impl std::str::FromStr for Profile {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "foxglove" => Ok(Profile::Foxglove),
            "ros2" => Ok(Profile::Ros2),
            other => Err(format!("profile {other:?}: foxglove or ros2")),
        }
    }
}

/// How payloads become records.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Conversion {
    /// The foxglove profile, frames as `image`.
    Foxglove(ImageMode),
    /// The ros2 profile.
    Ros2(Ros2),
}

impl Conversion {
    /// The conversion of `profile`, frames as `image` (`camera`: the
    /// calibration the ros2 profile's camera info and mount come from).
    pub fn new(profile: Profile, image: ImageMode, camera: CameraCalibration) -> Self {
        match profile {
            Profile::Foxglove => Conversion::Foxglove(image),
            Profile::Ros2 => Conversion::Ros2(Ros2 { image, camera }),
        }
    }

    /// A frame's records (the ros2 profile adds its camera info).
    pub fn frame(&self, h: &FrameHeader, px: &[u8], log: u64) -> Result<Vec<Record>, RecordError> {
        match self {
            Conversion::Foxglove(image) => Ok(vec![channels::frame_record(h, px, log, *image)?]),
            Conversion::Ros2(r) => r.frame_records(h, px, log),
        }
    }

    pub fn odometry(&self, o: &Odometry, log: u64) -> Result<Vec<Record>, RecordError> {
        match self {
            Conversion::Foxglove(_) => Ok(channels::odometry_records(o, log)),
            Conversion::Ros2(r) => r.odometry_records(o, log),
        }
    }

    pub fn ground_truth(&self, g: &GroundTruthPose, log: u64) -> Result<Vec<Record>, RecordError> {
        match self {
            Conversion::Foxglove(_) => Ok(channels::ground_truth_records(g, log)),
            Conversion::Ros2(r) => r.ground_truth_records(g, log),
        }
    }

    pub fn compass(&self, c: &CompassHeading, log: u64) -> Result<Record, RecordError> {
        match self {
            Conversion::Foxglove(_) => Ok(channels::compass_record(c, log)),
            Conversion::Ros2(r) => r.compass_record(c, log),
        }
    }

    pub fn steering(&self, s: &Steering, log: u64) -> Result<Record, RecordError> {
        match self {
            Conversion::Foxglove(_) => Ok(channels::steering_record(s, log)),
            Conversion::Ros2(r) => r.steering_record(s, log),
        }
    }

    pub fn crossing(&self, c: &CrossingDescription, log: u64) -> Result<Record, RecordError> {
        match self {
            Conversion::Foxglove(_) => Ok(channels::crossing_record(c, log)),
            Conversion::Ros2(r) => r.crossing_record(c, log),
        }
    }

    pub fn decision(&self, d: &ExitDecision, log: u64) -> Result<Record, RecordError> {
        match self {
            Conversion::Foxglove(_) => Ok(channels::decision_record(d, log)),
            Conversion::Ros2(r) => r.decision_record(d, log),
        }
    }

    pub fn map(&self, text: &[u8], update: u64, log: u64) -> Result<Record, RecordError> {
        match self {
            Conversion::Foxglove(_) => channels::map_record(text, update, log),
            Conversion::Ros2(r) => r.map_record(text, update, log),
        }
    }

    /// Vision's overlay: its JSON and, in the foxglove profile, the image
    /// annotations drawn from it.
    pub fn overlay(&self, o: &VisionOverlay, log: u64) -> Result<Vec<Record>, RecordError> {
        match self {
            Conversion::Foxglove(_) => Ok(channels::overlay_records(o, log)),
            Conversion::Ros2(r) => Ok(vec![r.overlay_record(o, log)?]),
        }
    }

    /// The map drawn as a 3D scene: the foxglove profile's only (`None`
    /// in the ros2 profile).
    pub fn map_scene(
        &self,
        text: &[u8],
        update: u64,
        log: u64,
    ) -> Option<Result<Record, RecordError>> {
        match self {
            Conversion::Foxglove(_) => Some(channels::map_scene_record(text, update, log)),
            Conversion::Ros2(_) => None,
        }
    }

    /// The records a recording starts with, logged at `log`: the ros2
    /// profile's `/tf_static`; none in the foxglove profile.
    pub fn start(&self, log: u64) -> Result<Vec<Record>, RecordError> {
        match self {
            Conversion::Foxglove(_) => Ok(Vec::new()),
            Conversion::Ros2(r) => Ok(vec![r.static_tf_record(log)?]),
        }
    }
}
