//! The ROS 2 messages a `ros2` recording carries, as plain structures, and
//! their CDR encoding (field by field, in the order of their `.msg`
//! definitions in `msg/`).

use super::cdr::{CdrError, CdrWriter};

/// `builtin_interfaces/msg/Time`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Time {
    pub sec: i32,
    pub nanosec: u32,
}

impl Time {
    /// A launch-clock time in nanoseconds; seconds past `i32::MAX` saturate.
    pub fn from_ns(ns: u64) -> Self {
        let sec = i32::try_from(ns / 1_000_000_000).unwrap_or(i32::MAX);
        Time {
            sec,
            nanosec: (ns % 1_000_000_000) as u32,
        }
    }
}

/// `std_msgs/msg/Header`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Header<'a> {
    pub stamp: Time,
    pub frame_id: &'a str,
}

/// `geometry_msgs/msg/Vector3` (and `Point`: the same fields).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Vector3 {
    pub x: f64,
    pub y: f64,
    pub z: f64,
}

/// `geometry_msgs/msg/Quaternion`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Quaternion {
    pub x: f64,
    pub y: f64,
    pub z: f64,
    pub w: f64,
}

impl Default for Quaternion {
    fn default() -> Self {
        Quaternion {
            x: 0.0,
            y: 0.0,
            z: 0.0,
            w: 1.0,
        }
    }
}

/// `geometry_msgs/msg/TransformStamped`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TransformStamped<'a> {
    pub header: Header<'a>,
    pub child_frame_id: &'a str,
    pub translation: Vector3,
    pub rotation: Quaternion,
}

/// `nav_msgs/msg/Odometry`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Odometry<'a> {
    pub header: Header<'a>,
    pub child_frame_id: &'a str,
    pub position: Vector3,
    pub orientation: Quaternion,
    pub pose_covariance: [f64; 36],
    pub linear: Vector3,
    pub angular: Vector3,
    pub twist_covariance: [f64; 36],
}

/// `sensor_msgs/msg/Image`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Image<'a> {
    pub header: Header<'a>,
    pub height: u32,
    pub width: u32,
    pub encoding: &'a str,
    pub is_bigendian: u8,
    pub step: u32,
    pub data: &'a [u8],
}

/// `sensor_msgs/msg/CompressedImage`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CompressedImage<'a> {
    pub header: Header<'a>,
    pub format: &'a str,
    pub data: &'a [u8],
}

/// `sensor_msgs/msg/RegionOfInterest`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct RegionOfInterest {
    pub x_offset: u32,
    pub y_offset: u32,
    pub height: u32,
    pub width: u32,
    pub do_rectify: bool,
}

/// `sensor_msgs/msg/CameraInfo`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CameraInfo<'a> {
    pub header: Header<'a>,
    pub height: u32,
    pub width: u32,
    pub distortion_model: &'a str,
    pub d: &'a [f64],
    pub k: [f64; 9],
    pub r: [f64; 9],
    pub p: [f64; 12],
    pub binning_x: u32,
    pub binning_y: u32,
    pub roi: RegionOfInterest,
}

/// `geometry_msgs/msg/Twist`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Twist {
    pub linear: Vector3,
    pub angular: Vector3,
}

/// A ROS 2 message type: its full name and its CDR body.
pub trait Ros2Msg {
    /// `pkg/msg/Type`.
    const NAME: &'static str;
    /// Writes the fields, in definition order.
    fn write(&self, w: &mut CdrWriter) -> Result<(), CdrError>;
    /// The whole CDR message: encapsulation header and body.
    fn encode(&self) -> Result<Vec<u8>, CdrError> {
        let mut w = CdrWriter::default();
        self.write(&mut w)?;
        Ok(w.finish())
    }
}

fn header(w: &mut CdrWriter, h: &Header) -> Result<(), CdrError> {
    w.i32(h.stamp.sec).u32(h.stamp.nanosec).string(h.frame_id)?;
    Ok(())
}

fn vector3(w: &mut CdrWriter, v: &Vector3) {
    w.f64(v.x).f64(v.y).f64(v.z);
}

fn quaternion(w: &mut CdrWriter, q: &Quaternion) {
    w.f64(q.x).f64(q.y).f64(q.z).f64(q.w);
}

impl Ros2Msg for TransformStamped<'_> {
    const NAME: &'static str = "geometry_msgs/msg/TransformStamped";
    fn write(&self, w: &mut CdrWriter) -> Result<(), CdrError> {
        header(w, &self.header)?;
        w.string(self.child_frame_id)?;
        vector3(w, &self.translation);
        quaternion(w, &self.rotation);
        Ok(())
    }
}

/// `tf2_msgs/msg/TFMessage`: a sequence of transforms.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct TfMessage<'a> {
    pub transforms: Vec<TransformStamped<'a>>,
}

impl Ros2Msg for TfMessage<'_> {
    const NAME: &'static str = "tf2_msgs/msg/TFMessage";
    fn write(&self, w: &mut CdrWriter) -> Result<(), CdrError> {
        w.seq_len(self.transforms.len())?;
        self.transforms.iter().try_for_each(|t| t.write(w))
    }
}

impl Ros2Msg for Odometry<'_> {
    const NAME: &'static str = "nav_msgs/msg/Odometry";
    fn write(&self, w: &mut CdrWriter) -> Result<(), CdrError> {
        header(w, &self.header)?;
        w.string(self.child_frame_id)?;
        vector3(w, &self.position);
        quaternion(w, &self.orientation);
        w.f64_array(&self.pose_covariance);
        vector3(w, &self.linear);
        vector3(w, &self.angular);
        w.f64_array(&self.twist_covariance);
        Ok(())
    }
}

impl Ros2Msg for Image<'_> {
    const NAME: &'static str = "sensor_msgs/msg/Image";
    fn write(&self, w: &mut CdrWriter) -> Result<(), CdrError> {
        header(w, &self.header)?;
        w.u32(self.height).u32(self.width).string(self.encoding)?;
        w.u8(self.is_bigendian).u32(self.step).bytes(self.data)?;
        Ok(())
    }
}

impl Ros2Msg for CompressedImage<'_> {
    const NAME: &'static str = "sensor_msgs/msg/CompressedImage";
    fn write(&self, w: &mut CdrWriter) -> Result<(), CdrError> {
        header(w, &self.header)?;
        w.string(self.format)?.bytes(self.data)?;
        Ok(())
    }
}

impl Ros2Msg for CameraInfo<'_> {
    const NAME: &'static str = "sensor_msgs/msg/CameraInfo";
    fn write(&self, w: &mut CdrWriter) -> Result<(), CdrError> {
        header(w, &self.header)?;
        w.u32(self.height).u32(self.width);
        w.string(self.distortion_model)?.f64_seq(self.d)?;
        w.f64_array(&self.k).f64_array(&self.r).f64_array(&self.p);
        w.u32(self.binning_x).u32(self.binning_y);
        let roi = &self.roi;
        w.u32(roi.x_offset)
            .u32(roi.y_offset)
            .u32(roi.height)
            .u32(roi.width);
        w.bool(roi.do_rectify);
        Ok(())
    }
}

impl Ros2Msg for Twist {
    const NAME: &'static str = "geometry_msgs/msg/Twist";
    fn write(&self, w: &mut CdrWriter) -> Result<(), CdrError> {
        vector3(w, &self.linear);
        vector3(w, &self.angular);
        Ok(())
    }
}

/// `std_msgs/msg/String`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct StringMsg<'a> {
    pub data: &'a str,
}

impl Ros2Msg for StringMsg<'_> {
    const NAME: &'static str = "std_msgs/msg/String";
    fn write(&self, w: &mut CdrWriter) -> Result<(), CdrError> {
        w.string(self.data)?;
        Ok(())
    }
}
