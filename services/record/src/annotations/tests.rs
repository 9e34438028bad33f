use super::*;
use foxglove::{Decode, Encode};
use vtm_shared::payloads::OverlayRow;

/// Three path rows, a centre in view, one connected and one dropped
/// region, two exits; mode approach.
fn overlay() -> VisionOverlay {
    let mut o = VisionOverlay {
        seq: 4,
        time_ns: 2_500_000_000,
        frame_seq: 37,
        mode: behaviour::APPROACH,
        row_count: 3,
        centre_seen: 1,
        centre_u_px: 320.0,
        centre_v_px: 200.0,
        region_count: 2,
        region_connected_bits: 0b01,
        exit_count: 2,
        ..Default::default()
    };
    for (k, v) in [479u16, 475, 471].into_iter().enumerate() {
        o.rows[k] = OverlayRow {
            v_px: v,
            left_px: 200 + k as u16,
            right_px: 440 - k as u16,
            _reserved: 0,
        };
    }
    (o.region_u_px[0], o.region_v_px[0]) = (100.0, 150.0);
    (o.region_u_px[1], o.region_v_px[1]) = (500.0, 160.0);
    (o.exit_u_px[0], o.exit_v_px[0]) = (320.0, 120.0);
    (o.exit_u_px[1], o.exit_v_px[1]) = (200.0, 210.0);
    o
}

fn decoded(o: &VisionOverlay) -> ImageAnnotations {
    let mut b = Vec::new();
    image_annotations(o).encode(&mut b).unwrap();
    ImageAnnotations::decode(b.as_slice()).unwrap()
}

fn xy(p: &[Point2]) -> Vec<(f64, f64)> {
    p.iter().map(|p| (p.x, p.y)).collect()
}

#[test]
fn the_path_rows_become_edge_and_middle_lines_at_pixel_centres() {
    let a = decoded(&overlay());
    assert_eq!(a.timestamp.unwrap().sec(), 2);
    assert_eq!(a.timestamp.unwrap().nsec(), 500_000_000);
    let strips: Vec<_> = a
        .points
        .iter()
        .filter(|p| p.r#type == points_annotation::Type::LineStrip as i32)
        .collect();
    assert_eq!(strips.len(), 3);
    assert_eq!(
        xy(&strips[0].points),
        [(200.5, 479.5), (201.5, 475.5), (202.5, 471.5)]
    );
    assert_eq!(
        xy(&strips[1].points),
        [(440.5, 479.5), (439.5, 475.5), (438.5, 471.5)]
    );
    assert_eq!(
        xy(&strips[2].points),
        [(320.5, 479.5), (320.5, 475.5), (320.5, 471.5)]
    );
    assert_eq!(a.texts[0].text, "approach");
}

#[test]
fn the_crossing_is_a_circle_its_regions_points_and_its_exits_rays() {
    let a = decoded(&overlay());
    assert_eq!(a.circles.len(), 1);
    let c = a.circles[0].position.unwrap();
    assert_eq!((c.x, c.y), (320.5, 200.5));
    let of = |t: points_annotation::Type| -> Vec<&PointsAnnotation> {
        a.points.iter().filter(|p| p.r#type == t as i32).collect()
    };
    let regions = of(points_annotation::Type::Points);
    assert_eq!(regions.len(), 2);
    assert_eq!(xy(&regions[0].points), [(100.5, 150.5)]);
    let col = |p: &PointsAnnotation| {
        let c = p.outline_color.unwrap();
        [c.r, c.g, c.b, c.a]
    };
    assert_eq!((col(regions[0]), col(regions[1])), (CONNECTED, DROPPED));
    let rays = of(points_annotation::Type::LineList);
    assert_eq!(rays.len(), 1);
    assert_eq!(
        xy(&rays[0].points),
        [
            (320.5, 200.5),
            (320.5, 120.5),
            (320.5, 200.5),
            (200.5, 210.5)
        ]
    );
}

#[test]
fn nothing_is_drawn_that_vision_did_not_see() {
    let mut o = overlay();
    o.centre_seen = 0;
    o.row_count = 0;
    o.region_count = 0;
    let a = decoded(&o);
    assert!(a.circles.is_empty() && a.points.is_empty(), "{a:?}");
    // Counts beyond the arrays are clamped, never a panic.
    let mut o = overlay();
    (o.row_count, o.region_count, o.exit_count, o.mode) = (u32::MAX, u32::MAX, u32::MAX, 99);
    let a = decoded(&o);
    assert_eq!(a.texts[0].text, "unknown mode");
    assert!(!a.points.is_empty());
}
