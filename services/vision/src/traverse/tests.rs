use super::*;
use crate::config::VisionConfig;

fn lut() -> ColorLut {
    let c = VisionConfig::default();
    ColorLut::compile(&c.colour.path_hsv, &c.colour.base_hsv)
}

/// A frame drawn from ground truth: path where |y - (a + b x)| <= w/2.
fn straight(a: f64, b: f64, w: f64, end_x: f64) -> Vec<u8> {
    let cam = CameraModel::default();
    let mut f = vec![0u8; 640 * 480 * 3];
    for v in 0..480 {
        for u in 0..640 {
            let on = cam.pixel_to_ground(u as f64, v as f64).is_some_and(|g| {
                (g.y - (a + b * g.x)).abs() <= w / 2.0 * (1.0 + b * b).sqrt() && g.x <= end_x
            });
            let px = if on { [170, 150, 120] } else { [70, 120, 50] };
            f[(v * 640 + u) * 3..(v * 640 + u) * 3 + 3].copy_from_slice(&px);
        }
    }
    f
}

#[test]
fn straight_path_ahead_is_followed_to_the_top() {
    let cam = CameraModel::default();
    let geo = ViewGeometry::new(&cam, 5.5);
    let mut t = Traversal::default();
    traverse(
        &straight(0.0, 0.0, 1.5, 99.0),
        &lut(),
        &geo,
        4,
        40,
        4,
        40,
        &mut t,
    );
    assert_eq!(t.last_row as usize, geo.top_row);
    assert!(
        (geo.far_m - 5.5).abs() < 0.05 && geo.near_m < 1.8,
        "{} {}",
        geo.near_m,
        geo.far_m
    );
    let f = features(&t, &geo);
    assert!(f.mean_offset_px.abs() < 2.0, "{f:?}");
    assert!((f.median_width_m - 1.5).abs() < 0.05, "{f:?}");
    assert!(!f.ends_inside);
    assert!(f.line_ok && f.line_a_m.abs() < 0.03 && f.line_b.abs() < 0.02);
}

#[test]
fn path_to_the_left_gives_positive_offset_and_true_width() {
    let cam = CameraModel::default();
    let geo = ViewGeometry::new(&cam, 5.5);
    let mut t = Traversal::default();
    // Heading 20 degrees off the path, path drifting left.
    let b = 20f64.to_radians().tan();
    traverse(
        &straight(0.1, b, 1.4, 99.0),
        &lut(),
        &geo,
        4,
        40,
        4,
        40,
        &mut t,
    );
    let f = features(&t, &geo);
    assert!(f.mean_offset_px > 20.0, "{f:?}");
    assert!((f.median_width_m - 1.4).abs() < 0.1, "{f:?}");
    assert!((f.line_b - b).abs() < 0.05, "{f:?}");
}

#[test]
fn path_ending_ahead_is_seen_ending_inside() {
    let cam = CameraModel::default();
    let geo = ViewGeometry::new(&cam, 5.5);
    let mut t = Traversal::default();
    traverse(
        &straight(0.0, 0.0, 1.5, 3.0),
        &lut(),
        &geo,
        4,
        40,
        4,
        40,
        &mut t,
    );
    let f = features(&t, &geo);
    assert!(f.ends_inside && (f.reach_m - 3.0).abs() < 0.1, "{f:?}");
}

#[test]
fn no_path_and_short_frames() {
    let cam = CameraModel::default();
    let geo = ViewGeometry::new(&cam, 5.5);
    let mut t = Traversal::default();
    traverse(
        &vec![0u8; 640 * 480 * 3],
        &lut(),
        &geo,
        4,
        40,
        4,
        40,
        &mut t,
    );
    assert!(t.rows.is_empty() && t.last_row == 480);
    traverse(&[1, 2, 3], &lut(), &geo, 4, 40, 4, 40, &mut t);
    assert!(t.rows.is_empty());
}
