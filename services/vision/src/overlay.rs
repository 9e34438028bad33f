//! [`overlay`]: what vision saw in a frame as the `vision/overlay` payload,
//! in image pixels (pure): the path rows, evenly thinned to
//! [`OVERLAY_ROWS`]; the crossing centre when it projects into the image;
//! the periphery regions; and the exits of the last report as rays from
//! the centre, 1.5 m long on the ground (as [`crate::annotate`] draws them).

use nalgebra::Vector2;
use vtm_geom::CameraModel;
use vtm_shared::payloads::{OverlayRow, VisionOverlay, MAX_EXITS, OVERLAY_REGIONS, OVERLAY_ROWS};

use crate::genav::FrameAnalysis;
use crate::traverse::PathRow;

/// Length of an exit's ray on the ground, m.
pub const EXIT_RAY_M: f64 = 1.5;

/// The indices of `n` items thinned evenly to at most `max`, first and last kept.
fn thinned(n: usize, max: usize) -> impl Iterator<Item = usize> {
    let k = n.min(max);
    (0..k).map(move |i| if k <= 1 { 0 } else { i * (n - 1) / (k - 1) })
}

fn row(r: &PathRow) -> OverlayRow {
    OverlayRow {
        v_px: r.v,
        left_px: r.left,
        right_px: r.right,
        _reserved: 0,
    }
}

/// The overlay of `a`, the analysis of frame `frame_seq` captured at
/// `time_ns`, numbered `seq`.
pub fn overlay(
    a: &FrameAnalysis,
    camera: &CameraModel,
    seq: u64,
    frame_seq: u64,
    time_ns: u64,
) -> VisionOverlay {
    let mut o = VisionOverlay {
        seq,
        time_ns,
        frame_seq,
        mode: a.mode,
        segmentation_quality: a.quality.quality as f32,
        ..Default::default()
    };
    let rows = &a.traversal.rows;
    for (k, i) in thinned(rows.len(), OVERLAY_ROWS).enumerate() {
        o.rows[k] = row(&rows[i]);
        o.row_count = k as u32 + 1;
    }
    let centre = a
        .centre_robot
        .and_then(|c| camera.ground_to_pixel(c).map(|px| (c, px)))
        .filter(|(_, (u, v))| camera.in_image(*u, *v));
    if let Some((_, (u, v))) = centre {
        (o.centre_seen, o.centre_u_px, o.centre_v_px) = (1, u, v);
    }
    if let Some(cf) = &a.crossing {
        for (k, r) in cf.regions.iter().take(OVERLAY_REGIONS).enumerate() {
            o.region_u_px[k] = r.u as f32;
            o.region_v_px[k] = r.v as f32;
            o.region_connected_bits |= u32::from(r.connected) << k;
            o.region_count = k as u32 + 1;
        }
    }
    if let Some((c, _)) = centre {
        let tips = a.exit_bearings_deg.iter().filter_map(|b| {
            let d = b.to_radians();
            camera.ground_to_pixel(c + Vector2::new(d.cos(), d.sin()) * EXIT_RAY_M)
        });
        for (k, (u, v)) in tips.take(MAX_EXITS).enumerate() {
            (o.exit_u_px[k], o.exit_v_px[k]) = (u as f32, v as f32);
            o.exit_count = k as u32 + 1;
        }
    }
    o
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::traverse::Traversal;

    fn rows(n: u16) -> Vec<PathRow> {
        (0..n)
            .map(|k| PathRow {
                v: 479 - 4 * k,
                left: 200 + k,
                right: 440 - k,
                clipped_left: false,
                clipped_right: false,
            })
            .collect()
    }

    #[test]
    fn rows_are_thinned_evenly_keeping_the_first_and_last() {
        let cam = CameraModel::default();
        let a = FrameAnalysis {
            traversal: Traversal {
                rows: rows(100),
                ..Default::default()
            },
            mode: 1,
            ..Default::default()
        };
        let o = overlay(&a, &cam, 7, 9, 11);
        assert_eq!((o.seq, o.frame_seq, o.time_ns, o.mode), (7, 9, 11, 1));
        assert_eq!(o.row_count as usize, OVERLAY_ROWS);
        assert_eq!(
            o.rows[0],
            OverlayRow {
                v_px: 479,
                left_px: 200,
                right_px: 440,
                _reserved: 0
            }
        );
        let last = o.rows[OVERLAY_ROWS - 1];
        assert_eq!(
            (last.v_px, last.left_px, last.right_px),
            (479 - 4 * 99, 299, 341)
        );
        assert!(o.rows.windows(2).all(|w| w[1].v_px < w[0].v_px));
        let few = FrameAnalysis {
            traversal: Traversal {
                rows: rows(5),
                ..Default::default()
            },
            ..Default::default()
        };
        let o = overlay(&few, &cam, 1, 1, 1);
        assert_eq!(o.row_count, 5);
        assert_eq!(o.rows[4].v_px, 479 - 16);
    }

    #[test]
    fn the_centre_and_exit_rays_are_where_the_camera_sees_them() {
        let cam = CameraModel::default();
        // 3 m ahead of the robot; exits straight on and 90 degrees left.
        let c = Vector2::new(3.0, 0.0);
        let a = FrameAnalysis {
            centre_robot: Some(c),
            exit_bearings_deg: vec![0.0, 90.0],
            ..Default::default()
        };
        let o = overlay(&a, &cam, 1, 1, 1);
        let (u, v) = cam.ground_to_pixel(c).unwrap();
        assert_eq!((o.centre_seen, o.centre_u_px, o.centre_v_px), (1, u, v));
        assert_eq!(o.exit_count, 2);
        let ahead = cam.ground_to_pixel(Vector2::new(4.5, 0.0)).unwrap();
        let left = cam.ground_to_pixel(Vector2::new(3.0, 1.5)).unwrap();
        assert_eq!(
            (o.exit_u_px[0], o.exit_v_px[0]),
            (ahead.0 as f32, ahead.1 as f32)
        );
        assert_eq!(
            (o.exit_u_px[1], o.exit_v_px[1]),
            (left.0 as f32, left.1 as f32)
        );
        // Straight on is higher in the image; left is left of the centre.
        assert!(o.exit_v_px[0] < v as f32 && o.exit_u_px[1] < u as f32);
        // A centre behind the camera is not drawn, nor its exits.
        let behind = FrameAnalysis {
            centre_robot: Some(Vector2::new(-2.0, 0.0)),
            exit_bearings_deg: vec![0.0],
            ..Default::default()
        };
        let o = overlay(&behind, &cam, 1, 1, 1);
        assert_eq!((o.centre_seen, o.exit_count), (0, 0));
    }
}
