//! `vtm-sim`: the simulated Pioneer 3-AT and TCM2 compass.
//!
//! Main types:
//! - [`SimRobot`] (from `vtm_world::robot`, the workspace's one robot model): skid-steer
//!   kinematics with acceleration limits, true pose and wheel odometry with a seeded error model
//!   ([`OdometryErrorModel`]);
//! - [`ArcosServer`]: the sans-io ARCOS server (SYNC0/1/2, OPEN, CLOSE, ENABLE, PULSE, VEL, RVEL,
//!   VEL2, SETO, SETV/SETA/SETRV, E-STOP, STOP; a SIP every 100 ms; 2 s watchdog);
//! - [`Tcm2Emulator`]: the sans-io TCM2 (`h`, `go`, `s?`, `sdo=`, `ec=`; standard or NMEA
//!   words with the XOR checksum, heading noise and a local magnetic distortion);
//! - [`cycle::Simulation`]: the loop's decisions (fixed physics step and catch-up, the link
//!   SIPs go to, the ground-truth message, the status period), bytes in and out.
//!
//! Everything above is sans-io. The one shell module is [`pty`], which opens and reads
//! pseudo-terminals for the binary; sockets, files and the clock stay in `main.rs`.
//!
//! The binary `vtm-sim` serves ARCOS on a pseudo-terminal and on TCP 127.0.0.1:8101, the TCM2
//! on its own pseudo-terminal, and publishes topic `ground_truth` (`GroundTruthPose`), driving
//! everything from the launch clock.

pub mod arcos_server;
pub mod cycle;
pub mod pty;
pub mod robot;
pub mod tcm2_emu;

pub use arcos_server::{ArcosServer, ServerState, ServerStats, SIP_PERIOD_NS, WATCHDOG_NS};
pub use robot::{OdometryErrorModel, RobotLimits, SimRobot};
pub use tcm2_emu::{Tcm2Config, Tcm2Emulator};
