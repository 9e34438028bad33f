//! Crossing recognition (paper, section 3.2).
//!
//! [`GroundGrid`] samples the frame on a bird's-eye grid of the ground in
//! front of the robot through the camera calibration. [`analyze_frame`] finds,
//! in one frame, the crossing centre on the approach centreline, the path-colour
//! regions on the image periphery (left, right and top borders) that are
//! connected by path to the approach, their centres on the ground, and the
//! base blob. [`CrossingTracker`] keeps these per-frame measurements in the
//! odometry frame while the robot approaches and turns them into exit
//! azimuths with the compass ([`CrossingTracker::finish`]).
//!
//! - [`grid`]: the ground grid and its cell classes;
//! - [`frame`]: the analysis of one frame;
//! - [`tracker`]: the measurements over several frames and the exits;
//! - [`pose`]: the odometry pose they are kept against;
//! - [`disc_fit`]: the disc as a circle through its edge (the look round
//!   at a wide crossing measures its centre with it).

pub mod clearance;
pub mod disc_fit;
pub mod exit_params;
pub mod frame;
pub mod grid;
pub mod pose;
pub mod tracker;

pub use clearance::{clearance_centre, Clearance, Ray};
pub use disc_fit::{fit_disc, DiscFit};
pub use frame::{
    analyze_frame, clear_along, periphery_pixels, AnalysisParams, CrossingFrame, Region, Scratch,
};
pub use grid::{GroundGrid, BASEC, CELL_M, GRASS, GRID_HALF_WIDTH_M, PATHC, UNSEEN};
pub use pose::OdomPose;
pub use tracker::{CrossingMeasurement, CrossingTracker, ExitParams};
