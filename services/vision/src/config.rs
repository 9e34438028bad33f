//! [`VisionConfig`]: every tuning constant of GeNav, loaded from
//! `launch/config/vision.toml`. Every field has a unit in its name (or is a
//! plain count/ratio) and a sane default, so an empty file is a valid config.

use serde::{Deserialize, Serialize};
use std::path::Path;

use crate::error::{VisionError, VisionErrorKind};

/// An HSV box: hue in degrees (the range may wrap through 0, e.g. 340..20),
/// saturation and value in `[0, 1]`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HsvRange {
    /// Lowest hue, degrees `[0, 360)`.
    pub hue_min_deg: f64,
    /// Highest hue, degrees `[0, 360)`; smaller than `hue_min_deg` means the range wraps through 0.
    pub hue_max_deg: f64,
    pub sat_min: f64,
    pub sat_max: f64,
    pub val_min: f64,
    pub val_max: f64,
}

impl HsvRange {
    /// Whether an HSV triple (hue degrees, sat and val in `[0, 1]`) lies in the box.
    pub fn contains(&self, h: f64, s: f64, v: f64) -> bool {
        let hue_ok = if self.hue_min_deg <= self.hue_max_deg {
            h >= self.hue_min_deg && h <= self.hue_max_deg
        } else {
            h >= self.hue_min_deg || h <= self.hue_max_deg
        };
        hue_ok && s >= self.sat_min && s <= self.sat_max && v >= self.val_min && v <= self.val_max
    }

    fn check(&self, name: &str) -> Result<(), VisionError> {
        let bad = |m: String| {
            Err(VisionError::new(
                VisionErrorKind::Config,
                format!("{name}: {m}"),
            ))
        };
        for (k, x) in [
            ("hue_min_deg", self.hue_min_deg),
            ("hue_max_deg", self.hue_max_deg),
        ] {
            if !(0.0..=360.0).contains(&x) {
                return bad(format!("{k} = {x} must be within [0, 360] degrees"));
            }
        }
        for (k, lo, hi) in [
            ("sat", self.sat_min, self.sat_max),
            ("val", self.val_min, self.val_max),
        ] {
            if !(0.0..=1.0).contains(&lo) || !(0.0..=1.0).contains(&hi) || lo > hi {
                return bad(format!(
                    "{k}_min/{k}_max = {lo}/{hi} must satisfy 0 <= min <= max <= 1"
                ));
            }
        }
        Ok(())
    }
}

/// All GeNav constants. Distances in metres, times in seconds, speeds in
/// m/s and rad/s, angles in degrees, image quantities in pixels.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct VisionConfig {
    // --- colour ---
    /// Path colour (sand / grey-brown gravel). Several boxes may be given.
    pub path_hsv: Vec<HsvRange>,
    /// Base marker colour (red disc `#d22828` by default).
    pub base_hsv: Vec<HsvRange>,
    /// Learn the path colour from the region in front of the robot at start and adapt it slowly.
    pub adaptive_color: bool,
    /// Adaptive colour: weight of each new observation in the running colour statistics (0..1).
    pub adapt_rate: f64,
    /// Adaptive colour: half-widths of the learnt box in standard deviations.
    pub adapt_sigmas: f64,
    /// Adaptive colour: frames between two rebuilds of the lookup table.
    pub adapt_every_frames: u32,

    // --- path traversing (section 3.1) ---
    /// Equation (2) alpha: forward speed per traversed image row, m/s per row.
    pub alpha_mps_per_row: f64,
    /// Equation (2) beta: turn rate per pixel of summed middle offset, rad/s per (px*row).
    pub beta_radps_per_px_row: f64,
    /// Ground farther than this is not analysed (rows above see far ground and sky), m.
    pub max_range_m: f64,
    /// Rows are visited every `row_step_px` rows from the bottom.
    pub row_step_px: u32,
    /// Traversing stops at the first row whose path width is below this, pixels.
    pub min_width_px: u32,
    /// A boundary is this many consecutive non-path pixels.
    pub boundary_gap_px: u32,
    /// Fewer path pixels than this on the bottom row means "no path".
    pub min_bottom_path_px: u32,
    /// Speed limits applied to equation (2).
    pub max_forward_mps: f64,
    pub max_turn_radps: f64,
    /// Adaptive filter: process noise of the middle offset (px^2 per frame^2).
    pub middle_process_noise: f64,
    /// Adaptive filter: process noise of the width (m^2 per frame^2).
    pub width_process_noise: f64,
    /// Adaptive filter: forgetting factor of the innovation-variance estimate (0..1).
    pub filter_adapt_rate: f64,

    // --- crossing recognition (section 3.2) ---
    /// A frame's width "departs" when it exceeds the prediction by this ratio...
    pub width_departure_ratio: f64,
    /// ...and by at least this much, m.
    pub width_departure_min_m: f64,
    /// Consecutive departing frames that make a crossing.
    pub departure_frames: u32,
    /// Consecutive frames with the path ending inside the image that make a dead end.
    pub end_frames: u32,
    /// The path "ends" when its last row is this much nearer than the far edge of the view, m.
    pub end_margin_m: f64,
    /// Frames the width filter needs after (re)start before detection is armed.
    pub arm_frames: u32,
    /// At most this many frames are analysed per crossing.
    pub measure_frames: u32,
    /// Frames are analysed while the crossing centre is at least this far ahead, m.
    pub measure_min_ahead_m: f64,
    /// Crossing-centre template radius as a fraction of the measured path width.
    pub centre_template_ratio: f64,
    /// Periphery regions whose bearing is within this of the way back are the approach path, degrees.
    pub back_exclusion_deg: f64,
    /// Region centres count for exits only this far beyond the crossing disc, m.
    pub beyond_disc_m: f64,
    /// An exit's direction is the line through its region centres (over the
    /// frames) when they spread at least this much along it (sd), m...
    pub line_min_spread_m: f64,
    /// ...scatter at most this much across it (sd), m...
    pub line_max_scatter_m: f64,
    /// ...and that line agrees with the bearing from the centre within this, degrees.
    pub line_max_disagreement_deg: f64,
    /// Bearings of region points closer than this are one exit, degrees.
    pub exit_merge_deg: f64,
    /// An exit needs region points from at least this many frames.
    pub exit_min_frames: u32,
    /// Base blob: minimum area of base-coloured ground near the centre, m^2.
    pub base_min_area_m2: f64,
    /// Base blob: fraction of analysed frames that must see it.
    pub base_min_frame_ratio: f64,

    // --- crossing passage ---
    /// Speed while driving to the crossing centre, m/s.
    pub approach_mps: f64,
    /// Stop when the crossing centre is this close (odometry), m.
    pub centre_tolerance_m: f64,
    /// Give up driving to the centre after this much extra distance, m.
    pub approach_max_m: f64,
    /// An approach detected within this distance of where the last one
    /// ended with no crossing to report (its centre estimate fell short)
    /// takes its centreline from the path driven, not from the frame, m;
    /// 0: never. So near the crossing's mouth, a branch that pulls the
    /// frame's path centreline aside cannot lead the centre search, nor the
    /// centre guessed at detection, off the path.
    pub redetect_within_m: f64,
    /// That centreline is fitted on this much of the path last driven, m.
    pub redetect_line_m: f64,
    /// Such an approach whose first this many measured frames found no
    /// crossing disc along that line is dropped (traversing resumes, with
    /// detection inhibited within `inhibit_m`): the robot stands in the
    /// crossing the first approach could not resolve, not at its mouth
    /// (a fork whose two branches both run within `through_tol_deg` of
    /// straight on, measured as one; on a generated garden the second
    /// approach drove 5 m on between the branches and reported there);
    /// 0: never.
    pub redetect_disc_frames: u32,
    /// Turning gain on the compass error, rad/s per degree.
    pub turn_gain_radps_per_deg: f64,
    /// Turning speed limits, rad/s.
    pub turn_max_radps: f64,
    pub turn_min_radps: f64,
    /// Turn done when the compass is within this of the chosen azimuth, degrees.
    pub turn_tolerance_deg: f64,
    /// Frames to stay within tolerance before the exit is checked.
    pub turn_settle_frames: u32,
    /// Give up a turn after this long, s.
    pub turn_timeout_s: f64,
    /// Exit check after the turn: the path in front must reach this far, m.
    pub exit_check_reach_m: f64,
    /// Distance driven after the turn before traversing resumes, m.
    pub depart_m: f64,
    /// Speed while departing, m/s.
    pub depart_mps: f64,
    /// Crossing detection stays off this long after departing, s...
    pub inhibit_s: f64,
    /// ...and until the robot is this far from the crossing centre, m.
    pub inhibit_m: f64,
    /// An approach that ends having measured one exit besides the way in,
    /// within this of straight on (and no base), is no crossing: traversing
    /// resumes without a report, degrees.
    pub through_tol_deg: f64,
    /// The turn is settled only while the compass turns slower than this, degrees/s.
    pub turn_settle_rate_degps: f64,

    // --- recovery when the path is lost ---
    /// Consecutive frames without a path in front (while traversing or
    /// departing) before the search starts; until then the robot stands, frames.
    pub lost_frames: u32,
    /// Search rotation speed on the spot, rad/s.
    pub search_radps: f64,
    /// The first sweep turns this far to each side of the reference azimuth
    /// (the side the path was last seen first), degrees.
    pub search_sweep_deg: f64,
    /// Frames in a row with a path leading away in front that end the search.
    pub search_found_frames: u32,
    /// ...that path must reach this far, m.
    pub search_found_reach_m: f64,
    /// Lost within this distance of the crossing just left: the search looks
    /// for the chosen exit only (within `search_exit_window_deg` of it) and,
    /// when the sweep fails, drives back to the centre and reports the exit
    /// unavailable, m.
    pub search_near_crossing_m: f64,
    /// Near the crossing just left, a path counts only this close to the chosen exit, degrees.
    pub search_exit_window_deg: f64,

    // --- input supervision ---
    /// Compass readings older than this are stale: stop, s.
    pub compass_timeout_s: f64,
    /// Frames whose path-pixel ratio is outside [min, max] are implausible (black/white/noise): stop.
    pub plausible_path_ratio_min: f64,
    pub plausible_path_ratio_max: f64,
}

/// Gravel (sand / grey-brown): low saturation at any warm hue; grass is
/// saturated green. Measured on `vtm_render` frames (1st-99th percentiles:
/// path saturation 0.11-0.46, grass 0.50-0.75).
fn default_path_hsv() -> Vec<HsvRange> {
    vec![
        HsvRange {
            hue_min_deg: 345.0,
            hue_max_deg: 80.0,
            sat_min: 0.04,
            sat_max: 0.49,
            val_min: 0.18,
            val_max: 0.98,
        },
        HsvRange {
            hue_min_deg: 80.0,
            hue_max_deg: 105.0,
            sat_min: 0.04,
            sat_max: 0.40,
            val_min: 0.18,
            val_max: 0.98,
        },
        // Gravel in tree shadows: dark, and sensor noise lifts its saturation.
        HsvRange {
            hue_min_deg: 345.0,
            hue_max_deg: 75.0,
            sat_min: 0.0,
            sat_max: 0.66,
            val_min: 0.05,
            val_max: 0.30,
        },
    ]
}

fn default_base_hsv() -> Vec<HsvRange> {
    vec![HsvRange {
        hue_min_deg: 345.0,
        hue_max_deg: 12.0,
        sat_min: 0.55,
        sat_max: 1.0,
        val_min: 0.30,
        val_max: 1.0,
    }]
}

impl Default for VisionConfig {
    fn default() -> Self {
        VisionConfig {
            path_hsv: default_path_hsv(),
            base_hsv: default_base_hsv(),
            adaptive_color: false,
            adapt_rate: 0.02,
            adapt_sigmas: 3.0,
            adapt_every_frames: 30,
            alpha_mps_per_row: 0.001875,
            max_range_m: 5.5,
            beta_radps_per_px_row: 2.2e-5,
            row_step_px: 4,
            min_width_px: 40,
            boundary_gap_px: 4,
            min_bottom_path_px: 40,
            max_forward_mps: 0.45,
            max_turn_radps: 0.8,
            middle_process_noise: 4.0,
            width_process_noise: 0.0004,
            filter_adapt_rate: 0.05,
            width_departure_ratio: 0.35,
            width_departure_min_m: 0.45,
            departure_frames: 3,
            end_frames: 4,
            end_margin_m: 0.8,
            arm_frames: 8,
            measure_frames: 200,
            measure_min_ahead_m: 2.9,
            centre_template_ratio: 0.68,
            back_exclusion_deg: 40.0,
            exit_merge_deg: 22.0,
            beyond_disc_m: 0.7,
            line_min_spread_m: 0.25,
            line_max_scatter_m: 0.12,
            line_max_disagreement_deg: 30.0,
            exit_min_frames: 3,
            base_min_area_m2: 0.12,
            base_min_frame_ratio: 0.3,
            approach_mps: 0.3,
            centre_tolerance_m: 0.08,
            approach_max_m: 6.0,
            redetect_within_m: 4.0,
            redetect_line_m: 5.0,
            redetect_disc_frames: 3,
            turn_gain_radps_per_deg: 0.02,
            turn_max_radps: 0.7,
            turn_min_radps: 0.08,
            turn_tolerance_deg: 3.0,
            turn_settle_frames: 3,
            turn_timeout_s: 30.0,
            exit_check_reach_m: 2.6,
            depart_m: 1.5,
            depart_mps: 0.3,
            inhibit_s: 3.0,
            inhibit_m: 3.0,
            through_tol_deg: 30.0,
            turn_settle_rate_degps: 4.0,
            lost_frames: 8,
            search_radps: 0.3,
            search_sweep_deg: 60.0,
            search_found_frames: 3,
            search_found_reach_m: 1.5,
            search_near_crossing_m: 3.0,
            search_exit_window_deg: 40.0,
            compass_timeout_s: 1.0,
            plausible_path_ratio_min: 0.02,
            plausible_path_ratio_max: 0.97,
        }
    }
}

impl VisionConfig {
    /// Reads a TOML file (missing fields take their defaults) and checks it.
    pub fn load(path: &Path) -> Result<Self, VisionError> {
        let cfg: VisionConfig = vtm_shared::config::load_toml(path)
            .map_err(|e| VisionError::new(VisionErrorKind::Config, e.to_string()))?;
        cfg.validate().map_err(|e| e.in_file(path))?;
        Ok(cfg)
    }

    /// Parses a TOML document and checks it.
    pub fn from_toml_str(text: &str) -> Result<Self, VisionError> {
        let cfg: VisionConfig = vtm_shared::config::parse_toml(Path::new("<vision config>"), text)
            .map_err(|e| VisionError::new(VisionErrorKind::Config, e.to_string()))?;
        cfg.validate()?;
        Ok(cfg)
    }

    /// Checks ranges; the error names the field and the allowed range.
    pub fn validate(&self) -> Result<(), VisionError> {
        if self.path_hsv.is_empty() {
            return Err(VisionError::new(
                VisionErrorKind::Config,
                "path_hsv: give at least one [[path_hsv]] box",
            ));
        }
        for (i, r) in self.path_hsv.iter().enumerate() {
            r.check(&format!("path_hsv[{i}]"))?;
        }
        for (i, r) in self.base_hsv.iter().enumerate() {
            r.check(&format!("base_hsv[{i}]"))?;
        }
        let pos = [
            ("alpha_mps_per_row", self.alpha_mps_per_row),
            ("beta_radps_per_px_row", self.beta_radps_per_px_row),
            ("max_forward_mps", self.max_forward_mps),
            ("max_range_m", self.max_range_m),
            ("max_turn_radps", self.max_turn_radps),
            ("middle_process_noise", self.middle_process_noise),
            ("width_process_noise", self.width_process_noise),
            ("width_departure_ratio", self.width_departure_ratio),
            ("centre_template_ratio", self.centre_template_ratio),
            ("exit_merge_deg", self.exit_merge_deg),
            ("approach_mps", self.approach_mps),
            ("centre_tolerance_m", self.centre_tolerance_m),
            ("approach_max_m", self.approach_max_m),
            ("redetect_line_m", self.redetect_line_m),
            ("turn_gain_radps_per_deg", self.turn_gain_radps_per_deg),
            ("turn_max_radps", self.turn_max_radps),
            ("turn_tolerance_deg", self.turn_tolerance_deg),
            ("turn_timeout_s", self.turn_timeout_s),
            ("depart_mps", self.depart_mps),
            ("compass_timeout_s", self.compass_timeout_s),
            ("adapt_sigmas", self.adapt_sigmas),
            ("turn_settle_rate_degps", self.turn_settle_rate_degps),
            ("search_radps", self.search_radps),
            ("search_sweep_deg", self.search_sweep_deg),
            ("search_exit_window_deg", self.search_exit_window_deg),
        ];
        check_each(&pos, |x| x.is_finite() && x > 0.0, "a positive number")?;
        let unit = [
            ("adapt_rate", self.adapt_rate),
            ("filter_adapt_rate", self.filter_adapt_rate),
            ("base_min_frame_ratio", self.base_min_frame_ratio),
            ("plausible_path_ratio_min", self.plausible_path_ratio_min),
            ("plausible_path_ratio_max", self.plausible_path_ratio_max),
        ];
        check_each(&unit, |x| (0.0..=1.0).contains(&x), "within [0, 1]")?;
        let nonneg = [
            ("width_departure_min_m", self.width_departure_min_m),
            ("end_margin_m", self.end_margin_m),
            ("back_exclusion_deg", self.back_exclusion_deg),
            ("beyond_disc_m", self.beyond_disc_m),
            ("line_min_spread_m", self.line_min_spread_m),
            ("line_max_scatter_m", self.line_max_scatter_m),
            ("line_max_disagreement_deg", self.line_max_disagreement_deg),
            ("base_min_area_m2", self.base_min_area_m2),
            ("turn_min_radps", self.turn_min_radps),
            ("depart_m", self.depart_m),
            ("measure_min_ahead_m", self.measure_min_ahead_m),
            ("redetect_within_m", self.redetect_within_m),
            ("exit_check_reach_m", self.exit_check_reach_m),
            ("inhibit_s", self.inhibit_s),
            ("inhibit_m", self.inhibit_m),
            ("through_tol_deg", self.through_tol_deg),
            ("search_found_reach_m", self.search_found_reach_m),
            ("search_near_crossing_m", self.search_near_crossing_m),
        ];
        check_each(
            &nonneg,
            |x| x.is_finite() && x >= 0.0,
            "a non-negative number",
        )?;
        if self.row_step_px == 0 || self.row_step_px > 32 {
            return Err(VisionError::new(
                VisionErrorKind::Config,
                format!("row_step_px = {} must be within 1..=32", self.row_step_px),
            ));
        }
        if self.boundary_gap_px == 0 || self.boundary_gap_px > 64 {
            return Err(VisionError::new(
                VisionErrorKind::Config,
                format!(
                    "boundary_gap_px = {} must be within 1..=64",
                    self.boundary_gap_px
                ),
            ));
        }
        if self.search_sweep_deg > 180.0 {
            return Err(VisionError::new(
                VisionErrorKind::Config,
                format!(
                    "search_sweep_deg = {} must be within (0, 180]",
                    self.search_sweep_deg
                ),
            ));
        }
        if self.lost_frames == 0 || self.search_found_frames == 0 {
            return Err(VisionError::new(
                VisionErrorKind::Config,
                "lost_frames and search_found_frames must be at least 1",
            ));
        }
        if self.departure_frames == 0 || self.end_frames == 0 || self.measure_frames == 0 {
            return Err(VisionError::new(
                VisionErrorKind::Config,
                "departure_frames, end_frames and measure_frames must be at least 1",
            ));
        }
        Ok(())
    }
}

/// Checks that every `(name, value)` is `ok`: the error says it must be `what`.
fn check_each(
    fields: &[(&str, f64)],
    ok: impl Fn(f64) -> bool,
    what: &str,
) -> Result<(), VisionError> {
    match fields.iter().find(|(_, x)| !ok(*x)) {
        Some((k, x)) => Err(VisionError::new(
            VisionErrorKind::Config,
            format!("{k} = {x} must be {what}"),
        )),
        None => Ok(()),
    }
}

#[cfg(test)]
mod tests;
