//! ARCOS packet framing, commands (client → robot) and server packets (robot → client).
//!
//! Wire format: `FA FB N <type> <data...> CK_hi CK_lo`, where `N` counts the bytes after
//! itself including the two checksum bytes. Integers are little-endian, the checksum alone
//! is big-endian.
//!
//! Split by concern, every item re-exported here so `arcos::X` paths stay as they were:
//! [`framing`] (checksum, framing, the streaming decoder), [`command`] (client → robot
//! commands both ways), [`config`] (the CONFIG packet), [`server`] (SYNC2 identity, SIP,
//! the relayed TCM2 packet, [`ServerPacket`]).

mod command;
mod config;
mod framing;
mod reader;
mod server;

pub use command::{code, decode_command, encode, Arg, Command};
pub use config::ConfigPacket;
pub use framing::{
    checksum, frame, wrap_delta, ArcosDecoder, ArcosEvent, Consume, DecoderStats, FaultKind,
    RawPacket,
};
pub use server::{RobotIdentity, ServerPacket, Sip, SipTail, Tcm2Packet};

/// First header byte.
pub const SYNC_A: u8 = 0xFA;
/// Second header byte.
pub const SYNC_B: u8 = 0xFB;
/// Largest allowed value of the length byte `N` (reference: max 249).
pub const MAX_LEN_BYTE: u8 = 249;
/// Largest whole packet on the wire: header (3) + `MAX_LEN_BYTE`.
pub const MAX_PACKET: usize = 3 + MAX_LEN_BYTE as usize;
/// Largest payload (type byte + data): `MAX_LEN_BYTE - 2`.
pub const MAX_PAYLOAD: usize = MAX_LEN_BYTE as usize - 2;

/// Argument type byte: positive integer (LSB, MSB follow).
pub const ARG_INT: u8 = 0x3B;
/// Argument type byte: negative integer (magnitude LSB, MSB follow).
pub const ARG_NINT: u8 = 0x1B;
/// Argument type byte: string (length byte, then bytes).
pub const ARG_STR: u8 = 0x2B;

/// Robot → client packet types.
pub const SIP_STOPPED: u8 = 0x32;
/// Standard SIP while the robot moves.
pub const SIP_MOVING: u8 = 0x33;
/// CONFIG packet.
pub const CONFIG_PACKET: u8 = 0x20;
/// TCM2 compass packet relayed by the robot.
pub const TCM2_PACKET: u8 = 0xC0;
