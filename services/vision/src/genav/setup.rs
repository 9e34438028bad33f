//! The fixed kind of [`super::Genav`]'s state: [`Setup`], what a
//! configuration and a camera make once and no frame changes (the
//! configuration, the view geometry, the ground grid's layout, the colour
//! table compiled from the configuration), and what follows from it alone:
//! the pixels a step may read, the plausibility check, the exit-measurement
//! constants.

use vtm_geom::CameraModel;

use super::io::InputFault;
use crate::color::ColorLut;
use crate::config::VisionConfig;
use crate::crossing::{periphery_pixels, ExitParams, GroundGrid};
use crate::quality::quality_rows;
use crate::traverse::{traversed_rows, ViewGeometry};

/// Fixed for a configuration and a camera. See the module documentation.
pub(crate) struct Setup {
    pub cfg: VisionConfig,
    pub geo: ViewGeometry,
    pub grid: GroundGrid,
    /// The colour table of the configuration (an adaptive colour table,
    /// when one is learnt, is [`super::scratch::PerFrame::adapted_lut`]).
    pub lut: ColorLut,
    /// The rows the segmentation quality reads ([`quality_rows`]).
    pub quality_rows: Vec<usize>,
}

/// The pixels `(u, v)` of the plausibility sample: each is read with its
/// right neighbour.
fn plausibility_samples(w: usize, h: usize) -> impl Iterator<Item = (usize, usize)> {
    (8..h)
        .step_by(24)
        .flat_map(move |v| (8..w.saturating_sub(1)).step_by(24).map(move |u| (u, v)))
}

impl Setup {
    pub fn new(cfg: VisionConfig, camera: CameraModel) -> Setup {
        let geo = ViewGeometry::new(&camera, cfg.traverse.max_range_m);
        let grid = GroundGrid::new(&camera, &geo);
        let lut = ColorLut::compile(&cfg.colour.path_hsv, &cfg.colour.base_hsv);
        let quality_rows = quality_rows(&geo, cfg.traverse.row_step_px);
        Setup {
            cfg,
            geo,
            grid,
            lut,
            quality_rows,
        }
    }

    /// Every pixel a step may read, as indices `v * width + u`, sorted and
    /// deduplicated: the plausibility sample, the rows traversal may visit,
    /// the ground grid's samples and the crossing periphery.
    pub fn pixels_read(&self) -> Vec<u32> {
        let (w, h) = (self.geo.width, self.geo.height);
        let mut px: Vec<usize> = plausibility_samples(w, h)
            .flat_map(|(u, v)| [v * w + u, v * w + u + 1])
            .collect();
        for v in traversed_rows(&self.geo, self.cfg.traverse.row_step_px) {
            px.extend(v * w..(v + 1) * w);
        }
        px.extend(self.grid.sample_pixels());
        px.extend(
            periphery_pixels(w, h, self.geo.top_row)
                .into_iter()
                .map(|(u, v)| v * w + u),
        );
        px.retain(|&i| i < w * h);
        px.sort_unstable();
        px.dedup();
        px.into_iter().map(|i| i as u32).collect()
    }

    /// Cheap whole-frame plausibility on a sparse sample.
    pub fn plausibility(&self, frame: &[u8]) -> Option<InputFault> {
        let (w, h) = (self.geo.width, self.geo.height);
        let mut sum = 0u64;
        let mut diff = 0u64;
        let mut n = 0u64;
        for (u, v) in plausibility_samples(w, h) {
            let i = (v * w + u) * 3;
            let (a, b) = (&frame[i..i + 3], &frame[i + 3..i + 6]);
            sum += a.iter().map(|&x| x as u64).sum::<u64>();
            diff += a
                .iter()
                .zip(b)
                .map(|(&x, &y)| (x as i32 - y as i32).unsigned_abs() as u64)
                .sum::<u64>();
            n += 3;
        }
        if n == 0 {
            return None;
        }
        let mean = sum as f64 / n as f64;
        let nd = diff as f64 / n as f64;
        if mean < 12.0 {
            Some(InputFault::Dark { mean })
        } else if mean > 243.0 {
            Some(InputFault::Saturated { mean })
        } else if nd > 60.0 {
            Some(InputFault::Noise { neighbour_diff: nd })
        } else {
            None
        }
    }

    /// The exit-measurement constants of the configuration.
    pub fn exit_params(&self) -> ExitParams {
        let c = &self.cfg.crossing;
        ExitParams {
            back_exclusion_deg: c.back_exclusion_deg,
            merge_deg: c.exit_merge_deg,
            min_frames: c.exit_min_frames,
            base_min_area_m2: c.base_min_area_m2,
            base_min_frame_ratio: c.base_min_frame_ratio,
            beyond_disc_m: c.beyond_disc_m,
            line_min_spread_m: c.line_min_spread_m,
            line_max_scatter_m: c.line_max_scatter_m,
            line_max_disagreement_deg: c.line_max_disagreement_deg,
        }
    }
}
