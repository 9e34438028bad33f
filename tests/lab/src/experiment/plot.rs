//! The plots of `vtm-experiment`'s results: crossings traversed per path,
//! failures and exploration time against map size, a line per strategy,
//! with the paper's Table 1 where its maps were run.

use std::collections::BTreeMap;

use anyhow::{anyhow, Result};
use plotters::prelude::*;

use super::{PaperRow, Row, PAPER_TABLE_1};

/// Which plot.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Plot {
    /// Crossings traversed per path against map size.
    TraversalsPerPath,
    /// Failed runs (%) against map size.
    Failures,
    /// Exploration time against map size.
    Time,
}

impl Plot {
    pub const ALL: [Plot; 3] = [Plot::TraversalsPerPath, Plot::Failures, Plot::Time];

    /// The file name in the results directory.
    pub fn file(self) -> &'static str {
        match self {
            Plot::TraversalsPerPath => "traversals.svg",
            Plot::Failures => "failures.svg",
            Plot::Time => "time.svg",
        }
    }

    fn caption(self) -> &'static str {
        match self {
            Plot::TraversalsPerPath => "crossings traversed per path",
            Plot::Failures => "failed runs (%)",
            Plot::Time => "exploration time (s, simulated)",
        }
    }

    fn value(self, r: &Row) -> f64 {
        match self {
            Plot::TraversalsPerPath => r.traversed_per_path,
            Plot::Failures => 100.0 * r.failures as f64 / r.runs as f64,
            Plot::Time => r.time_s,
        }
    }

    fn paper_value(self, p: &PaperRow, paths: f64) -> f64 {
        match self {
            Plot::TraversalsPerPath => p.traversed / paths,
            Plot::Failures => 10.0 * p.failures as f64,
            Plot::Time => p.time_s,
        }
    }
}

/// Points of one series: map size (crossings) → mean of the rows there.
fn series(rows: &[Row], strategy: &str, plot: Plot) -> Vec<(f64, f64)> {
    let mut by_n: BTreeMap<usize, (f64, f64)> = BTreeMap::new();
    for r in rows.iter().filter(|r| r.strategy == strategy) {
        let e = by_n.entry(r.crossings).or_default();
        e.0 += plot.value(r) * r.runs as f64;
        e.1 += r.runs as f64;
    }
    by_n.into_iter()
        .map(|(n, (v, w))| (n as f64, v / w))
        .collect()
}

/// One plot as SVG text: a line per strategy, and the paper's Table 1
/// where its maps were run.
pub fn plot_svg(rows: &[Row], plot: Plot) -> Result<String> {
    let mut strategies: Vec<&str> = rows.iter().map(|r| r.strategy.as_str()).collect();
    strategies.sort_unstable();
    strategies.dedup();
    let mut all: Vec<(String, Vec<(f64, f64)>)> = strategies
        .iter()
        .map(|s| (format!("vtm, {s} strategy"), series(rows, s, plot)))
        .collect();
    let paper: Vec<(f64, f64)> = PAPER_TABLE_1
        .iter()
        .filter_map(|p| {
            let r = rows.iter().find(|r| r.group == p.world)?;
            Some((p.crossings as f64, plot.paper_value(p, r.paths)))
        })
        .collect();
    if !paper.is_empty() {
        all.push(("paper's Table 1".to_string(), paper));
    }
    let x_max = all
        .iter()
        .flat_map(|(_, v)| v.iter().map(|p| p.0))
        .fold(1.0, f64::max);
    let y_max = all
        .iter()
        .flat_map(|(_, v)| v.iter().map(|p| p.1))
        .fold(1.0, f64::max);
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (720, 440)).into_drawing_area();
        root.fill(&WHITE).map_err(plot_err)?;
        let mut chart = ChartBuilder::on(&root)
            .caption(plot.caption(), ("sans-serif", 20))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(56)
            .build_cartesian_2d(0.0..x_max * 1.08, 0.0..y_max * 1.12)
            .map_err(plot_err)?;
        chart
            .configure_mesh()
            .x_desc("map size (crossings)")
            .y_desc(plot.caption())
            .draw()
            .map_err(plot_err)?;
        for (i, (name, pts)) in all.iter().enumerate() {
            let color = Palette99::pick(i).to_rgba();
            chart
                .draw_series(LineSeries::new(pts.iter().copied(), color.stroke_width(2)))
                .map_err(plot_err)?
                .label(name.as_str())
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], color));
            chart
                .draw_series(pts.iter().map(|p| Circle::new(*p, 4, color.filled())))
                .map_err(plot_err)?;
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperLeft)
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .draw()
            .map_err(plot_err)?;
        root.present().map_err(plot_err)?;
    }
    Ok(svg)
}

fn plot_err<E: std::fmt::Display>(e: E) -> anyhow::Error {
    anyhow!("drawing a plot: {e}")
}
