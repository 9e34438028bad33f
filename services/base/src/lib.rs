//! `vtm-base`: the base driver, the only process that owns the robot's serial links.
//!
//! Main types:
//! - [`ArcosClient`] (module [`client`]): the sans-io ARCOS connection state machine — clear a
//!   stale session (CLOSE), SYNC0/1/2 with restarts, robot identity → [`RobotParams`], OPEN,
//!   ENABLE 1; steering → VEL/RVEL clamped and re-sent, PULSE when idle, stop on steering
//!   timeout; SIP odometry with the 15-bit wrap; link loss and reconnect with backoff and a
//!   session counter; optional HOSTBAUD switch with fallback.
//! - [`Tcm2Client`] (module [`tcm2_client`]): compass init (`h`, `sdo=t`, `go`), word parsing,
//!   silence detection.
//! - [`driver`]: the binary loop's decisions — link reopen timing and log levels, when decoder
//!   faults are logged, the session file's text, the published messages.
//! - [`carry`]: which steering message the client's bytes carry out; [`latency`]: the
//!   frame-to-wheel samples, their bounded recorder and per-hop summary.
//! - [`link`]: the shell module, the only one that does I/O — serial device or pty
//!   (`serialport`), or TCP `host:port`. Everything else is sans-io.
//!
//! The binary `vtm-base` reads topic `vision/steering` (`Steering`) and writes
//! `base/odometry` (`Odometry`) and `base/compass` (`CompassHeading`).

pub mod carry;
pub mod client;
pub mod driver;
pub mod error;
pub mod latency;
pub mod link;
pub mod params;
pub mod tcm2_client;

pub use client::{ArcosClient, ClientConfig, ClientEvent, ClientStats, LinkPhase, OdometryState};
pub use error::{BaseError, BaseErrorKind};
pub use link::{Link, LinkSpec};
pub use params::RobotParams;
pub use tcm2_client::{CompassEvent, CompassReading, Tcm2Client, Tcm2ClientConfig};
