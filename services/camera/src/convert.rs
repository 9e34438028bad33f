//! Pixel conversions into a caller's RGB8 buffer (row-major, top row first,
//! 3 bytes per pixel), bounds-checked: a wrong size is an error, never a
//! panic or a partial write.

use image::codecs::jpeg::JpegDecoder;
use image::{ColorType, ImageDecoder};
use std::mem::MaybeUninit;

use crate::error::{CameraError, CameraErrorKind};
use crate::{FRAME_LEN, HEIGHT, WIDTH};

/// BT.601 limited-range ("studio swing", what webcams send) YCbCr to RGB,
/// in 8.8 fixed point. Returns `[r, g, b]`.
#[inline(always)]
pub fn ycbcr_to_rgb(y: u8, cb: u8, cr: u8) -> [u8; 3] {
    let c = 298 * (y as i32 - 16);
    let d = cb as i32 - 128;
    let e = cr as i32 - 128;
    let clip = |v: i32| ((v + 128) >> 8).clamp(0, 255) as u8;
    [
        clip(c + 409 * e),
        clip(c - 100 * d - 208 * e),
        clip(c + 516 * d),
    ]
}

fn bad_size(what: &str, got: usize, want: usize) -> CameraError {
    CameraError::new(
        CameraErrorKind::BadSize,
        format!("{what} is {got} bytes, expected {want}"),
    )
}

fn yuyv_generic<T: Copy>(
    src: &[u8],
    width: usize,
    height: usize,
    stride: usize,
    dst: &mut [T],
    wrap: impl Fn(u8) -> T,
) -> Result<(), CameraError> {
    if width == 0 || height == 0 || !width.is_multiple_of(2) {
        return Err(CameraError::new(
            CameraErrorKind::BadSize,
            format!("YUYV frame size {width}x{height} must be non-empty with an even width"),
        ));
    }
    if stride < 2 * width {
        return Err(CameraError::new(
            CameraErrorKind::BadSize,
            format!("YUYV line stride {stride} is shorter than 2 x width {width}"),
        ));
    }
    // The last line needs only its pixels, not the full stride.
    let need = stride * (height - 1) + 2 * width;
    if src.len() < need {
        return Err(bad_size("YUYV source", src.len(), need));
    }
    if dst.len() != width * height * 3 {
        return Err(bad_size("RGB8 destination", dst.len(), width * height * 3));
    }
    for (row, out) in dst.chunks_exact_mut(width * 3).enumerate() {
        let line = &src[row * stride..row * stride + 2 * width];
        for (q, px) in line.chunks_exact(4).zip(out.chunks_exact_mut(6)) {
            let a = ycbcr_to_rgb(q[0], q[1], q[3]);
            let b = ycbcr_to_rgb(q[2], q[1], q[3]);
            px[0] = wrap(a[0]);
            px[1] = wrap(a[1]);
            px[2] = wrap(a[2]);
            px[3] = wrap(b[0]);
            px[4] = wrap(b[1]);
            px[5] = wrap(b[2]);
        }
    }
    Ok(())
}

/// Converts a 640x480 YUYV frame (`Y0 U Y1 V`, 1280 bytes per line) into a
/// 640x480 RGB8 buffer. `src` may be longer than 614400 bytes (drivers pad);
/// `dst` must be exactly [`FRAME_LEN`] bytes.
pub fn yuyv_to_rgb8(src: &[u8], dst: &mut [u8]) -> Result<(), CameraError> {
    yuyv_to_rgb8_strided(
        src,
        WIDTH as usize,
        HEIGHT as usize,
        2 * WIDTH as usize,
        dst,
    )
}

/// [`yuyv_to_rgb8`] for any even width and a line stride in bytes (the
/// driver's `bytesperline`, at least `2 * width`).
pub fn yuyv_to_rgb8_strided(
    src: &[u8],
    width: usize,
    height: usize,
    stride: usize,
    dst: &mut [u8],
) -> Result<(), CameraError> {
    yuyv_generic(src, width, height, stride, dst, |b| b)
}

/// [`yuyv_to_rgb8_strided`] into an uninitialised buffer (a loaned
/// shared-memory sample); on `Ok` every byte of `dst` is initialised.
pub fn yuyv_to_rgb8_uninit(
    src: &[u8],
    width: usize,
    height: usize,
    stride: usize,
    dst: &mut [MaybeUninit<u8>],
) -> Result<(), CameraError> {
    yuyv_generic(src, width, height, stride, dst, MaybeUninit::new)
}

/// Decodes one MJPEG frame (a baseline or progressive JPEG) into a 640x480
/// RGB8 buffer of exactly [`FRAME_LEN`] bytes. Corrupt data, a size other
/// than 640x480 or a non-RGB JPEG (greyscale, CMYK) is an error; nothing
/// panics. Grey JPEGs are rejected rather than guessed at. Frames without
/// Huffman tables (usual for UVC cameras) get the JPEG standard's tables,
/// which costs one copy of the compressed frame.
pub fn mjpeg_to_rgb8(src: &[u8], dst: &mut [u8]) -> Result<(), CameraError> {
    if dst.len() != FRAME_LEN {
        return Err(bad_size("RGB8 destination", dst.len(), FRAME_LEN));
    }
    let bad = |m: String| CameraError::new(CameraErrorKind::BadFrame, m);
    if src.len() < 4 || src[0] != 0xFF || src[1] != 0xD8 {
        return Err(bad(format!(
            "MJPEG frame of {} bytes does not start with a JPEG SOI marker",
            src.len()
        )));
    }
    // Many webcams omit the Huffman tables (they use the JPEG standard's).
    let src = crate::mjpeg_dht::with_default_tables(src);
    let src = &src[..];
    // The decoder is fuzzed upstream; the unwind guard makes sure a decoder
    // bug on hostile data becomes an error here, not a dead grabber.
    let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        let dec = JpegDecoder::new(std::io::Cursor::new(src))
            .map_err(|e| bad(format!("corrupt MJPEG frame header: {e}")))?;
        let (w, h) = dec.dimensions();
        if (w, h) != (WIDTH, HEIGHT) {
            return Err(bad(format!(
                "MJPEG frame is {w}x{h}, expected {WIDTH}x{HEIGHT}"
            )));
        }
        if dec.color_type() != ColorType::Rgb8 {
            return Err(bad(format!(
                "MJPEG frame has colour type {:?}, expected 8-bit RGB",
                dec.color_type()
            )));
        }
        dec.read_image(dst)
            .map_err(|e| bad(format!("corrupt MJPEG frame data: {e}")))
    }));
    result.unwrap_or_else(|_| Err(bad("the JPEG decoder failed on this frame".into())))
}

#[cfg(test)]
mod tests {
    use super::*;
    use image::codecs::jpeg::JpegEncoder;
    use image::{ExtendedColorType, ImageEncoder};

    /// BT.601 studio-swing forward transform (ITU-R BT.601 coefficients),
    /// independent of the fixed-point inverse under test.
    fn rgb_to_ycbcr(rgb: [u8; 3]) -> [u8; 3] {
        let [r, g, b] = rgb.map(|v| v as f64 / 255.0);
        let y = 16.0 + 65.481 * r + 128.553 * g + 24.966 * b;
        let cb = 128.0 - 37.797 * r - 74.203 * g + 112.0 * b;
        let cr = 128.0 + 112.0 * r - 93.786 * g - 18.214 * b;
        [y, cb, cr].map(|v| v.round().clamp(0.0, 255.0) as u8)
    }

    #[test]
    fn golden_bt601_colours() {
        // Standard 100% colour-bar code values (Y, Cb, Cr) for BT.601.
        let bars: [([u8; 3], [u8; 3]); 8] = [
            ([235, 128, 128], [255, 255, 255]),
            ([16, 128, 128], [0, 0, 0]),
            ([81, 90, 240], [255, 0, 0]),
            ([145, 54, 34], [0, 255, 0]),
            ([41, 240, 110], [0, 0, 255]),
            ([210, 16, 146], [255, 255, 0]),
            ([170, 166, 16], [0, 255, 255]),
            ([106, 202, 222], [255, 0, 255]),
        ];
        for (ycc, rgb) in bars {
            let got = ycbcr_to_rgb(ycc[0], ycc[1], ycc[2]);
            for k in 0..3 {
                assert!(
                    (got[k] as i32 - rgb[k] as i32).abs() <= 2,
                    "{ycc:?} -> {got:?}, expected {rgb:?}"
                );
            }
        }
    }

    #[test]
    fn yuyv_frame_of_known_colours() {
        // Left half grass green, right half gravel; each macropixel shares chroma.
        let left = [70u8, 120, 46];
        let right = [168u8, 152, 124];
        let (yl, yr) = (rgb_to_ycbcr(left), rgb_to_ycbcr(right));
        let mut src = Vec::with_capacity(640 * 480 * 2);
        for _row in 0..480 {
            for x in (0..640).step_by(2) {
                let c = if x < 320 { yl } else { yr };
                src.extend_from_slice(&[c[0], c[1], c[0], c[2]]);
            }
        }
        let mut dst = vec![0u8; FRAME_LEN];
        yuyv_to_rgb8(&src, &mut dst).unwrap();
        for (x, y) in [(0, 0), (319, 100), (320, 200), (639, 479)] {
            let k = 3 * (y * 640 + x);
            let want = if x < 320 { left } else { right };
            for c in 0..3 {
                assert!(
                    (dst[k + c] as i32 - want[c] as i32).abs() <= 2,
                    "pixel ({x},{y}) {:?} vs {want:?}",
                    &dst[k..k + 3]
                );
            }
        }
        // The uninit variant writes the same bytes.
        let mut u = vec![MaybeUninit::<u8>::uninit(); FRAME_LEN];
        yuyv_to_rgb8_uninit(&src, 640, 480, 1280, &mut u).unwrap();
        // SAFETY: Ok means every byte was written.
        assert!(u
            .iter()
            .zip(&dst)
            .all(|(a, b)| unsafe { a.assume_init() } == *b));
    }

    #[test]
    fn yuyv_honours_stride_and_rejects_wrong_sizes() {
        // 4x2 frame with 4 bytes of padding per line.
        let src = [
            235, 128, 16, 128, 235, 128, 16, 128, 9, 9, 9, 9, //
            16, 128, 235, 128, 16, 128, 235, 128, 9, 9, 9, 9,
        ];
        let mut dst = [0u8; 4 * 2 * 3];
        yuyv_to_rgb8_strided(&src, 4, 2, 12, &mut dst).unwrap();
        assert_eq!(&dst[0..6], &[255, 255, 255, 0, 0, 0]);
        assert_eq!(&dst[12..18], &[0, 0, 0, 255, 255, 255]);
        // Short source, wrong destination, odd width, short stride.
        let e = yuyv_to_rgb8_strided(&src[..19], 4, 2, 12, &mut dst).unwrap_err();
        assert_eq!(e.kind, CameraErrorKind::BadSize);
        assert!(e.to_string().contains("expected 20"), "{e}");
        assert!(yuyv_to_rgb8_strided(&src, 4, 2, 12, &mut dst[..23]).is_err());
        assert!(yuyv_to_rgb8_strided(&src, 3, 2, 12, &mut dst[..18]).is_err());
        assert!(yuyv_to_rgb8_strided(&src, 4, 2, 6, &mut dst).is_err());
        assert!(yuyv_to_rgb8(&[0u8; 100], &mut vec![0u8; FRAME_LEN]).is_err());
        assert!(yuyv_to_rgb8(&vec![0u8; 614_400], &mut [0u8; 10]).is_err());
        // A padded buffer is fine.
        assert!(yuyv_to_rgb8(&vec![128u8; 614_400 + 4096], &mut vec![0u8; FRAME_LEN]).is_ok());
    }

    fn test_jpeg() -> (Vec<u8>, Vec<u8>) {
        // Smooth colour gradient: JPEG keeps it within a few levels.
        let mut rgb = Vec::with_capacity(FRAME_LEN);
        for y in 0..480u32 {
            for x in 0..640u32 {
                rgb.extend_from_slice(&[(x * 255 / 639) as u8, (y * 255 / 479) as u8, 96]);
            }
        }
        let mut jpeg = Vec::new();
        JpegEncoder::new_with_quality(&mut jpeg, 92)
            .write_image(&rgb, 640, 480, ExtendedColorType::Rgb8)
            .unwrap();
        (jpeg, rgb)
    }

    #[test]
    fn mjpeg_decodes_an_encoded_frame() {
        let (jpeg, rgb) = test_jpeg();
        let mut dst = vec![0u8; FRAME_LEN];
        mjpeg_to_rgb8(&jpeg, &mut dst).unwrap();
        let worst = dst
            .iter()
            .zip(&rgb)
            .map(|(a, b)| (*a as i32 - *b as i32).abs())
            .max()
            .unwrap();
        assert!(worst <= 12, "worst channel error {worst}");
        let mean = dst
            .iter()
            .zip(&rgb)
            .map(|(a, b)| (*a as i32 - *b as i32).abs() as f64)
            .sum::<f64>()
            / FRAME_LEN as f64;
        assert!(mean < 2.0, "mean error {mean}");
    }

    #[test]
    fn mjpeg_rejects_wrong_size_grey_and_bad_destination() {
        let mut jpeg = Vec::new();
        JpegEncoder::new(&mut jpeg)
            .write_image(
                &vec![50u8; 320 * 240 * 3],
                320,
                240,
                ExtendedColorType::Rgb8,
            )
            .unwrap();
        let mut dst = vec![0u8; FRAME_LEN];
        let e = mjpeg_to_rgb8(&jpeg, &mut dst).unwrap_err();
        assert!(e.to_string().contains("320x240"), "{e}");
        let mut grey = Vec::new();
        JpegEncoder::new(&mut grey)
            .write_image(&vec![50u8; 640 * 480], 640, 480, ExtendedColorType::L8)
            .unwrap();
        assert_eq!(
            mjpeg_to_rgb8(&grey, &mut dst).unwrap_err().kind,
            CameraErrorKind::BadFrame
        );
        let (ok, _) = test_jpeg();
        assert_eq!(
            mjpeg_to_rgb8(&ok, &mut dst[..100]).unwrap_err().kind,
            CameraErrorKind::BadSize
        );
    }

    #[test]
    fn mjpeg_truncated_or_garbage_is_an_error_not_a_panic() {
        let (jpeg, _) = test_jpeg();
        let mut dst = vec![0u8; FRAME_LEN];
        let no_dht = crate::mjpeg_dht::tests::strip_dht(&jpeg);
        for cut in (0..no_dht.len()).step_by(997) {
            let _ = mjpeg_to_rgb8(&no_dht[..cut], &mut dst);
        }
        for cut in [
            0,
            1,
            2,
            3,
            10,
            100,
            600,
            jpeg.len() / 3,
            jpeg.len() / 2,
            jpeg.len() - 200,
        ] {
            // Truncated data must never panic; past the headers the decoder
            // may pad the missing scan, so only the early cuts must fail.
            let r = mjpeg_to_rgb8(&jpeg[..cut], &mut dst);
            if cut <= 600 {
                assert!(r.is_err(), "cut at {cut} accepted");
            }
        }
        let mut seed = 0x1234_5678_u64;
        let mut next = || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            seed
        };
        for _ in 0..40 {
            let n = (next() % 5000) as usize;
            let mut junk: Vec<u8> = (0..n).map(|_| next() as u8).collect();
            if n > 2 {
                junk[0] = 0xFF;
                junk[1] = 0xD8;
            }
            let _ = mjpeg_to_rgb8(&junk, &mut dst);
        }
        // Bit flips in a valid frame.
        for _ in 0..40 {
            let mut j = jpeg.clone();
            for _ in 0..8 {
                let k = (next() as usize) % j.len();
                j[k] ^= 1 << (next() % 8);
            }
            let _ = mjpeg_to_rgb8(&j, &mut dst);
        }
    }
}
