//! ARCOS packet framing, commands (client → robot) and server packets (robot → client).
//!
//! Wire format: `FA FB N <type> <data...> CK_hi CK_lo`, where `N` counts the bytes after
//! itself including the two checksum bytes. Integers are little-endian, the checksum alone
//! is big-endian.

use crate::error::{ProtoError, ProtoErrorKind};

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

/// The ARCOS checksum over `payload` (type byte through the last data byte).
pub fn checksum(payload: &[u8]) -> u16 {
    let mut c: u16 = 0;
    let mut chunks = payload.chunks_exact(2);
    for pair in &mut chunks {
        c = c.wrapping_add(u16::from(pair[0]) << 8 | u16::from(pair[1]));
    }
    if let [last] = chunks.remainder() {
        c ^= u16::from(*last);
    }
    c
}

/// Frames `payload` (type byte + data) into `out`: header, length, payload, checksum.
///
/// Fails with [`ProtoErrorKind::TooLong`] if the payload exceeds [`MAX_PAYLOAD`] or is empty.
pub fn frame(payload: &[u8], out: &mut Vec<u8>) -> Result<(), ProtoError> {
    if payload.is_empty() || payload.len() > MAX_PAYLOAD {
        return Err(ProtoError::new(
            ProtoErrorKind::TooLong,
            format!(
                "ARCOS payload of {} bytes cannot be framed (1..={MAX_PAYLOAD} allowed)",
                payload.len()
            ),
        ));
    }
    let ck = checksum(payload);
    out.extend_from_slice(&[SYNC_A, SYNC_B, (payload.len() + 2) as u8]);
    out.extend_from_slice(payload);
    out.extend_from_slice(&ck.to_be_bytes());
    Ok(())
}

/// Signed 15-bit odometry wrap: the change from `last_raw` to `new_raw` (both masked to 15 bits),
/// unwrapped as in the reference and ARIA: above 0x1000 subtract 0x8000, else below -0x1000 add
/// 0x8000 (so steps of up to 0x1000 raw units per SIP are unwrapped correctly).
pub fn wrap_delta(new_raw: u16, last_raw: u16) -> i32 {
    let x = i32::from(new_raw & 0x7FFF);
    let last = i32::from(last_raw & 0x7FFF);
    let mut dx = x - last;
    if dx > 0x1000 {
        dx -= 0x8000;
    } else if dx < -0x1000 {
        dx += 0x8000;
    }
    dx
}

/// One validated packet: the type/command byte and its data (checksum stripped).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RawPacket {
    payload: Vec<u8>,
}

impl RawPacket {
    /// Wraps an already validated payload (type byte + data); must not be empty.
    pub fn from_payload(payload: Vec<u8>) -> Result<Self, ProtoError> {
        if payload.is_empty() || payload.len() > MAX_PAYLOAD {
            return Err(ProtoError::new(
                ProtoErrorKind::TooLong,
                format!("ARCOS payload of {} bytes", payload.len()),
            ));
        }
        Ok(RawPacket { payload })
    }
    /// The type (robot → client) or command number (client → robot).
    pub fn kind(&self) -> u8 {
        self.payload[0]
    }
    /// Type byte and data.
    pub fn payload(&self) -> &[u8] {
        &self.payload
    }
    /// Data after the type byte.
    pub fn data(&self) -> &[u8] {
        &self.payload[1..]
    }
    /// Writes the framed packet.
    pub fn encode(&self, out: &mut Vec<u8>) {
        // Length was checked at construction.
        let _ = frame(&self.payload, out);
    }
}

/// Why bytes were dropped by the decoder.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FaultKind {
    /// Bytes that were not part of any packet (before a header, or a header with an impossible length).
    Garbage,
    /// A complete candidate packet whose checksum did not match.
    BadChecksum,
    /// A packet cut short: the next header appeared inside it and the checksum failed.
    Truncated,
}

/// Something the decoder yields.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum ArcosEvent {
    /// A packet with a valid checksum.
    Packet(RawPacket),
    /// `bytes` bytes were skipped for the reason `kind` while resynchronising on `FA FB`.
    Fault { kind: FaultKind, bytes: usize },
}

/// Counters kept by [`ArcosDecoder`].
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct DecoderStats {
    pub packets: u64,
    pub garbage_bytes: u64,
    pub bad_checksums: u64,
    pub truncated: u64,
}

/// Streaming ARCOS decoder: resynchronises on `FA FB`, keeps at most [`ArcosDecoder::CAPACITY`]
/// bytes, never panics.
#[derive(Debug, Clone, Default)]
pub struct ArcosDecoder {
    buf: Vec<u8>,
    stats: DecoderStats,
    pending_garbage: usize,
}

impl ArcosDecoder {
    /// Upper bound of the internal buffer.
    pub const CAPACITY: usize = 2 * MAX_PACKET;

    pub fn new() -> Self {
        ArcosDecoder {
            buf: Vec::with_capacity(Self::CAPACITY),
            ..Default::default()
        }
    }

    /// Counters so far.
    pub fn stats(&self) -> DecoderStats {
        self.stats
    }

    /// Bytes currently buffered (always `<= CAPACITY`).
    pub fn buffered(&self) -> usize {
        self.buf.len()
    }

    /// Drops any partial packet (e.g. after a reconnect).
    pub fn reset(&mut self) {
        self.buf.clear();
        self.pending_garbage = 0;
    }

    /// Appends as many bytes of `bytes` as fit, returning how many were taken.
    /// Call [`next_event`](Self::next_event) until it yields `None`, then push the rest.
    pub fn push(&mut self, bytes: &[u8]) -> usize {
        let room = Self::CAPACITY - self.buf.len();
        let n = room.min(bytes.len());
        self.buf.extend_from_slice(&bytes[..n]);
        n
    }

    /// Feeds `bytes` and yields every event they complete. The buffer stays bounded however long
    /// `bytes` is.
    pub fn consume<'a>(&'a mut self, bytes: &'a [u8]) -> Consume<'a> {
        Consume {
            dec: self,
            rest: bytes,
        }
    }

    fn take_garbage(&mut self) -> Option<ArcosEvent> {
        if self.pending_garbage > 0 {
            let bytes = std::mem::take(&mut self.pending_garbage);
            self.stats.garbage_bytes += bytes as u64;
            return Some(ArcosEvent::Fault {
                kind: FaultKind::Garbage,
                bytes,
            });
        }
        None
    }

    /// The next event from the buffered bytes, if one is complete.
    pub fn next_event(&mut self) -> Option<ArcosEvent> {
        loop {
            // Find a header.
            let start = self.buf.windows(2).position(|w| w == [SYNC_A, SYNC_B]);
            match start {
                None => {
                    // Keep a trailing FA (it may start a header).
                    let keep = usize::from(self.buf.last() == Some(&SYNC_A));
                    let drop = self.buf.len() - keep;
                    if drop > 0 {
                        self.buf.drain(..drop);
                        self.pending_garbage += drop;
                    }
                    return self.take_garbage();
                }
                Some(s) if s > 0 => {
                    self.buf.drain(..s);
                    self.pending_garbage += s;
                    continue;
                }
                Some(_) => {}
            }
            if self.buf.len() < 3 {
                return self.take_garbage();
            }
            let n = self.buf[2];
            if !(3..=MAX_LEN_BYTE).contains(&n) {
                // Impossible length: the header was noise.
                self.buf.drain(..2);
                self.pending_garbage += 2;
                continue;
            }
            let total = 3 + usize::from(n);
            if self.buf.len() < total {
                // Incomplete: first report garbage seen before this header.
                return self.take_garbage();
            }
            if let Some(ev) = self.take_garbage() {
                return Some(ev);
            }
            let payload = &self.buf[3..total - 2];
            let want = u16::from_be_bytes([self.buf[total - 2], self.buf[total - 1]]);
            if checksum(payload) == want {
                let payload = payload.to_vec();
                self.buf.drain(..total);
                self.stats.packets += 1;
                return Some(ArcosEvent::Packet(RawPacket { payload }));
            }
            // Bad: resynchronise on the next header candidate after this one (it may lie inside
            // the rejected span when this packet was cut short or its length byte was hit).
            let next = self.buf[1..]
                .windows(2)
                .position(|w| w == [SYNC_A, SYNC_B])
                .map(|p| p + 1);
            let (kind, skip) = match next {
                Some(p) if p < total => (FaultKind::Truncated, p),
                Some(p) => (FaultKind::BadChecksum, p),
                None => {
                    let keep = usize::from(self.buf.last() == Some(&SYNC_A));
                    (FaultKind::BadChecksum, self.buf.len() - keep)
                }
            };
            match kind {
                FaultKind::Truncated => self.stats.truncated += 1,
                _ => self.stats.bad_checksums += 1,
            }
            self.buf.drain(..skip);
            return Some(ArcosEvent::Fault { kind, bytes: skip });
        }
    }
}

/// Iterator returned by [`ArcosDecoder::consume`].
pub struct Consume<'a> {
    dec: &'a mut ArcosDecoder,
    rest: &'a [u8],
}

impl Iterator for Consume<'_> {
    type Item = ArcosEvent;
    fn next(&mut self) -> Option<ArcosEvent> {
        loop {
            if let Some(ev) = self.dec.next_event() {
                return Some(ev);
            }
            if self.rest.is_empty() {
                return None;
            }
            let n = self.dec.push(self.rest);
            self.rest = &self.rest[n..];
        }
    }
}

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

/// Name, class and subclass from the SYNC2 echo.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct RobotIdentity {
    pub name: String,
    pub class: String,
    pub subclass: String,
}

impl RobotIdentity {
    /// The SYNC2 echo payload: `02 name\0 class\0 subclass\0`.
    pub fn sync2_payload(&self) -> Vec<u8> {
        let mut p = vec![2u8];
        for s in [&self.name, &self.class, &self.subclass] {
            let b: Vec<u8> = s.bytes().filter(|&c| c != 0).take(60).collect();
            p.extend_from_slice(&b);
            p.push(0);
        }
        p
    }

    /// Parses the data of a SYNC2 echo (after the type byte). Missing strings become empty;
    /// bytes are decoded lossily.
    pub fn parse(data: &[u8]) -> RobotIdentity {
        let mut it = data
            .split(|&b| b == 0)
            .map(|s| String::from_utf8_lossy(s).into_owned());
        RobotIdentity {
            name: it.next().unwrap_or_default(),
            class: it.next().unwrap_or_default(),
            subclass: it.next().unwrap_or_default(),
        }
    }
}

/// The optional fields after the sonar readings, each present only if bytes remain.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct SipTail {
    pub grip_state: Option<u8>,
    pub anport: Option<u8>,
    pub analog: Option<u8>,
    pub digin: Option<u8>,
    pub digout: Option<u8>,
    pub battery_x10: Option<u16>,
    pub charge_state: Option<u8>,
    /// deg/s × 10.
    pub rot_vel: Option<i16>,
    pub fault_flags: Option<u16>,
    pub lat_vel: Option<i16>,
    pub temp: Option<i8>,
    pub soc: Option<u8>,
}

/// A standard SIP (type 0x32 stopped / 0x33 moving), every field of the reference table.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct Sip {
    pub moving: bool,
    /// Raw XPOS; only the 15 LSBs are valid (mm × DistConvFactor).
    pub x_raw: u16,
    pub y_raw: u16,
    /// 4096 units per revolution.
    pub th_raw: i16,
    pub left_vel: i16,
    pub right_vel: i16,
    /// 0.1 V.
    pub battery: u8,
    pub stall_bumpers: u16,
    pub control: i16,
    pub flags: u16,
    pub compass: u8,
    /// `(index, range)` pairs.
    pub sonars: Vec<(u8, u16)>,
    pub tail: SipTail,
}

struct Reader<'a> {
    b: &'a [u8],
    i: usize,
}

impl Reader<'_> {
    fn u8(&mut self) -> Option<u8> {
        let v = *self.b.get(self.i)?;
        self.i += 1;
        Some(v)
    }
    fn u16(&mut self) -> Option<u16> {
        let lo = *self.b.get(self.i)?;
        let hi = *self.b.get(self.i + 1)?;
        self.i += 2;
        Some(u16::from_le_bytes([lo, hi]))
    }
    fn i16(&mut self) -> Option<i16> {
        self.u16().map(|v| v as i16)
    }
}

fn need<T>(v: Option<T>, what: &str) -> Result<T, ProtoError> {
    v.ok_or_else(|| {
        ProtoError::new(
            ProtoErrorKind::Truncated,
            format!("packet ends before field {what}"),
        )
    })
}

impl Sip {
    /// Motors enabled (FLAGS bit 0).
    pub fn motors_on(&self) -> bool {
        self.flags & 1 != 0
    }
    /// Left wheel stalled.
    pub fn left_stall(&self) -> bool {
        self.stall_bumpers & 1 != 0
    }
    /// Right wheel stalled.
    pub fn right_stall(&self) -> bool {
        self.stall_bumpers & 0x100 != 0
    }
    /// Bumper bits: front (bits 1-7 → 0-6) and rear (bits 9-15 → 0-6).
    pub fn bumpers(&self) -> (u8, u8) {
        (
            ((self.stall_bumpers >> 1) & 0x7F) as u8,
            ((self.stall_bumpers >> 9) & 0x7F) as u8,
        )
    }

    /// Parses a packet payload (type byte first). Fails if the type is not 0x32/0x33 or a
    /// mandatory field is missing; tail fields are read while bytes remain.
    pub fn parse(payload: &[u8]) -> Result<Sip, ProtoError> {
        let mut r = Reader { b: payload, i: 0 };
        let t = need(r.u8(), "type")?;
        if t != SIP_STOPPED && t != SIP_MOVING {
            return Err(ProtoError::new(
                ProtoErrorKind::WrongType,
                format!("packet type 0x{t:02X} is not a standard SIP (0x32/0x33)"),
            ));
        }
        let mut s = Sip {
            moving: t == SIP_MOVING,
            x_raw: need(r.u16(), "XPOS")?,
            y_raw: need(r.u16(), "YPOS")?,
            th_raw: need(r.i16(), "THPOS")?,
            left_vel: need(r.i16(), "LVEL")?,
            right_vel: need(r.i16(), "RVEL")?,
            battery: need(r.u8(), "BATTERY")?,
            stall_bumpers: need(r.u16(), "STALL+BUMPERS")?,
            control: need(r.i16(), "CONTROL")?,
            flags: need(r.u16(), "FLAGS")?,
            compass: need(r.u8(), "COMPASS")?,
            ..Default::default()
        };
        let n = need(r.u8(), "SONAR_COUNT")?;
        for _ in 0..n {
            let idx = need(r.u8(), "sonar index")?;
            let range = need(r.u16(), "sonar range")?;
            s.sonars.push((idx, range));
        }
        let t = &mut s.tail;
        t.grip_state = r.u8();
        t.anport = t.grip_state.and_then(|_| r.u8());
        t.analog = t.anport.and_then(|_| r.u8());
        t.digin = t.analog.and_then(|_| r.u8());
        t.digout = t.digin.and_then(|_| r.u8());
        t.battery_x10 = t.digout.and_then(|_| r.u16());
        t.charge_state = t.battery_x10.and_then(|_| r.u8());
        t.rot_vel = t.charge_state.and_then(|_| r.i16());
        t.fault_flags = t.rot_vel.and_then(|_| r.u16());
        t.lat_vel = t.fault_flags.and_then(|_| r.i16());
        t.temp = t.lat_vel.and_then(|_| r.u8()).map(|v| v as i8);
        t.soc = t.temp.and_then(|_| r.u8());
        Ok(s)
    }

    /// The payload (type byte first); tail fields are written up to the first `None`.
    /// At most 70 sonar readings are written.
    pub fn payload(&self) -> Vec<u8> {
        let mut p = Vec::with_capacity(64);
        p.push(if self.moving { SIP_MOVING } else { SIP_STOPPED });
        p.extend_from_slice(&self.x_raw.to_le_bytes());
        p.extend_from_slice(&self.y_raw.to_le_bytes());
        p.extend_from_slice(&self.th_raw.to_le_bytes());
        p.extend_from_slice(&self.left_vel.to_le_bytes());
        p.extend_from_slice(&self.right_vel.to_le_bytes());
        p.push(self.battery);
        p.extend_from_slice(&self.stall_bumpers.to_le_bytes());
        p.extend_from_slice(&self.control.to_le_bytes());
        p.extend_from_slice(&self.flags.to_le_bytes());
        p.push(self.compass);
        let sonars = &self.sonars[..self.sonars.len().min(70)];
        p.push(sonars.len() as u8);
        for (i, r) in sonars {
            p.push(*i);
            p.extend_from_slice(&r.to_le_bytes());
        }
        let t = &self.tail;
        let fields: [Option<Vec<u8>>; 12] = [
            t.grip_state.map(|v| vec![v]),
            t.anport.map(|v| vec![v]),
            t.analog.map(|v| vec![v]),
            t.digin.map(|v| vec![v]),
            t.digout.map(|v| vec![v]),
            t.battery_x10.map(|v| v.to_le_bytes().to_vec()),
            t.charge_state.map(|v| vec![v]),
            t.rot_vel.map(|v| v.to_le_bytes().to_vec()),
            t.fault_flags.map(|v| v.to_le_bytes().to_vec()),
            t.lat_vel.map(|v| v.to_le_bytes().to_vec()),
            t.temp.map(|v| vec![v as u8]),
            t.soc.map(|v| vec![v]),
        ];
        for f in fields {
            match f {
                Some(b) => p.extend_from_slice(&b),
                None => break,
            }
        }
        p
    }

    /// Frames the SIP into `out`.
    pub fn encode(&self, out: &mut Vec<u8>) {
        let _ = frame(&self.payload(), out);
    }
}

/// The 0xC0 TCM2 packet relayed by the robot (raw scaled integers).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Tcm2Packet {
    /// Heading × 10 (degrees).
    pub heading_x10: i16,
    pub pitch_x10: i16,
    pub roll_x10: i16,
    /// Field × 100 (µT).
    pub bx_x100: i16,
    pub by_x100: i16,
    pub bz_x100: i16,
    /// Temperature × 10 (°C).
    pub temp_x10: i16,
    pub error: i16,
    pub cal_h: u8,
    pub cal_v: u8,
    pub cal_m_x100: i16,
}

impl Tcm2Packet {
    /// Heading in degrees.
    pub fn heading_deg(&self) -> f64 {
        f64::from(self.heading_x10) / 10.0
    }

    /// Parses a payload (type byte 0xC0 first).
    pub fn parse(payload: &[u8]) -> Result<Tcm2Packet, ProtoError> {
        let mut r = Reader { b: payload, i: 0 };
        let t = need(r.u8(), "type")?;
        if t != TCM2_PACKET {
            return Err(ProtoError::new(
                ProtoErrorKind::WrongType,
                format!("packet type 0x{t:02X} is not a TCM2 packet (0xC0)"),
            ));
        }
        Ok(Tcm2Packet {
            heading_x10: need(r.i16(), "heading")?,
            pitch_x10: need(r.i16(), "pitch")?,
            roll_x10: need(r.i16(), "roll")?,
            bx_x100: need(r.i16(), "Bx")?,
            by_x100: need(r.i16(), "By")?,
            bz_x100: need(r.i16(), "Bz")?,
            temp_x10: need(r.i16(), "temp")?,
            error: need(r.i16(), "error")?,
            cal_h: need(r.u8(), "calH")?,
            cal_v: need(r.u8(), "calV")?,
            cal_m_x100: need(r.i16(), "calM")?,
        })
    }

    /// The payload (type byte first).
    pub fn payload(&self) -> Vec<u8> {
        let mut p = vec![TCM2_PACKET];
        for v in [
            self.heading_x10,
            self.pitch_x10,
            self.roll_x10,
            self.bx_x100,
            self.by_x100,
            self.bz_x100,
            self.temp_x10,
            self.error,
        ] {
            p.extend_from_slice(&v.to_le_bytes());
        }
        p.push(self.cal_h);
        p.push(self.cal_v);
        p.extend_from_slice(&self.cal_m_x100.to_le_bytes());
        p
    }
}

/// A robot → client packet, interpreted.
#[derive(Debug, Clone, PartialEq)]
pub enum ServerPacket {
    /// Echo of SYNC0 / SYNC1 (type byte 0 or 1, no data).
    SyncEcho(u8),
    /// Echo of SYNC2 with the robot's identity.
    Sync2(RobotIdentity),
    Sip(Sip),
    Tcm2(Tcm2Packet),
    /// Any other type (CONFIG, encoder, IO, ...) or a malformed SIP/TCM2 packet.
    Other(RawPacket),
}

impl ServerPacket {
    /// Interprets a packet from the robot. Never fails: unknown or malformed packets become
    /// [`ServerPacket::Other`].
    pub fn parse(p: &RawPacket) -> ServerPacket {
        match p.kind() {
            0 | 1 if p.data().is_empty() => ServerPacket::SyncEcho(p.kind()),
            2 => ServerPacket::Sync2(RobotIdentity::parse(p.data())),
            SIP_STOPPED | SIP_MOVING => match Sip::parse(p.payload()) {
                Ok(s) => ServerPacket::Sip(s),
                Err(_) => ServerPacket::Other(p.clone()),
            },
            TCM2_PACKET => match Tcm2Packet::parse(p.payload()) {
                Ok(t) => ServerPacket::Tcm2(t),
                Err(_) => ServerPacket::Other(p.clone()),
            },
            _ => ServerPacket::Other(p.clone()),
        }
    }
}
