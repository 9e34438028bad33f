//! The CONFIG packet (type 0x20) both ways.

use super::reader::Reader;
use super::{CONFIG_PACKET, MAX_PAYLOAD};
use crate::error::{ProtoError, ProtoErrorKind};

/// The CONFIG packet (type 0x20), answering the CONFIG command (#18), in the field order
/// ARIA's `ArRobotConfigPacketReader` reads. Field order checked against AMRISim's packet and
/// the values ARIA logs for it; the bytes after `firmware_version` (gyro, lateral-motion and
/// power settings) are kept verbatim in `trailer`.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct ConfigPacket {
    pub robot_type: String,
    pub subtype: String,
    pub serial: String,
    pub four_mots: u8,
    /// Unsettable maxima: deg/s, mm/s, deg/s², mm/s².
    pub rot_vel_top: u16,
    pub trans_vel_top: u16,
    pub rot_accel_top: u16,
    pub trans_accel_top: u16,
    pub pwm_max: u16,
    pub name: String,
    /// SIP cycle, ms.
    pub sip_cycle: u8,
    pub host_baud: u8,
    pub aux1_baud: u8,
    pub has_gripper: u16,
    pub front_sonar: u16,
    pub rear_sonar: u8,
    /// Decivolts.
    pub low_battery: u16,
    pub rev_count: u16,
    /// ms.
    pub watchdog: u16,
    pub normal_motor_packets: u8,
    pub stall_val: u16,
    pub stall_count: u16,
    pub joy_vel: u16,
    pub joy_rvel: u16,
    /// Current maxima and accelerations: deg/s, mm/s, deg/s², mm/s².
    pub rot_vel_max: u16,
    pub trans_vel_max: u16,
    pub rot_accel: u16,
    pub rot_decel: u16,
    pub rot_kp: u16,
    pub rot_kv: u16,
    pub rot_ki: u16,
    pub trans_accel: u16,
    pub trans_decel: u16,
    pub trans_kp: u16,
    pub trans_kv: u16,
    pub trans_ki: u16,
    pub front_bumps: u8,
    pub rear_bumps: u8,
    pub has_charger: u8,
    pub sonar_cycle: u8,
    /// 2: the robot resets to 9600 baud on disconnect.
    pub reset_baud: u8,
    pub gyro_type: u8,
    pub drift_factor: i16,
    pub aux2_baud: u8,
    pub aux3_baud: u8,
    pub ticks_mm: u16,
    pub shutdown_voltage: u16,
    pub firmware_version: String,
    /// Everything after the firmware version, verbatim.
    pub trailer: Vec<u8>,
}

impl ConfigPacket {
    /// Parses a CONFIG payload (type byte first).
    pub fn parse(payload: &[u8]) -> Result<ConfigPacket, ProtoError> {
        let bad = |what: &str| {
            ProtoError::new(
                ProtoErrorKind::Malformed,
                format!("CONFIG packet ({} bytes): {what}", payload.len()),
            )
        };
        if payload.first() != Some(&CONFIG_PACKET) {
            return Err(bad("type byte is not 0x20"));
        }
        let mut r = Reader { b: payload, i: 1 };
        let s = |r: &mut Reader| -> Option<String> {
            let rest = r.b.get(r.i..)?;
            let n = rest.iter().position(|&c| c == 0)?;
            let v = String::from_utf8_lossy(&rest[..n]).into_owned();
            r.i += n + 1;
            Some(v)
        };
        let short = || bad("ends early");
        macro_rules! u8f {
            () => {
                r.u8().ok_or_else(short)?
            };
        }
        macro_rules! u16f {
            () => {
                r.u16().ok_or_else(short)?
            };
        }
        // Fields are evaluated in the order written: the wire order.
        Ok(ConfigPacket {
            robot_type: s(&mut r).ok_or_else(short)?,
            subtype: s(&mut r).ok_or_else(short)?,
            serial: s(&mut r).ok_or_else(short)?,
            four_mots: u8f!(),
            rot_vel_top: u16f!(),
            trans_vel_top: u16f!(),
            rot_accel_top: u16f!(),
            trans_accel_top: u16f!(),
            pwm_max: u16f!(),
            name: s(&mut r).ok_or_else(short)?,
            sip_cycle: u8f!(),
            host_baud: u8f!(),
            aux1_baud: u8f!(),
            has_gripper: u16f!(),
            front_sonar: u16f!(),
            rear_sonar: u8f!(),
            low_battery: u16f!(),
            rev_count: u16f!(),
            watchdog: u16f!(),
            normal_motor_packets: u8f!(),
            stall_val: u16f!(),
            stall_count: u16f!(),
            joy_vel: u16f!(),
            joy_rvel: u16f!(),
            rot_vel_max: u16f!(),
            trans_vel_max: u16f!(),
            rot_accel: u16f!(),
            rot_decel: u16f!(),
            rot_kp: u16f!(),
            rot_kv: u16f!(),
            rot_ki: u16f!(),
            trans_accel: u16f!(),
            trans_decel: u16f!(),
            trans_kp: u16f!(),
            trans_kv: u16f!(),
            trans_ki: u16f!(),
            front_bumps: u8f!(),
            rear_bumps: u8f!(),
            has_charger: u8f!(),
            sonar_cycle: u8f!(),
            reset_baud: u8f!(),
            gyro_type: u8f!(),
            drift_factor: r.i16().ok_or_else(short)?,
            aux2_baud: u8f!(),
            aux3_baud: u8f!(),
            ticks_mm: u16f!(),
            shutdown_voltage: u16f!(),
            firmware_version: s(&mut r).ok_or_else(short)?,
            trailer: payload[r.i..].to_vec(),
        })
    }

    /// The payload (type byte first). Strings lose NULs and are cut to 40 bytes; the trailer
    /// is cut so that the packet fits [`MAX_PAYLOAD`].
    pub fn payload(&self) -> Vec<u8> {
        let mut p = vec![CONFIG_PACKET];
        let s = |p: &mut Vec<u8>, v: &str| {
            p.extend(v.bytes().filter(|&c| c != 0).take(40));
            p.push(0);
        };
        let w = |p: &mut Vec<u8>, v: u16| p.extend_from_slice(&v.to_le_bytes());
        s(&mut p, &self.robot_type);
        s(&mut p, &self.subtype);
        s(&mut p, &self.serial);
        p.push(self.four_mots);
        for v in [
            self.rot_vel_top,
            self.trans_vel_top,
            self.rot_accel_top,
            self.trans_accel_top,
            self.pwm_max,
        ] {
            w(&mut p, v);
        }
        s(&mut p, &self.name);
        p.extend_from_slice(&[self.sip_cycle, self.host_baud, self.aux1_baud]);
        w(&mut p, self.has_gripper);
        w(&mut p, self.front_sonar);
        p.push(self.rear_sonar);
        w(&mut p, self.low_battery);
        w(&mut p, self.rev_count);
        w(&mut p, self.watchdog);
        p.push(self.normal_motor_packets);
        for v in [
            self.stall_val,
            self.stall_count,
            self.joy_vel,
            self.joy_rvel,
            self.rot_vel_max,
            self.trans_vel_max,
            self.rot_accel,
            self.rot_decel,
            self.rot_kp,
            self.rot_kv,
            self.rot_ki,
            self.trans_accel,
            self.trans_decel,
            self.trans_kp,
            self.trans_kv,
            self.trans_ki,
        ] {
            w(&mut p, v);
        }
        p.extend_from_slice(&[
            self.front_bumps,
            self.rear_bumps,
            self.has_charger,
            self.sonar_cycle,
            self.reset_baud,
            self.gyro_type,
        ]);
        w(&mut p, self.drift_factor as u16);
        p.extend_from_slice(&[self.aux2_baud, self.aux3_baud]);
        w(&mut p, self.ticks_mm);
        w(&mut p, self.shutdown_voltage);
        s(&mut p, &self.firmware_version);
        let room = MAX_PAYLOAD.saturating_sub(p.len());
        p.extend(self.trailer.iter().take(room));
        p
    }
}
