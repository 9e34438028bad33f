//! The `ros2` profile (`vtm-record --profile ros2`): the channels of a
//! recording as ROS 2 messages, CDR-encoded under `ros2msg` schemas, an MCAP
//! file `ros2 bag` and the `rosbags` library read (pure: payload in, encoded
//! bytes out).
//!
//! | MCAP topic | ROS 2 type | from |
//! |---|---|---|
//! | `/camera/image_raw` | `sensor_msgs/msg/Image` (rgb8) | frames (raw) |
//! | `/camera/image_raw/compressed` | `sensor_msgs/msg/CompressedImage` (jpeg) | frames (`--jpeg Q`) |
//! | `/camera/camera_info` | `sensor_msgs/msg/CameraInfo` | the camera calibration, with every frame |
//! | `/odom` | `nav_msgs/msg/Odometry` (frame `odom`, child `base_link`) | odometry |
//! | `/tf` | `tf2_msgs/msg/TFMessage` | `odom`→`base_link` (odometry), `world`→`robot_true` (true pose) |
//! | `/tf_static` | `tf2_msgs/msg/TFMessage` | `base_link`→`camera_link`→`camera_optical_frame`, once at the start |
//! | `/vision/steering` | `geometry_msgs/msg/Twist` | steering: `linear.x` forward speed, `angular.z` turn rate |
//! | `/base/compass` | `std_msgs/msg/String` | compass, the foxglove profile's JSON |
//! | `/vision/crossing` | `std_msgs/msg/String` | crossings, JSON |
//! | `/explorer/decision` | `std_msgs/msg/String` | decisions, JSON |
//! | `/sim/ground_truth` | `std_msgs/msg/String` | true pose, JSON |
//! | `/explorer/map` | `std_msgs/msg/String` | the explorer's `map.json`, JSON |
//!
//! Steering is not on `/cmd_vel`: a `ros2 bag play` next to a real robot's
//! driver must not drive it. Header stamps are the payload's own time (a
//! frame's capture time, odometry's time) on the launch clock; log and
//! publish times are the foxglove profile's. Frames are in
//! `camera_optical_frame` (z along the optical axis, x right, y down);
//! `base_link` is vtm's robot frame (x forward, y left, z up, on the ground
//! below the robot centre), and `camera_link` sits where the calibration
//! (`launch/config/camera.toml`) puts the camera, pitched down by its tilt.
//! Odometry covariances are all zero (not estimated).

pub mod cdr;
pub mod msgs;
pub mod schema;
#[cfg(test)]
mod tests;

use vtm_geom::CameraCalibration;
use vtm_shared::payloads::{
    CompassHeading, CrossingDescription, ExitDecision, FrameHeader, GroundTruthPose, Odometry,
    Steering, VisionOverlay,
};

use crate::channels::{self, Chan, ChannelDef, ImageMode, Record, RecordError};
use msgs::{
    CameraInfo, CompressedImage, Header, Image, Quaternion, Ros2Msg, StringMsg, TfMessage, Time,
    TransformStamped, Twist, Vector3,
};

/// The MCAP profile name of a `ros2` recording.
pub const PROFILE: &str = "ros2";

/// The frame of the camera's images.
pub const OPTICAL_FRAME: &str = "camera_optical_frame";

/// Every channel of the profile, in the order they are declared.
pub const CHANNELS: [Chan; 12] = [
    Chan::Frame,
    Chan::CameraInfo,
    Chan::Odometry,
    Chan::Tf,
    Chan::TfStatic,
    Chan::Steering,
    Chan::Compass,
    Chan::Crossing,
    Chan::Decision,
    Chan::GroundTruth,
    Chan::Map,
    Chan::Overlay,
];

/// The topic and ROS 2 type of channel `chan`; `None` for a channel the
/// profile does not have (the foxglove profile's poses: `/odom` and `/tf`
/// carry them; its map scene and image annotations, Foxglove's own types:
/// `/explorer/map` and `/vision/overlay` carry what they draw).
pub fn topic_and_type(chan: Chan, image: ImageMode) -> Option<(&'static str, &'static str)> {
    Some(match chan {
        Chan::Frame => match image {
            ImageMode::Raw => ("/camera/image_raw", Image::NAME),
            ImageMode::Jpeg { .. } => ("/camera/image_raw/compressed", CompressedImage::NAME),
        },
        Chan::CameraInfo => ("/camera/camera_info", CameraInfo::NAME),
        Chan::Odometry => ("/odom", msgs::Odometry::NAME),
        Chan::Tf => ("/tf", TfMessage::NAME),
        Chan::TfStatic => ("/tf_static", TfMessage::NAME),
        Chan::Steering => ("/vision/steering", Twist::NAME),
        Chan::Compass => ("/base/compass", StringMsg::NAME),
        Chan::Crossing => ("/vision/crossing", StringMsg::NAME),
        Chan::Decision => ("/explorer/decision", StringMsg::NAME),
        Chan::GroundTruth => ("/sim/ground_truth", StringMsg::NAME),
        Chan::Map => ("/explorer/map", StringMsg::NAME),
        Chan::Overlay => ("/vision/overlay", StringMsg::NAME),
        Chan::OdometryPose | Chan::GroundTruthPose | Chan::MapScene | Chan::Annotations => {
            return None
        }
    })
}

/// A channel's metadata: key, value.
pub type ChannelMeta = Vec<(String, String)>;

/// The QoS rosbag2 records for `/tf_static` (transient local, as
/// `robot_state_publisher` offers it), so `ros2 bag play` latches it.
const TF_STATIC_QOS: &str = "- history: 3\n  depth: 0\n  reliability: 1\n  durability: 1\n  deadline:\n    sec: 2147483647\n    nsec: 4294967295\n  lifespan:\n    sec: 2147483647\n    nsec: 4294967295\n  liveliness: 1\n  liveliness_lease_duration:\n    sec: 2147483647\n    nsec: 4294967295\n  avoid_ros_namespace_conventions: false\n";

/// Every channel's declaration, and the channel metadata of each (the
/// `/tf_static` QoS).
pub fn channel_table(image: ImageMode) -> Vec<(ChannelDef, ChannelMeta)> {
    CHANNELS
        .iter()
        .filter_map(|&chan| {
            let (topic, ty) = topic_and_type(chan, image)?;
            let def = ChannelDef {
                chan,
                topic,
                schema_name: ty.to_string(),
                schema_encoding: "ros2msg".into(),
                schema_data: schema::schema_data(ty)?,
                message_encoding: "cdr".into(),
            };
            let meta = match chan {
                Chan::TfStatic => vec![("offered_qos_profiles".into(), TF_STATIC_QOS.into())],
                _ => Vec::new(),
            };
            Some((def, meta))
        })
        .collect()
}

/// The `ros2` conversion of payloads: frames as `image`, camera info from
/// the calibration `camera`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ros2 {
    pub image: ImageMode,
    pub camera: CameraCalibration,
}

fn header(ns: u64, frame_id: &str) -> Header<'_> {
    Header {
        stamp: Time::from_ns(ns),
        frame_id,
    }
}

fn yaw(yaw_rad: f64) -> Quaternion {
    let h = yaw_rad / 2.0;
    Quaternion {
        z: h.sin(),
        w: h.cos(),
        ..Quaternion::default()
    }
}

fn planar_tf<'a>(
    ns: u64,
    parent: &'a str,
    child: &'a str,
    x: f64,
    y: f64,
    yaw_rad: f64,
) -> TransformStamped<'a> {
    TransformStamped {
        header: header(ns, parent),
        child_frame_id: child,
        translation: Vector3 { x, y, z: 0.0 },
        rotation: yaw(yaw_rad),
    }
}

fn record(chan: Chan, seq: u64, time_ns: u64, log: u64, data: Vec<u8>) -> Record {
    Record {
        chan,
        sequence: seq as u32,
        log_time_ns: log,
        publish_time_ns: time_ns,
        data,
    }
}

/// A foxglove-profile JSON record as a `std_msgs/msg/String` of the same JSON.
fn as_string(r: Record) -> Result<Record, RecordError> {
    // serde_json writes UTF-8; a lossy view never changes valid text.
    let text = String::from_utf8_lossy(&r.data).into_owned();
    let data = StringMsg { data: &text }.encode()?;
    Ok(Record { data, ..r })
}

impl Ros2 {
    /// The camera's pinhole model as `sensor_msgs/msg/CameraInfo` (no
    /// distortion: `plumb_bob` with zero coefficients).
    pub fn camera_info(&self, stamp_ns: u64) -> Result<Vec<u8>, RecordError> {
        let c = &self.camera;
        let (fx, fy, cx, cy) = (c.fx_px, c.fy_px, c.cx_px, c.cy_px);
        let info = CameraInfo {
            header: header(stamp_ns, OPTICAL_FRAME),
            height: c.height_px,
            width: c.width_px,
            distortion_model: "plumb_bob",
            d: &[0.0; 5],
            k: [fx, 0.0, cx, 0.0, fy, cy, 0.0, 0.0, 1.0],
            r: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
            p: [fx, 0.0, cx, 0.0, 0.0, fy, cy, 0.0, 0.0, 0.0, 1.0, 0.0],
            binning_x: 0,
            binning_y: 0,
            roi: Default::default(),
        };
        Ok(info.encode()?)
    }

    /// A frame as an image and its camera info. The header is checked
    /// first, as the foxglove profile does.
    pub fn frame_records(
        &self,
        h: &FrameHeader,
        pixels: &[u8],
        log: u64,
    ) -> Result<Vec<Record>, RecordError> {
        h.check(pixels.len())?;
        let pixels = &pixels[..h.stride_bytes as usize * h.height_px as usize];
        let hd = header(h.capture_time_ns, OPTICAL_FRAME);
        let data = match self.image {
            ImageMode::Raw => Image {
                header: hd,
                height: h.height_px,
                width: h.width_px,
                encoding: "rgb8",
                is_bigendian: 0,
                step: h.stride_bytes,
                data: pixels,
            }
            .encode()?,
            ImageMode::Jpeg { quality } => {
                let jpeg = channels::jpeg(pixels, h.width_px, h.height_px, quality)?;
                CompressedImage {
                    header: hd,
                    format: "jpeg",
                    data: &jpeg,
                }
                .encode()?
            }
        };
        let (t, seq) = (h.capture_time_ns, h.seq);
        Ok(vec![
            record(Chan::Frame, seq, t, log, data),
            record(Chan::CameraInfo, seq, t, log, self.camera_info(t)?),
        ])
    }

    /// `/tf_static`: `base_link`→`camera_link` (the camera's mount: ahead
    /// by `forward_m`, up by `height_m`, pitched down by `tilt_deg`) and
    /// `camera_link`→`camera_optical_frame`, stamped `log`.
    pub fn static_tf_record(&self, log: u64) -> Result<Record, RecordError> {
        let c = &self.camera;
        let half = c.tilt_deg.to_radians() / 2.0;
        let mount = TransformStamped {
            header: header(log, "base_link"),
            child_frame_id: "camera_link",
            translation: Vector3 {
                x: c.forward_m,
                y: 0.0,
                z: c.height_m,
            },
            // Positive about y (left) pitches x (forward) down.
            rotation: Quaternion {
                y: half.sin(),
                w: half.cos(),
                ..Quaternion::default()
            },
        };
        let optical = TransformStamped {
            header: header(log, "camera_link"),
            child_frame_id: OPTICAL_FRAME,
            translation: Vector3::default(),
            rotation: Quaternion {
                x: -0.5,
                y: 0.5,
                z: -0.5,
                w: 0.5,
            },
        };
        let data = TfMessage {
            transforms: vec![mount, optical],
        }
        .encode()?;
        Ok(record(Chan::TfStatic, 0, log, log, data))
    }

    /// Odometry on `/odom` (pose in `odom`, twist in `base_link`) and the
    /// `odom`→`base_link` transform.
    pub fn odometry_records(&self, o: &Odometry, log: u64) -> Result<Vec<Record>, RecordError> {
        let odom = msgs::Odometry {
            header: header(o.time_ns, "odom"),
            child_frame_id: "base_link",
            position: Vector3 {
                x: o.x_m,
                y: o.y_m,
                z: 0.0,
            },
            orientation: yaw(o.heading_rad),
            pose_covariance: [0.0; 36],
            linear: Vector3 {
                x: o.forward_mps,
                ..Vector3::default()
            },
            angular: Vector3 {
                z: o.turn_rate_radps,
                ..Vector3::default()
            },
            twist_covariance: [0.0; 36],
        };
        let tf = TfMessage {
            transforms: vec![planar_tf(
                o.time_ns,
                "odom",
                "base_link",
                o.x_m,
                o.y_m,
                o.heading_rad,
            )],
        };
        let (t, seq) = (o.time_ns, o.seq);
        Ok(vec![
            record(Chan::Odometry, seq, t, log, odom.encode()?),
            record(Chan::Tf, seq, t, log, tf.encode()?),
        ])
    }

    /// The true pose as JSON text, and the `world`→`robot_true` transform.
    pub fn ground_truth_records(
        &self,
        g: &GroundTruthPose,
        log: u64,
    ) -> Result<Vec<Record>, RecordError> {
        let mut rs = channels::ground_truth_records(g, log);
        let tf = TfMessage {
            transforms: vec![planar_tf(
                g.time_ns,
                "world",
                "robot_true",
                g.east_m,
                g.north_m,
                g.yaw_rad,
            )],
        };
        let json = as_string(rs.swap_remove(0))?;
        Ok(vec![
            json,
            record(Chan::Tf, g.seq, g.time_ns, log, tf.encode()?),
        ])
    }

    /// Steering as a twist.
    pub fn steering_record(&self, s: &Steering, log: u64) -> Result<Record, RecordError> {
        let twist = Twist {
            linear: Vector3 {
                x: s.forward_mps,
                ..Vector3::default()
            },
            angular: Vector3 {
                z: s.turn_rate_radps,
                ..Vector3::default()
            },
        };
        Ok(record(
            Chan::Steering,
            s.seq,
            s.time_ns,
            log,
            twist.encode()?,
        ))
    }

    pub fn compass_record(&self, c: &CompassHeading, log: u64) -> Result<Record, RecordError> {
        as_string(channels::compass_record(c, log))
    }

    pub fn crossing_record(
        &self,
        c: &CrossingDescription,
        log: u64,
    ) -> Result<Record, RecordError> {
        as_string(channels::crossing_record(c, log))
    }

    pub fn decision_record(&self, d: &ExitDecision, log: u64) -> Result<Record, RecordError> {
        as_string(channels::decision_record(d, log))
    }

    /// The explorer's `map.json`, refused as the foxglove profile refuses it.
    pub fn map_record(&self, text: &[u8], update: u64, log: u64) -> Result<Record, RecordError> {
        as_string(channels::map_record(text, update, log)?)
    }

    /// Vision's overlay as a `std_msgs/msg/String` of its JSON.
    pub fn overlay_record(&self, o: &VisionOverlay, log: u64) -> Result<Record, RecordError> {
        let json = channels::overlay_records(o, log).swap_remove(0);
        as_string(json)
    }
}
