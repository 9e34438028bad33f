//! The decisions of `vtm-base`'s loop, without its I/O: when a closed link is opened again and
//! how loudly its failures are logged ([`ReopenPolicy`]), when decoder faults are worth a log
//! line ([`FaultLog`]), the persisted session number's text, and the messages published on
//! `base/odometry` and `base/compass`.

use crate::client::{ClientStats, OdometryState};
use crate::tcm2_client::CompassReading;
use vtm_proto::arcos::DecoderStats;
use vtm_shared::payloads::{compass_flags, odometry_flags, CompassHeading, Odometry};

/// How often a closed link is tried again, ns.
pub const REOPEN_EVERY_NS: u64 = 500_000_000;
/// After the client asked for a reopen: wait this long before the next open, ns.
pub const REOPEN_AFTER_NS: u64 = 200_000_000;
/// Decoder faults are logged at most this often, ns.
pub const FAULT_LOG_EVERY_NS: u64 = 5_000_000_000;

/// Retry timing and log levels of one link that reopens itself.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct ReopenPolicy {
    next_try_ns: u64,
    last_error: Option<String>,
    /// Set after the first failure of an outage: further opens and failures log at debug level
    /// until the link works again (bounded log rate).
    in_outage: bool,
}

impl ReopenPolicy {
    /// Whether a closed link should be tried now; if so the next try is one period later.
    pub fn try_now(&mut self, now_ns: u64) -> bool {
        if now_ns < self.next_try_ns {
            return false;
        }
        self.next_try_ns = now_ns + REOPEN_EVERY_NS;
        true
    }

    /// The link opened. Returns true when that is worth only a debug line (within an outage).
    pub fn opened(&mut self) -> bool {
        self.last_error = None;
        self.in_outage
    }

    /// Opening failed with `msg`. Returns true when it is to be warned about (not the same
    /// error as the last attempt's).
    pub fn open_failed(&mut self, msg: &str) -> bool {
        if self.last_error.as_deref() == Some(msg) {
            return false;
        }
        self.last_error = Some(msg.to_string());
        true
    }

    /// An open link failed. Returns true for the first failure of an outage (a warning);
    /// later ones are debug lines.
    pub fn failed(&mut self) -> bool {
        !std::mem::replace(&mut self.in_outage, true)
    }

    /// The link works again (the peer answered): the outage is over.
    pub fn working(&mut self) {
        self.in_outage = false;
    }

    /// Closed on purpose: the next open comes `REOPEN_AFTER_NS` after `now_ns`.
    pub fn reopen_soon(&mut self, now_ns: u64) {
        self.next_try_ns = now_ns + REOPEN_AFTER_NS;
    }
}

/// Decides when the robot link's fault counters are logged: at most every 5 s, and only
/// when they changed since the last look.
#[derive(Debug, Clone, Default)]
pub struct FaultLog {
    last_ns: u64,
    last: ClientStats,
}

impl FaultLog {
    /// Starts from the counters `stats` (logged as seen).
    pub fn new(stats: ClientStats) -> Self {
        FaultLog {
            last_ns: 0,
            last: stats,
        }
    }

    /// The counters to log now, if any.
    pub fn check(&mut self, now_ns: u64, stats: ClientStats) -> Option<ClientStats> {
        if now_ns.saturating_sub(self.last_ns) < FAULT_LOG_EVERY_NS {
            return None;
        }
        self.last_ns = now_ns;
        let faults = |d: &DecoderStats| (d.garbage_bytes, d.bad_checksums, d.truncated);
        let changed = faults(&stats.decoder) != faults(&self.last.decoder)
            || stats.link_losses != self.last.link_losses;
        self.last = stats;
        changed.then_some(stats)
    }
}

/// The session file's text: `{"session": N}`.
pub fn session_text(session: u32) -> String {
    format!("{{\"session\": {session}}}\n")
}

/// The number in a session file's text, `None` if it is not `{"session": N}`.
pub fn parse_session(text: &str) -> Option<u32> {
    text.split_once("\"session\"")
        .and_then(|(_, rest)| rest.split_once(':'))
        .map(|(_, v)| {
            v.trim_start()
                .chars()
                .take_while(|c| c.is_ascii_digit())
                .collect::<String>()
        })
        .and_then(|d| d.parse::<u32>().ok())
}

/// The `base/odometry` message for `o`.
pub fn odometry_msg(o: &OdometryState, connected: bool) -> Odometry {
    let mut flags = 0;
    if o.motors_on {
        flags |= odometry_flags::MOTORS_ON;
    }
    if connected {
        flags |= odometry_flags::CONNECTED;
    }
    Odometry {
        seq: o.seq,
        time_ns: o.time_ns,
        x_m: o.x_m,
        y_m: o.y_m,
        heading_rad: o.heading_rad,
        forward_mps: o.forward_mps,
        turn_rate_radps: o.turn_rate_radps,
        left_wheel_mps: o.left_wheel_mps,
        right_wheel_mps: o.right_wheel_mps,
        battery_v: o.battery_v,
        stall_bumpers: o.stall_bumpers,
        flags,
        session: o.session,
    }
}

/// The `base/compass` message for a heading the robot relayed (0xC0 packet).
pub fn robot_compass_msg(seq: u64, time_ns: u64, heading_deg: f64, error: i16) -> CompassHeading {
    CompassHeading {
        seq,
        time_ns,
        azimuth_deg: heading_deg.rem_euclid(360.0),
        error_bits: u32::from(error as u16),
        flags: if error == 0 { compass_flags::VALID } else { 0 },
        ..Default::default()
    }
}

/// The `base/compass` message for a reading of the TCM2 on its own port.
pub fn tcm2_compass_msg(seq: u64, r: &CompassReading) -> CompassHeading {
    CompassHeading {
        seq,
        time_ns: r.time_ns,
        azimuth_deg: r.heading_deg,
        pitch_deg: r.pitch_deg,
        roll_deg: r.roll_deg,
        error_bits: u32::from(r.error_bits),
        flags: if r.error_bits == 0 {
            compass_flags::VALID
        } else {
            0
        },
    }
}

/// Bytes as hex for logs: `fa fb 03 ...`.
pub fn hex(b: &[u8]) -> String {
    let mut s = String::with_capacity(b.len() * 3);
    for (i, x) in b.iter().enumerate() {
        if i > 0 {
            s.push(' ');
        }
        s.push_str(&format!("{x:02x}"));
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_closed_link_is_tried_every_half_second() {
        let mut p = ReopenPolicy::default();
        assert!(p.try_now(0));
        assert!(!p.try_now(REOPEN_EVERY_NS - 1));
        assert!(p.try_now(REOPEN_EVERY_NS));
        p.reopen_soon(REOPEN_EVERY_NS);
        assert!(!p.try_now(REOPEN_EVERY_NS + REOPEN_AFTER_NS - 1));
        assert!(p.try_now(REOPEN_EVERY_NS + REOPEN_AFTER_NS));
    }

    #[test]
    fn the_same_open_error_is_warned_about_once() {
        let mut p = ReopenPolicy::default();
        assert!(p.open_failed("no such device"));
        assert!(!p.open_failed("no such device"));
        assert!(p.open_failed("permission denied"));
        assert!(!p.opened(), "no outage yet: an open is news");
        assert!(p.open_failed("permission denied"), "forgotten once opened");
    }

    #[test]
    fn an_outage_warns_once_until_the_link_works_again() {
        let mut p = ReopenPolicy::default();
        assert!(p.failed());
        assert!(!p.failed());
        assert!(p.opened(), "a reopen within the outage is quiet");
        p.working();
        assert!(!p.opened());
        assert!(p.failed());
    }

    #[test]
    fn faults_are_logged_when_changed_at_most_every_five_seconds() {
        let mut log = FaultLog::new(ClientStats::default());
        let mut s = ClientStats::default();
        assert_eq!(log.check(FAULT_LOG_EVERY_NS, s), None, "nothing changed");
        s.decoder.garbage_bytes = 3;
        assert_eq!(log.check(FAULT_LOG_EVERY_NS + 1, s), None, "too soon");
        assert_eq!(log.check(2 * FAULT_LOG_EVERY_NS, s), Some(s));
        assert_eq!(log.check(3 * FAULT_LOG_EVERY_NS, s), None, "already logged");
        s.sips = 100;
        assert_eq!(
            log.check(4 * FAULT_LOG_EVERY_NS, s),
            None,
            "SIPs are no fault"
        );
        s.link_losses = 1;
        assert_eq!(log.check(5 * FAULT_LOG_EVERY_NS, s), Some(s));
    }

    #[test]
    fn the_session_text_round_trips_and_damage_is_none() {
        for n in [0, 1, 41, u32::MAX] {
            assert_eq!(parse_session(&session_text(n)), Some(n));
        }
        assert_eq!(parse_session("{\"session\":7}"), Some(7));
        assert_eq!(parse_session("{\"session\": x}"), None);
        assert_eq!(parse_session("garbage"), None);
        assert_eq!(parse_session("{\"session\": 99999999999}"), None);
    }

    #[test]
    fn compass_messages_carry_validity_and_wrap_the_heading() {
        let m = robot_compass_msg(3, 10, -90.0, 0);
        assert_eq!((m.seq, m.time_ns, m.azimuth_deg), (3, 10, 270.0));
        assert_eq!(m.flags, compass_flags::VALID);
        let m = robot_compass_msg(4, 11, 370.0, 2);
        assert_eq!((m.azimuth_deg, m.error_bits, m.flags), (10.0, 2, 0));
        let r = CompassReading {
            time_ns: 5,
            heading_deg: 12.5,
            pitch_deg: 1.0,
            roll_deg: -1.0,
            error_bits: 0,
        };
        let m = tcm2_compass_msg(9, &r);
        assert_eq!((m.seq, m.time_ns, m.azimuth_deg), (9, 5, 12.5));
        assert_eq!(
            (m.pitch_deg, m.roll_deg, m.flags),
            (1.0, -1.0, compass_flags::VALID)
        );
    }

    #[test]
    fn odometry_flags_say_motors_and_connection() {
        let o = OdometryState {
            motors_on: true,
            seq: 7,
            session: 2,
            ..Default::default()
        };
        let m = odometry_msg(&o, false);
        assert_eq!((m.seq, m.session), (7, 2));
        assert_eq!(m.flags, odometry_flags::MOTORS_ON);
        let m = odometry_msg(&OdometryState::default(), true);
        assert_eq!(m.flags, odometry_flags::CONNECTED);
    }

    #[test]
    fn hex_is_spaced_lowercase() {
        assert_eq!(hex(&[0xFA, 0xFB, 3]), "fa fb 03");
        assert_eq!(hex(&[]), "");
    }
}
