//! Shell module (does I/O), the only one of this library: a V4L2 capture device at 640x480: open, enumerate, negotiate (YUYV
//! preferred, else MJPEG), stream through mmap buffers, and convert each
//! frame into a buffer the caller supplies (a loaned shared-memory sample).
//!
//! No video devices exist on the build machines, so this path is compiled
//! and its pure parts ([`crate::negotiate`], [`crate::convert`]) are tested;
//! the ioctls themselves are the `v4l` crate's.

use std::io;
use std::ops::ControlFlow;
use std::path::{Path, PathBuf};
use std::time::Duration;

use v4l::buffer::Type;
use v4l::framesize::FrameSizeEnum;
use v4l::io::traits::CaptureStream;
use v4l::video::Capture;
use v4l::{Device, Format, FourCC};

use crate::convert::{mjpeg_to_rgb8, yuyv_to_rgb8_strided};
use crate::error::{CameraError, CameraErrorKind};
use crate::negotiate::{choose_format, Negotiated, OfferedFormat, OfferedSize, PixelFormat};
use crate::{FRAME_LEN, HEIGHT, WIDTH};

/// Longest wait for one frame that [`V4lCamera::stream`] accepts.
pub const MAX_FRAME_TIMEOUT: Duration = Duration::from_secs(60);

/// An open, negotiated V4L2 camera.
pub struct V4lCamera {
    dev: Device,
    path: PathBuf,
    negotiated: Negotiated,
    /// Bytes per line the driver reports (YUYV may pad lines).
    stride: usize,
}

/// One captured frame, valid during the [`V4lCamera::stream`] callback.
pub struct CapturedFrame<'a> {
    raw: &'a [u8],
    format: PixelFormat,
    stride: usize,
    /// The driver's frame counter.
    pub sequence: u32,
    /// The driver's capture timestamp, microseconds (monotonic on most drivers).
    pub timestamp_us: i64,
}

impl CapturedFrame<'_> {
    /// The raw bytes the driver delivered (YUYV or one JPEG).
    pub fn raw(&self) -> &[u8] {
        self.raw
    }

    /// Converts the frame into `dst`, a 640x480 RGB8 buffer of [`FRAME_LEN`] bytes.
    pub fn convert_into(&self, dst: &mut [u8]) -> Result<(), CameraError> {
        match self.format {
            PixelFormat::Yuyv => {
                yuyv_to_rgb8_strided(self.raw, WIDTH as usize, HEIGHT as usize, self.stride, dst)
            }
            PixelFormat::Mjpeg => mjpeg_to_rgb8(self.raw, dst),
        }
    }
}

fn io_error(path: &Path, what: &str, e: io::Error) -> CameraError {
    let kind = match e.kind() {
        io::ErrorKind::NotFound | io::ErrorKind::PermissionDenied => CameraErrorKind::NoDevice,
        io::ErrorKind::TimedOut => CameraErrorKind::Timeout,
        _ => CameraErrorKind::Io,
    };
    let hint = match kind {
        CameraErrorKind::NoDevice => {
            "; check that the camera is plugged in, that the path is right (ls /dev/video*) \
             and that you may open it (group `video`), or use --source sim"
        }
        CameraErrorKind::Timeout => "; the camera delivers no frames: replug it or lower the load",
        _ => "",
    };
    CameraError::new(kind, format!("{what}: {e}{hint}")).on_device(path)
}

/// Runs a `v4l` call that may panic on malformed driver strings (it unwraps
/// UTF-8 decoding of names) and turns such a panic into an error.
fn guard<T>(path: &Path, what: &str, f: impl FnOnce() -> T) -> Result<T, CameraError> {
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(f)).map_err(|_| {
        CameraError::new(
            CameraErrorKind::Io,
            format!("{what}: the driver returned malformed data (non-UTF-8 names)"),
        )
        .on_device(path)
    })
}

impl V4lCamera {
    /// Opens `path` (e.g. `/dev/video0`), lists its formats, negotiates
    /// 640x480 YUYV or MJPEG and sets it.
    pub fn open(path: &Path) -> Result<V4lCamera, CameraError> {
        let dev = Device::with_path(path).map_err(|e| io_error(path, "cannot open", e))?;
        let caps = guard(path, "querying capabilities", || dev.query_caps())?.map_err(|e| {
            CameraError::new(
                CameraErrorKind::NoDevice,
                format!(
                    "is not a V4L2 device ({e}); pass the camera's /dev/videoN \
                     (v4l2-ctl --list-devices) or use --source sim"
                ),
            )
            .on_device(path)
        })?;
        if !caps
            .capabilities
            .contains(v4l::capability::Flags::VIDEO_CAPTURE)
        {
            return Err(CameraError::new(
                CameraErrorKind::NoDevice,
                format!(
                    "{} ({}) cannot capture video (it may be the metadata node of a camera; \
                     try the next /dev/videoN)",
                    caps.card, caps.driver
                ),
            )
            .on_device(path));
        }
        let offered = Self::offered_formats(&dev, path)?;
        let negotiated = choose_format(&offered).map_err(|e| e.on_device(path))?;
        let want = Format::new(WIDTH, HEIGHT, FourCC::new(&negotiated.format.fourcc()));
        let got = dev
            .set_format(&want)
            .map_err(|e| io_error(path, "cannot set the capture format", e))?;
        if got.width != WIDTH || got.height != HEIGHT || got.fourcc.repr != want.fourcc.repr {
            return Err(CameraError::new(
                CameraErrorKind::FormatRejected,
                format!(
                    "asked for {} {WIDTH}x{HEIGHT}, the driver set {} {}x{}; \
                     another program may hold the camera",
                    want.fourcc, got.fourcc, got.width, got.height
                ),
            )
            .on_device(path));
        }
        let min_stride = 2 * WIDTH as usize;
        let stride = match negotiated.format {
            PixelFormat::Yuyv => (got.stride as usize).max(min_stride),
            PixelFormat::Mjpeg => 0,
        };
        Ok(V4lCamera {
            dev,
            path: path.to_path_buf(),
            negotiated,
            stride,
        })
    }

    /// The formats and frame sizes the device offers for video capture.
    fn offered_formats(dev: &Device, path: &Path) -> Result<Vec<OfferedFormat>, CameraError> {
        let descs = guard(path, "listing formats", || dev.enum_formats())?.map_err(|e| {
            io_error(
                path,
                "cannot list capture formats (not a capture device?)",
                e,
            )
        })?;
        let mut out = Vec::with_capacity(descs.len());
        for d in descs {
            // A format whose sizes cannot be listed is still reported, with none.
            let sizes = guard(path, "listing frame sizes", || {
                dev.enum_framesizes(d.fourcc)
            })?
            .unwrap_or_default()
            .into_iter()
            .map(|s| match s.size {
                FrameSizeEnum::Discrete(x) => OfferedSize::Discrete {
                    width: x.width,
                    height: x.height,
                },
                FrameSizeEnum::Stepwise(x) => OfferedSize::Stepwise {
                    min_width: x.min_width,
                    max_width: x.max_width,
                    step_width: x.step_width,
                    min_height: x.min_height,
                    max_height: x.max_height,
                    step_height: x.step_height,
                },
            })
            .collect();
            out.push(OfferedFormat {
                fourcc: d.fourcc.repr,
                description: d.description,
                sizes,
            });
        }
        Ok(out)
    }

    /// The device path.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The negotiated format (always 640x480).
    pub fn negotiated(&self) -> Negotiated {
        self.negotiated
    }

    /// Captures frames with `buffers` mmap buffers (2..=32) and hands each
    /// to `on_frame` until it returns `ControlFlow::Break`. Each wait for a
    /// frame is bounded by `frame_timeout` (at most [`MAX_FRAME_TIMEOUT`]);
    /// a timeout or a driver error ends streaming with an error naming the
    /// device. Errors returned by `on_frame` (e.g. a corrupt MJPEG frame from
    /// `convert_into`) are the caller's to count or skip.
    pub fn stream(
        &mut self,
        buffers: u32,
        frame_timeout: Duration,
        mut on_frame: impl FnMut(&CapturedFrame<'_>) -> ControlFlow<()>,
    ) -> Result<(), CameraError> {
        let path = self.path.clone();
        let mut stream = v4l::io::mmap::Stream::with_buffers(
            &self.dev,
            Type::VideoCapture,
            buffers.clamp(2, 32),
        )
        .map_err(|e| io_error(&path, "cannot allocate capture buffers", e))?;
        stream.set_timeout(frame_timeout.clamp(Duration::from_millis(1), MAX_FRAME_TIMEOUT));
        loop {
            let (buf, meta) = stream
                .next()
                .map_err(|e| io_error(&path, "capture failed", e))?;
            let used = (meta.bytesused as usize).min(buf.len());
            // Some drivers report 0 for uncompressed frames: use the buffer.
            let raw = if used == 0 { buf } else { &buf[..used] };
            let frame = CapturedFrame {
                raw,
                format: self.negotiated.format,
                stride: self.stride,
                sequence: meta.sequence,
                timestamp_us: meta.timestamp.sec * 1_000_000 + meta.timestamp.usec,
            };
            if on_frame(&frame).is_break() {
                return Ok(());
            }
        }
    }
}

/// Frame buffer size [`CapturedFrame::convert_into`] expects.
pub const RGB_FRAME_LEN: usize = FRAME_LEN;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn missing_device_is_a_clear_error() {
        let p = Path::new("/dev/video-does-not-exist-77");
        let e = match V4lCamera::open(p) {
            Err(e) => e,
            Ok(_) => panic!("opened a device that does not exist"),
        };
        assert_eq!(e.kind, CameraErrorKind::NoDevice);
        let s = e.to_string();
        assert!(
            s.starts_with("camera /dev/video-does-not-exist-77: cannot open"),
            "{s}"
        );
        assert!(s.contains("--source sim"), "{s}");
    }

    #[test]
    fn a_non_video_file_is_refused() {
        // /dev/null opens but answers no V4L2 ioctl.
        match V4lCamera::open(Path::new("/dev/null")) {
            Err(e) => {
                assert_eq!(e.kind, CameraErrorKind::NoDevice, "{e}");
                assert!(e.to_string().contains("is not a V4L2 device"), "{e}");
            }
            Ok(_) => panic!("/dev/null accepted as a camera"),
        }
    }
}
