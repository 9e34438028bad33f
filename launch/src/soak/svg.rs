//! A small SVG line-plot writer (pure): panels stacked top to bottom, each with its own
//! y axis and one polyline per series over a shared x axis.

use std::fmt::Write;

/// One named line.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    pub name: String,
    pub points: Vec<(f64, f64)>,
}

/// One panel: a title, the y unit and its lines.
#[derive(Debug, Clone, PartialEq)]
pub struct Panel {
    pub title: String,
    pub unit: String,
    pub series: Vec<Series>,
}

const WIDTH: f64 = 900.0;
const PANEL_H: f64 = 220.0;
const LEFT: f64 = 70.0;
const RIGHT: f64 = 170.0;
const TOP: f64 = 30.0;
const BOTTOM: f64 = 40.0;
const COLOURS: [&str; 8] = [
    "#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b", "#e377c2", "#17becf",
];

/// Escapes text for SVG character data and attribute values.
pub fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// The range of `values`, widened to a non-empty span (a constant series gets +-1, or 5%).
fn range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
        (lo.min(v), hi.max(v))
    });
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    if hi > lo {
        return (lo, hi);
    }
    let pad = if lo == 0.0 { 1.0 } else { lo.abs() * 0.05 };
    (lo - pad, hi + pad)
}

/// The whole picture: `panels` over the x axis labelled `x_label`.
pub fn plot(title: &str, x_label: &str, panels: &[Panel]) -> String {
    let height = TOP + panels.len().max(1) as f64 * (PANEL_H + BOTTOM);
    let xs = panels
        .iter()
        .flat_map(|p| &p.series)
        .flat_map(|s| s.points.iter().map(|p| p.0));
    let (x0, x1) = range(xs);
    let mut out = String::new();
    let _ = writeln!(
        out,
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{WIDTH}\" height=\"{height}\" \
         font-family=\"sans-serif\" font-size=\"11\">\n<rect width=\"100%\" height=\"100%\" \
         fill=\"white\"/>\n<text x=\"{LEFT}\" y=\"18\" font-size=\"14\">{}</text>",
        escape(title)
    );
    for (i, p) in panels.iter().enumerate() {
        let top = TOP + i as f64 * (PANEL_H + BOTTOM);
        panel(&mut out, p, top, (x0, x1), x_label);
    }
    out.push_str("</svg>\n");
    out
}

fn panel(out: &mut String, p: &Panel, top: f64, (x0, x1): (f64, f64), x_label: &str) {
    let (y0, y1) = range(p.series.iter().flat_map(|s| s.points.iter().map(|p| p.1)));
    let plot_w = WIDTH - LEFT - RIGHT;
    let sx = |x: f64| LEFT + (x - x0) / (x1 - x0) * plot_w;
    let sy = |y: f64| top + PANEL_H - (y - y0) / (y1 - y0) * PANEL_H;
    let bottom = top + PANEL_H;
    let _ = writeln!(
        out,
        "<rect x=\"{LEFT}\" y=\"{top}\" width=\"{plot_w}\" height=\"{PANEL_H}\" fill=\"none\" \
         stroke=\"#888\"/>\n<text x=\"{LEFT}\" y=\"{}\">{} ({})</text>",
        top - 4.0,
        escape(&p.title),
        escape(&p.unit)
    );
    for (v, y) in [(y0, bottom), (y1, top)] {
        let _ = writeln!(
            out,
            "<text x=\"{}\" y=\"{}\" text-anchor=\"end\">{}</text>",
            LEFT - 4.0,
            y + 4.0,
            label(v)
        );
    }
    for (v, anchor) in [(x0, "start"), (x1, "end")] {
        let _ = writeln!(
            out,
            "<text x=\"{:.1}\" y=\"{}\" text-anchor=\"{anchor}\">{} {}</text>",
            sx(v),
            bottom + 14.0,
            label(v),
            escape(x_label)
        );
    }
    for (k, s) in p.series.iter().enumerate() {
        let colour = COLOURS[k % COLOURS.len()];
        let pts: Vec<String> = s
            .points
            .iter()
            .map(|&(x, y)| format!("{:.1},{:.1}", sx(x), sy(y)))
            .collect();
        let _ = writeln!(
            out,
            "<polyline fill=\"none\" stroke=\"{colour}\" stroke-width=\"1.5\" points=\"{}\"/>\n\
             <text x=\"{}\" y=\"{}\" fill=\"{colour}\">{}</text>",
            pts.join(" "),
            WIDTH - RIGHT + 8.0,
            top + 14.0 + 14.0 * k as f64,
            escape(&s.name)
        );
    }
}

/// A number for an axis: whole numbers as such, others to 3 significant places.
fn label(v: f64) -> String {
    if v.fract() == 0.0 && v.abs() < 1e9 {
        format!("{v:.0}")
    } else {
        format!("{v:.3}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn one(points: Vec<(f64, f64)>) -> Vec<Panel> {
        vec![Panel {
            title: "RSS".into(),
            unit: "MiB".into(),
            series: vec![Series {
                name: "vtm-<base>".into(),
                points,
            }],
        }]
    }

    #[test]
    fn points_map_onto_the_panel_corners() {
        let svg = plot("soak", "h", &one(vec![(0.0, 10.0), (2.0, 20.0)]));
        // x 0..2 onto 70..730, y 10..20 onto 250..30 (the panel's bottom and top).
        assert!(svg.contains("points=\"70.0,250.0 730.0,30.0\""), "{svg}");
        assert!(svg.starts_with("<svg ") && svg.ends_with("</svg>\n"));
        assert!(svg.contains(">vtm-&lt;base&gt;</text>"), "names escaped");
        assert!(svg.contains(">RSS (MiB)</text>"));
    }

    #[test]
    fn a_constant_series_is_drawn_mid_panel_and_nothing_breaks_on_no_points() {
        let svg = plot("soak", "h", &one(vec![(0.0, 4.0), (1.0, 4.0)]));
        assert!(svg.contains("points=\"70.0,140.0 730.0,140.0\""), "{svg}");
        let empty = plot("soak", "h", &one(vec![]));
        assert!(empty.contains("points=\"\""));
        assert!(!empty.contains("NaN") && !svg.contains("NaN"));
        let none = plot("soak", "h", &[]);
        assert!(none.ends_with("</svg>\n"));
    }

    #[test]
    fn escape_covers_markup() {
        assert_eq!(escape("a<b>&\"c\""), "a&lt;b&gt;&amp;&quot;c&quot;");
    }
}
