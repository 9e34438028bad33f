//! Segmentation quality: how cleanly the colour table separates path from
//! grass in one frame, a figure in `[0, 1]` ([`segmentation_quality`]).
//!
//! GeNav's colour classes come from a fixed table ([`crate::color`]). On a
//! frame the table suits, path and grass fall into their classes as
//! regions: a row of the near ground changes class a few times (the
//! path's two edges, a crossing's branches, a grain of another colour).
//! Under a light or a camera the table was not made for, path and grass
//! colours drift onto the table's class boundary, where a little noise
//! flips a pixel's class: the classes stop forming regions and the rows
//! fray into many short runs. The figure counts that fraying: the mean
//! number of class changes (path or not) along the sampled rows (the near
//! half of the rows traversing visits, every other column: pixels vision
//! reads anyway, see [`crate::Genav::pixels_read`]), mapped to 1 at
//! [`CLEAN_CHANGES`] changes a row or fewer and to 0 at [`FRAYED_CHANGES`]
//! or more. It does not depend on how much of the view is path, so a frame
//! of path alone (the centre of a crossing) or of grass alone (a turn)
//! scores 1. Below `supervision.min_segmentation_quality` GeNav stops and
//! waits, then creeps straight on ([`crate::genav::blind`]).

use crate::color::{ColorLut, BASE, PATH};
use crate::traverse::{traversed_rows, ViewGeometry};

/// Class changes a row (of the sampled columns) at or below which the
/// quality is 1.
pub const CLEAN_CHANGES: f64 = 4.0;
/// Class changes a row at or above which the quality is 0.
pub const FRAYED_CHANGES: f64 = 64.0;

/// Every `COLUMN_STEP`-th column of a quality row is read.
const COLUMN_STEP: usize = 2;

/// One frame's segmentation quality with what it is made of.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SegmentationQuality {
    /// The figure, `[0, 1]`: 1 at [`CLEAN_CHANGES`] class changes a row or
    /// fewer, falling linearly to 0 at [`FRAYED_CHANGES`].
    pub quality: f64,
    /// Mean class changes a sampled row.
    pub changes_per_row: f64,
    /// Share of the sampled pixels classed path (or base).
    pub path_share: f64,
}

/// The rows the quality reads: the near half of the rows traversing may
/// visit (bottom first).
pub fn quality_rows(geo: &ViewGeometry, row_step_px: u32) -> Vec<usize> {
    let rows: Vec<usize> = traversed_rows(geo, row_step_px).collect();
    let near = rows.len().div_ceil(2);
    rows[..near].to_vec()
}

/// The segmentation quality of an RGB8 frame of `geo.width x geo.height`
/// over `rows` ([`quality_rows`]) under `lut`; a frame too short for a row
/// gives quality 0.
pub fn segmentation_quality(
    frame: &[u8],
    lut: &ColorLut,
    geo: &ViewGeometry,
    rows: &[usize],
) -> SegmentationQuality {
    let w = geo.width;
    let (mut n, mut path, mut changes) = (0u32, 0u32, 0u32);
    for &v in rows {
        let Some(row) = frame.get(v * w * 3..(v + 1) * w * 3) else {
            return SegmentationQuality::default();
        };
        let mut last = None;
        for p in row.chunks_exact(3).step_by(COLUMN_STEP) {
            let c = lut.class(p[0], p[1], p[2]) & (PATH | BASE) != 0;
            n += 1;
            path += u32::from(c);
            changes += u32::from(last.is_some_and(|l| l != c));
            last = Some(c);
        }
    }
    if n == 0 || rows.is_empty() {
        return SegmentationQuality::default();
    }
    let changes_per_row = f64::from(changes) / rows.len() as f64;
    let frayed = (changes_per_row - CLEAN_CHANGES) / (FRAYED_CHANGES - CLEAN_CHANGES);
    SegmentationQuality {
        quality: (1.0 - frayed).clamp(0.0, 1.0),
        changes_per_row,
        path_share: f64::from(path) / f64::from(n),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::VisionConfig;
    use vtm_geom::CameraModel;

    fn setup() -> (ColorLut, ViewGeometry, Vec<usize>) {
        let cfg = VisionConfig::default();
        let lut = ColorLut::compile(&cfg.colour.path_hsv, &cfg.colour.base_hsv);
        let geo = ViewGeometry::new(&CameraModel::default(), cfg.traverse.max_range_m);
        let rows = quality_rows(&geo, cfg.traverse.row_step_px);
        (lut, geo, rows)
    }

    /// A frame of grass with a gravel band down the middle, `band` columns wide.
    fn frame(geo: &ViewGeometry, grass: [u8; 3], gravel: [u8; 3], band: usize) -> Vec<u8> {
        let mut f = Vec::with_capacity(geo.width * geo.height * 3);
        for _ in 0..geo.height {
            for u in 0..geo.width {
                let on = u.abs_diff(geo.width / 2) < band / 2;
                f.extend_from_slice(if on { &gravel } else { &grass });
            }
        }
        f
    }

    #[test]
    fn clear_colours_score_one_whatever_the_share_of_path() {
        let (lut, geo, rows) = setup();
        for band in [0, 200, 2 * geo.width] {
            let f = frame(&geo, [70, 120, 50], [170, 150, 120], band);
            let q = segmentation_quality(&f, &lut, &geo, &rows);
            assert_eq!(q.quality, 1.0, "band {band}: {q:?}");
        }
        let q = segmentation_quality(
            &frame(&geo, [70, 120, 50], [170, 150, 120], 320),
            &lut,
            &geo,
            &rows,
        );
        assert!((q.path_share - 0.5).abs() < 0.02, "{q:?}");
    }

    /// Gravel and grass mixed pixel by pixel (colours on the class
    /// boundary that noise flips): quality 0; a frame too short, 0.
    #[test]
    fn classes_frayed_pixel_by_pixel_score_zero() {
        let (lut, geo, rows) = setup();
        let mut f = frame(&geo, [70, 120, 50], [170, 150, 120], 0);
        for (k, px) in f.chunks_exact_mut(3).enumerate() {
            if (k as u32).wrapping_mul(2654435761) >> 31 == 1 {
                px.copy_from_slice(&[170, 150, 120]);
            }
        }
        let q = segmentation_quality(&f, &lut, &geo, &rows);
        assert_eq!(q.quality, 0.0, "{q:?}");
        assert!(q.changes_per_row > FRAYED_CHANGES, "{q:?}");
        assert_eq!(
            segmentation_quality(&f[..100], &lut, &geo, &rows).quality,
            0.0
        );
    }

    #[test]
    fn the_rows_are_rows_traversing_reads() {
        let (_, geo, rows) = setup();
        let all: Vec<usize> = traversed_rows(&geo, 4).collect();
        assert!(!rows.is_empty() && rows.iter().all(|v| all.contains(v)));
        assert_eq!(rows[0], geo.height - 1);
    }
}
