//! Pure: vision's `vision/overlay` as `foxglove.ImageAnnotations` for the
//! camera image (`camera/frame/annotations`), stamped with the frame's
//! capture time so Foxglove's image panel pairs them with their frame:
//! - the path's left and right edges, one line strip each ([`EDGE`]), and
//!   its middle ([`MIDDLE`]), over the rows vision segmented;
//! - the crossing centre, a circle ([`CENTRE`]), when it is in view;
//! - the periphery regions, points (connected [`CONNECTED`], else
//!   [`DROPPED`]);
//! - the exits of the last report, a line from the centre along each
//!   ([`EXIT`]);
//! - the behaviour mode, as words, at the top left.
//!
//! Vision's pixel coordinates are pixel centres; Foxglove's origin is the
//! top-left corner of the top-left pixel, so every point moves by half a pixel.

use foxglove::schemas::{
    points_annotation, CircleAnnotation, Color, ImageAnnotations, Point2, PointsAnnotation,
    TextAnnotation,
};
use vtm_shared::payloads::{behaviour, VisionOverlay};

use crate::channels::timestamp;

/// The path's edges.
pub const EDGE: [f64; 4] = [1.0, 0.9, 0.0, 1.0];
/// The path's middle.
pub const MIDDLE: [f64; 4] = [0.0, 0.35, 1.0, 1.0];
/// The crossing centre.
pub const CENTRE: [f64; 4] = [0.0, 1.0, 1.0, 1.0];
/// A region connected to the centre.
pub const CONNECTED: [f64; 4] = [1.0, 0.0, 1.0, 1.0];
/// A region vision dropped.
pub const DROPPED: [f64; 4] = [0.6, 0.6, 0.6, 1.0];
/// An exit of the last report.
pub const EXIT: [f64; 4] = [0.0, 1.0, 0.0, 1.0];

fn color([r, g, b, a]: [f64; 4]) -> Option<Color> {
    Some(Color { r, g, b, a })
}

/// A point at vision's pixel centre `(u, v)`.
fn at(u: f64, v: f64) -> Point2 {
    Point2 {
        x: u + 0.5,
        y: v + 0.5,
    }
}

fn points(kind: points_annotation::Type, pts: Vec<Point2>, c: [f64; 4]) -> PointsAnnotation {
    PointsAnnotation {
        r#type: kind as i32,
        points: pts,
        outline_color: color(c),
        fill_color: color(c),
        thickness: 2.0,
        ..Default::default()
    }
}

/// The words of a behaviour mode.
pub fn mode_name(mode: u32) -> &'static str {
    match mode {
        behaviour::STOP => "stop",
        behaviour::TRAVERSE => "traverse",
        behaviour::APPROACH => "approach",
        behaviour::WAIT_DECISION => "wait for decision",
        behaviour::TURN => "turn",
        behaviour::DEPART => "depart",
        behaviour::COMPLETE => "complete",
        behaviour::FAULT => "fault",
        behaviour::WAIT_SEE => "cannot see: waiting",
        _ => "unknown mode",
    }
}

/// The path's edges and middle over the overlay's rows.
fn path(o: &VisionOverlay) -> Vec<PointsAnnotation> {
    let rows = &o.rows[..(o.row_count as usize).min(o.rows.len())];
    if rows.is_empty() {
        return Vec::new();
    }
    let strip = |f: &dyn Fn(&vtm_shared::payloads::OverlayRow) -> f64, c| {
        let pts = rows.iter().map(|r| at(f(r), r.v_px as f64)).collect();
        points(points_annotation::Type::LineStrip, pts, c)
    };
    vec![
        strip(&|r| r.left_px as f64, EDGE),
        strip(&|r| r.right_px as f64, EDGE),
        strip(&|r| (r.left_px as f64 + r.right_px as f64) / 2.0, MIDDLE),
    ]
}

/// The crossing: its centre, its regions and the exit rays.
fn crossing(o: &VisionOverlay) -> (Vec<CircleAnnotation>, Vec<PointsAnnotation>) {
    let mut circles = Vec::new();
    let mut pts = Vec::new();
    let n = (o.region_count as usize).min(o.region_u_px.len());
    for connected in [true, false] {
        let sel: Vec<Point2> = (0..n)
            .filter(|&k| (o.region_connected_bits >> k & 1 == 1) == connected)
            .map(|k| at(o.region_u_px[k] as f64, o.region_v_px[k] as f64))
            .collect();
        if !sel.is_empty() {
            let c = if connected { CONNECTED } else { DROPPED };
            let mut p = points(points_annotation::Type::Points, sel, c);
            p.thickness = 8.0;
            pts.push(p);
        }
    }
    if o.centre_seen == 1 {
        let c = at(o.centre_u_px, o.centre_v_px);
        circles.push(CircleAnnotation {
            position: Some(c),
            diameter: 14.0,
            thickness: 3.0,
            outline_color: color(CENTRE),
            ..Default::default()
        });
        let m = (o.exit_count as usize).min(o.exit_u_px.len());
        let rays: Vec<Point2> = (0..m)
            .flat_map(|k| [c, at(o.exit_u_px[k] as f64, o.exit_v_px[k] as f64)])
            .collect();
        if !rays.is_empty() {
            pts.push(points(points_annotation::Type::LineList, rays, EXIT));
        }
    }
    (circles, pts)
}

/// The annotations of one overlay.
pub fn image_annotations(o: &VisionOverlay) -> ImageAnnotations {
    let (circles, mut marks) = crossing(o);
    let mut pts = path(o);
    pts.append(&mut marks);
    ImageAnnotations {
        timestamp: Some(timestamp(o.time_ns)),
        circles,
        points: pts,
        texts: vec![TextAnnotation {
            position: Some(Point2 { x: 8.0, y: 24.0 }),
            text: mode_name(o.mode).into(),
            font_size: 18.0,
            text_color: color([1.0, 1.0, 1.0, 1.0]),
            background_color: color([0.0, 0.0, 0.0, 0.6]),
            ..Default::default()
        }],
        ..Default::default()
    }
}

#[cfg(test)]
mod tests;
