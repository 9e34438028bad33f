//! The camera library's error: what failed, on which device, what to do.

use std::path::PathBuf;

/// What kind of failure a [`CameraError`] is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CameraErrorKind {
    /// The device node does not exist or cannot be opened.
    NoDevice,
    /// The device offers no YUYV or MJPEG format at exactly 640x480.
    UnsupportedFormat,
    /// The driver refused or changed the format we set.
    FormatRejected,
    /// An ioctl or read on an open device failed.
    Io,
    /// No frame arrived within the timeout.
    Timeout,
    /// A source or destination buffer has the wrong size.
    BadSize,
    /// A compressed frame is corrupt or not a 640x480 colour JPEG.
    BadFrame,
}

/// A camera failure, naming the device when there is one.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{}{message}", device.as_ref().map(|d| format!("camera {}: ", d.display())).unwrap_or_default())]
pub struct CameraError {
    pub kind: CameraErrorKind,
    pub device: Option<PathBuf>,
    pub message: String,
}

impl CameraError {
    pub fn new(kind: CameraErrorKind, message: impl Into<String>) -> Self {
        CameraError {
            kind,
            device: None,
            message: message.into(),
        }
    }

    /// The same error, naming `device`.
    pub fn on_device(mut self, device: impl Into<PathBuf>) -> Self {
        self.device = Some(device.into());
        self
    }
}
