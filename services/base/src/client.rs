//! The sans-io ARCOS client: connection state machine, steering, watchdog keeping and SIP
//! odometry. Driven by [`ArcosClient::handle_bytes`], [`ArcosClient::set_steering`] and
//! [`ArcosClient::tick`]; it never touches a port or a clock itself.

use crate::params::RobotParams;
use std::collections::VecDeque;
use std::f64::consts::PI;
use vtm_proto::arcos::{
    encode, wrap_delta, ArcosDecoder, ArcosEvent, Command, DecoderStats, RobotIdentity,
    ServerPacket, Sip,
};

const MS: u64 = 1_000_000;

/// Timing and limits of the client.
#[derive(Debug, Clone, PartialEq)]
pub struct ClientConfig {
    /// How long CLOSE is given to clear a stale session before SYNC0. CLOSE is sent only when
    /// SIPs arrive while syncing (the robot is already open), as ARIA does: its bytes
    /// `FA FB 03 02 00 02` are also SYNC2, which a robot outside a session answers.
    pub close_settle_ns: u64,
    /// Wait for each SYNC echo before giving up on this attempt.
    pub sync_timeout_ns: u64,
    /// Wait for the first SIP after OPEN.
    pub open_timeout_ns: u64,
    /// After this many failed handshakes in a row on one open link, ask the I/O layer to
    /// reopen it ([`ClientEvent::ReopenLink`]): a peer may have stopped reading the socket.
    pub reopen_after_failures: u32,
    /// No SIP for this long while connected: the link is lost (reference: notice within 1 s).
    pub link_timeout_ns: u64,
    /// VEL/RVEL are re-sent at least this often while steering (reference: 500 ms).
    pub resend_ns: u64,
    /// PULSE this often when idle.
    pub pulse_ns: u64,
    /// Steering older than this stops the robot (E-STOP), so that it is still within 0.6 s of
    /// the last command.
    pub steering_timeout_ns: u64,
    /// Reconnect backoff: first delay and cap.
    pub backoff_initial_ns: u64,
    pub backoff_max_ns: u64,
    /// Optional HOSTBAUD code to switch to after connecting (2 = 38400); `None` stays at 9600.
    pub host_baud_code: Option<u8>,
    /// Revert to 9600 if no SIP arrives within this long after HOSTBAUD.
    pub baud_fallback_ns: u64,
    /// Ask the robot for its compass (TCM2 command 3: continuous 0xC0 packets) after OPEN;
    /// they come out as [`ClientEvent::RobotCompass`].
    pub robot_compass: bool,
    /// Caps below the robot's own limits, m/s and rad/s.
    pub max_forward_mps: f64,
    pub max_turn_radps: f64,
}

impl Default for ClientConfig {
    fn default() -> Self {
        ClientConfig {
            close_settle_ns: 100 * MS,
            sync_timeout_ns: 400 * MS,
            open_timeout_ns: 1000 * MS,
            reopen_after_failures: 3,
            link_timeout_ns: 800 * MS,
            resend_ns: 200 * MS,
            pulse_ns: 500 * MS,
            steering_timeout_ns: 300 * MS,
            backoff_initial_ns: 100 * MS,
            backoff_max_ns: 800 * MS,
            host_baud_code: None,
            baud_fallback_ns: 900 * MS,
            robot_compass: false,
            max_forward_mps: 1.2,
            max_turn_radps: 300f64.to_radians(),
        }
    }
}

/// Baud rate of a HOSTBAUD code.
pub fn baud_of_code(code: u8) -> Option<u32> {
    match code {
        0 => Some(9600),
        1 => Some(19200),
        2 => Some(38400),
        3 => Some(57600),
        4 => Some(115200),
        _ => None,
    }
}

/// Where the connection is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LinkPhase {
    /// CLOSE sent, letting a stale session die.
    Closing,
    /// SYNC`n` sent, waiting for its echo.
    Syncing(u8),
    /// OPEN and ENABLE 1 sent, waiting for the first SIP.
    Opening,
    /// SIPs flowing.
    Connected,
    /// HOSTBAUD sent, waiting for a SIP at the new rate.
    SwitchingBaud,
    /// Waiting before the next attempt.
    Backoff,
    /// Shut down (ENABLE 0, CLOSE sent); nothing more is sent.
    Closed,
}

impl LinkPhase {
    /// A short name for logs.
    pub fn name(&self) -> &'static str {
        match self {
            LinkPhase::Closing => "closing a stale session",
            LinkPhase::Syncing(0) => "waiting for the SYNC0 echo",
            LinkPhase::Syncing(1) => "waiting for the SYNC1 echo",
            LinkPhase::Syncing(_) => "waiting for the SYNC2 echo",
            LinkPhase::Opening => "waiting for the first SIP after OPEN",
            LinkPhase::Connected => "connected",
            LinkPhase::SwitchingBaud => "switching baud",
            LinkPhase::Backoff => "backing off",
            LinkPhase::Closed => "closed",
        }
    }
}

/// Most bytes of one handshake attempt kept for the failure report.
pub const HANDSHAKE_LOG_BYTES: usize = 96;

/// Why a handshake attempt failed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum HandshakeFailure {
    /// No answer in time.
    Timeout,
    /// An echo out of sequence (the attempt restarts at SYNC0).
    OutOfSequence,
}

/// Odometry accumulated from SIPs (odometry frame: x forward at connection, y left).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct OdometryState {
    /// Connection session (1 for the first); the pose restarts at the first SIP of each.
    pub session: u32,
    /// SIPs in this session.
    pub seq: u64,
    /// Time of the SIP (injected clock).
    pub time_ns: u64,
    pub x_m: f64,
    pub y_m: f64,
    /// CCW from the odometry x axis, `(-pi, pi]`.
    pub heading_rad: f64,
    pub forward_mps: f64,
    pub turn_rate_radps: f64,
    pub left_wheel_mps: f64,
    pub right_wheel_mps: f64,
    pub battery_v: f64,
    pub stall_bumpers: u16,
    pub motors_on: bool,
    pub moving: bool,
    /// SIP COMPASS byte × 2 degrees (meaningful only with TCM2 mode 1).
    pub compass_deg: f64,
}

/// What the client reports to its I/O layer and to the publishers.
#[derive(Debug, Clone, PartialEq)]
pub enum ClientEvent {
    /// A session started.
    Connected {
        session: u32,
        identity: RobotIdentity,
        params: RobotParams,
    },
    /// One SIP's worth of odometry.
    Odometry(OdometryState),
    /// The compass through the robot's 0xC0 packet, degrees.
    RobotCompass { heading_deg: f64, error: i16 },
    /// No SIP for the link timeout (or the I/O layer reported the link down).
    LinkLost { session: u32 },
    /// The I/O layer must change the serial baud rate now (after sending pending bytes).
    SetBaud(u32),
    /// The steering timeout stopped the robot.
    SteeringTimeout,
    /// A handshake attempt failed in `phase`; `received` holds the bytes received during the
    /// attempt (the last [`HANDSHAKE_LOG_BYTES`] of them), `failures` the count in a row.
    HandshakeFailed {
        phase: LinkPhase,
        why: HandshakeFailure,
        received: Vec<u8>,
        failures: u32,
    },
    /// `failures` handshakes failed in a row: the I/O layer must close the link and open it
    /// again (TCP reconnect, serial port reopened), then call [`ArcosClient::link_up`].
    ReopenLink { failures: u32 },
    /// Shutdown finished: ENABLE 0 and CLOSE were queued.
    Closed,
}

/// Counters.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct ClientStats {
    pub decoder: DecoderStats,
    pub sips: u64,
    pub sessions: u32,
    pub link_losses: u64,
    pub sync_restarts: u64,
    pub sync_timeouts: u64,
    pub stale_session_closes: u64,
    pub steering_timeouts: u64,
    /// VEL/RVEL pairs sent from steering (changed, or re-sent).
    pub motion_commands: u64,
    pub baud_fallbacks: u64,
    pub handshake_failures: u64,
    pub link_reopens: u64,
}

/// The ARCOS client state machine.
#[derive(Debug)]
pub struct ArcosClient {
    cfg: ClientConfig,
    dec: ArcosDecoder,
    out: Vec<u8>,
    events: VecDeque<ClientEvent>,
    phase: LinkPhase,
    phase_since_ns: u64,
    started: bool,
    backoff_ns: u64,
    identity: Option<RobotIdentity>,
    params: RobotParams,
    session: u32,
    odo: OdometryState,
    last_raw: Option<(u16, u16)>,
    last_sip_ns: u64,
    // steering
    steering: Option<(f64, f64)>,
    last_steer_ns: u64,
    sent_vw: Option<(i16, i16)>,
    last_motion_tx_ns: u64,
    last_pulse_ns: u64,
    last_enable_ns: u64,
    baud_tried: bool,
    /// Bytes received during the current handshake attempt (bounded).
    attempt_rx: Vec<u8>,
    /// Failed handshakes in a row on this link.
    failures: u32,
    /// Waiting for the I/O layer to reopen the link.
    awaiting_reopen: bool,
    stats: ClientStats,
}

impl ArcosClient {
    pub fn new(cfg: ClientConfig) -> Self {
        let backoff = cfg.backoff_initial_ns;
        ArcosClient {
            cfg,
            dec: ArcosDecoder::new(),
            out: Vec::new(),
            events: VecDeque::new(),
            phase: LinkPhase::Backoff,
            phase_since_ns: 0,
            started: false,
            backoff_ns: backoff,
            identity: None,
            params: RobotParams::for_subclass("p3at-sh"),
            session: 0,
            odo: OdometryState::default(),
            last_raw: None,
            last_sip_ns: 0,
            steering: None,
            last_steer_ns: 0,
            sent_vw: None,
            last_motion_tx_ns: 0,
            last_pulse_ns: 0,
            last_enable_ns: 0,
            baud_tried: false,
            attempt_rx: Vec::new(),
            failures: 0,
            awaiting_reopen: false,
            stats: ClientStats::default(),
        }
    }

    pub fn config(&self) -> &ClientConfig {
        &self.cfg
    }
    pub fn phase(&self) -> LinkPhase {
        self.phase
    }
    pub fn is_connected(&self) -> bool {
        matches!(self.phase, LinkPhase::Connected | LinkPhase::SwitchingBaud)
    }
    pub fn session(&self) -> u32 {
        self.session
    }
    /// Sets the last session number (e.g. persisted by a previous run of the process): the
    /// next connection is `last + 1`, so a consumer sees every session change.
    pub fn set_last_session(&mut self, last: u32) {
        self.session = last;
    }
    pub fn identity(&self) -> Option<&RobotIdentity> {
        self.identity.as_ref()
    }
    pub fn params(&self) -> &RobotParams {
        &self.params
    }
    /// The latest odometry.
    pub fn odometry(&self) -> &OdometryState {
        &self.odo
    }
    pub fn stats(&self) -> ClientStats {
        let mut s = self.stats;
        s.decoder = self.dec.stats();
        s.sessions = self.session;
        s
    }
    /// Next queued event.
    pub fn poll_event(&mut self) -> Option<ClientEvent> {
        self.events.pop_front()
    }

    fn send(&mut self, c: &Command) {
        encode(c, &mut self.out);
    }

    fn enter(&mut self, p: LinkPhase, now_ns: u64) {
        self.phase = p;
        self.phase_since_ns = now_ns;
    }

    /// Starts a handshake: SYNC0 at once, or first CLOSE when SIPs showed the robot is
    /// already open (`close_first`). Never a bare CLOSE otherwise: its bytes are SYNC2's.
    fn start_attempt(&mut self, now_ns: u64, close_first: bool) {
        self.dec.reset();
        self.attempt_rx.clear();
        if close_first {
            self.send(&Command::Close);
            self.enter(LinkPhase::Closing, now_ns);
        } else {
            self.send(&Command::Sync0);
            self.enter(LinkPhase::Syncing(0), now_ns);
        }
    }

    /// Records a failed attempt; returns true when the link must be reopened.
    fn handshake_failed(&mut self, why: HandshakeFailure) -> bool {
        self.failures += 1;
        self.stats.handshake_failures += 1;
        self.events.push_back(ClientEvent::HandshakeFailed {
            phase: self.phase,
            why,
            received: std::mem::take(&mut self.attempt_rx),
            failures: self.failures,
        });
        if self.failures >= self.cfg.reopen_after_failures.max(1) {
            self.stats.link_reopens += 1;
            self.events.push_back(ClientEvent::ReopenLink {
                failures: self.failures,
            });
            self.awaiting_reopen = true;
            self.enter(LinkPhase::Backoff, self.phase_since_ns);
            true
        } else {
            false
        }
    }

    fn go_backoff(&mut self, now_ns: u64) {
        self.enter(LinkPhase::Backoff, now_ns);
    }

    fn lose_link(&mut self, now_ns: u64) {
        if self.is_connected() {
            self.stats.link_losses += 1;
            self.events.push_back(ClientEvent::LinkLost {
                session: self.session,
            });
        }
        self.sent_vw = None;
        self.backoff_ns = self.cfg.backoff_initial_ns;
        self.go_backoff(now_ns);
    }

    /// The I/O layer lost the link (EOF, write error): treated like missing SIPs.
    pub fn link_down(&mut self, now_ns: u64) {
        if self.phase != LinkPhase::Closed {
            self.lose_link(now_ns);
        }
    }

    /// The I/O layer (re)opened the link: start a handshake now.
    pub fn link_up(&mut self, now_ns: u64) {
        self.failures = 0;
        self.awaiting_reopen = false;
        if self.phase != LinkPhase::Closed && !self.is_connected() {
            self.started = true;
            self.start_attempt(now_ns, false);
        }
    }

    /// Steering in m/s and rad/s (CCW positive); clamped to the robot's and the config's limits.
    pub fn set_steering(&mut self, forward_mps: f64, turn_radps: f64, now_ns: u64) {
        let vmax = self
            .cfg
            .max_forward_mps
            .min(self.params.max_velocity_mmps / 1000.0);
        let wmax = self
            .cfg
            .max_turn_radps
            .min(self.params.max_rot_velocity_degps.to_radians());
        let v = if forward_mps.is_finite() {
            forward_mps.clamp(-vmax, vmax)
        } else {
            0.0
        };
        let w = if turn_radps.is_finite() {
            turn_radps.clamp(-wmax, wmax)
        } else {
            0.0
        };
        self.steering = Some((v, w));
        self.last_steer_ns = now_ns;
    }

    /// Explicit stop: VEL 0, RVEL 0 and STOP; steering is cleared.
    pub fn stop(&mut self, now_ns: u64) {
        self.steering = None;
        if self.is_connected() {
            self.send(&Command::Vel(0));
            self.send(&Command::RVel(0));
            self.send(&Command::Stop);
            self.sent_vw = Some((0, 0));
            self.last_motion_tx_ns = now_ns;
        }
    }

    /// Emergency stop at maximum deceleration; steering is cleared.
    pub fn estop(&mut self, now_ns: u64) {
        self.steering = None;
        if self.is_connected() {
            self.send(&Command::EStop);
            self.sent_vw = Some((0, 0));
            self.last_motion_tx_ns = now_ns;
        }
    }

    /// Shutdown: STOP, ENABLE 0, CLOSE; the client is then closed for good.
    pub fn shutdown(&mut self, _now_ns: u64) {
        if self.phase == LinkPhase::Closed {
            return;
        }
        self.steering = None;
        self.send(&Command::Stop);
        self.send(&Command::Enable(false));
        self.send(&Command::Close);
        self.phase = LinkPhase::Closed;
        self.events.push_back(ClientEvent::Closed);
    }

    /// Bytes received from the robot at `now_ns`.
    pub fn handle_bytes(&mut self, bytes: &[u8], now_ns: u64) {
        if !self.is_connected() && self.phase != LinkPhase::Closed {
            self.attempt_rx.extend_from_slice(bytes);
            let n = self.attempt_rx.len();
            if n > HANDSHAKE_LOG_BYTES {
                self.attempt_rx.drain(..n - HANDSHAKE_LOG_BYTES);
            }
        }
        let mut pkts = Vec::new();
        for ev in self.dec.consume(bytes) {
            if let ArcosEvent::Packet(p) = ev {
                pkts.push(p);
            }
        }
        for p in pkts {
            let sp = ServerPacket::parse(&p);
            self.handle_packet(sp, now_ns);
        }
    }

    fn handle_packet(&mut self, p: ServerPacket, now_ns: u64) {
        match (self.phase, p) {
            (LinkPhase::Closed, _) => {}
            (LinkPhase::Syncing(step), ServerPacket::SyncEcho(i)) if i == step && i < 2 => {
                let next = step + 1;
                self.send(if next == 1 {
                    &Command::Sync1
                } else {
                    &Command::Sync2
                });
                self.enter(LinkPhase::Syncing(next), now_ns);
            }
            (LinkPhase::Syncing(2), ServerPacket::Sync2(id)) => {
                self.params = RobotParams::for_subclass(&id.subclass);
                self.identity = Some(id);
                self.send(&Command::Open);
                self.send(&Command::Enable(true));
                if self.cfg.robot_compass {
                    self.send(&Command::Tcm2(3));
                }
                self.last_enable_ns = now_ns;
                self.enter(LinkPhase::Opening, now_ns);
            }
            (LinkPhase::Syncing(_), ServerPacket::Sip(_)) => {
                // The robot is already open: close it and retry (as ARIA does).
                self.stats.stale_session_closes += 1;
                self.start_attempt(now_ns, true);
            }
            (LinkPhase::Syncing(_), ServerPacket::SyncEcho(_) | ServerPacket::Sync2(_)) => {
                // Out of sequence: restart at SYNC0.
                self.stats.sync_restarts += 1;
                if !self.handshake_failed(HandshakeFailure::OutOfSequence) {
                    self.start_attempt(now_ns, false);
                }
            }
            (LinkPhase::Opening, ServerPacket::Sip(s)) => {
                self.session = self.session.wrapping_add(1).max(1);
                self.failures = 0;
                self.attempt_rx.clear();
                self.backoff_ns = self.cfg.backoff_initial_ns;
                self.last_raw = None;
                self.odo = OdometryState {
                    session: self.session,
                    ..Default::default()
                };
                self.sent_vw = None;
                self.enter(LinkPhase::Connected, now_ns);
                self.events.push_back(ClientEvent::Connected {
                    session: self.session,
                    identity: self.identity.clone().unwrap_or_default(),
                    params: self.params.clone(),
                });
                self.on_sip(&s, now_ns);
                if let (Some(code), false) = (self.cfg.host_baud_code, self.baud_tried) {
                    if let Some(baud) = baud_of_code(code).filter(|_| code != 0) {
                        self.baud_tried = true;
                        self.send(&Command::HostBaud(code));
                        self.events.push_back(ClientEvent::SetBaud(baud));
                        self.enter(LinkPhase::SwitchingBaud, now_ns);
                    }
                }
            }
            (LinkPhase::SwitchingBaud, ServerPacket::Sip(s)) => {
                self.on_sip(&s, now_ns);
                if now_ns.saturating_sub(self.phase_since_ns) >= 150 * MS {
                    self.enter(LinkPhase::Connected, now_ns);
                }
            }
            (LinkPhase::Connected, ServerPacket::Sip(s)) => self.on_sip(&s, now_ns),
            (LinkPhase::Connected | LinkPhase::SwitchingBaud, ServerPacket::Tcm2(t)) => {
                self.events.push_back(ClientEvent::RobotCompass {
                    heading_deg: t.heading_deg(),
                    error: t.error,
                });
            }
            _ => {}
        }
    }

    fn on_sip(&mut self, s: &Sip, now_ns: u64) {
        let p = &self.params;
        let conv = p.dist_conv_factor / 1000.0;
        match self.last_raw {
            None => {
                let sx = |r: u16| {
                    let v = i32::from(r & 0x7FFF);
                    if v >= 0x4000 {
                        v - 0x8000
                    } else {
                        v
                    }
                };
                self.odo.x_m = f64::from(sx(s.x_raw)) * conv;
                self.odo.y_m = f64::from(sx(s.y_raw)) * conv;
            }
            Some((lx, ly)) => {
                self.odo.x_m += f64::from(wrap_delta(s.x_raw, lx)) * conv;
                self.odo.y_m += f64::from(wrap_delta(s.y_raw, ly)) * conv;
            }
        }
        self.last_raw = Some((s.x_raw, s.y_raw));
        let th = f64::from(s.th_raw) * p.angle_conv_factor;
        self.odo.heading_rad = (th + PI).rem_euclid(2.0 * PI) - PI;
        let l = f64::from(s.left_vel) * p.vel_conv_factor / 1000.0;
        let r = f64::from(s.right_vel) * p.vel_conv_factor / 1000.0;
        self.odo.left_wheel_mps = l;
        self.odo.right_wheel_mps = r;
        self.odo.forward_mps = (l + r) / 2.0;
        self.odo.turn_rate_radps = match s.tail.rot_vel {
            Some(rv) => (f64::from(rv) / 10.0).to_radians(),
            None => (r - l) * 1000.0 / 2.0 * p.diff_conv_factor,
        };
        // Both are tenths of a volt (ARIA: getRealBatteryVoltage() = BATTERYX10 × 0.1,
        // getBatteryVoltage() = byte 10 × 0.1); the 16-bit one has more range.
        self.odo.battery_v = match s.tail.battery_x10 {
            Some(b) if b > 0 => f64::from(b) / 10.0,
            _ => f64::from(s.battery) / 10.0,
        };
        self.odo.stall_bumpers = s.stall_bumpers;
        self.odo.motors_on = s.motors_on();
        self.odo.moving = s.moving;
        self.odo.compass_deg = f64::from(s.compass) * 2.0;
        self.odo.seq += 1;
        self.odo.time_ns = now_ns;
        self.last_sip_ns = now_ns;
        self.stats.sips += 1;
        self.events.push_back(ClientEvent::Odometry(self.odo));
    }

    /// Advances timers at `now_ns`; returns the bytes to write to the robot.
    pub fn tick(&mut self, now_ns: u64) -> Vec<u8> {
        if !self.started {
            self.started = true;
            self.start_attempt(now_ns, false);
        }
        let in_phase = now_ns.saturating_sub(self.phase_since_ns);
        match self.phase {
            LinkPhase::Closed => {}
            LinkPhase::Backoff => {
                if !self.awaiting_reopen && in_phase >= self.backoff_ns {
                    self.backoff_ns = (self.backoff_ns * 2).min(self.cfg.backoff_max_ns);
                    self.start_attempt(now_ns, false);
                }
            }
            LinkPhase::Closing => {
                if in_phase >= self.cfg.close_settle_ns {
                    self.dec.reset();
                    self.send(&Command::Sync0);
                    self.enter(LinkPhase::Syncing(0), now_ns);
                }
            }
            LinkPhase::Syncing(_) => {
                if in_phase >= self.cfg.sync_timeout_ns {
                    self.stats.sync_timeouts += 1;
                    if !self.handshake_failed(HandshakeFailure::Timeout) {
                        self.go_backoff(now_ns);
                    }
                }
            }
            LinkPhase::Opening => {
                if in_phase >= self.cfg.open_timeout_ns
                    && !self.handshake_failed(HandshakeFailure::Timeout)
                {
                    self.go_backoff(now_ns);
                }
            }
            LinkPhase::SwitchingBaud => {
                let last = self.last_sip_ns.max(self.phase_since_ns);
                if now_ns.saturating_sub(last) >= self.cfg.baud_fallback_ns {
                    self.stats.baud_fallbacks += 1;
                    self.events.push_back(ClientEvent::SetBaud(9600));
                    self.lose_link(now_ns);
                }
                self.drive(now_ns);
            }
            LinkPhase::Connected => {
                if now_ns.saturating_sub(self.last_sip_ns) >= self.cfg.link_timeout_ns {
                    self.lose_link(now_ns);
                } else {
                    self.drive(now_ns);
                }
            }
        }
        std::mem::take(&mut self.out)
    }

    fn drive(&mut self, now_ns: u64) {
        if let Some((v, w)) = self.steering {
            if now_ns.saturating_sub(self.last_steer_ns) >= self.cfg.steering_timeout_ns {
                self.stats.steering_timeouts += 1;
                self.events.push_back(ClientEvent::SteeringTimeout);
                self.estop(now_ns);
                return;
            }
            let vc = (v * 1000.0).round() as i16;
            let wc = w.to_degrees().round() as i16;
            let changed = self.sent_vw != Some((vc, wc));
            if changed || now_ns.saturating_sub(self.last_motion_tx_ns) >= self.cfg.resend_ns {
                self.send(&Command::Vel(vc));
                self.send(&Command::RVel(wc));
                self.stats.motion_commands += 1;
                self.sent_vw = Some((vc, wc));
                self.last_motion_tx_ns = now_ns;
            }
            if !self.odo.motors_on && now_ns.saturating_sub(self.last_enable_ns) >= 1000 * MS {
                self.send(&Command::Enable(true));
                self.last_enable_ns = now_ns;
            }
        } else if now_ns.saturating_sub(self.last_pulse_ns.max(self.last_motion_tx_ns))
            >= self.cfg.pulse_ns
        {
            self.send(&Command::Pulse);
            self.last_pulse_ns = now_ns;
        }
    }
}
