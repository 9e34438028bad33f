//! The sans-io TCM2 compass client: init sequence, word parsing, silence detection.

use std::collections::VecDeque;
use vtm_proto::tcm2::{OutputFormat, Tcm2Command, Tcm2Event, Tcm2Parser, Tcm2Stats};

const MS: u64 = 1_000_000;

/// One compass reading.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct CompassReading {
    pub time_ns: u64,
    /// Degrees clockwise from magnetic north, `[0, 360)`.
    pub heading_deg: f64,
    pub pitch_deg: f64,
    pub roll_deg: f64,
    /// Error bits of the word's `E` field (0 if none).
    pub error_bits: u16,
}

/// What the compass client reports.
#[derive(Debug, Clone, PartialEq)]
pub enum CompassEvent {
    Reading(CompassReading),
    /// No word for the silence timeout; the init sequence is re-sent.
    Silent,
    /// The compass answered a command with `:E<code>`.
    CommandError(u16),
}

/// Timing of the compass client.
#[derive(Debug, Clone, PartialEq)]
pub struct Tcm2ClientConfig {
    /// No word for this long: silence.
    pub silence_ns: u64,
    /// Pause between `h` and the rest of the init sequence.
    pub halt_settle_ns: u64,
}

impl Default for Tcm2ClientConfig {
    fn default() -> Self {
        Tcm2ClientConfig {
            silence_ns: 1000 * MS,
            halt_settle_ns: 100 * MS,
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Phase {
    Start,
    Halted(u64),
    Running(u64),
}

/// The TCM2 client.
#[derive(Debug)]
pub struct Tcm2Client {
    cfg: Tcm2ClientConfig,
    parser: Tcm2Parser,
    phase: Phase,
    last_word_ns: Option<u64>,
    silent_reported: bool,
    events: VecDeque<CompassEvent>,
    readings: u64,
    inits: u64,
}

impl Tcm2Client {
    pub fn new(cfg: Tcm2ClientConfig) -> Self {
        Tcm2Client {
            cfg,
            parser: Tcm2Parser::new(),
            phase: Phase::Start,
            last_word_ns: None,
            silent_reported: false,
            events: VecDeque::new(),
            readings: 0,
            inits: 0,
        }
    }

    pub fn parser_stats(&self) -> Tcm2Stats {
        self.parser.stats()
    }
    pub fn readings(&self) -> u64 {
        self.readings
    }
    /// How many times the init sequence was sent.
    pub fn inits(&self) -> u64 {
        self.inits
    }
    pub fn poll_event(&mut self) -> Option<CompassEvent> {
        self.events.pop_front()
    }

    /// Bytes from the compass.
    pub fn handle_bytes(&mut self, bytes: &[u8], now_ns: u64) {
        for ev in self.parser.consume(bytes) {
            match ev {
                Tcm2Event::Standard(r) => {
                    if let Some(h) = r.heading_deg {
                        self.readings += 1;
                        self.last_word_ns = Some(now_ns);
                        self.silent_reported = false;
                        self.events.push_back(CompassEvent::Reading(CompassReading {
                            time_ns: now_ns,
                            heading_deg: h.rem_euclid(360.0),
                            pitch_deg: r.pitch_deg.unwrap_or(0.0),
                            roll_deg: r.roll_deg.unwrap_or(0.0),
                            error_bits: r.error.unwrap_or(0),
                        }));
                    }
                }
                Tcm2Event::Nmea { heading_deg } => {
                    self.readings += 1;
                    self.last_word_ns = Some(now_ns);
                    self.silent_reported = false;
                    self.events.push_back(CompassEvent::Reading(CompassReading {
                        time_ns: now_ns,
                        heading_deg: heading_deg.rem_euclid(360.0),
                        ..Default::default()
                    }));
                }
                Tcm2Event::Error(code) => self.events.push_back(CompassEvent::CommandError(code)),
                Tcm2Event::Ok | Tcm2Event::Fault { .. } => {}
            }
        }
    }

    /// Advances timers; returns bytes to send to the compass.
    pub fn tick(&mut self, now_ns: u64) -> Vec<u8> {
        let mut out = Vec::new();
        match self.phase {
            Phase::Start => {
                Tcm2Command::Halt.encode(&mut out);
                self.inits += 1;
                self.phase = Phase::Halted(now_ns);
            }
            Phase::Halted(t) if now_ns.saturating_sub(t) >= self.cfg.halt_settle_ns => {
                for c in [
                    Tcm2Command::OutputFormat(OutputFormat::Standard),
                    Tcm2Command::EnableField {
                        field: 'c',
                        on: true,
                    },
                    Tcm2Command::EnableField {
                        field: 'p',
                        on: true,
                    },
                    Tcm2Command::EnableField {
                        field: 'r',
                        on: true,
                    },
                    Tcm2Command::Go,
                ] {
                    c.encode(&mut out);
                }
                self.phase = Phase::Running(now_ns);
            }
            Phase::Running(t) => {
                let last = self.last_word_ns.unwrap_or(t).max(t);
                if now_ns.saturating_sub(last) >= self.cfg.silence_ns {
                    if !self.silent_reported {
                        self.events.push_back(CompassEvent::Silent);
                        self.silent_reported = true;
                    }
                    self.phase = Phase::Start;
                }
            }
            Phase::Halted(_) => {}
        }
        out
    }
}
