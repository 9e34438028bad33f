//! `vtm-runtime`: the process plumbing every service shares, over the
//! message contract of `vtm-shared`.
//!
//! - [`ports`]: typed publishers and subscribers ([`ports::Publisher`],
//!   [`ports::Subscriber`], [`ports::FramePublisher`],
//!   [`ports::FrameSubscriber`]) opened on a `vtm_shared::topics` constant
//!   with its QoS, each paired with an event port for wake-up.
//! - [`runtime`]: node creation with iceoryx2 signal handling disabled,
//!   [`runtime::Shutdown`] on SIGINT/SIGTERM via `ctrlc`, dead-node cleanup,
//!   logging, the WaitSet [`runtime::EventLoop`], and `heartbeat` and
//!   `status` to the service manager over sd_notify.
//! - [`clock`]: the [`clock::LaunchClock`], real or scaled simulation time
//!   common to all processes of a launch.
//! - [`config`]: TOML loading with file:line errors.
//! - [`files`]: the private run directory, the state directory, and state
//!   files written atomically and never through a symlink.
//!
//! This crate reads and writes no topic itself.

pub mod clock;
pub mod config;
pub mod error;
pub mod files;
pub mod ports;
pub mod runtime;

pub use error::{IpcError, IpcErrorKind};
