//! The explorer's outputs as text: map pictures (GraphViz DOT and SVG at
//! the estimated positions) and the summary line.

use crate::Explorer;
use std::fmt::Write;
use vtm_geom::map::TopoMap;

/// GraphViz DOT of a map: one node per vertex (the base doubled and filled),
/// one arc per directed edge labelled by its azimuth; unexplored exits point
/// to small grey stubs.
pub fn to_dot(map: &TopoMap) -> String {
    let mut s = String::from("digraph vtm_map {\n  node [shape=circle];\n");
    for v in &map.vertices {
        let pos = v
            .position_m
            .map(|p| format!(", pos=\"{:.1},{:.1}!\"", p[0] / 4.0, p[1] / 4.0))
            .unwrap_or_default();
        if v.base {
            let _ = writeln!(s, "  v{} [label=\"{} (base)\", shape=doublecircle, style=filled, fillcolor=\"#d22828\"{pos}];", v.id, v.id);
        } else if v.doubt.is_some() {
            let _ = writeln!(s, "  v{} [label=\"{}?\", style=dashed{pos}];", v.id, v.id);
        } else {
            let _ = writeln!(s, "  v{} [label=\"{}\"{pos}];", v.id, v.id);
        }
    }
    for (i, e) in map.edges.iter().enumerate() {
        match e.to {
            Some(t) => {
                let _ = writeln!(
                    s,
                    "  v{} -> v{} [label=\"{:.0}\"];",
                    e.from, t, e.azimuth_deg
                );
            }
            None => {
                let _ = writeln!(s, "  u{i} [shape=point, color=grey];\n  v{} -> u{i} [label=\"{:.0}?\", style=dashed, color=grey];", e.from, e.azimuth_deg);
            }
        }
    }
    s.push_str("}\n");
    s
}

/// SVG of a map drawn at the estimated vertex positions (north up), the base
/// highlighted, each edge drawn from its `from` end and labelled with its
/// azimuth; unexplored exits are short dashed stubs.
pub fn to_svg(map: &TopoMap) -> String {
    let (x0, y0, x1, y1) = bounds(map);
    let margin = 10.0;
    let scale = 600.0 / (x1 - x0 + 2.0 * margin).max(y1 - y0 + 2.0 * margin);
    let w = (x1 - x0 + 2.0 * margin) * scale;
    let h = (y1 - y0 + 2.0 * margin) * scale;
    let tx = |p: [f64; 2]| ((p[0] - x0 + margin) * scale, (y1 - p[1] + margin) * scale);
    let pos_of = |id: u32| {
        map.vertices
            .iter()
            .find(|v| v.id == id)
            .and_then(|v| v.position_m)
    };
    let mut s = String::new();
    let _ = writeln!(s, "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w:.0}\" height=\"{h:.0}\" viewBox=\"0 0 {w:.1} {h:.1}\">");
    let _ = writeln!(s, "<rect width=\"100%\" height=\"100%\" fill=\"#eef5e8\"/>");
    for e in &map.edges {
        let Some(a) = pos_of(e.from) else { continue };
        let (ax, ay) = tx(a);
        let rad = e.azimuth_deg.to_radians();
        match e.to.and_then(pos_of) {
            Some(b) => {
                let (bx, by) = tx(b);
                let _ = writeln!(s, "<line x1=\"{ax:.1}\" y1=\"{ay:.1}\" x2=\"{bx:.1}\" y2=\"{by:.1}\" stroke=\"#8a6d3b\" stroke-width=\"3\"/>");
            }
            None => {
                let (bx, by) = (ax + 4.0 * scale * rad.sin(), ay - 4.0 * scale * rad.cos());
                let _ = writeln!(s, "<line x1=\"{ax:.1}\" y1=\"{ay:.1}\" x2=\"{bx:.1}\" y2=\"{by:.1}\" stroke=\"grey\" stroke-width=\"2\" stroke-dasharray=\"4 3\"/>");
            }
        }
        let (lx, ly) = (ax + 2.5 * scale * rad.sin(), ay - 2.5 * scale * rad.cos());
        let _ = writeln!(s, "<text x=\"{lx:.1}\" y=\"{ly:.1}\" font-size=\"10\" font-family=\"sans-serif\" fill=\"#333\">{:.0}</text>", e.azimuth_deg);
    }
    for v in &map.vertices {
        let Some(p) = v.position_m else { continue };
        let (x, y) = tx(p);
        let (fill, r) = if v.base {
            ("#d22828", 9.0)
        } else {
            ("#3b6ea8", 6.0)
        };
        let _ = writeln!(
            s,
            "<circle cx=\"{x:.1}\" cy=\"{y:.1}\" r=\"{r}\" fill=\"{fill}\" stroke=\"black\"/>"
        );
        let _ = writeln!(
            s,
            "<text x=\"{:.1}\" y=\"{:.1}\" font-size=\"12\" font-family=\"sans-serif\">{}{}</text>",
            x + 8.0,
            y - 8.0,
            v.id,
            if v.base { " base" } else { "" }
        );
    }
    s.push_str("</svg>\n");
    s
}

/// The least and greatest east and north of the vertex positions
/// `(x0, y0, x1, y1)`; a unit square at the origin when none is known.
fn bounds(map: &TopoMap) -> (f64, f64, f64, f64) {
    let pts: Vec<[f64; 2]> = map.vertices.iter().filter_map(|v| v.position_m).collect();
    let (mut x0, mut y0, mut x1, mut y1) = (0.0f64, 0.0f64, 1.0f64, 1.0f64);
    if let Some(p) = pts.first() {
        (x0, y0, x1, y1) = (p[0], p[1], p[0], p[1]);
    }
    for p in &pts {
        x0 = x0.min(p[0]);
        y0 = y0.min(p[1]);
        x1 = x1.max(p[0]);
        y1 = y1.max(p[1]);
    }
    (x0, y0, x1, y1)
}

/// Time since the launch began: simulated and real seconds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Elapsed {
    pub sim_s: f64,
    pub wall_s: f64,
}

/// The one-line summary of a run (`summary.txt`, the last line the
/// explorer prints).
pub fn summary(explorer: &Explorer, map: &TopoMap, t: Elapsed) -> String {
    let p = explorer.progress();
    let mut s = format!(
        "{}: {} vertices, {} paths explored, {} unexplored exits, {} crossings traversed, simulated time {:.0} s, wall time {:.0} s",
        if explorer.failure().is_some() { "exploration GIVEN UP" } else if p.complete && map.base.is_none() { "exploration ended without seeing the base (map incomplete)" } else if p.complete { "exploration complete" } else { "exploration in progress" },
        p.vertices,
        map.edges.iter().filter(|e| e.to.is_some()).count() / 2,
        p.unexplored_exits,
        p.traversals,
        t.sim_s,
        t.wall_s,
    );
    if let Some(c) = map.confidence {
        s.push_str(&format!(", confidence {c:.2}"));
    }
    let doubted: Vec<String> = map
        .vertices
        .iter()
        .filter_map(|v| v.doubt.as_ref().map(|d| format!("vertex {}: {d}", v.id)))
        .collect();
    if !doubted.is_empty() {
        let more = if doubted.len() > 3 { "; ..." } else { "" };
        s.push_str(&format!(
            ", {} vertices in doubt ({}{more})",
            doubted.len(),
            doubted[..doubted.len().min(3)].join("; ")
        ));
    }
    if let Some(why) = explorer.failure() {
        s.push_str(&format!(" ({why})"));
    }
    s
}
