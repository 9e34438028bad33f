//! `vtm-proto`: sans-io codecs for the robot's two serial links.
//!
//! Main types:
//! - [`arcos::ArcosDecoder`]: bytes in, [`arcos::ArcosEvent`]s out (resynchronises on `FA FB`,
//!   bounded buffer, fault counters); [`arcos::Command`] with [`arcos::encode`] and
//!   [`arcos::decode_command`] (both directions), [`arcos::Sip`] (standard SIP), the SYNC2
//!   [`arcos::RobotIdentity`], the 0xC0 [`arcos::Tcm2Packet`] and [`arcos::wrap_delta`].
//! - [`tcm2::Tcm2Parser`]: bytes from a PNI TCM2 compass in, [`tcm2::Tcm2Event`]s out
//!   (standard output words and `$HCHDM`, XOR checksum checked, bounded line buffer);
//!   [`tcm2::format_standard`] / [`tcm2::format_nmea`] for emulators, and
//!   [`tcm2::Tcm2CommandParser`] for the compass side of the command channel.
//!
//! No I/O, no clocks, no panics on any input. Wire facts:
//! [`docs/wire/p3at-arcos-tcm2.md`](../../../docs/wire/p3at-arcos-tcm2.md) (the wire reference).

pub mod arcos;
pub mod error;
pub mod tcm2;

pub use arcos::{
    decode_command, encode, wrap_delta, ArcosDecoder, ArcosEvent, Command, RawPacket,
    RobotIdentity, ServerPacket, Sip, Tcm2Packet,
};
pub use error::{ProtoError, ProtoErrorKind};
pub use tcm2::{Tcm2Command, Tcm2CommandParser, Tcm2Event, Tcm2Parser, Tcm2Reading};
