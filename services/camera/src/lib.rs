//! `vtm-camera` library: the pure parts of the camera grabber.
//!
//! The process (`src/main.rs`, binary `vtm-camera`) writes 640x480 RGB8
//! frames into loaned samples of the `camera/frame` topic and, for the `sim`
//! source, reads the simulator's `sim/ground_truth` pose; this library does
//! no I/O of its own except in [`v4l_device`], its one shell module (device
//! ioctls and mmap); everything else is pure.
//!
//! Main types and functions:
//! - [`choose_format`] over [`OfferedFormat`]s → [`Negotiated`]: YUYV at
//!   exactly 640x480 if offered, else MJPEG at 640x480, else a
//!   [`CameraError`] listing what the device offers;
//! - [`yuyv_to_rgb8`] / [`yuyv_to_rgb8_strided`] / [`yuyv_to_rgb8_uninit`]
//!   (BT.601 limited range) and [`mjpeg_to_rgb8`] (the `image` crate's JPEG
//!   decoder): convert into a caller's buffer, errors on wrong sizes or
//!   corrupt data, never a panic;
//! - [`RenderedFrame`]: a synthetic frame rendered straight into a loaned
//!   sample, and [`check_calibration_size`]: the calibration must be of the
//!   transported frame size (640x480), checked before anything is drawn;
//! - [`v4l_device::V4lCamera`]: `open(path)` negotiates and sets the format,
//!   `stream(buffers, timeout, |frame| ..)` hands each [`v4l_device::CapturedFrame`]
//!   to a callback that calls `frame.convert_into(&mut sample)`.
//!
//! ```no_run
//! use std::ops::ControlFlow;
//! use vtm_camera::v4l_device::V4lCamera;
//! let mut cam = V4lCamera::open(std::path::Path::new("/dev/video0"))?;
//! let mut rgb = vec![0u8; vtm_camera::FRAME_LEN];
//! cam.stream(4, std::time::Duration::from_secs(2), |frame| {
//!     if frame.convert_into(&mut rgb).is_ok() { /* publish rgb */ }
//!     ControlFlow::Continue(())
//! })?;
//! # Ok::<(), vtm_camera::CameraError>(())
//! ```

pub mod convert;
pub mod error;
mod mjpeg_dht;
pub mod negotiate;
mod sim;
pub mod v4l_device;

pub use convert::{mjpeg_to_rgb8, yuyv_to_rgb8, yuyv_to_rgb8_strided, yuyv_to_rgb8_uninit};
pub use error::{CameraError, CameraErrorKind};
pub use negotiate::{choose_format, Negotiated, OfferedFormat, OfferedSize, PixelFormat};
pub use sim::{check_calibration_size, RenderedFrame};

/// Frame width the whole system uses.
pub const WIDTH: u32 = 640;
/// Frame height the whole system uses.
pub const HEIGHT: u32 = 480;
/// Bytes of one RGB8 frame.
pub const FRAME_LEN: usize = (WIDTH * HEIGHT * 3) as usize;
