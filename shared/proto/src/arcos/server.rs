//! Robot → client packets: the SYNC2 [`RobotIdentity`], the standard [`Sip`], the relayed
//! [`Tcm2Packet`] and their interpretation as a [`ServerPacket`].

use super::config::ConfigPacket;
use super::framing::{frame, RawPacket};
use super::reader::{need, Reader};
use super::{CONFIG_PACKET, SIP_MOVING, SIP_STOPPED, TCM2_PACKET};
use crate::error::{ProtoError, ProtoErrorKind};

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
    Config(Box<ConfigPacket>),
    /// Any other type (encoder, IO, ...) or a malformed SIP/TCM2/CONFIG packet.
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
            CONFIG_PACKET => match ConfigPacket::parse(p.payload()) {
                Ok(c) => ServerPacket::Config(Box::new(c)),
                Err(_) => ServerPacket::Other(p.clone()),
            },
            _ => ServerPacket::Other(p.clone()),
        }
    }
}
