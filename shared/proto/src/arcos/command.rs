//! Client → robot commands: [`Command`], its encoding ([`encode`]) and the server-side
//! [`decode_command`].

use super::framing::frame;
use super::{ARG_INT, ARG_NINT, ARG_STR, MAX_PAYLOAD};
use crate::error::{ProtoError, ProtoErrorKind};

/// A command argument.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Arg {
    None,
    /// An integer in `-65535..=65535` (sign byte plus 16-bit magnitude).
    Int(i32),
    /// A string argument (raw bytes, without length or terminating NUL).
    Str(Vec<u8>),
}

/// Command numbers (see the reference table).
pub mod code {
    pub const PULSE: u8 = 0;
    pub const SYNC0: u8 = 0;
    pub const OPEN: u8 = 1;
    pub const SYNC1: u8 = 1;
    pub const CLOSE: u8 = 2;
    pub const SYNC2: u8 = 2;
    pub const POLLING: u8 = 3;
    pub const ENABLE: u8 = 4;
    pub const SETA: u8 = 5;
    pub const SETV: u8 = 6;
    pub const SETO: u8 = 7;
    pub const MOVE: u8 = 8;
    pub const ROTATE: u8 = 9;
    pub const SETRV: u8 = 10;
    pub const VEL: u8 = 11;
    pub const HEAD: u8 = 12;
    pub const DHEAD: u8 = 13;
    pub const SAY: u8 = 15;
    pub const CONFIG: u8 = 18;
    pub const ENCODER: u8 = 19;
    pub const RVEL: u8 = 21;
    pub const DCHEAD: u8 = 22;
    pub const SETRA: u8 = 23;
    pub const SONAR: u8 = 28;
    pub const STOP: u8 = 29;
    pub const DIGOUT: u8 = 30;
    pub const VEL2: u8 = 32;
    pub const TCM2: u8 = 45;
    pub const HOSTBAUD: u8 = 50;
    pub const ESTOP: u8 = 55;
}

/// A client → robot command.
///
/// `Sync0/1/2` share their numbers with `Pulse/Open/Close`; the wire cannot tell them apart, so
/// [`decode_command`] returns `Pulse/Open/Close` and a server interprets them by its state
/// (see [`Command::sync_index`]).
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Command {
    Sync0,
    Sync1,
    Sync2,
    Pulse,
    Open,
    Close,
    Polling(Vec<u8>),
    Enable(bool),
    /// mm/s² (+ acceleration, − deceleration).
    SetA(i16),
    /// Maximum velocity, mm/s.
    SetV(u16),
    SetO,
    Move(i16),
    Rotate(i16),
    /// Maximum rotational velocity, deg/s.
    SetRv(u16),
    /// mm/s.
    Vel(i16),
    Head(i16),
    DHead(i16),
    Say(Vec<u8>),
    Config,
    Encoder(u16),
    /// deg/s, + counter-clockwise.
    RVel(i16),
    SetRa(i16),
    Sonar(u16),
    Stop,
    DigOut(u16),
    /// Left and right wheel velocities, units of 20 mm/s (Vel2Divisor).
    Vel2(i8, i8),
    /// 0 off, 1 compass in SIP, 2 one packet, 3 continuous, 4/5 calibrate, 6 stop auto-cal, 7 reset.
    Tcm2(u8),
    /// Baud code: 0=9600, 1=19200, 2=38400, 3=57600, 4=115200.
    HostBaud(u8),
    EStop,
    /// Any other command number with its argument.
    Other(u8, Arg),
}

impl Command {
    /// The command number.
    pub fn code(&self) -> u8 {
        use code::*;
        match self {
            Command::Sync0 | Command::Pulse => PULSE,
            Command::Sync1 | Command::Open => OPEN,
            Command::Sync2 | Command::Close => CLOSE,
            Command::Polling(_) => POLLING,
            Command::Enable(_) => ENABLE,
            Command::SetA(_) => SETA,
            Command::SetV(_) => SETV,
            Command::SetO => SETO,
            Command::Move(_) => MOVE,
            Command::Rotate(_) => ROTATE,
            Command::SetRv(_) => SETRV,
            Command::Vel(_) => VEL,
            Command::Head(_) => HEAD,
            Command::DHead(_) => DHEAD,
            Command::Say(_) => SAY,
            Command::Config => CONFIG,
            Command::Encoder(_) => ENCODER,
            Command::RVel(_) => RVEL,
            Command::SetRa(_) => SETRA,
            Command::Sonar(_) => SONAR,
            Command::Stop => STOP,
            Command::DigOut(_) => DIGOUT,
            Command::Vel2(..) => VEL2,
            Command::Tcm2(_) => TCM2,
            Command::HostBaud(_) => HOSTBAUD,
            Command::EStop => ESTOP,
            Command::Other(c, _) => *c,
        }
    }

    /// The argument as sent on the wire.
    pub fn arg(&self) -> Arg {
        match self {
            Command::Sync0
            | Command::Sync1
            | Command::Sync2
            | Command::Pulse
            | Command::Open
            | Command::Close
            | Command::SetO
            | Command::Config
            | Command::Stop
            | Command::EStop => Arg::None,
            Command::Polling(s) | Command::Say(s) => Arg::Str(s.clone()),
            Command::Enable(b) => Arg::Int(i32::from(*b)),
            Command::SetA(v)
            | Command::Move(v)
            | Command::Rotate(v)
            | Command::Vel(v)
            | Command::Head(v)
            | Command::DHead(v)
            | Command::RVel(v)
            | Command::SetRa(v) => Arg::Int(i32::from(*v)),
            Command::SetV(v) | Command::SetRv(v) | Command::Encoder(v) | Command::Sonar(v) => {
                Arg::Int(i32::from(*v))
            }
            Command::DigOut(v) => Arg::Int(i32::from(*v)),
            Command::Vel2(l, r) => Arg::Int(i32::from((*l as u8 as u16) << 8 | (*r as u8 as u16))),
            Command::Tcm2(m) | Command::HostBaud(m) => Arg::Int(i32::from(*m)),
            Command::Other(_, a) => a.clone(),
        }
    }

    /// For the three codes shared with the sync sequence: which SYNC step (0, 1, 2) this would be
    /// before the connection is open.
    pub fn sync_index(&self) -> Option<u8> {
        match self {
            Command::Sync0 | Command::Pulse => Some(0),
            Command::Sync1 | Command::Open => Some(1),
            Command::Sync2 | Command::Close => Some(2),
            _ => None,
        }
    }

    /// The payload bytes (command number and encoded argument), without framing.
    pub fn payload(&self) -> Vec<u8> {
        let mut p = vec![self.code()];
        match self.arg() {
            Arg::None => {}
            Arg::Int(v) => {
                let mag = v.unsigned_abs().min(0xFFFF) as u16;
                p.push(if v < 0 { ARG_NINT } else { ARG_INT });
                p.extend_from_slice(&mag.to_le_bytes());
            }
            Arg::Str(s) => {
                let n = s.len().min(MAX_PAYLOAD - 3);
                p.push(ARG_STR);
                p.push(n as u8);
                p.extend_from_slice(&s[..n]);
            }
        }
        p
    }
}

/// Frames `cmd` into `out`. Never fails: integer magnitudes saturate at 65535 and strings are
/// cut to fit the largest packet.
pub fn encode(cmd: &Command, out: &mut Vec<u8>) {
    let p = cmd.payload();
    // The payload is at most MAX_PAYLOAD by construction.
    let _ = frame(&p, out);
}

fn decode_arg(code: u8, rest: &[u8]) -> Result<Arg, ProtoError> {
    match rest {
        [] => Ok(Arg::None),
        [ARG_INT, lo, hi, ..] => Ok(Arg::Int(i32::from(u16::from_le_bytes([*lo, *hi])))),
        [ARG_NINT, lo, hi, ..] => Ok(Arg::Int(-i32::from(u16::from_le_bytes([*lo, *hi])))),
        [ARG_STR, tail @ ..] => {
            // Standard: length byte then exactly that many bytes. `soar` variant: bytes then NUL.
            if let [len, s @ ..] = tail {
                if usize::from(*len) == s.len() {
                    return Ok(Arg::Str(s.to_vec()));
                }
            }
            let s = match tail.split_last() {
                Some((0, body)) => body,
                _ => tail,
            };
            Ok(Arg::Str(s.to_vec()))
        }
        [t, ..] => Err(ProtoError::new(
            ProtoErrorKind::BadArgument,
            format!("command {code}: unknown argument type byte 0x{t:02X} (expected 0x3B, 0x1B or 0x2B)"),
        )),
    }
}

fn int_arg(code: u8, a: &Arg) -> Result<i32, ProtoError> {
    match a {
        Arg::Int(v) => Ok(*v),
        Arg::None => Err(ProtoError::new(
            ProtoErrorKind::BadArgument,
            format!("command {code} needs an integer argument and got none"),
        )),
        Arg::Str(_) => Err(ProtoError::new(
            ProtoErrorKind::BadArgument,
            format!("command {code} needs an integer argument and got a string"),
        )),
    }
}

fn sat_i16(v: i32) -> i16 {
    v.clamp(i32::from(i16::MIN), i32::from(i16::MAX)) as i16
}

fn sat_u16(v: i32) -> u16 {
    v.clamp(0, 0xFFFF) as u16
}

/// Decodes a client → robot payload (command number and argument), the server side of
/// [`encode`]. Codes 0, 1, 2 decode as `Pulse`, `Open`, `Close`.
pub fn decode_command(payload: &[u8]) -> Result<Command, ProtoError> {
    use code::*;
    let Some((&c, rest)) = payload.split_first() else {
        return Err(ProtoError::new(
            ProtoErrorKind::Truncated,
            "empty ARCOS command payload".to_string(),
        ));
    };
    let arg = decode_arg(c, rest)?;
    let str_arg = |a: &Arg| match a {
        Arg::Str(s) => s.clone(),
        _ => Vec::new(),
    };
    Ok(match c {
        PULSE => Command::Pulse,
        OPEN => Command::Open,
        CLOSE => Command::Close,
        POLLING => Command::Polling(str_arg(&arg)),
        ENABLE => Command::Enable(int_arg(c, &arg)? != 0),
        SETA => Command::SetA(sat_i16(int_arg(c, &arg)?)),
        SETV => Command::SetV(sat_u16(int_arg(c, &arg)?)),
        SETO => Command::SetO,
        MOVE => Command::Move(sat_i16(int_arg(c, &arg)?)),
        ROTATE => Command::Rotate(sat_i16(int_arg(c, &arg)?)),
        SETRV => Command::SetRv(sat_u16(int_arg(c, &arg)?)),
        VEL => Command::Vel(sat_i16(int_arg(c, &arg)?)),
        HEAD => Command::Head(sat_i16(int_arg(c, &arg)?)),
        DHEAD => Command::DHead(sat_i16(int_arg(c, &arg)?)),
        SAY => Command::Say(str_arg(&arg)),
        CONFIG => Command::Config,
        ENCODER => Command::Encoder(sat_u16(int_arg(c, &arg)?)),
        RVEL => Command::RVel(sat_i16(int_arg(c, &arg)?)),
        SETRA => Command::SetRa(sat_i16(int_arg(c, &arg)?)),
        SONAR => Command::Sonar(sat_u16(int_arg(c, &arg)?)),
        STOP => Command::Stop,
        DIGOUT => Command::DigOut(sat_u16(int_arg(c, &arg)?)),
        VEL2 => {
            let v = sat_u16(int_arg(c, &arg)?);
            Command::Vel2((v >> 8) as u8 as i8, (v & 0xFF) as u8 as i8)
        }
        TCM2 => Command::Tcm2(int_arg(c, &arg)?.clamp(0, 255) as u8),
        HOSTBAUD => Command::HostBaud(int_arg(c, &arg)?.clamp(0, 255) as u8),
        ESTOP => Command::EStop,
        _ => Command::Other(c, arg),
    })
}
