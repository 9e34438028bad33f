//! Format negotiation: pick YUYV or MJPEG at exactly 640x480 from what a
//! device offers (pure; the V4L2 enumeration lives in `v4l_device`).

use std::fmt;

use crate::error::{CameraError, CameraErrorKind};
use crate::{HEIGHT, WIDTH};

/// The pixel formats the grabber can convert.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum PixelFormat {
    /// Packed 4:2:2 `Y0 U Y1 V`, 2 bytes per pixel (FourCC `YUYV`, `YUY2`).
    Yuyv,
    /// Motion JPEG, one JPEG image per frame (FourCC `MJPG`, `JPEG`).
    Mjpeg,
}

impl PixelFormat {
    /// The format for a V4L2 FourCC, if the grabber can convert it.
    pub fn from_fourcc(fourcc: [u8; 4]) -> Option<PixelFormat> {
        match &fourcc {
            b"YUYV" | b"YUY2" => Some(PixelFormat::Yuyv),
            b"MJPG" | b"JPEG" => Some(PixelFormat::Mjpeg),
            _ => None,
        }
    }

    /// The FourCC to request from the driver.
    pub fn fourcc(self) -> [u8; 4] {
        match self {
            PixelFormat::Yuyv => *b"YUYV",
            PixelFormat::Mjpeg => *b"MJPG",
        }
    }
}

/// Frame sizes a device offers for one format.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OfferedSize {
    Discrete {
        width: u32,
        height: u32,
    },
    /// Every `min + k * step` up to `max` in each direction (step 0 or 1
    /// means continuous).
    Stepwise {
        min_width: u32,
        max_width: u32,
        step_width: u32,
        min_height: u32,
        max_height: u32,
        step_height: u32,
    },
}

fn in_steps(v: u32, min: u32, max: u32, step: u32) -> bool {
    v >= min && v <= max && (step <= 1 || (v - min).is_multiple_of(step))
}

impl OfferedSize {
    /// Whether `width` x `height` is one of the sizes.
    pub fn contains(&self, width: u32, height: u32) -> bool {
        match *self {
            OfferedSize::Discrete {
                width: w,
                height: h,
            } => w == width && h == height,
            OfferedSize::Stepwise {
                min_width,
                max_width,
                step_width,
                min_height,
                max_height,
                step_height,
            } => {
                in_steps(width, min_width, max_width, step_width)
                    && in_steps(height, min_height, max_height, step_height)
            }
        }
    }
}

impl fmt::Display for OfferedSize {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            OfferedSize::Discrete { width, height } => write!(f, "{width}x{height}"),
            OfferedSize::Stepwise {
                min_width,
                max_width,
                min_height,
                max_height,
                ..
            } => write!(f, "{min_width}x{min_height}..{max_width}x{max_height}"),
        }
    }
}

/// One format a device offers, with its frame sizes.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct OfferedFormat {
    pub fourcc: [u8; 4],
    /// The driver's description, e.g. "YUYV 4:2:2".
    pub description: String,
    pub sizes: Vec<OfferedSize>,
}

impl fmt::Display for OfferedFormat {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let cc: String = self
            .fourcc
            .iter()
            .map(|&b| if b.is_ascii_graphic() { b as char } else { '?' })
            .collect();
        write!(f, "{cc}")?;
        if !self.description.is_empty() {
            write!(f, " ({})", self.description)?;
        }
        if self.sizes.is_empty() {
            return write!(f, " at no listed size");
        }
        let sizes: Vec<String> = self.sizes.iter().map(|s| s.to_string()).collect();
        write!(f, " at {}", sizes.join(", "))
    }
}

/// The outcome of negotiation.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Negotiated {
    pub format: PixelFormat,
    pub width: u32,
    pub height: u32,
}

/// Picks YUYV at exactly 640x480 if offered, else MJPEG at 640x480. The
/// error lists everything the device offers.
pub fn choose_format(offered: &[OfferedFormat]) -> Result<Negotiated, CameraError> {
    for want in [PixelFormat::Yuyv, PixelFormat::Mjpeg] {
        let found = offered.iter().any(|f| {
            PixelFormat::from_fourcc(f.fourcc) == Some(want)
                && f.sizes.iter().any(|s| s.contains(WIDTH, HEIGHT))
        });
        if found {
            return Ok(Negotiated {
                format: want,
                width: WIDTH,
                height: HEIGHT,
            });
        }
    }
    let list = if offered.is_empty() {
        "nothing (no capture formats)".to_string()
    } else {
        offered
            .iter()
            .map(|f| f.to_string())
            .collect::<Vec<_>>()
            .join("; ")
    };
    Err(CameraError::new(
        CameraErrorKind::UnsupportedFormat,
        format!(
            "needs YUYV or MJPEG at exactly {WIDTH}x{HEIGHT}, but the device offers {list}; \
             use another camera or --source sim"
        ),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fmt(cc: &[u8; 4], sizes: Vec<OfferedSize>) -> OfferedFormat {
        OfferedFormat {
            fourcc: *cc,
            description: String::new(),
            sizes,
        }
    }

    const VGA: OfferedSize = OfferedSize::Discrete {
        width: 640,
        height: 480,
    };
    const HD: OfferedSize = OfferedSize::Discrete {
        width: 1280,
        height: 720,
    };

    #[test]
    fn prefers_yuyv_over_mjpeg() {
        let offered = [fmt(b"MJPG", vec![HD, VGA]), fmt(b"YUYV", vec![VGA])];
        let n = choose_format(&offered).unwrap();
        assert_eq!(n.format, PixelFormat::Yuyv);
        assert_eq!((n.width, n.height), (640, 480));
    }

    #[test]
    fn falls_back_to_mjpeg_when_yuyv_lacks_vga() {
        let offered = [fmt(b"YUYV", vec![HD]), fmt(b"MJPG", vec![VGA])];
        assert_eq!(choose_format(&offered).unwrap().format, PixelFormat::Mjpeg);
    }

    #[test]
    fn stepwise_sizes_are_honoured() {
        let step = |step: u32| OfferedSize::Stepwise {
            min_width: 160,
            max_width: 1920,
            step_width: step,
            min_height: 120,
            max_height: 1080,
            step_height: step,
        };
        assert!(choose_format(&[fmt(b"YUYV", vec![step(8)])]).is_ok());
        assert!(choose_format(&[fmt(b"YUYV", vec![step(0)])]).is_ok());
        // 640 - 160 = 480 is not a multiple of 96.
        assert!(choose_format(&[fmt(b"YUYV", vec![step(96)])]).is_err());
    }

    #[test]
    fn error_lists_what_the_device_offers() {
        let offered = [
            OfferedFormat {
                fourcc: *b"GREY",
                description: "8-bit Greyscale".into(),
                sizes: vec![VGA],
            },
            fmt(b"YUYV", vec![HD]),
        ];
        let e = choose_format(&offered).unwrap_err();
        assert_eq!(e.kind, CameraErrorKind::UnsupportedFormat);
        let s = e.to_string();
        assert!(s.contains("GREY (8-bit Greyscale) at 640x480"), "{s}");
        assert!(s.contains("YUYV at 1280x720"), "{s}");
        let e = choose_format(&[]).unwrap_err();
        assert!(e.to_string().contains("no capture formats"));
    }
}
