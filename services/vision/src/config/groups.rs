//! The groups of [`super::VisionConfig`], one per phase of GeNav: each a
//! TOML table of `launch/config/vision.toml`.

use serde::{Deserialize, Serialize};

use super::HsvRange;

/// Colour segmentation: the path and base colour boxes, adaptive colour.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ColourConfig {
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
}

impl Default for ColourConfig {
    fn default() -> Self {
        ColourConfig {
            path_hsv: default_path_hsv(),
            base_hsv: default_base_hsv(),
            adaptive_color: false,
            adapt_rate: 0.02,
            adapt_sigmas: 3.0,
            adapt_every_frames: 30,
        }
    }
}

/// Path traversing (the paper's section 3.1): rows, widths, equation (2), the adaptive filter.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TraverseConfig {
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
}

impl Default for TraverseConfig {
    fn default() -> Self {
        TraverseConfig {
            alpha_mps_per_row: 0.001875,
            beta_radps_per_px_row: 2.2e-5,
            max_range_m: 5.5,
            row_step_px: 4,
            min_width_px: 40,
            boundary_gap_px: 4,
            min_bottom_path_px: 40,
            max_forward_mps: 0.45,
            max_turn_radps: 0.8,
            middle_process_noise: 4.0,
            width_process_noise: 0.0004,
            filter_adapt_rate: 0.05,
        }
    }
}

/// Crossing recognition (section 3.2): detection, dead ends, the exits' measurement, the base blob.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CrossingConfig {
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
}

impl Default for CrossingConfig {
    fn default() -> Self {
        CrossingConfig {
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
            beyond_disc_m: 0.7,
            line_min_spread_m: 0.25,
            line_max_scatter_m: 0.12,
            line_max_disagreement_deg: 30.0,
            exit_merge_deg: 22.0,
            exit_min_frames: 3,
            base_min_area_m2: 0.12,
            base_min_frame_ratio: 0.3,
        }
    }
}

/// [`PassageConfig::discless`]: a crossing measured with no frame finding
/// its disc.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Discless {
    /// Reported as measured.
    Report,
    /// Reported, marked uncertain.
    Uncertain,
    /// Not confirmed: traversing resumes.
    Traverse,
    /// Looked round at the guessed centre (as a wide crossing).
    Scan,
}

/// Crossing passage: approach to the centre, re-detection, the turn, the exit check, departure.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PassageConfig {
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
    /// What an approach makes of a crossing with exits whose disc no frame
    /// found (its centre is the guess made at detection): report it,
    /// report it marked uncertain (the explorer doubts the vertex), take it
    /// as not confirmed and traverse on, or look round there as at a wide
    /// crossing (`scan_deg`), which measures the centre and exits afresh.
    pub discless: Discless,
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
    /// Exit check after the turn: the path in front must reach this far, m...
    pub exit_check_reach_m: f64,
    /// ...or the connected path straight ahead this far, m: beyond the
    /// widest crossing disc the world format allows and
    /// `crossing.beyond_disc_m`, so that a disc alone never passes.
    pub exit_check_line_m: f64,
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
    /// At a crossing whose disc measures at least this radius, the robot
    /// looks round on the spot at the centre before reporting it, m. An
    /// exit counts only beyond the disc (`crossing.beyond_disc_m`): on a
    /// wide disc that lies outside the view's sides or range for most of
    /// the approach, and a side exit can go unseen.
    pub scan_min_disc_m: f64,
    /// Look round also where the disc measures at least this many times the
    /// width of the path driven in: a wider path ends there, whose share of
    /// the disc the narrow approach sees in part and misplaces (the far
    /// edge of the disc, straight on, is then taken for an exit); 0: never
    /// for this reason.
    pub scan_min_disc_ratio: f64,
    /// Look round also where the approach measured a dead end: a crossing
    /// taken for a dead end turns the exploration back for good.
    pub scan_dead_ends: bool,
    /// How far that look round turns, degrees; 0: never look round.
    pub scan_deg: f64,
    /// Its turning speed, rad/s.
    pub scan_radps: f64,
}

impl Default for PassageConfig {
    fn default() -> Self {
        PassageConfig {
            approach_mps: 0.3,
            centre_tolerance_m: 0.08,
            approach_max_m: 6.0,
            redetect_within_m: 4.0,
            redetect_line_m: 5.0,
            redetect_disc_frames: 3,
            discless: Discless::Scan,
            turn_gain_radps_per_deg: 0.02,
            turn_max_radps: 0.7,
            turn_min_radps: 0.08,
            turn_tolerance_deg: 3.0,
            turn_settle_frames: 3,
            turn_timeout_s: 30.0,
            exit_check_reach_m: 2.6,
            exit_check_line_m: 4.0,
            depart_m: 1.5,
            depart_mps: 0.3,
            inhibit_s: 3.0,
            inhibit_m: 3.0,
            through_tol_deg: 30.0,
            turn_settle_rate_degps: 4.0,
            scan_min_disc_m: 1.7,
            scan_min_disc_ratio: 0.95,
            scan_dead_ends: true,
            scan_deg: 360.0,
            scan_radps: 0.5,
        }
    }
}

/// Recovery when the path is lost: the search on the spot.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RecoveryConfig {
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
}

impl Default for RecoveryConfig {
    fn default() -> Self {
        RecoveryConfig {
            lost_frames: 8,
            search_radps: 0.3,
            search_sweep_deg: 60.0,
            search_found_frames: 3,
            search_found_reach_m: 1.5,
            search_near_crossing_m: 3.0,
            search_exit_window_deg: 40.0,
        }
    }
}

/// Input supervision: stale compass, implausible frames, frames vision
/// cannot segment.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SupervisionConfig {
    /// Compass readings older than this are stale: stop, s.
    pub compass_timeout_s: f64,
    /// Frames whose path-pixel ratio is outside [min, max] are implausible (black/white/noise): stop.
    pub plausible_path_ratio_min: f64,
    pub plausible_path_ratio_max: f64,
    /// Segmentation quality (`vtm_vision::quality`, 0..1) below which a frame is one vision cannot see in; 0 never.
    pub min_segmentation_quality: f64,
    /// This many frames in a row below `min_segmentation_quality` stop the robot: it waits, then creeps straight on.
    pub low_quality_frames: u32,
    /// This many frames in a row at or above `min_segmentation_quality` end the stop: vision goes on as before.
    pub good_quality_frames: u32,
    /// How long the robot stands still before it creeps on, s.
    pub low_quality_wait_s: f64,
    /// Creeping speed along the last good heading (0: wait for good frames), m/s.
    pub low_quality_creep_mps: f64,
}

impl Default for SupervisionConfig {
    fn default() -> Self {
        SupervisionConfig {
            compass_timeout_s: 1.0,
            plausible_path_ratio_min: 0.02,
            plausible_path_ratio_max: 0.97,
            min_segmentation_quality: 0.2,
            low_quality_frames: 5,
            good_quality_frames: 5,
            low_quality_wait_s: 3.0,
            low_quality_creep_mps: 0.1,
        }
    }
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
