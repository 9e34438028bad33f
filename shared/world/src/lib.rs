//! `vtm-world`: the world model and its ground truth, shared by the
//! simulator, the renderer, the scorer, the experiments and the tests. It is
//! a plain library: no iceoryx2, no topics. Perception (vision, explorer)
//! must not depend on it except in dev-dependencies; what perception may
//! know is in `vtm-geom`, whose modules this crate re-exports.
//!
//! Main types:
//! - [`World`] (module [`world`]): a `vtm-world/1` path network loaded from TOML, with
//!   validation, exit azimuths, ground truth surface queries and the abstract graph;
//! - [`robot`]: [`robot::SimRobot`], the one simulated robot (kinematics, odometry and compass
//!   error models), driven by the ARCOS simulator, the vision closed loop and the stepped pipeline;
//! - [`score`]: [`score::GroundTruth`], the exact map of a world, and the check of an
//!   explorer's [`map::TopoMap`] against it;
//! - re-exported from `vtm-geom`: [`geometry`], [`camera`] ([`CameraModel`]), [`map`],
//!   [`contract`] (which crossings are map vertices), [`error`].
//!
//! Conventions: positions are `[east, north]` metres (`Vector2<f64>`); yaw is
//! counter-clockwise from east in radians; azimuths are degrees clockwise from
//! north in `[0, 360)`. [`geometry`] converts between them.

pub mod robot;
pub mod score;
pub mod world;

pub use vtm_geom::{
    azimuth_to_yaw, yaw_to_azimuth, CameraCalibration, CameraModel, Pose2, WorldError,
    WorldErrorKind,
};
pub use vtm_geom::{camera, contract, error, geometry, map};
pub use world::{Base, Crossing, CrossingKind, Exit, PathSeg, Start, Surface, World};
