//! The channel table of a recording and the conversion of every payload into
//! MCAP records (pure: payload in, encoded bytes out).
//!
//! | MCAP topic | schema | from |
//! |---|---|---|
//! | `camera/frame` | `foxglove.RawImage` (rgb8) or `foxglove.CompressedImage` (jpeg) | frames |
//! | `base/odometry` | `vtm.Odometry.v1` (JSON) | odometry, every field |
//! | `base/odometry/pose` | `foxglove.PoseInFrame` (frame `odom`) | odometry |
//! | `base/compass` | `vtm.CompassHeading.v1` (JSON) | compass |
//! | `vision/steering` | `vtm.Steering.v2` (JSON; v1 is read too) | steering |
//! | `vision/crossing` | `vtm.CrossingDescription.v1` (JSON) | crossings |
//! | `explorer/decision` | `vtm.ExitDecision.v1` (JSON) | decisions |
//! | `sim/ground_truth` | `vtm.GroundTruthPose.v1` (JSON) | true pose |
//! | `sim/ground_truth/pose` | `foxglove.PoseInFrame` (frame `world`) | true pose |
//! | `/tf` | `foxglove.FrameTransform` | `odom`→`base_link`, `world`→`robot_true` |
//! | `explorer/map` | `vtm-map/1` (JSON) | the explorer's `map.json` at every update |
//! | `vision/overlay` | `vtm.VisionOverlay.v2` (JSON) | what vision saw in each frame, in pixels |
//! | `camera/frame/annotations` | `foxglove.ImageAnnotations` | the same, drawn over the frame ([`crate::annotations`]) |
//! | `explorer/map/scene` | `foxglove.SceneUpdate` (frame `map`) | the same map for the 3D panel ([`crate::scene`]) |
//!
//! That is the foxglove profile (the default). The `ros2` profile
//! (`vtm-record --profile ros2`) records the same payloads as ROS 2
//! messages on ROS-style topics (`/camera/image_raw` or
//! `/camera/image_raw/compressed`, `/camera/camera_info`, `/odom`, `/tf`,
//! `/tf_static`, `/vision/steering`, `/vision/crossing`, ...): its table is
//! in [`crate::ros2`].
//!
//! The JSON channels carry every field of the payload (the feeder reads
//! them back losslessly); their JSON schemas come from the payload types
//! (`schemars`). Log time is the recorder's launch clock at receipt; publish
//! time is the payload's own time (a frame's capture time).

use std::io::Cursor;

use foxglove::schemas::{
    CompressedImage, FrameTransform, ImageAnnotations, Pose, PoseInFrame, Quaternion, RawImage,
    SceneUpdate, Timestamp, Vector3,
};
use foxglove::Encode;
use serde::Serialize;
use vtm_shared::payloads::{
    CompassHeading, CrossingDescription, ExitDecision, FrameHeader, GroundTruthPose, Odometry,
    Steering, VisionOverlay,
};

/// How frames are recorded.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ImageMode {
    /// `foxglove.RawImage`, rgb8, every byte of the frame.
    Raw,
    /// `foxglove.CompressedImage`, JPEG of this quality (1-100).
    Jpeg { quality: u8 },
}

/// A channel of a recording.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Chan {
    Frame,
    Odometry,
    OdometryPose,
    Compass,
    Steering,
    Crossing,
    Decision,
    GroundTruth,
    GroundTruthPose,
    Tf,
    Map,
    MapScene,
    Overlay,
    Annotations,
    /// The camera's calibration with every frame (the `ros2` profile only).
    CameraInfo,
    /// The camera's mount, once (the `ros2` profile only).
    TfStatic,
}

impl Chan {
    /// Every channel of the foxglove profile, in the order they are declared
    /// in a recording (the `ros2` profile's: [`crate::ros2::CHANNELS`]).
    pub const ALL: [Chan; 14] = [
        Chan::Frame,
        Chan::Odometry,
        Chan::OdometryPose,
        Chan::Compass,
        Chan::Steering,
        Chan::Crossing,
        Chan::Decision,
        Chan::GroundTruth,
        Chan::GroundTruthPose,
        Chan::Tf,
        Chan::Map,
        Chan::MapScene,
        Chan::Overlay,
        Chan::Annotations,
    ];

    /// The MCAP topic name in the foxglove profile (the `ros2` profile's:
    /// [`crate::ros2::topic_and_type`]).
    pub fn topic(self) -> &'static str {
        match self {
            Chan::Frame => "camera/frame",
            Chan::Odometry => "base/odometry",
            Chan::OdometryPose => "base/odometry/pose",
            Chan::Compass => "base/compass",
            Chan::Steering => "vision/steering",
            Chan::Crossing => "vision/crossing",
            Chan::Decision => "explorer/decision",
            Chan::GroundTruth => "sim/ground_truth",
            Chan::GroundTruthPose => "sim/ground_truth/pose",
            Chan::Tf => "/tf",
            Chan::Map => "explorer/map",
            Chan::MapScene => "explorer/map/scene",
            Chan::Overlay => "vision/overlay",
            Chan::Annotations => "camera/frame/annotations",
            Chan::CameraInfo => "/camera/camera_info",
            Chan::TfStatic => "/tf_static",
        }
    }

    /// The channel of MCAP topic `topic`.
    pub fn by_topic(topic: &str) -> Option<Chan> {
        Chan::ALL.into_iter().find(|c| c.topic() == topic)
    }
}

/// The pipeline topics a recording takes (`--topics`): every one, or a
/// list of `vtm_shared::topics` names and `explorer/map` (the map file).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TopicSelection(Option<Vec<&'static str>>);

impl TopicSelection {
    /// Every topic.
    pub fn all() -> Self {
        TopicSelection(None)
    }

    /// Whether pipeline topic (or `explorer/map`) `topic` is recorded.
    pub fn contains(&self, topic: &str) -> bool {
        self.0.as_ref().is_none_or(|l| l.contains(&topic))
    }
}

impl std::str::FromStr for TopicSelection {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        if s.trim() == "all" {
            return Ok(TopicSelection::all());
        }
        let known = || {
            vtm_shared::topics::ALL
                .iter()
                .map(|t| t.name)
                .chain([Chan::Map.topic()])
        };
        let mut list = Vec::new();
        for part in s.split(',').map(str::trim).filter(|p| !p.is_empty()) {
            match known().find(|k| *k == part) {
                Some(k) => list.push(k),
                None => {
                    return Err(format!(
                        "--topics {s}: {part:?} is not a topic (all, or some of: {})",
                        known().collect::<Vec<_>>().join(", ")
                    ))
                }
            }
        }
        if list.is_empty() {
            return Err(format!("--topics {s:?}: no topic named (all, or a list)"));
        }
        Ok(TopicSelection(Some(list)))
    }
}

/// A channel's declaration: topic, schema and message encoding.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ChannelDef {
    pub chan: Chan,
    pub topic: &'static str,
    pub schema_name: String,
    /// `protobuf` or `jsonschema`.
    pub schema_encoding: String,
    pub schema_data: Vec<u8>,
    /// `protobuf` or `json`.
    pub message_encoding: String,
}

/// Schema name of the map channel.
pub const MAP_SCHEMA: &str = "vtm-map/1";

fn foxglove_def<T: Encode>(chan: Chan) -> ChannelDef {
    let s = T::get_schema().expect("every foxglove schema type has a schema");
    ChannelDef {
        chan,
        topic: chan.topic(),
        schema_name: s.name,
        schema_encoding: s.encoding,
        schema_data: s.data.into_owned(),
        message_encoding: T::get_message_encoding(),
    }
}

fn json_def<T: schemars::JsonSchema>(chan: Chan, name: &str) -> ChannelDef {
    let mut schema = schemars::schema_for!(T);
    schema.insert("title".into(), name.into());
    ChannelDef {
        chan,
        topic: chan.topic(),
        schema_name: name.to_string(),
        schema_encoding: "jsonschema".into(),
        schema_data: serde_json::to_vec(&schema).expect("a JSON schema serialises"),
        message_encoding: "json".into(),
    }
}

/// The declaration of channel `chan` when frames are recorded as `image`;
/// `None` for a channel of the `ros2` profile only ([`Chan::CameraInfo`],
/// [`Chan::TfStatic`]: [`crate::ros2::channel_table`] declares them).
pub fn channel_def(chan: Chan, image: ImageMode) -> Option<ChannelDef> {
    use vtm_shared::topics as t;
    Some(match chan {
        Chan::Frame => match image {
            ImageMode::Raw => foxglove_def::<RawImage>(chan),
            ImageMode::Jpeg { .. } => foxglove_def::<CompressedImage>(chan),
        },
        Chan::Odometry => json_def::<Odometry>(chan, t::ODOMETRY.spec.type_name),
        Chan::OdometryPose | Chan::GroundTruthPose => foxglove_def::<PoseInFrame>(chan),
        Chan::Compass => json_def::<CompassHeading>(chan, t::COMPASS.spec.type_name),
        Chan::Steering => json_def::<Steering>(chan, t::STEERING.spec.type_name),
        Chan::Crossing => json_def::<CrossingDescription>(chan, t::CROSSING.spec.type_name),
        Chan::Decision => json_def::<ExitDecision>(chan, t::DECISION.spec.type_name),
        Chan::GroundTruth => json_def::<GroundTruthPose>(chan, t::GROUND_TRUTH.spec.type_name),
        Chan::Tf => foxglove_def::<FrameTransform>(chan),
        Chan::MapScene => foxglove_def::<SceneUpdate>(chan),
        Chan::Overlay => json_def::<VisionOverlay>(chan, t::VISION_OVERLAY.spec.type_name),
        Chan::Annotations => foxglove_def::<ImageAnnotations>(chan),
        Chan::CameraInfo | Chan::TfStatic => return None,
        Chan::Map => ChannelDef {
            chan,
            topic: chan.topic(),
            schema_name: MAP_SCHEMA.into(),
            schema_encoding: "jsonschema".into(),
            schema_data: br#"{"title":"vtm-map/1","description":"the explorer's map.json (format vtm-map/1) at every update","type":"object"}"#.to_vec(),
            message_encoding: "json".into(),
        },
    })
}

/// Every channel's declaration.
pub fn channel_table(image: ImageMode) -> Vec<ChannelDef> {
    Chan::ALL
        .iter()
        .filter_map(|&c| channel_def(c, image))
        .collect()
}

/// One message of a recording, encoded.
#[derive(Debug, Clone, PartialEq)]
pub struct Record {
    pub chan: Chan,
    /// The payload's own sequence number (truncated to 32 bits).
    pub sequence: u32,
    /// Launch-clock time the recorder received it.
    pub log_time_ns: u64,
    /// The payload's own time (a frame's capture time).
    pub publish_time_ns: u64,
    pub data: Vec<u8>,
}

/// A foxglove timestamp of a launch-clock time.
pub fn timestamp(ns: u64) -> Timestamp {
    Timestamp::new((ns / 1_000_000_000) as u32, (ns % 1_000_000_000) as u32)
}

fn encode<T: Encode>(m: &T) -> Vec<u8> {
    let mut buf = Vec::with_capacity(m.encoded_len().unwrap_or(256));
    // A Vec grows as needed: encoding into it cannot run out of space.
    m.encode(&mut buf).expect("encoding into a Vec");
    buf
}

fn json<T: Serialize>(m: &T) -> Vec<u8> {
    serde_json::to_vec(m).expect("payloads serialise to JSON")
}

fn yaw_quaternion(yaw_rad: f64) -> Quaternion {
    let h = yaw_rad / 2.0;
    Quaternion {
        x: 0.0,
        y: 0.0,
        z: h.sin(),
        w: h.cos(),
    }
}

fn pose(x: f64, y: f64, yaw_rad: f64) -> Pose {
    Pose {
        position: Some(Vector3 { x, y, z: 0.0 }),
        orientation: Some(yaw_quaternion(yaw_rad)),
    }
}

fn transform(time_ns: u64, parent: &str, child: &str, x: f64, y: f64, yaw: f64) -> FrameTransform {
    FrameTransform {
        timestamp: Some(timestamp(time_ns)),
        parent_frame_id: parent.into(),
        child_frame_id: child.into(),
        translation: Some(Vector3 { x, y, z: 0.0 }),
        rotation: Some(yaw_quaternion(yaw)),
    }
}

/// The record of a camera frame. The header is checked first (a frame the
/// pipeline would refuse is not recorded: the error says why).
pub fn frame_record(
    header: &FrameHeader,
    pixels: &[u8],
    log_time_ns: u64,
    image: ImageMode,
) -> Result<Record, RecordError> {
    header.check(pixels.len())?;
    let n = header.stride_bytes as usize * header.height_px as usize;
    let pixels = &pixels[..n];
    let data = match image {
        ImageMode::Raw => encode(&RawImage {
            timestamp: Some(timestamp(header.capture_time_ns)),
            frame_id: "camera".into(),
            width: header.width_px,
            height: header.height_px,
            encoding: "rgb8".into(),
            step: header.stride_bytes,
            data: foxglove::bytes::Bytes::copy_from_slice(pixels),
        }),
        ImageMode::Jpeg { quality } => encode(&CompressedImage {
            timestamp: Some(timestamp(header.capture_time_ns)),
            frame_id: "camera".into(),
            data: jpeg(pixels, header.width_px, header.height_px, quality)?.into(),
            format: "jpeg".into(),
        }),
    };
    Ok(Record {
        chan: Chan::Frame,
        sequence: header.seq as u32,
        log_time_ns,
        publish_time_ns: header.capture_time_ns,
        data,
    })
}

/// JPEG of an RGB8 frame.
pub fn jpeg(pixels: &[u8], width: u32, height: u32, quality: u8) -> Result<Vec<u8>, RecordError> {
    let mut out = Cursor::new(Vec::with_capacity(pixels.len() / 8));
    image::codecs::jpeg::JpegEncoder::new_with_quality(&mut out, quality.clamp(1, 100))
        .encode(pixels, width, height, image::ExtendedColorType::Rgb8)
        .map_err(|source| RecordError::Jpeg {
            width,
            height,
            source,
        })?;
    Ok(out.into_inner())
}

/// Why a frame or the map is not recorded.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    #[error("{0}")]
    Frame(#[from] vtm_shared::payloads::FrameError),
    #[error("JPEG encoding of a {width}x{height} frame failed: {source}")]
    Jpeg {
        width: u32,
        height: u32,
        source: image::ImageError,
    },
    #[error("map.json is not JSON: {0}")]
    MapNotJson(#[from] serde_json::Error),
    #[error("map.json is not a JSON object")]
    MapNotObject,
    #[error("map.json is no vtm-map/1 map: {0}")]
    MapInvalid(#[from] vtm_geom::map::MapError),
    #[error("{0}")]
    Cdr(#[from] crate::ros2::cdr::CdrError),
}

fn json_record<T: Serialize>(chan: Chan, seq: u64, time_ns: u64, log: u64, m: &T) -> Record {
    Record {
        chan,
        sequence: seq as u32,
        log_time_ns: log,
        publish_time_ns: time_ns,
        data: json(m),
    }
}

/// Odometry: every field as JSON, the pose in frame `odom`, and the
/// `odom`→`base_link` transform.
pub fn odometry_records(o: &Odometry, log: u64) -> Vec<Record> {
    let p = PoseInFrame {
        timestamp: Some(timestamp(o.time_ns)),
        frame_id: "odom".into(),
        pose: Some(pose(o.x_m, o.y_m, o.heading_rad)),
    };
    let tf = transform(o.time_ns, "odom", "base_link", o.x_m, o.y_m, o.heading_rad);
    vec![
        json_record(Chan::Odometry, o.seq, o.time_ns, log, o),
        Record {
            data: encode(&p),
            ..json_record(Chan::OdometryPose, o.seq, o.time_ns, log, &())
        },
        Record {
            data: encode(&tf),
            ..json_record(Chan::Tf, o.seq, o.time_ns, log, &())
        },
    ]
}

/// The true pose: every field as JSON, the pose in frame `world` (x east,
/// y north) and the `world`→`robot_true` transform.
pub fn ground_truth_records(g: &GroundTruthPose, log: u64) -> Vec<Record> {
    let p = PoseInFrame {
        timestamp: Some(timestamp(g.time_ns)),
        frame_id: "world".into(),
        pose: Some(pose(g.east_m, g.north_m, g.yaw_rad)),
    };
    let tf = transform(
        g.time_ns,
        "world",
        "robot_true",
        g.east_m,
        g.north_m,
        g.yaw_rad,
    );
    vec![
        json_record(Chan::GroundTruth, g.seq, g.time_ns, log, g),
        Record {
            data: encode(&p),
            ..json_record(Chan::GroundTruthPose, g.seq, g.time_ns, log, &())
        },
        Record {
            data: encode(&tf),
            ..json_record(Chan::Tf, g.seq, g.time_ns, log, &())
        },
    ]
}

pub fn compass_record(c: &CompassHeading, log: u64) -> Record {
    json_record(Chan::Compass, c.seq, c.time_ns, log, c)
}

pub fn steering_record(s: &Steering, log: u64) -> Record {
    json_record(Chan::Steering, s.seq, s.time_ns, log, s)
}

pub fn crossing_record(c: &CrossingDescription, log: u64) -> Record {
    json_record(Chan::Crossing, c.seq, c.time_ns, log, c)
}

pub fn decision_record(d: &ExitDecision, log: u64) -> Record {
    json_record(Chan::Decision, d.crossing_seq, d.time_ns, log, d)
}

/// Vision's overlay: every field as JSON, and drawn as image annotations
/// stamped with the frame's capture time.
pub fn overlay_records(o: &VisionOverlay, log: u64) -> Vec<Record> {
    vec![
        json_record(Chan::Overlay, o.seq, o.time_ns, log, o),
        Record {
            data: encode(&crate::annotations::image_annotations(o)),
            ..json_record(Chan::Annotations, o.seq, o.time_ns, log, &())
        },
    ]
}

/// The explorer's `map.json` (`update` counts the updates seen). Text that is
/// not JSON is refused (a half-written file would be; the explorer writes
/// atomically, so it never should).
pub fn map_record(text: &[u8], update: u64, log: u64) -> Result<Record, RecordError> {
    let v: serde_json::Value = serde_json::from_slice(text)?;
    if !v.is_object() {
        return Err(RecordError::MapNotObject);
    }
    Ok(Record {
        chan: Chan::Map,
        sequence: update as u32,
        log_time_ns: log,
        publish_time_ns: log,
        data: serde_json::to_vec(&v).expect("a JSON value serialises"),
    })
}

/// The explorer's `map.json` as a scene for the 3D panel
/// ([`crate::scene::map_scene`]); text that is not a valid `vtm-map/1`
/// map is refused (its JSON is still recorded by [`map_record`]).
pub fn map_scene_record(text: &[u8], update: u64, log: u64) -> Result<Record, RecordError> {
    let text = std::str::from_utf8(text).map_err(|_| RecordError::MapNotObject)?;
    let map = vtm_geom::map::TopoMap::from_json_str(text)?;
    Ok(Record {
        chan: Chan::MapScene,
        sequence: update as u32,
        log_time_ns: log,
        publish_time_ns: log,
        data: encode(&crate::scene::map_scene(&map, log)),
    })
}

#[cfg(test)]
mod tests;
