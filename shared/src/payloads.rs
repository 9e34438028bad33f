//! Payload types of every topic: `#[repr(C)]`, fixed-size, self-contained,
//! units in field names. Type names carry a version (`vtm.<Name>.v1`), so a
//! process built against another layout fails to open the service instead of
//! misreading bytes. Every payload is also `serde` (JSON in recordings) and
//! has a JSON schema (`schemars`), which recordings carry for Foxglove.

use iceoryx2::prelude::*;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// Width of every camera frame, pixels.
pub const FRAME_WIDTH_PX: u32 = 640;
/// Height of every camera frame, pixels.
pub const FRAME_HEIGHT_PX: u32 = 480;
/// Bytes of one RGB8 frame (`640 * 480 * 3`).
pub const FRAME_BYTES: usize = (FRAME_WIDTH_PX * FRAME_HEIGHT_PX * 3) as usize;
/// At most this many exits are reported per crossing.
pub const MAX_EXITS: usize = 8;

/// Pixel formats of [`FrameHeader::pixel_format`].
pub mod pixel_format {
    /// 8-bit RGB, row-major, top row first, no padding.
    pub const RGB8: u32 = 1;
}

/// Frame sources of [`FrameHeader::source_kind`].
pub mod source_kind {
    pub const SIM: u32 = 1;
    pub const V4L: u32 = 2;
    pub const REPLAY: u32 = 3;
}

/// The user header of a camera frame; the pixels are the `[u8]` payload.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Default, ZeroCopySend, Serialize, Deserialize, JsonSchema,
)]
#[type_name("vtm.FrameHeader.v1")]
#[repr(C)]
pub struct FrameHeader {
    pub seq: u64,
    /// Capture time on the launch clock (see `vtm_runtime::clock`): the moment
    /// the whole frame exists as a camera delivers it, before this pipeline
    /// does anything with it. `vtm-camera --source sim` stamps it after the
    /// renderer drew the frame (rendering is the simulated camera's exposure
    /// and read-out), just before publishing; `--source v4l` stamps the
    /// moment the driver handed the filled buffer over (the dequeue), before
    /// the conversion to RGB8, which counts in the frame's first hop;
    /// `vtm-replay` stamps the moment it publishes a recorded frame. Frame
    /// latency (`vtm.Steering.v2`'s `frame_capture_ns`) is measured from it.
    pub capture_time_ns: u64,
    pub width_px: u32,
    pub height_px: u32,
    pub stride_bytes: u32,
    pub pixel_format: u32,
    pub source_kind: u32,
    pub _reserved: u32,
}

impl FrameHeader {
    /// The header of a standard 640x480 RGB8 frame.
    pub fn rgb8(seq: u64, capture_time_ns: u64, source_kind: u32) -> Self {
        FrameHeader {
            seq,
            capture_time_ns,
            width_px: FRAME_WIDTH_PX,
            height_px: FRAME_HEIGHT_PX,
            stride_bytes: FRAME_WIDTH_PX * 3,
            pixel_format: pixel_format::RGB8,
            source_kind,
            _reserved: 0,
        }
    }

    /// Checks that the header describes what the pipeline expects and that
    /// `payload_len` bytes hold the whole frame. The error says what is off.
    pub fn check(&self, payload_len: usize) -> Result<(), FrameError> {
        if self.pixel_format != pixel_format::RGB8 {
            return Err(FrameError::PixelFormat(self.pixel_format));
        }
        if self.width_px != FRAME_WIDTH_PX || self.height_px != FRAME_HEIGHT_PX {
            return Err(FrameError::Size {
                width_px: self.width_px,
                height_px: self.height_px,
            });
        }
        if self.stride_bytes != self.width_px * 3 {
            return Err(FrameError::Stride(self.stride_bytes));
        }
        let need = self.stride_bytes as usize * self.height_px as usize;
        if payload_len < need {
            return Err(FrameError::Short {
                have: payload_len,
                need,
            });
        }
        Ok(())
    }
}

/// What is off in a frame header, from [`FrameHeader::check`].
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum FrameError {
    #[error("pixel format {0} is not RGB8 ({rgb8})", rgb8 = pixel_format::RGB8)]
    PixelFormat(u32),
    #[error("frame is {width_px}x{height_px}, expected {FRAME_WIDTH_PX}x{FRAME_HEIGHT_PX}")]
    Size { width_px: u32, height_px: u32 },
    #[error("stride {0} bytes, expected {expected}", expected = FRAME_WIDTH_PX * 3)]
    Stride(u32),
    #[error("payload holds {have} bytes, frame needs {need}")]
    Short { have: usize, need: usize },
}

/// Behaviour modes of [`Steering::mode`].
pub mod behaviour {
    pub const STOP: u32 = 0;
    pub const TRAVERSE: u32 = 1;
    pub const APPROACH: u32 = 2;
    pub const WAIT_DECISION: u32 = 3;
    pub const TURN: u32 = 4;
    pub const DEPART: u32 = 5;
    pub const COMPLETE: u32 = 6;
    pub const FAULT: u32 = 7;
    /// Stopped, or creeping straight on, because vision cannot see the
    /// path well enough (its segmentation quality is low).
    pub const WAIT_SEE: u32 = 8;
}

/// A velocity command from vision to the base driver, with the stamps that
/// link it to the frame it answers (all on the launch clock, so differences
/// across processes are valid).
///
/// v2 (from v1): `frame_seq`, `frame_capture_ns`, `frame_received_ns`,
/// `vision_done_ns` and `crossing_seq` added; 40 bytes became 80.
#[derive(
    Debug, Clone, Copy, PartialEq, Default, ZeroCopySend, Serialize, Deserialize, JsonSchema,
)]
#[type_name("vtm.Steering.v2")]
#[repr(C)]
pub struct Steering {
    /// Counts the steering messages of one vision process run.
    pub seq: u64,
    /// The time the command is for: the capture time of the frame it
    /// answers, or the launch time of a stop that answers no frame.
    pub time_ns: u64,
    /// Sequence number of the frame it answers; 0 for none (a stop sent
    /// because frames stopped, or at shutdown).
    pub frame_seq: u64,
    /// Capture time of that frame (its header's `capture_time_ns`); 0 for none.
    pub frame_capture_ns: u64,
    /// When vision took that frame from `camera/frame`; 0 for none.
    pub frame_received_ns: u64,
    /// When vision was done with the frame: the launch clock right before
    /// this message was published.
    pub vision_done_ns: u64,
    /// The crossing whose exit decision this command carries out (the
    /// decision's `crossing_seq`); 0 for none (before the first decision,
    /// and from a new crossing report until its decision).
    pub crossing_seq: u64,
    pub forward_mps: f64,
    /// Counter-clockwise positive.
    pub turn_rate_radps: f64,
    /// One of [`behaviour`].
    pub mode: u32,
    pub _reserved: u32,
}

/// Flag bits of [`CrossingDescription::flags`].
pub mod crossing_flags {
    /// The base blob was seen at the crossing centre.
    pub const BASE_SEEN: u32 = 1;
    /// No exit but the way back: the path ends here.
    pub const DEAD_END: u32 = 2;
    /// The robot could not find the exit at `unavailable_azimuth_deg` it was sent to.
    pub const EXIT_UNAVAILABLE: u32 = 4;
    /// `entry_azimuth_deg` is meaningful (false for the very first crossing
    /// when the robot's approach is unknown).
    pub const HAS_ENTRY: u32 = 8;
    /// Vision made the report while it could not see well (its
    /// segmentation quality was low on a frame since it last traversed a
    /// path seeing well): the explorer doubts what the report says.
    pub const UNCERTAIN: u32 = 16;
}

/// A crossing as vision saw it, sent to the explorer. Re-sent until an
/// [`ExitDecision`] with the same `seq` arrives; the explorer deduplicates by `seq`.
#[derive(
    Debug, Clone, Copy, PartialEq, Default, ZeroCopySend, Serialize, Deserialize, JsonSchema,
)]
#[type_name("vtm.CrossingDescription.v1")]
#[repr(C)]
pub struct CrossingDescription {
    /// Counts crossings reported by this vision process run; with
    /// `vision_session` it identifies a report.
    pub seq: u64,
    pub time_ns: u64,
    /// Random per vision process start, so a restarted vision's seq 1 is not
    /// mistaken for the old one's.
    pub vision_session: u64,
    /// Exits seen leaving the crossing, excluding the way the robot came in;
    /// degrees clockwise from north. Only the first `exit_count` are valid.
    pub exits_azimuth_deg: [f64; MAX_EXITS],
    pub exit_count: u32,
    /// Bits of [`crossing_flags`].
    pub flags: u32,
    /// Azimuth, seen from the crossing, of the path the robot arrived by.
    pub entry_azimuth_deg: f64,
    /// With [`crossing_flags::EXIT_UNAVAILABLE`]: the exit that was not found.
    pub unavailable_azimuth_deg: f64,
    /// Dead-reckoned position of the crossing centre, `[east, north]` metres
    /// from where this vision process started: odometry distance increments
    /// along the compass heading (robust to odometry resets on reconnection).
    pub dr_east_m: f64,
    pub dr_north_m: f64,
    /// Compass azimuth of the robot when the exits were measured, degrees.
    pub compass_azimuth_deg: f64,
    /// Odometry connection session at the report.
    pub odom_session: u32,
    pub _reserved: u32,
}

impl CrossingDescription {
    pub fn exits(&self) -> &[f64] {
        &self.exits_azimuth_deg[..(self.exit_count as usize).min(MAX_EXITS)]
    }
}

/// Kinds of [`ExitDecision::kind`].
pub mod decision_kind {
    /// Leave by `azimuth_deg`.
    pub const EXIT: u32 = 1;
    /// The map is complete: stop.
    pub const COMPLETE: u32 = 2;
}

/// The explorer's answer to a [`CrossingDescription`]. Re-published
/// periodically, so a restarted vision still receives the decision it waits for.
#[derive(
    Debug, Clone, Copy, PartialEq, Default, ZeroCopySend, Serialize, Deserialize, JsonSchema,
)]
#[type_name("vtm.ExitDecision.v1")]
#[repr(C)]
pub struct ExitDecision {
    pub crossing_seq: u64,
    pub vision_session: u64,
    pub time_ns: u64,
    /// One of [`decision_kind`].
    pub kind: u32,
    pub _reserved: u32,
    pub azimuth_deg: f64,
}

/// Flag bits of [`Odometry::flags`].
pub mod odometry_flags {
    pub const MOTORS_ON: u16 = 1;
    pub const CONNECTED: u16 = 2;
}

/// Wheel odometry from the base driver, at the SIP rate (10 Hz).
#[derive(
    Debug, Clone, Copy, PartialEq, Default, ZeroCopySend, Serialize, Deserialize, JsonSchema,
)]
#[type_name("vtm.Odometry.v1")]
#[repr(C)]
pub struct Odometry {
    pub seq: u64,
    pub time_ns: u64,
    /// Odometry frame: x forward at connection, y left; reset when `session` changes.
    pub x_m: f64,
    pub y_m: f64,
    /// Counter-clockwise from the odometry x axis.
    pub heading_rad: f64,
    pub forward_mps: f64,
    pub turn_rate_radps: f64,
    pub left_wheel_mps: f64,
    pub right_wheel_mps: f64,
    pub battery_v: f64,
    /// SIP stall and bumper bits, as sent by the robot.
    pub stall_bumpers: u16,
    /// Bits of [`odometry_flags`].
    pub flags: u16,
    /// Goes up on every (re)connection; the pose restarts at zero then.
    pub session: u32,
}

/// Flag bits of [`CompassHeading::flags`].
pub mod compass_flags {
    pub const VALID: u32 = 1;
}

/// Compass reading from the TCM2.
#[derive(
    Debug, Clone, Copy, PartialEq, Default, ZeroCopySend, Serialize, Deserialize, JsonSchema,
)]
#[type_name("vtm.CompassHeading.v1")]
#[repr(C)]
pub struct CompassHeading {
    pub seq: u64,
    pub time_ns: u64,
    /// Degrees clockwise from magnetic north, [0, 360).
    pub azimuth_deg: f64,
    pub pitch_deg: f64,
    pub roll_deg: f64,
    /// TCM2 error code bits (`E<xxx>` as a number), 0 when fine.
    pub error_bits: u32,
    /// Bits of [`compass_flags`].
    pub flags: u32,
}

/// The simulator's true robot pose (simulation only: renderer and scoring).
#[derive(
    Debug, Clone, Copy, PartialEq, Default, ZeroCopySend, Serialize, Deserialize, JsonSchema,
)]
#[type_name("vtm.GroundTruthPose.v1")]
#[repr(C)]
pub struct GroundTruthPose {
    pub seq: u64,
    pub time_ns: u64,
    pub east_m: f64,
    pub north_m: f64,
    /// Counter-clockwise from east.
    pub yaw_rad: f64,
    pub forward_mps: f64,
    pub turn_rate_radps: f64,
}

/// Rows of a [`VisionOverlay`]: vision's path rows, evenly thinned.
pub const OVERLAY_ROWS: usize = 32;
/// Periphery regions of a [`VisionOverlay`].
pub const OVERLAY_REGIONS: usize = 8;

/// One path row vision found: image row and the path's first and last column.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Default, ZeroCopySend, Serialize, Deserialize, JsonSchema,
)]
#[type_name("vtm.OverlayRow.v1")]
#[repr(C)]
pub struct OverlayRow {
    pub v_px: u16,
    pub left_px: u16,
    pub right_px: u16,
    pub _reserved: u16,
}

/// What vision saw in one frame, in image pixels, for drawing over it
/// (`vision/overlay`; recorded and shown as `foxglove.ImageAnnotations`):
/// the path rows it segmented, the crossing centre and periphery regions
/// it detected, and the exits of its last report as rays from the centre.
/// Only the first `row_count`, `region_count` and `exit_count` entries count.
///
/// v2 (from v1): `segmentation_quality` added; 448 bytes became 456.
#[derive(
    Debug, Clone, Copy, PartialEq, Default, ZeroCopySend, Serialize, Deserialize, JsonSchema,
)]
#[type_name("vtm.VisionOverlay.v2")]
#[repr(C)]
pub struct VisionOverlay {
    pub seq: u64,
    /// The frame's capture time (launch clock) and its seq.
    pub time_ns: u64,
    pub frame_seq: u64,
    /// Behaviour mode ([`behaviour`]).
    pub mode: u32,
    pub row_count: u32,
    /// Bottom row first.
    pub rows: [OverlayRow; OVERLAY_ROWS],
    /// 1 when the crossing centre is in view (then `centre_*_px` count).
    pub centre_seen: u32,
    pub region_count: u32,
    pub centre_u_px: f64,
    pub centre_v_px: f64,
    /// Bit `k` set: region `k` is connected to the centre.
    pub region_connected_bits: u32,
    pub exit_count: u32,
    pub region_u_px: [f32; OVERLAY_REGIONS],
    pub region_v_px: [f32; OVERLAY_REGIONS],
    /// The far end of each exit's ray (1.5 m from the centre on the ground).
    pub exit_u_px: [f32; MAX_EXITS],
    pub exit_v_px: [f32; MAX_EXITS],
    /// How well the colour classes separate path from grass in this frame,
    /// 0 (not at all) to 1 (`vtm_vision::quality`).
    pub segmentation_quality: f32,
    pub _reserved: u32,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn layouts_are_fixed() {
        // The sizes are part of the contract: a change needs a new type name version.
        assert_eq!(std::mem::size_of::<FrameHeader>(), 40);
        assert_eq!(std::mem::size_of::<Steering>(), 80);
        assert_eq!(std::mem::size_of::<CrossingDescription>(), 144);
        assert_eq!(std::mem::size_of::<ExitDecision>(), 40);
        assert_eq!(std::mem::size_of::<Odometry>(), 88);
        assert_eq!(std::mem::size_of::<CompassHeading>(), 48);
        assert_eq!(std::mem::size_of::<GroundTruthPose>(), 56);
        assert_eq!(std::mem::size_of::<VisionOverlay>(), 456);
    }

    #[test]
    fn steering_v2_layout() {
        use std::mem::offset_of;
        // The stamps sit after v1's seq and time_ns, the speeds after them
        // (the JSON round trip is the recorder's test).
        assert_eq!(offset_of!(Steering, frame_seq), 16);
        assert_eq!(offset_of!(Steering, vision_done_ns), 40);
        assert_eq!(offset_of!(Steering, crossing_seq), 48);
        assert_eq!(offset_of!(Steering, forward_mps), 56);
        assert_eq!(offset_of!(Steering, mode), 72);
    }

    #[test]
    fn frame_header_check() {
        let h = FrameHeader::rgb8(1, 2, source_kind::SIM);
        assert!(h.check(FRAME_BYTES).is_ok());
        assert!(h
            .check(FRAME_BYTES - 1)
            .unwrap_err()
            .to_string()
            .contains("needs"));
        let mut bad = h;
        bad.width_px = 320;
        assert!(bad
            .check(FRAME_BYTES)
            .unwrap_err()
            .to_string()
            .contains("320x480"));
        bad = h;
        bad.pixel_format = 7;
        assert!(bad.check(FRAME_BYTES).is_err());
    }
}
