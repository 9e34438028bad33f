//! `vtm-geom`: what perception may know of the world — geometry, camera
//! calibration and the map format, and nothing of ground truth. Vision and
//! the explorer depend on this crate only; the world, its ground truth and
//! the scorer are in `vtm-world`, which they cannot name outside their tests
//! (checked by `vtm-tests`' `crate_graph` test).
//!
//! Modules:
//! - [`geometry`]: poses, the yaw/azimuth conventions, compass-aided dead reckoning;
//! - [`camera`]: [`CameraModel`], the calibrated pinhole camera over the ground;
//! - [`map`]: [`map::TopoMap`], the explorer's `vtm-map/1` output format;
//! - [`contract`]: which crossings of a world are vertices of its map;
//! - [`decision`]: [`Decision`], the explorer's answer to a crossing report;
//! - [`error`]: [`WorldError`], the error of loading a file of these formats.
//!
//! Conventions: positions are `[east, north]` metres (`Vector2<f64>`); yaw is
//! counter-clockwise from east in radians; azimuths are degrees clockwise from
//! north in `[0, 360)`. [`geometry`] converts between them.

pub mod camera;
pub mod contract;
pub mod decision;
pub mod error;
pub mod geometry;
pub mod map;

pub use camera::{CameraCalibration, CameraModel};
pub use decision::Decision;
pub use error::{WorldError, WorldErrorKind};
pub use geometry::{azimuth_to_yaw, yaw_to_azimuth, Pose2};
