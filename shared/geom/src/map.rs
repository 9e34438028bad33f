//! The explorer's output: a topological map in format `vtm-map/1`.
//!
//! Main type: [`TopoMap`]. Edges are directed: every explored path appears
//! once per direction, with the azimuth measured at its `from` end. An exit
//! seen but not explored has `"to": null`. Positions are `[east, north]`
//! metres or `null`.
//!
//! ```json
//! { "format": "vtm-map/1", "complete": true, "base": 0,
//!   "vertices": [ {"id": 0, "base": true, "position_m": [0.0, 0.0]} ],
//!   "edges": [ {"from": 0, "to": 1, "azimuth_deg": 92.5, "length_m": 14.2} ] }
//! ```
//!
//! Which places are vertices is the map contract ([`crate::contract`]):
//! every crossing of three or more paths, every dead end, the base, and every
//! crossing of two paths whose path turns there by at least
//! [`crate::contract::VERTEX_MIN_TURN_DEG`]. A crossing of two paths turning
//! by less than [`crate::contract::BEND_MAX_TURN_DEG`] is a bend inside one
//! edge, never a vertex: its two paths are one edge, leaving and arriving at
//! the far ends' azimuths. Between the two, a map may have it or not.
//!
//! The exact map of a world (ground truth) is built on the ground-truth side,
//! by `vtm_world::score::GroundTruth::exact_map`: this crate knows no world.

use serde::{Deserialize, Serialize};
use std::collections::HashSet;
use std::fmt;

/// The format tag every `vtm-map/1` document carries.
pub const MAP_FORMAT: &str = "vtm-map/1";

/// A `vtm-map/1` topological map.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TopoMap {
    /// Always [`MAP_FORMAT`].
    pub format: String,
    /// True when no vertex has an unexplored exit, the explorer finished and
    /// the base was seen; false while exploring, when the explorer gave up
    /// (its reason is in the explorer's progress and summary) and when it
    /// finished without seeing the base (vision missed it).
    pub complete: bool,
    /// Id of the base vertex, `null` while the base has not been seen.
    pub base: Option<u32>,
    /// The explorer's probability that the map has every exit of every
    /// vertex, under its model of vision's errors; absent without one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub confidence: Option<f64>,
    pub vertices: Vec<MapVertex>,
    pub edges: Vec<MapEdge>,
}

/// One vertex (a crossing or dead end).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MapVertex {
    pub id: u32,
    pub base: bool,
    /// Estimated `[east, north]` in metres, or `null` if unknown.
    pub position_m: Option<[f64; 2]>,
    /// Why the explorer is not sure of this vertex (which crossing it is,
    /// or its exits), in words; absent when it is.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub doubt: Option<String>,
}

/// One directed edge: an exit of `from`, leading to `to` (or unexplored).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MapEdge {
    pub from: u32,
    /// `null` for an exit that was seen but not explored.
    pub to: Option<u32>,
    /// Azimuth of the exit at `from`, degrees clockwise from north, `[0, 360)`.
    pub azimuth_deg: f64,
    /// Length of the path, `null` when unknown.
    pub length_m: Option<f64>,
}

/// What kind of failure a [`MapError`] is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MapErrorKind {
    /// The text is not JSON of the `vtm-map/1` shape (syntax, unknown or missing keys).
    Syntax,
    /// It parses but breaks a rule of the format (format tag, ids, references, ranges).
    Invalid,
}

/// A `vtm-map/1` document that could not be read or written.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("vtm-map/1 {kind:?}: {message}")]
pub struct MapError {
    pub kind: MapErrorKind,
    /// What failed and where (line/column, vertex or edge index) and what to fix.
    pub message: String,
}

impl MapError {
    fn invalid(message: impl Into<String>) -> Self {
        MapError {
            kind: MapErrorKind::Invalid,
            message: message.into(),
        }
    }
}

impl TopoMap {
    /// An empty, incomplete map without a base.
    pub fn empty() -> Self {
        TopoMap {
            format: MAP_FORMAT.to_string(),
            complete: false,
            base: None,
            confidence: None,
            vertices: Vec::new(),
            edges: Vec::new(),
        }
    }

    /// Parses and validates a `vtm-map/1` document.
    pub fn from_json_str(text: &str) -> Result<Self, MapError> {
        let map: TopoMap = serde_json::from_str(text).map_err(|e| MapError {
            kind: MapErrorKind::Syntax,
            message: format!(
                "line {} column {}: {e}; expected the vtm-map/1 shape (format, complete, base, vertices, edges)",
                e.line(),
                e.column()
            ),
        })?;
        map.validate()?;
        Ok(map)
    }

    /// Validates and serialises as pretty-printed JSON.
    pub fn to_json_string(&self) -> Result<String, MapError> {
        self.validate()?;
        serde_json::to_string_pretty(self).map_err(|e| MapError {
            kind: MapErrorKind::Syntax,
            message: format!("cannot serialise the map: {e}"),
        })
    }

    /// Checks the format's rules: the tag, unique vertex ids, edge references,
    /// azimuth range, finite numbers, the base flag agreeing with `base`.
    pub fn validate(&self) -> Result<(), MapError> {
        if self.format != MAP_FORMAT {
            return Err(MapError::invalid(format!(
                "format is {:?}, expected {MAP_FORMAT:?}",
                self.format
            )));
        }
        let mut ids = HashSet::new();
        for (i, v) in self.vertices.iter().enumerate() {
            if !ids.insert(v.id) {
                return Err(MapError::invalid(format!(
                    "vertex #{i}: duplicate id {}",
                    v.id
                )));
            }
            if let Some(p) = v.position_m {
                if !p[0].is_finite() || !p[1].is_finite() {
                    return Err(MapError::invalid(format!(
                        "vertex {}: position_m must be finite",
                        v.id
                    )));
                }
            }
            if v.base != (self.base == Some(v.id)) {
                return Err(MapError::invalid(format!(
                    "vertex {}: base flag {} disagrees with top-level base {:?}",
                    v.id, v.base, self.base
                )));
            }
        }
        if let Some(c) = self.confidence {
            if !(0.0..=1.0).contains(&c) {
                return Err(MapError::invalid(format!("confidence {c} outside [0, 1]")));
            }
        }
        if let Some(b) = self.base {
            if !ids.contains(&b) {
                return Err(MapError::invalid(format!("base {b} is not a vertex id")));
            }
        }
        for (i, e) in self.edges.iter().enumerate() {
            if !ids.contains(&e.from) {
                return Err(MapError::invalid(format!(
                    "edge #{i}: from {} is not a vertex id",
                    e.from
                )));
            }
            if let Some(t) = e.to {
                if !ids.contains(&t) {
                    return Err(MapError::invalid(format!(
                        "edge #{i}: to {t} is not a vertex id"
                    )));
                }
            }
            if !(e.azimuth_deg.is_finite() && (0.0..360.0).contains(&e.azimuth_deg)) {
                return Err(MapError::invalid(format!(
                    "edge #{i}: azimuth_deg {} outside [0, 360)",
                    e.azimuth_deg
                )));
            }
            if let Some(l) = e.length_m {
                if !(l.is_finite() && l >= 0.0) {
                    return Err(MapError::invalid(format!(
                        "edge #{i}: length_m {l} must be finite and non-negative"
                    )));
                }
            }
        }
        Ok(())
    }

    /// Number of exits not yet explored (`to: null`).
    pub fn unexplored(&self) -> usize {
        self.edges.iter().filter(|e| e.to.is_none()).count()
    }
}

impl fmt::Display for TopoMap {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "vtm-map/1: {} vertices, {} edges ({} unexplored), base {:?}, {}",
            self.vertices.len(),
            self.edges.len(),
            self.unexplored(),
            self.base,
            if self.complete {
                "complete"
            } else {
                "incomplete"
            }
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const ISSUE_EXAMPLE: &str = r#"{ "format": "vtm-map/1",
  "complete": true,
  "base": 0,
  "vertices": [ {"id": 0, "base": true, "position_m": [0.0, 0.0]},
                {"id": 1, "base": false, "position_m": null} ],
  "edges": [ {"from": 0, "to": 1, "azimuth_deg": 92.5, "length_m": 14.2},
             {"from": 1, "to": null, "azimuth_deg": 272.5, "length_m": null} ] }"#;

    #[test]
    fn parses_the_issue_example_and_round_trips() {
        let m = TopoMap::from_json_str(ISSUE_EXAMPLE).unwrap();
        assert_eq!(m.base, Some(0));
        assert_eq!(m.edges[0].to, Some(1));
        assert_eq!(m.edges[0].azimuth_deg, 92.5);
        assert_eq!(m.edges[1].to, None);
        assert_eq!(m.vertices[1].position_m, None);
        assert_eq!(m.unexplored(), 1);
        let again = TopoMap::from_json_str(&m.to_json_string().unwrap()).unwrap();
        assert_eq!(again, m);
    }

    #[test]
    fn rejects_bad_documents_with_a_kind() {
        let e = TopoMap::from_json_str("{").unwrap_err();
        assert_eq!(e.kind, MapErrorKind::Syntax);
        let e =
            TopoMap::from_json_str(&ISSUE_EXAMPLE.replace("vtm-map/1", "vtm-map/2")).unwrap_err();
        assert_eq!(e.kind, MapErrorKind::Invalid);
        let e =
            TopoMap::from_json_str(&ISSUE_EXAMPLE.replace("\"to\": 1", "\"to\": 7")).unwrap_err();
        assert_eq!(e.kind, MapErrorKind::Invalid);
        assert!(e.message.contains("to 7"), "{e}");
        let e = TopoMap::from_json_str(&ISSUE_EXAMPLE.replace("92.5", "360.0")).unwrap_err();
        assert_eq!(e.kind, MapErrorKind::Invalid);
        let e = TopoMap::from_json_str(
            &ISSUE_EXAMPLE.replace("\"complete\"", "\"extra\": 1, \"complete\""),
        )
        .unwrap_err();
        assert_eq!(e.kind, MapErrorKind::Syntax);
        let e = TopoMap::from_json_str(&ISSUE_EXAMPLE.replace("\"base\": 0", "\"base\": 1"))
            .unwrap_err();
        assert_eq!(e.kind, MapErrorKind::Invalid);
    }

    #[test]
    fn never_panics_on_garbage() {
        for s in [
            "",
            "null",
            "[]",
            "{\"format\":1}",
            "\u{0}\u{ff}",
            "{\"vertices\":[{}]}",
        ] {
            assert!(TopoMap::from_json_str(s).is_err());
        }
    }
}
