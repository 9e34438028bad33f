//! [`annotate`]: a debug picture of one frame: path rows (boundaries in
//! yellow), the middle line (blue), periphery regions (magenta: connected,
//! grey: dropped), the crossing centre (cyan) and the lines from it to the
//! region centres (white); a band at the top shows the behaviour mode.

use image::{Rgb, RgbImage};
use nalgebra::Vector2;
use vtm_geom::CameraModel;

use crate::genav::FrameAnalysis;

fn put(img: &mut RgbImage, u: i64, v: i64, c: [u8; 3]) {
    if u >= 0 && v >= 0 && (u as u32) < img.width() && (v as u32) < img.height() {
        img.put_pixel(u as u32, v as u32, Rgb(c));
    }
}

fn dot(img: &mut RgbImage, u: f64, v: f64, r: i64, c: [u8; 3]) {
    let (u, v) = (u.round() as i64, v.round() as i64);
    for dv in -r..=r {
        for du in -r..=r {
            if du * du + dv * dv <= r * r {
                put(img, u + du, v + dv, c);
            }
        }
    }
}

fn line(img: &mut RgbImage, a: (f64, f64), b: (f64, f64), c: [u8; 3]) {
    let n = ((b.0 - a.0).abs().max((b.1 - a.1).abs()).ceil() as usize).clamp(1, 4000);
    for k in 0..=n {
        let t = k as f64 / n as f64;
        put(
            img,
            (a.0 + t * (b.0 - a.0)).round() as i64,
            (a.1 + t * (b.1 - a.1)).round() as i64,
            c,
        );
    }
}

/// Draws the analysis over a copy of `frame` (RGB8, `camera` size). A frame
/// of the wrong size gives a grey picture with only the overlay.
pub fn annotate(frame: &[u8], analysis: &FrameAnalysis, camera: &CameraModel) -> RgbImage {
    let (w, h) = (camera.width_px(), camera.height_px());
    let mut img = if frame.len() == (w * h * 3) as usize {
        RgbImage::from_raw(w, h, frame.to_vec()).unwrap_or_else(|| RgbImage::new(w, h))
    } else {
        RgbImage::from_pixel(w, h, Rgb([60, 60, 60]))
    };
    let rows = &analysis.traversal.rows;
    for r in rows {
        dot(&mut img, r.left as f64, r.v as f64, 1, [255, 230, 0]);
        dot(&mut img, r.right as f64, r.v as f64, 1, [255, 230, 0]);
    }
    for p in rows.windows(2) {
        line(
            &mut img,
            (p[0].middle(), p[0].v as f64),
            (p[1].middle(), p[1].v as f64),
            [0, 90, 255],
        );
    }
    if let Some(m) = analysis.traversal.bottom_mean_px {
        dot(&mut img, m, h as f64 - 3.0, 4, [0, 90, 255]);
    }
    let centre_px = analysis
        .centre_robot
        .and_then(|c| camera.ground_to_pixel(c))
        .filter(|&(u, v)| camera.in_image(u, v));
    if let Some(cf) = &analysis.crossing {
        for r in &cf.regions {
            let col = if r.connected {
                [255, 0, 255]
            } else {
                [150, 150, 150]
            };
            dot(&mut img, r.u, r.v, 6, col);
            if let (Some(c), true) = (centre_px, r.connected) {
                line(&mut img, c, (r.u, r.v), [255, 255, 255]);
            }
        }
    }
    if let Some(c) = centre_px {
        dot(&mut img, c.0, c.1, 7, [0, 255, 255]);
    }
    // Exits of the last report, drawn as rays from the centre.
    if let Some(c) = analysis.centre_robot {
        for b in &analysis.exit_bearings_deg {
            let d = b.to_radians();
            let tip = c + Vector2::new(d.cos(), d.sin()) * 1.5;
            if let (Some(p0), Some(p1)) = (camera.ground_to_pixel(c), camera.ground_to_pixel(tip)) {
                line(&mut img, p0, p1, [0, 255, 0]);
            }
        }
    }
    // Mode band: one colour per behaviour.
    let band = match analysis.mode {
        0 => [90, 90, 90],
        1 => [0, 160, 0],
        2 => [230, 160, 0],
        3 => [230, 0, 0],
        4 => [0, 120, 230],
        5 => [0, 200, 200],
        6 => [255, 255, 255],
        _ => [255, 0, 255],
    };
    for v in 0..6.min(h) {
        for u in 0..w {
            img.put_pixel(u, v, Rgb(band));
        }
    }
    img
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::traverse::{PathRow, Traversal};

    #[test]
    fn draws_rows_middle_and_mode_band() {
        let cam = CameraModel::default();
        let frame = vec![100u8; 640 * 480 * 3];
        let rows = (0..10)
            .map(|k| PathRow {
                v: 479 - 4 * k,
                left: 200,
                right: 440,
                clipped_left: false,
                clipped_right: false,
            })
            .collect();
        let a = FrameAnalysis {
            traversal: Traversal {
                rows,
                last_row: 440,
                bottom_mean_px: Some(320.0),
                ..Default::default()
            },
            mode: 1,
            ..Default::default()
        };
        let img = annotate(&frame, &a, &cam);
        assert_eq!(img.dimensions(), (640, 480));
        assert_eq!(img.get_pixel(200, 475).0, [255, 230, 0]); // boundary
        assert_eq!(img.get_pixel(320, 470).0, [0, 90, 255]); // middle line
        assert_eq!(img.get_pixel(10, 2).0, [0, 160, 0]); // traverse band
        assert_eq!(img.get_pixel(10, 300).0, [100, 100, 100]); // untouched
                                                               // A frame of the wrong size still gives a picture.
        assert_eq!(annotate(&[1, 2, 3], &a, &cam).dimensions(), (640, 480));
    }
}
