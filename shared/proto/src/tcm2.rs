//! PNI TCM2 compass: output words (compass → host) and commands (host → compass).
//!
//! Standard word: `$C<hdg>P<pitch>R<roll>X<Bx>Y<By>Z<Bz>T<temp>[E<xxx>]*<cs>\r\n`, NMEA word
//! `$HCHDM,<hdg>,M*<cs>\r\n`; the checksum is the XOR of the bytes between `$` and `*`, two hex
//! digits. Replies to commands are `:` (ok) or `:E<code>`.

use crate::error::{ProtoError, ProtoErrorKind};
use std::fmt::Write as _;

/// Longest line kept by the parsers; longer input is dropped and counted.
pub const MAX_LINE: usize = 96;

/// Error bits of the `E` field and of `:E` replies (hexadecimal codes of the manual).
pub mod error_bits {
    pub const INCLINOMETER_RANGE: u16 = 0x002;
    pub const MAGNETOMETER_RANGE: u16 = 0x004;
    pub const INVALID_COMMAND: u16 = 0x010;
    pub const INVALID_PARAMETER: u16 = 0x040;
    pub const EEPROM_A: u16 = 0x400;
    pub const EEPROM_B: u16 = 0x800;
}

/// The fields of one standard output word; a field is `None` when it was not enabled.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Tcm2Reading {
    /// Degrees clockwise from magnetic north, `[0, 360)`.
    pub heading_deg: Option<f64>,
    pub pitch_deg: Option<f64>,
    pub roll_deg: Option<f64>,
    pub bx_ut: Option<f64>,
    pub by_ut: Option<f64>,
    pub bz_ut: Option<f64>,
    pub temp_c: Option<f64>,
    /// Error bits ([`error_bits`]), present only on error.
    pub error: Option<u16>,
}

/// Why compass bytes were dropped.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Tcm2FaultKind {
    /// A word whose checksum did not match.
    BadChecksum,
    /// A line that is not a word or reply (missing `*`, unknown field, bad number).
    Malformed,
    /// A line longer than [`MAX_LINE`].
    Overlong,
    /// A word cut short by the start of the next one.
    Truncated,
}

/// Something [`Tcm2Parser`] yields.
#[derive(Debug, Clone, PartialEq)]
pub enum Tcm2Event {
    Standard(Tcm2Reading),
    /// `$HCHDM` heading.
    Nmea {
        heading_deg: f64,
    },
    /// `:` reply.
    Ok,
    /// `:E<code>` reply.
    Error(u16),
    Fault {
        kind: Tcm2FaultKind,
        bytes: usize,
    },
}

/// Counters kept by [`Tcm2Parser`].
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Tcm2Stats {
    pub words: u64,
    pub bad_checksums: u64,
    pub malformed: u64,
    pub overlong: u64,
    pub truncated: u64,
}

/// XOR of `bytes`.
pub fn xor_checksum(bytes: &[u8]) -> u8 {
    bytes.iter().fold(0, |a, b| a ^ b)
}

fn push_word(body: &str, out: &mut String) {
    let cs = xor_checksum(body.as_bytes());
    let _ = write!(out, "${body}*{cs:02X}\r\n");
}

/// Formats a standard output word (fields in the order C P R X Y Z T E) with its checksum and CR LF.
pub fn format_standard(r: &Tcm2Reading) -> String {
    let mut body = String::with_capacity(64);
    let f = |b: &mut String, tag: char, v: Option<f64>, dec: usize| {
        if let Some(v) = v {
            let _ = write!(b, "{tag}{v:.dec$}");
        }
    };
    f(&mut body, 'C', r.heading_deg, 1);
    f(&mut body, 'P', r.pitch_deg, 1);
    f(&mut body, 'R', r.roll_deg, 1);
    f(&mut body, 'X', r.bx_ut, 2);
    f(&mut body, 'Y', r.by_ut, 2);
    f(&mut body, 'Z', r.bz_ut, 2);
    f(&mut body, 'T', r.temp_c, 1);
    if let Some(e) = r.error {
        let _ = write!(body, "E{:03X}", e & 0xFFF);
    }
    let mut out = String::with_capacity(body.len() + 6);
    push_word(&body, &mut out);
    out
}

/// Formats an NMEA heading word `$HCHDM,<hdg>,M*cs\r\n`.
pub fn format_nmea(heading_deg: f64) -> String {
    let mut out = String::new();
    push_word(&format!("HCHDM,{heading_deg:.1},M"), &mut out);
    out
}

fn malformed(msg: String) -> ProtoError {
    ProtoError::new(ProtoErrorKind::Malformed, msg)
}

/// Parses one word line (starting with `$`, without CR LF).
pub fn parse_word(line: &[u8]) -> Result<Tcm2Event, ProtoError> {
    // ASCII only: the field scanner below slices the text at byte positions.
    if !line.is_ascii() {
        return Err(malformed(format!(
            "TCM2 word {:?} is not ASCII",
            String::from_utf8_lossy(line)
        )));
    }
    let text =
        std::str::from_utf8(line).map_err(|_| malformed("TCM2 word is not ASCII".to_string()))?;
    let body_cs = text
        .strip_prefix('$')
        .ok_or_else(|| malformed(format!("TCM2 word {text:?} does not start with '$'")))?;
    let (body, cs) = body_cs
        .rsplit_once('*')
        .ok_or_else(|| malformed(format!("TCM2 word {text:?} has no '*' checksum")))?;
    let want = u8::from_str_radix(cs, 16)
        .ok()
        .filter(|_| cs.len() == 2)
        .ok_or_else(|| {
            malformed(format!(
                "TCM2 word {text:?}: checksum {cs:?} is not 2 hex digits"
            ))
        })?;
    let got = xor_checksum(body.as_bytes());
    if got != want {
        return Err(ProtoError::new(
            ProtoErrorKind::BadChecksum,
            format!("TCM2 word {text:?}: checksum {want:02X} sent, {got:02X} computed"),
        ));
    }
    if let Some(rest) = body.strip_prefix("HCHDM,") {
        let hdg = rest
            .split(',')
            .next()
            .and_then(|h| h.parse::<f64>().ok())
            .filter(|h| h.is_finite())
            .ok_or_else(|| malformed(format!("NMEA word {text:?}: bad heading")))?;
        return Ok(Tcm2Event::Nmea { heading_deg: hdg });
    }
    let mut r = Tcm2Reading::default();
    let b = body.as_bytes();
    let mut i = 0;
    while i < b.len() {
        let tag = b[i];
        i += 1;
        let start = i;
        if tag == b'E' {
            while i < b.len() && b[i].is_ascii_hexdigit() {
                i += 1;
            }
            let code = u16::from_str_radix(&body[start..i], 16)
                .map_err(|_| malformed(format!("TCM2 word {text:?}: bad E field")))?;
            r.error = Some(code);
            continue;
        }
        while i < b.len() && matches!(b[i], b'0'..=b'9' | b'.' | b'-' | b'+') {
            i += 1;
        }
        let v = body[start..i]
            .parse::<f64>()
            .ok()
            .filter(|v| v.is_finite())
            .ok_or_else(|| {
                malformed(format!(
                    "TCM2 word {text:?}: field '{}' has no number",
                    tag as char
                ))
            })?;
        let slot = match tag {
            b'C' => &mut r.heading_deg,
            b'P' => &mut r.pitch_deg,
            b'R' => &mut r.roll_deg,
            b'X' => &mut r.bx_ut,
            b'Y' => &mut r.by_ut,
            b'Z' => &mut r.bz_ut,
            b'T' => &mut r.temp_c,
            _ => {
                return Err(malformed(format!(
                    "TCM2 word {text:?}: unknown field '{}'",
                    tag as char
                )))
            }
        };
        *slot = Some(v);
    }
    Ok(Tcm2Event::Standard(r))
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
enum LineState {
    #[default]
    Idle,
    Word,
    Colon,
    ColonE,
    Skipping,
}

/// Streaming parser of compass output. Bounded: at most [`MAX_LINE`] bytes are kept.
#[derive(Debug, Clone, Default)]
pub struct Tcm2Parser {
    buf: Vec<u8>,
    state: LineState,
    skipped: usize,
    stats: Tcm2Stats,
}

impl Tcm2Parser {
    pub fn new() -> Self {
        Self::default()
    }

    pub fn stats(&self) -> Tcm2Stats {
        self.stats
    }

    /// Bytes currently buffered (always `<= MAX_LINE`).
    pub fn buffered(&self) -> usize {
        self.buf.len()
    }

    /// Feeds `bytes`, returning the events they complete.
    pub fn consume(&mut self, bytes: &[u8]) -> Vec<Tcm2Event> {
        let mut out = Vec::new();
        for &b in bytes {
            self.byte(b, &mut out);
        }
        out
    }

    fn finish_word(&mut self, out: &mut Vec<Tcm2Event>) {
        let n = self.buf.len();
        match parse_word(&self.buf) {
            Ok(ev) => {
                self.stats.words += 1;
                out.push(ev);
            }
            Err(e) => {
                let kind = if e.kind == ProtoErrorKind::BadChecksum {
                    self.stats.bad_checksums += 1;
                    Tcm2FaultKind::BadChecksum
                } else {
                    self.stats.malformed += 1;
                    Tcm2FaultKind::Malformed
                };
                out.push(Tcm2Event::Fault { kind, bytes: n });
            }
        }
        self.buf.clear();
        self.state = LineState::Idle;
    }

    fn finish_error(&mut self, out: &mut Vec<Tcm2Event>) {
        let code = std::str::from_utf8(&self.buf[2..])
            .ok()
            .and_then(|s| u16::from_str_radix(s, 16).ok());
        match code {
            Some(c) => out.push(Tcm2Event::Error(c)),
            None => {
                self.stats.malformed += 1;
                out.push(Tcm2Event::Fault {
                    kind: Tcm2FaultKind::Malformed,
                    bytes: self.buf.len(),
                });
            }
        }
        self.buf.clear();
        self.state = LineState::Idle;
    }

    fn byte(&mut self, b: u8, out: &mut Vec<Tcm2Event>) {
        match self.state {
            LineState::Idle => match b {
                b'$' => {
                    self.buf.clear();
                    self.buf.push(b);
                    self.state = LineState::Word;
                }
                b':' => {
                    self.buf.clear();
                    self.buf.push(b);
                    self.state = LineState::Colon;
                }
                b'\r' | b'\n' => {}
                _ => {
                    self.skipped = 1;
                    self.state = LineState::Skipping;
                }
            },
            LineState::Skipping => match b {
                b'\r' | b'\n' | b'$' | b':' => {
                    self.stats.malformed += 1;
                    out.push(Tcm2Event::Fault {
                        kind: Tcm2FaultKind::Malformed,
                        bytes: self.skipped,
                    });
                    self.skipped = 0;
                    self.state = LineState::Idle;
                    if b == b'$' || b == b':' {
                        self.byte(b, out);
                    }
                }
                _ => self.skipped = self.skipped.saturating_add(1),
            },
            LineState::Word => match b {
                b'\r' | b'\n' => self.finish_word(out),
                b'$' => {
                    self.stats.truncated += 1;
                    out.push(Tcm2Event::Fault {
                        kind: Tcm2FaultKind::Truncated,
                        bytes: self.buf.len(),
                    });
                    self.buf.clear();
                    self.buf.push(b);
                }
                _ if self.buf.len() >= MAX_LINE => {
                    self.stats.overlong += 1;
                    out.push(Tcm2Event::Fault {
                        kind: Tcm2FaultKind::Overlong,
                        bytes: self.buf.len(),
                    });
                    self.buf.clear();
                    self.skipped = 1;
                    self.state = LineState::Skipping;
                }
                _ => self.buf.push(b),
            },
            LineState::Colon => {
                if b == b'E' {
                    self.buf.push(b);
                    self.state = LineState::ColonE;
                } else {
                    out.push(Tcm2Event::Ok);
                    self.buf.clear();
                    self.state = LineState::Idle;
                    self.byte(b, out);
                }
            }
            LineState::ColonE => {
                if b.is_ascii_hexdigit() && self.buf.len() < 6 {
                    self.buf.push(b);
                } else {
                    self.finish_error(out);
                    self.byte(b, out);
                }
            }
        }
    }
}

/// Output format selected with `sdo=`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OutputFormat {
    /// `sdo=t`: the standard word.
    Standard,
    /// `sdo=n`: NMEA `$HCHDM`.
    Nmea,
}

/// A command to the compass (one CR-terminated line).
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Tcm2Command {
    /// `h`: halt continuous output.
    Halt,
    /// `go`: continuous output.
    Go,
    /// `s?`: one output word.
    Single,
    /// `c?`, `m?`, `i?`, `t?`: single queries (compass, magnetometer, inclinometer, temperature).
    Query(char),
    /// `sdo=t|n`.
    OutputFormat(OutputFormat),
    /// `e<f>=e|d` for field `f` in `c p r m t x y z` (`ec`, `ep`, `er`, `em`, `et`, ...).
    EnableField { field: char, on: bool },
    /// Any other `key=value` setting (e.g. `sp=8`, `sn=m`); accepted without effect.
    Set { key: String, value: String },
}

impl Tcm2Command {
    /// The command text without CR.
    pub fn text(&self) -> String {
        match self {
            Tcm2Command::Halt => "h".into(),
            Tcm2Command::Go => "go".into(),
            Tcm2Command::Single => "s?".into(),
            Tcm2Command::Query(c) => format!("{c}?"),
            Tcm2Command::OutputFormat(OutputFormat::Standard) => "sdo=t".into(),
            Tcm2Command::OutputFormat(OutputFormat::Nmea) => "sdo=n".into(),
            Tcm2Command::EnableField { field, on } => {
                format!("e{field}={}", if *on { 'e' } else { 'd' })
            }
            Tcm2Command::Set { key, value } => format!("{key}={value}"),
        }
    }

    /// The command with its CR, as sent on the wire.
    pub fn encode(&self, out: &mut Vec<u8>) {
        out.extend_from_slice(self.text().as_bytes());
        out.push(b'\r');
    }

    /// Parses one command line (without CR). Errors: [`ProtoErrorKind::Malformed`] for an unknown
    /// command (the compass answers `:E010`), [`ProtoErrorKind::BadArgument`] for a bad value
    /// (`:E040`).
    pub fn parse(line: &str) -> Result<Tcm2Command, ProtoError> {
        let l = line.trim();
        let bad_arg = |msg: String| ProtoError::new(ProtoErrorKind::BadArgument, msg);
        match l {
            "h" => return Ok(Tcm2Command::Halt),
            "go" => return Ok(Tcm2Command::Go),
            "s?" => return Ok(Tcm2Command::Single),
            "c?" | "m?" | "i?" | "t?" => {
                return Ok(Tcm2Command::Query(l.chars().next().unwrap_or('c')))
            }
            _ => {}
        }
        let Some((key, value)) = l.split_once('=') else {
            return Err(malformed(format!("unknown TCM2 command {l:?}")));
        };
        if key.is_empty() || !key.bytes().all(|c| c.is_ascii_lowercase()) {
            return Err(malformed(format!("unknown TCM2 command {l:?}")));
        }
        if key == "sdo" {
            return match value {
                "t" => Ok(Tcm2Command::OutputFormat(OutputFormat::Standard)),
                "n" => Ok(Tcm2Command::OutputFormat(OutputFormat::Nmea)),
                _ => Err(bad_arg(format!("sdo={value}: expected t or n"))),
            };
        }
        let kb = key.as_bytes();
        if kb.len() == 2 && kb[0] == b'e' && b"cprmtxyz".contains(&kb[1]) {
            let on = match value {
                "e" => true,
                "d" => false,
                _ => return Err(bad_arg(format!("{key}={value}: expected e or d"))),
            };
            return Ok(Tcm2Command::EnableField {
                field: kb[1] as char,
                on,
            });
        }
        if value.is_empty() || value.len() > 16 || !value.bytes().all(|c| c.is_ascii_graphic()) {
            return Err(bad_arg(format!("{key}={value}: bad value")));
        }
        Ok(Tcm2Command::Set {
            key: key.to_string(),
            value: value.to_string(),
        })
    }
}

/// Splits the host → compass byte stream into command lines (CR or LF terminated, bounded).
#[derive(Debug, Clone, Default)]
pub struct Tcm2CommandParser {
    buf: Vec<u8>,
    overlong: bool,
}

impl Tcm2CommandParser {
    pub fn new() -> Self {
        Self::default()
    }

    /// Feeds bytes, returning one result per completed non-empty line.
    pub fn consume(&mut self, bytes: &[u8]) -> Vec<Result<Tcm2Command, ProtoError>> {
        let mut out = Vec::new();
        for &b in bytes {
            if b == b'\r' || b == b'\n' {
                if self.overlong {
                    out.push(Err(ProtoError::new(
                        ProtoErrorKind::TooLong,
                        format!("TCM2 command line longer than {MAX_LINE} bytes"),
                    )));
                } else if !self.buf.is_empty() {
                    let line = String::from_utf8_lossy(&self.buf).into_owned();
                    out.push(Tcm2Command::parse(&line));
                }
                self.buf.clear();
                self.overlong = false;
            } else if self.buf.len() >= MAX_LINE {
                self.overlong = true;
            } else {
                self.buf.push(b);
            }
        }
        out
    }
}
