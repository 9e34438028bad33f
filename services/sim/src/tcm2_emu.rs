//! The TCM2 compass emulator (sans-io): command bytes in, replies and output words out.

use crate::robot::gaussian;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use vtm_proto::tcm2::{
    error_bits, format_nmea, format_standard, OutputFormat, Tcm2Command, Tcm2CommandParser,
    Tcm2Reading,
};
use vtm_proto::ProtoErrorKind;
use vtm_world::geometry::{wrap_deg, yaw_to_azimuth};
use vtm_world::robot::CompassErrorModel;

/// Emulator settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tcm2Config {
    /// Continuous output rate, words per second.
    pub rate_hz: f64,
    /// Standard deviation of the heading noise, degrees.
    pub noise_deg: f64,
    /// Amplitude of the local magnetic distortion, degrees: the reported heading is off by
    /// `amplitude * sin(heading + phase)` (a hard-iron-like one-cycle error).
    pub distortion_amplitude_deg: f64,
    pub distortion_phase_deg: f64,
    /// Magnetic declination: magnetic north is this many degrees east of world north.
    pub declination_deg: f64,
    pub seed: u64,
}

impl Default for Tcm2Config {
    fn default() -> Self {
        Tcm2Config {
            rate_hz: 8.0,
            noise_deg: 0.5,
            distortion_amplitude_deg: 3.0,
            distortion_phase_deg: 30.0,
            declination_deg: 0.0,
            seed: 7,
        }
    }
}

/// Sans-io TCM2 emulator.
#[derive(Debug)]
pub struct Tcm2Emulator {
    cfg: Tcm2Config,
    rng: ChaCha8Rng,
    cmds: Tcm2CommandParser,
    continuous: bool,
    format: OutputFormat,
    /// Enabled fields of the standard word: c p r x y z t.
    fields: [bool; 7],
    next_word_ns: Option<u64>,
    words: u64,
}

const FIELDS: &[u8; 7] = b"cprxyzt";

impl Tcm2Emulator {
    /// A compass in its power-on state: continuous standard output with heading, pitch, roll and
    /// temperature enabled.
    pub fn new(cfg: Tcm2Config) -> Self {
        Tcm2Emulator {
            rng: ChaCha8Rng::seed_from_u64(cfg.seed),
            cfg,
            cmds: Tcm2CommandParser::new(),
            continuous: true,
            format: OutputFormat::Standard,
            fields: [true, true, true, false, false, false, true],
            next_word_ns: None,
            words: 0,
        }
    }

    pub fn config(&self) -> &Tcm2Config {
        &self.cfg
    }
    /// Continuous output on (`go`) or halted (`h`).
    pub fn continuous(&self) -> bool {
        self.continuous
    }
    pub fn format(&self) -> OutputFormat {
        self.format
    }
    /// Output words written so far.
    pub fn words(&self) -> u64 {
        self.words
    }

    /// The compass model of this emulator: declination as a bias, the local
    /// distortion, the noise.
    pub fn model(&self) -> CompassErrorModel {
        CompassErrorModel {
            noise_deg: self.cfg.noise_deg,
            bias_deg: -self.cfg.declination_deg,
            distortion_amplitude_deg: self.cfg.distortion_amplitude_deg,
            distortion_phase_deg: self.cfg.distortion_phase_deg,
        }
    }

    /// The systematic error the emulator adds at true magnetic heading `h` (degrees).
    pub fn distortion_deg(&self, heading_deg: f64) -> f64 {
        self.model().distortion_deg(heading_deg)
    }

    /// The noiseless reading for a true yaw (rad, CCW from east): magnetic azimuth plus distortion.
    pub fn expected_heading_deg(&self, true_yaw_rad: f64) -> f64 {
        self.model().expected_deg(yaw_to_azimuth(true_yaw_rad))
    }

    fn word(&mut self, true_yaw_rad: f64) -> String {
        let noise = gaussian(&mut self.rng, self.cfg.noise_deg);
        let hdg = wrap_deg(self.expected_heading_deg(true_yaw_rad) + noise);
        // Rounded to the 0.1° the word carries; 360.0 would be out of range.
        let hdg = if (hdg * 10.0).round() >= 3600.0 {
            0.0
        } else {
            hdg
        };
        self.words += 1;
        match self.format {
            OutputFormat::Nmea => format_nmea(hdg),
            OutputFormat::Standard => {
                let h_ut = 20.0;
                let a = hdg.to_radians();
                let pitch = gaussian(&mut self.rng, 0.2);
                let roll = gaussian(&mut self.rng, 0.2);
                let f = &self.fields;
                let r = Tcm2Reading {
                    heading_deg: f[0].then_some(hdg),
                    pitch_deg: f[1].then_some(pitch),
                    roll_deg: f[2].then_some(roll),
                    bx_ut: f[3].then_some(h_ut * a.cos()),
                    by_ut: f[4].then_some(-h_ut * a.sin()),
                    bz_ut: f[5].then_some(40.0),
                    temp_c: f[6].then_some(21.5),
                    error: None,
                };
                format_standard(&r)
            }
        }
    }

    /// Feeds command bytes received at `now_ns`; returns the replies (`:`/`:E..` or a word).
    pub fn handle_bytes(&mut self, bytes: &[u8], now_ns: u64, true_yaw_rad: f64) -> Vec<u8> {
        let mut out = String::new();
        for r in self.cmds.consume(bytes) {
            match r {
                Ok(Tcm2Command::Halt) => {
                    self.continuous = false;
                    out.push_str(":\r\n");
                }
                Ok(Tcm2Command::Go) => {
                    self.continuous = true;
                    self.next_word_ns = Some(now_ns);
                }
                Ok(Tcm2Command::Single) | Ok(Tcm2Command::Query(_)) => {
                    let w = self.word(true_yaw_rad);
                    out.push_str(&w);
                }
                Ok(Tcm2Command::OutputFormat(f)) => {
                    self.format = f;
                    out.push_str(":\r\n");
                }
                Ok(Tcm2Command::EnableField { field, on }) => {
                    if let Some(i) = FIELDS.iter().position(|&c| c == field as u8) {
                        self.fields[i] = on;
                    }
                    out.push_str(":\r\n");
                }
                Ok(Tcm2Command::Set { .. }) => out.push_str(":\r\n"),
                Err(e) => {
                    let code = if e.kind == ProtoErrorKind::BadArgument {
                        error_bits::INVALID_PARAMETER
                    } else {
                        error_bits::INVALID_COMMAND
                    };
                    out.push_str(&format!(":E{code:03X}\r\n"));
                }
            }
        }
        out.into_bytes()
    }

    /// Returns an output word when one is due in continuous mode.
    pub fn poll(&mut self, now_ns: u64, true_yaw_rad: f64) -> Vec<u8> {
        if !self.continuous || self.cfg.rate_hz.is_nan() || self.cfg.rate_hz <= 0.0 {
            return Vec::new();
        }
        let period = (1e9 / self.cfg.rate_hz) as u64;
        let due = *self.next_word_ns.get_or_insert(now_ns);
        if now_ns < due {
            return Vec::new();
        }
        let mut next = due + period;
        if next <= now_ns {
            next = now_ns + period;
        }
        self.next_word_ns = Some(next);
        self.word(true_yaw_rad).into_bytes()
    }
}
