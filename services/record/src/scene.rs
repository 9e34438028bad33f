//! Pure: the explorer's map as a `foxglove.SceneUpdate` for Foxglove's 3D
//! panel, in frame [`MAP_FRAME`] (x east, y north, metres, as the map's
//! `position_m`).
//!
//! Each update first deletes every entity of the topic, then adds:
//! - `vertices`: a sphere per placed vertex, coloured by what it is (the
//!   base [`BASE`], a vertex with a doubt [`DOUBT`], any other [`VERTEX`]),
//!   labelled `v<id>` (and `base`, and the doubt's words); the map's
//!   completeness, confidence and counts as metadata;
//! - `edges`: a straight line per explored path (one per pair of directed
//!   edges), from vertex to vertex;
//! - `exits`: an arrow per exit along its azimuth, explored [`EXPLORED`] or
//!   not [`UNEXPLORED`], labelled with the azimuth in degrees.
//!
//! A vertex without a position (`null`) is left out, with its exits and
//! edges; the metadata counts it.

use foxglove::schemas::{
    scene_entity_deletion, ArrowPrimitive, Color, KeyValuePair, LinePrimitive, Point3, Pose,
    Quaternion, SceneEntity, SceneEntityDeletion, SceneUpdate, SpherePrimitive, TextPrimitive,
    Vector3,
};
use vtm_geom::map::{MapEdge, TopoMap};

use crate::channels::timestamp;

/// The frame of the scene: the map's own (x east, y north).
pub const MAP_FRAME: &str = "map";

/// A vertex's colour.
pub const VERTEX: [f64; 4] = [0.2, 0.8, 0.3, 1.0];
/// The base's colour.
pub const BASE: [f64; 4] = [0.2, 0.4, 1.0, 1.0];
/// A vertex the explorer is unsure of.
pub const DOUBT: [f64; 4] = [1.0, 0.5, 0.0, 1.0];
/// An exit that was driven.
pub const EXPLORED: [f64; 4] = [0.9, 0.9, 0.9, 1.0];
/// An exit seen but not driven.
pub const UNEXPLORED: [f64; 4] = [1.0, 0.9, 0.1, 1.0];

/// Sphere diameter of a vertex, metres.
const VERTEX_M: f64 = 0.8;
/// Length of an exit arrow, metres.
const EXIT_M: f64 = 1.5;

fn color([r, g, b, a]: [f64; 4]) -> Option<Color> {
    Some(Color { r, g, b, a })
}

/// A pose at `(x, y, z)` turned by `yaw_rad` counter-clockwise about z.
fn pose(x: f64, y: f64, z: f64, yaw_rad: f64) -> Option<Pose> {
    let h = yaw_rad / 2.0;
    Some(Pose {
        position: Some(Vector3 { x, y, z }),
        orientation: Some(Quaternion {
            x: 0.0,
            y: 0.0,
            z: h.sin(),
            w: h.cos(),
        }),
    })
}

/// The direction of an azimuth (clockwise from north) as a yaw from east.
pub fn azimuth_yaw_rad(azimuth_deg: f64) -> f64 {
    (90.0 - azimuth_deg).to_radians()
}

fn text(x: f64, y: f64, z: f64, words: String, c: [f64; 4]) -> TextPrimitive {
    TextPrimitive {
        pose: pose(x, y, z, 0.0),
        billboard: true,
        font_size: 14.0,
        scale_invariant: true,
        color: color(c),
        text: words,
    }
}

fn meta(key: &str, value: String) -> KeyValuePair {
    KeyValuePair {
        key: key.into(),
        value,
    }
}

fn entity(id: &str, time_ns: u64) -> SceneEntity {
    SceneEntity {
        timestamp: Some(timestamp(time_ns)),
        frame_id: MAP_FRAME.into(),
        id: id.into(),
        ..Default::default()
    }
}

/// The position of vertex `id`, when the map has one.
fn position(map: &TopoMap, id: u32) -> Option<[f64; 2]> {
    map.vertices
        .iter()
        .find(|v| v.id == id)
        .and_then(|v| v.position_m)
}

fn vertices(map: &TopoMap, time_ns: u64) -> SceneEntity {
    let mut e = entity("vertices", time_ns);
    for v in &map.vertices {
        let Some([x, y]) = v.position_m else { continue };
        let c = match (v.base, &v.doubt) {
            (true, _) => BASE,
            (false, Some(_)) => DOUBT,
            (false, None) => VERTEX,
        };
        e.spheres.push(SpherePrimitive {
            pose: pose(x, y, 0.0, 0.0),
            size: Some(Vector3 {
                x: VERTEX_M,
                y: VERTEX_M,
                z: VERTEX_M,
            }),
            color: color(c),
        });
        let mut label = format!("v{}", v.id);
        if v.base {
            label.push_str(" base");
        }
        if let Some(d) = &v.doubt {
            label.push_str(": ");
            label.push_str(d);
        }
        e.texts.push(text(x, y, VERTEX_M, label, c));
    }
    let placed = map
        .vertices
        .iter()
        .filter(|v| v.position_m.is_some())
        .count();
    e.metadata = vec![
        meta("complete", map.complete.to_string()),
        meta(
            "confidence",
            map.confidence.map_or("none".into(), |c| format!("{c:.3}")),
        ),
        meta("vertices", map.vertices.len().to_string()),
        meta("placed", placed.to_string()),
        meta("edges", map.edges.len().to_string()),
        meta(
            "doubts",
            map.vertices
                .iter()
                .filter(|v| v.doubt.is_some())
                .count()
                .to_string(),
        ),
    ];
    e
}

/// Whether `e` is the one of its pair drawn as a line: the directed edge
/// from the lower id (a loop, from a vertex to itself, once per exit).
fn drawn(e: &MapEdge) -> bool {
    e.to.is_some_and(|t| e.from <= t)
}

fn edges(map: &TopoMap, time_ns: u64) -> SceneEntity {
    let mut e = entity("edges", time_ns);
    for edge in map.edges.iter().filter(|e| drawn(e)) {
        let to = edge.to.expect("drawn edges lead somewhere");
        let (Some(a), Some(b)) = (position(map, edge.from), position(map, to)) else {
            continue;
        };
        e.lines.push(LinePrimitive {
            r#type: foxglove::schemas::line_primitive::Type::LineStrip as i32,
            pose: pose(0.0, 0.0, 0.0, 0.0),
            thickness: 0.15,
            scale_invariant: false,
            points: [a, b]
                .iter()
                .map(|p| Point3 {
                    x: p[0],
                    y: p[1],
                    z: 0.0,
                })
                .collect(),
            color: color(EXPLORED),
            ..Default::default()
        });
    }
    e
}

fn exits(map: &TopoMap, time_ns: u64) -> SceneEntity {
    let mut e = entity("exits", time_ns);
    for edge in &map.edges {
        let Some([x, y]) = position(map, edge.from) else {
            continue;
        };
        let c = if edge.to.is_some() {
            EXPLORED
        } else {
            UNEXPLORED
        };
        let yaw = azimuth_yaw_rad(edge.azimuth_deg);
        e.arrows.push(ArrowPrimitive {
            pose: pose(x, y, 0.1, yaw),
            shaft_length: EXIT_M * 0.75,
            shaft_diameter: 0.08,
            head_length: EXIT_M * 0.25,
            head_diameter: 0.25,
            color: color(c),
        });
        let (tx, ty) = (x + EXIT_M * yaw.cos(), y + EXIT_M * yaw.sin());
        e.texts
            .push(text(tx, ty, 0.2, format!("{:.0}°", edge.azimuth_deg), c));
    }
    e
}

/// The scene of `map` at launch time `time_ns`.
pub fn map_scene(map: &TopoMap, time_ns: u64) -> SceneUpdate {
    SceneUpdate {
        deletions: vec![SceneEntityDeletion {
            timestamp: Some(timestamp(time_ns)),
            r#type: scene_entity_deletion::Type::All as i32,
            id: String::new(),
        }],
        entities: vec![
            vertices(map, time_ns),
            edges(map, time_ns),
            exits(map, time_ns),
        ],
    }
}

#[cfg(test)]
mod tests;
