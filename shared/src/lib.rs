//! `vtm-shared`: the message contract of the vtm pipeline. What crosses
//! between processes is defined here and nowhere else; `vtm-runtime` opens
//! ports on it.
//!
//! - [`topics`]: every topic's name, payload type and QoS ([`topics::Topic`]
//!   constants such as [`topics::CAMERA_FRAME`], [`topics::STEERING`]), and the
//!   ports each service binary opens ([`topics::SERVICES`]), which the
//!   launcher checks launch files against.
//! - [`payloads`]: the `#[repr(C)]` fixed-size payload types.
//! - [`resend`]: [`resend::Resend`], the one re-send policy of the reliable
//!   topics (vision's pending report, the explorer's owed decision).
//!
//! This crate reads and writes no topic itself.

pub mod payloads;
pub mod resend;
pub mod topics;
