//! `vtm-world`: the world model shared by the simulator, the renderer, the
//! vision tests, the scorer and the experiments. It is a plain library: no
//! iceoryx2, no topics.
//!
//! Main types:
//! - [`World`] (module [`world`]): a `vtm-world/1` path network loaded from TOML, with
//!   validation, exit azimuths, ground truth surface queries and the abstract graph;
//! - [`CameraModel`] (module [`camera`]): the calibrated pinhole camera over the ground;
//! - [`map::TopoMap`] (module [`map`]): the explorer's `vtm-map/1` output format, and
//!   [`score`] which checks such a map against a world.
//!
//! Conventions: positions are `[east, north]` metres (`Vector2<f64>`); yaw is
//! counter-clockwise from east in radians; azimuths are degrees clockwise from
//! north in `[0, 360)`. [`geometry`] converts between them.

pub mod camera;
pub mod error;
pub mod geometry;
pub mod map;
pub mod score;
pub mod world;

pub use camera::{CameraCalibration, CameraModel};
pub use error::{WorldError, WorldErrorKind};
pub use geometry::{azimuth_to_yaw, yaw_to_azimuth, Pose2};
pub use world::{Base, Crossing, Exit, PathSeg, Start, Surface, World};
