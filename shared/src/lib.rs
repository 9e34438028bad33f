//! `vtm-shared`: the message contracts of the vtm pipeline and the process
//! plumbing every service shares.
//!
//! - [`topics`]: every topic's name, payload type and QoS ([`topics::Topic`]
//!   constants such as [`topics::CAMERA_FRAME`], [`topics::STEERING`]), and the
//!   ports each service binary opens ([`topics::SERVICES`]), which the
//!   launcher checks launch files against.
//! - [`payloads`]: the `#[repr(C)]` fixed-size payload types.
//! - [`ports`]: typed publishers and subscribers ([`ports::Publisher`],
//!   [`ports::Subscriber`], [`ports::FramePublisher`],
//!   [`ports::FrameSubscriber`]), each paired with an event port for wake-up.
//! - [`runtime`]: node creation with iceoryx2 signal handling disabled,
//!   [`runtime::Shutdown`] on SIGINT/SIGTERM via `ctrlc`, dead-node cleanup,
//!   logging, and the WaitSet [`runtime::EventLoop`].
//! - [`resend`]: [`resend::Resend`], the one re-send policy (vision's
//!   pending report, the explorer's owed decision).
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
pub mod payloads;
pub mod ports;
pub mod resend;
pub mod runtime;
pub mod topics;

pub use error::{IpcError, IpcErrorKind};
