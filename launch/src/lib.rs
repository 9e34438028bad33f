//! `vtm-launch`: the launcher and supervisor of the vtm pipeline.
//!
//! The main type is [`supervisor::Supervisor`], which runs the services of a
//! [`file::LaunchFile`] (TOML, format `vtm-launch/1`) as supervised child
//! processes. The pieces:
//! - [`file`]: parsing, `${VAR}` substitution and defaults ([`file::parse`], [`file::load`]);
//! - [`check`]: the pure consistency check ([`check::check`]): every subscribed
//!   topic has a publisher of the same payload type, known topics and binaries,
//!   unique names, QoS port limits; errors name the file and line;
//! - [`policy`]: the pure restart-policy state machine ([`policy::RestartMachine`]):
//!   exit events and times in, [`policy::Action`]s out;
//! - [`chaos`]: the pure, seeded fault schedule of `--chaos` and its report;
//! - [`supervisor`]: the process shell around the core (notify sockets and
//!   watchdog, fault injection);
//! - [`output`]: prefixed lines, or a progress display on a terminal, and the log file;
//! - [`status`]: the status file `$VTM_RUN_DIR/launch-status.json`;
//! - [`soak`]: the soak run's samples, drift, plot and report (pure; binary `vtm-soak`).
//!
//! The launcher itself reads and writes no topic; it only lists and cleans up
//! iceoryx2 nodes (`vtm_runtime::runtime::cleanup_dead_nodes`).

pub mod chaos;
pub mod check;
pub mod error;
pub mod file;
pub mod output;
pub mod policy;
pub mod soak;
pub mod status;
pub mod supervisor;

pub use error::{LaunchError, LaunchErrorKind, LaunchErrors};
pub use file::{LaunchFile, Overrides, ServiceSpec};
pub use supervisor::{RunReport, Supervisor};

#[cfg(test)]
mod tests;
