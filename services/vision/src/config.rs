//! [`VisionConfig`]: every tuning constant of GeNav, loaded from
//! `launch/config/vision.toml`. Every field has a unit in its name (or is a
//! plain count/ratio) and a sane default, so an empty file is a valid config.

use serde::{Deserialize, Serialize};
use std::path::Path;

use crate::error::{VisionError, VisionErrorKind};

mod groups;
pub use groups::{
    ColourConfig, CrossingConfig, Discless, PassageConfig, RecoveryConfig, SupervisionConfig,
    TraverseConfig,
};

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

/// All GeNav constants, grouped by phase (one TOML table each). Distances
/// in metres, times in seconds, speeds in m/s and rad/s, angles in degrees,
/// image quantities in pixels.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct VisionConfig {
    /// `[colour]`: colour segmentation: the path and base colour boxes, adaptive colour.
    pub colour: ColourConfig,
    /// `[traverse]`: path traversing (the paper's section 3.1): rows, widths, equation (2), the adaptive filter.
    pub traverse: TraverseConfig,
    /// `[crossing]`: crossing recognition (section 3.2): detection, dead ends, the exits' measurement, the base blob.
    pub crossing: CrossingConfig,
    /// `[passage]`: crossing passage: approach to the centre, re-detection, the turn, the exit check, departure.
    pub passage: PassageConfig,
    /// `[recovery]`: recovery when the path is lost: the search on the spot.
    pub recovery: RecoveryConfig,
    /// `[supervision]`: input supervision: stale compass, implausible frames.
    pub supervision: SupervisionConfig,
}

impl VisionConfig {
    /// Reads a TOML file (missing fields take their defaults) and checks it.
    pub fn load(path: &Path) -> Result<Self, VisionError> {
        let text = std::fs::read_to_string(path).map_err(|e| {
            VisionError::new(
                VisionErrorKind::Config,
                format!("{}: cannot read: {e}", path.display()),
            )
        })?;
        Self::parse(path, &text).map_err(|e| e.in_file(path))
    }

    /// Parses a TOML document and checks it.
    pub fn from_toml_str(text: &str) -> Result<Self, VisionError> {
        Self::parse(Path::new("<vision config>"), text)
    }

    fn parse(file: &Path, text: &str) -> Result<Self, VisionError> {
        if let Some(msg) = flat_key(text) {
            let msg = format!("{}:{msg}", file.display());
            return Err(VisionError::new(VisionErrorKind::Config, msg));
        }
        let cfg: VisionConfig = vtm_runtime::config::parse_toml(file, text)
            .map_err(|e| VisionError::new(VisionErrorKind::Config, e.to_string()))?;
        cfg.validate()?;
        Ok(cfg)
    }

    /// Checks ranges; the error names the field and the allowed range.
    pub fn validate(&self) -> Result<(), VisionError> {
        self.validate_colour()?;
        check_each(
            &self.positive_fields(),
            |x| x.is_finite() && x > 0.0,
            "a positive number",
        )?;
        check_each(
            &self.unit_fields(),
            |x| (0.0..=1.0).contains(&x),
            "within [0, 1]",
        )?;
        check_each(
            &self.non_negative_fields(),
            |x| x.is_finite() && x >= 0.0,
            "a non-negative number",
        )?;
        self.validate_counts()
    }

    /// The colour boxes: at least one path box, each box well formed.
    fn validate_colour(&self) -> Result<(), VisionError> {
        if self.colour.path_hsv.is_empty() {
            return Err(VisionError::new(
                VisionErrorKind::Config,
                "colour.path_hsv: give at least one [[colour.path_hsv]] box",
            ));
        }
        for (i, r) in self.colour.path_hsv.iter().enumerate() {
            r.check(&format!("colour.path_hsv[{i}]"))?;
        }
        for (i, r) in self.colour.base_hsv.iter().enumerate() {
            r.check(&format!("colour.base_hsv[{i}]"))?;
        }
        Ok(())
    }

    /// The fields that must be positive, by key.
    fn positive_fields(&self) -> Vec<(&'static str, f64)> {
        vec![
            (
                "traverse.alpha_mps_per_row",
                self.traverse.alpha_mps_per_row,
            ),
            (
                "traverse.beta_radps_per_px_row",
                self.traverse.beta_radps_per_px_row,
            ),
            ("traverse.max_forward_mps", self.traverse.max_forward_mps),
            ("traverse.max_range_m", self.traverse.max_range_m),
            ("traverse.max_turn_radps", self.traverse.max_turn_radps),
            (
                "traverse.middle_process_noise",
                self.traverse.middle_process_noise,
            ),
            (
                "traverse.width_process_noise",
                self.traverse.width_process_noise,
            ),
            (
                "crossing.width_departure_ratio",
                self.crossing.width_departure_ratio,
            ),
            (
                "crossing.centre_template_ratio",
                self.crossing.centre_template_ratio,
            ),
            ("crossing.exit_merge_deg", self.crossing.exit_merge_deg),
            ("passage.approach_mps", self.passage.approach_mps),
            (
                "passage.centre_tolerance_m",
                self.passage.centre_tolerance_m,
            ),
            ("passage.approach_max_m", self.passage.approach_max_m),
            ("passage.redetect_line_m", self.passage.redetect_line_m),
            (
                "passage.turn_gain_radps_per_deg",
                self.passage.turn_gain_radps_per_deg,
            ),
            ("passage.turn_max_radps", self.passage.turn_max_radps),
            (
                "passage.turn_tolerance_deg",
                self.passage.turn_tolerance_deg,
            ),
            ("passage.turn_timeout_s", self.passage.turn_timeout_s),
            ("passage.depart_mps", self.passage.depart_mps),
            (
                "supervision.compass_timeout_s",
                self.supervision.compass_timeout_s,
            ),
            ("colour.adapt_sigmas", self.colour.adapt_sigmas),
            (
                "passage.turn_settle_rate_degps",
                self.passage.turn_settle_rate_degps,
            ),
            ("recovery.search_radps", self.recovery.search_radps),
            ("passage.scan_radps", self.passage.scan_radps),
            ("recovery.search_sweep_deg", self.recovery.search_sweep_deg),
            (
                "recovery.search_exit_window_deg",
                self.recovery.search_exit_window_deg,
            ),
        ]
    }

    /// The fields that must lie within `[0, 1]`, by key.
    fn unit_fields(&self) -> Vec<(&'static str, f64)> {
        vec![
            ("colour.adapt_rate", self.colour.adapt_rate),
            (
                "traverse.filter_adapt_rate",
                self.traverse.filter_adapt_rate,
            ),
            (
                "crossing.base_min_frame_ratio",
                self.crossing.base_min_frame_ratio,
            ),
            (
                "supervision.plausible_path_ratio_min",
                self.supervision.plausible_path_ratio_min,
            ),
            (
                "supervision.plausible_path_ratio_max",
                self.supervision.plausible_path_ratio_max,
            ),
            (
                "supervision.min_segmentation_quality",
                self.supervision.min_segmentation_quality,
            ),
        ]
    }

    /// The fields that must not be negative, by key.
    fn non_negative_fields(&self) -> Vec<(&'static str, f64)> {
        vec![
            (
                "crossing.width_departure_min_m",
                self.crossing.width_departure_min_m,
            ),
            ("crossing.end_margin_m", self.crossing.end_margin_m),
            (
                "crossing.back_exclusion_deg",
                self.crossing.back_exclusion_deg,
            ),
            ("crossing.beyond_disc_m", self.crossing.beyond_disc_m),
            (
                "crossing.line_min_spread_m",
                self.crossing.line_min_spread_m,
            ),
            (
                "crossing.line_max_scatter_m",
                self.crossing.line_max_scatter_m,
            ),
            (
                "crossing.line_max_disagreement_deg",
                self.crossing.line_max_disagreement_deg,
            ),
            ("crossing.base_min_area_m2", self.crossing.base_min_area_m2),
            ("passage.turn_min_radps", self.passage.turn_min_radps),
            ("passage.depart_m", self.passage.depart_m),
            (
                "crossing.measure_min_ahead_m",
                self.crossing.measure_min_ahead_m,
            ),
            ("passage.redetect_within_m", self.passage.redetect_within_m),
            (
                "passage.exit_check_reach_m",
                self.passage.exit_check_reach_m,
            ),
            ("passage.exit_check_line_m", self.passage.exit_check_line_m),
            ("passage.inhibit_s", self.passage.inhibit_s),
            ("passage.inhibit_m", self.passage.inhibit_m),
            ("passage.through_tol_deg", self.passage.through_tol_deg),
            ("passage.scan_min_disc_m", self.passage.scan_min_disc_m),
            (
                "passage.scan_min_disc_ratio",
                self.passage.scan_min_disc_ratio,
            ),
            ("passage.scan_deg", self.passage.scan_deg),
            (
                "recovery.search_found_reach_m",
                self.recovery.search_found_reach_m,
            ),
            (
                "recovery.search_near_crossing_m",
                self.recovery.search_near_crossing_m,
            ),
            (
                "supervision.low_quality_wait_s",
                self.supervision.low_quality_wait_s,
            ),
            (
                "supervision.low_quality_creep_mps",
                self.supervision.low_quality_creep_mps,
            ),
        ]
    }

    /// The counts and pixel steps: within their ranges.
    fn validate_counts(&self) -> Result<(), VisionError> {
        if self.traverse.row_step_px == 0 || self.traverse.row_step_px > 32 {
            return Err(VisionError::new(
                VisionErrorKind::Config,
                format!(
                    "traverse.row_step_px = {} must be within 1..=32",
                    self.traverse.row_step_px
                ),
            ));
        }
        if self.traverse.boundary_gap_px == 0 || self.traverse.boundary_gap_px > 64 {
            return Err(VisionError::new(
                VisionErrorKind::Config,
                format!(
                    "traverse.boundary_gap_px = {} must be within 1..=64",
                    self.traverse.boundary_gap_px
                ),
            ));
        }
        if self.recovery.search_sweep_deg > 180.0 {
            return Err(VisionError::new(
                VisionErrorKind::Config,
                format!(
                    "recovery.search_sweep_deg = {} must be within (0, 180]",
                    self.recovery.search_sweep_deg
                ),
            ));
        }
        if self.recovery.lost_frames == 0 || self.recovery.search_found_frames == 0 {
            return Err(VisionError::new(
                VisionErrorKind::Config,
                "recovery.lost_frames and search_found_frames must be at least 1",
            ));
        }
        if self.crossing.departure_frames == 0
            || self.crossing.end_frames == 0
            || self.crossing.measure_frames == 0
        {
            return Err(VisionError::new(
                VisionErrorKind::Config,
                "crossing.departure_frames, end_frames and measure_frames must be at least 1",
            ));
        }
        if self.supervision.low_quality_frames == 0 || self.supervision.good_quality_frames == 0 {
            return Err(VisionError::new(
                VisionErrorKind::Config,
                "supervision.low_quality_frames and good_quality_frames must be at least 1",
            ));
        }
        Ok(())
    }
}

/// The first key of an ungrouped (flat) vision config, the format before
/// the tables: `LINE: KEY is now KEY under [GROUP]...`. The groups' keys
/// are read off the default config, so the message never goes stale.
fn flat_key(text: &str) -> Option<String> {
    let defaults = toml::Table::try_from(VisionConfig::default()).ok()?;
    let group_of = |key: &str| {
        defaults
            .iter()
            .find(|(_, t)| t.as_table().is_some_and(|t| t.contains_key(key)))
            .map(|(g, _)| g.clone())
    };
    let mut in_table = false;
    for (i, line) in text.lines().enumerate() {
        let line = line.trim();
        if let Some(header) = line.strip_prefix('[') {
            let name = header.trim_matches(|c| c == '[' || c == ']' || c == ' ');
            if let Some(g) = group_of(name) {
                return Some(format!(
                    "{}: [[{name}]] is now [[{g}.{name}]] (vision configs are grouped by phase); rename the table",
                    i + 1
                ));
            }
            in_table = true;
            continue;
        }
        let key = line.split('=').next().unwrap_or("").trim();
        if in_table || !line.contains('=') || key.starts_with('#') {
            continue;
        }
        if let Some(g) = group_of(key) {
            return Some(format!(
                "{}: {key} is now {key} under [{g}] (vision configs are grouped by phase); move it into that table",
                i + 1
            ));
        }
    }
    None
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
