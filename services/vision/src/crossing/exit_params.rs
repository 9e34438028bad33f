//! [`ExitParams`]: how [`super::CrossingTracker`] turns region centres
//! into exits, and their variant for a look round at a measured centre.

/// Parameters of [`super::CrossingTracker::finish`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ExitParams {
    pub back_exclusion_deg: f64,
    pub merge_deg: f64,
    pub min_frames: u32,
    pub base_min_area_m2: f64,
    pub base_min_frame_ratio: f64,
    /// Region centres count only this far beyond the crossing disc, m.
    pub beyond_disc_m: f64,
    /// An exit's direction comes from the line through its region centres
    /// when they spread at least this much along it (standard deviation), m...
    pub line_min_spread_m: f64,
    /// ...scatter at most this much across it (sd), m...
    pub line_max_scatter_m: f64,
    /// ...and the line agrees with the bearing from the centre within this, degrees.
    pub line_max_disagreement_deg: f64,
}

impl ExitParams {
    /// These parameters for regions seen from one spot, looking round at a
    /// measured centre:
    /// - every exit's direction is its bearing from the centre. The line
    ///   through one exit's region centres follows the view's range-limit
    ///   row and the path's curve there, not its centreline: on a curving
    ///   path it is the tangent metres out, farther from the exit's bearing
    ///   than the bearing itself;
    /// - exits count down to [`LOOK_ROUND_BACK_EXCLUSION_DEG`] from the way
    ///   back. The look round keeps no region on the path driven (its
    ///   trail), and an exit as far from the way in as the world format
    ///   asks (`MIN_EXIT_SEPARATION_DEG` in vtm-world, where the map
    ///   contract measures an exit) may lie nearer it where the look round
    ///   sees it, metres farther out on a curve.
    pub fn look_round(self) -> ExitParams {
        ExitParams {
            line_min_spread_m: f64::INFINITY,
            back_exclusion_deg: self.back_exclusion_deg.min(LOOK_ROUND_BACK_EXCLUSION_DEG),
            ..self
        }
    }
}

/// [`ExitParams::look_round`]'s bound on the way back, degrees: half the
/// world format's least separation of two exits.
pub const LOOK_ROUND_BACK_EXCLUSION_DEG: f64 = 20.0;
