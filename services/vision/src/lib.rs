//! `vtm-vision`: the GeNav visual navigation of the paper's section 3. The
//! main type is [`Genav`], a pure state machine (no I/O, no clock) that turns
//! camera frames plus compass and odometry into steering commands and crossing
//! descriptions, and carries out the explorer's exit decisions.
//!
//! The binary `vtm-vision` reads topics `camera/frame` (in place, no copy),
//! `base/compass`, `base/odometry` and `explorer/decision`, and writes
//! `vision/steering` (every frame; a stop when inputs go stale, and a stop,
//! a wait and a straight creep when the frames' segmentation quality says
//! it cannot see, [`genav::blind`]) and
//! `vision/crossing` (re-sent every 200 ms until decided).
//!
//! Modules:
//! - [`color`]: HSV spec compiled into an RGB lookup table ([`color::ColorLut`]);
//!   [`adapt`]: optional adaptive path colour.
//! - [`traverse`]: path traversing from the bottom row up and equation (2) inputs.
//! - [`filter`]: the second-order adaptive filter for middle and width.
//! - [`crossing`]: crossing recognition: the ground grid, the per-frame
//!   analysis (centre, periphery regions, base blob) and the multi-frame
//!   tracker (exit azimuths).
//! - [`anchor`]: one continuous odometry frame across odometry restarts.
//! - [`genav`]: the behaviours and the crossing passage state machine, one
//!   module and type per phase ([`genav::phase`]); dead reckoning is
//!   [`vtm_geom::geometry::DeadReckoner`].
//! - [`quality`]: the per-frame segmentation quality, how well the colour
//!   table separates path from grass.
//! - [`annotate`]: debug pictures.
//! - [`intake`]: the input policy around [`Genav`] (compass age, stale
//!   frames, decisions, steering numbering, rate-limited warnings), pure,
//!   run by `main.rs` and the stepped pipeline alike.
//! - [`service`]: the `vtm-vision` process's policies (state file, payloads,
//!   re-send and save schedules), pure; `main.rs` wires them.

pub mod adapt;
pub mod anchor;
pub mod annotate;
pub mod color;
pub mod config;
pub mod crossing;
pub mod error;
pub mod filter;
pub mod genav;
pub mod intake;
pub mod overlay;
pub mod quality;
pub mod service;
pub mod traverse;

pub use annotate::annotate;
pub use config::{HsvRange, VisionConfig};
pub use crossing::OdomPose;
pub use error::{VisionError, VisionErrorKind};
pub use genav::{
    CrossingReport, Decision, FrameAnalysis, Genav, GenavState, InputFault, SteeringCmd, StepInput,
    StepOutput,
};
