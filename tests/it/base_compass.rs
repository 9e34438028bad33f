//! `Tcm2Client` against vtm-sim's `Tcm2Emulator` on a simulated clock: the init sequence
//! turns the compass on, readings follow the emulator's heading model, silence is noticed.

use vtm_base::{CompassEvent, Tcm2Client, Tcm2ClientConfig};
use vtm_sim::{Tcm2Config, Tcm2Emulator};
use vtm_world::geometry::azimuth_diff_deg;

const MS: u64 = 1_000_000;

struct Bench {
    client: Tcm2Client,
    emu: Tcm2Emulator,
    now: u64,
    connected: bool,
    readings: Vec<(u64, f64, u16)>,
    silent: Vec<u64>,
    errors: Vec<u16>,
}

impl Bench {
    fn new(cfg: Tcm2Config) -> Self {
        let mut emu = Tcm2Emulator::new(cfg);
        // Power-on state differs from what the client wants: NMEA output, halted.
        emu.handle_bytes(b"sdo=n\rh\r", 0, 0.0);
        Bench {
            client: Tcm2Client::new(Tcm2ClientConfig::default()),
            emu,
            now: 0,
            connected: true,
            readings: Vec::new(),
            silent: Vec::new(),
            errors: Vec::new(),
        }
    }

    fn step(&mut self, yaw: f64) {
        self.now += 10 * MS;
        let out = self.client.tick(self.now);
        if self.connected {
            let reply = self.emu.handle_bytes(&out, self.now, yaw);
            let word = self.emu.poll(self.now, yaw);
            self.client.handle_bytes(&reply, self.now);
            self.client.handle_bytes(&word, self.now);
        }
        while let Some(e) = self.client.poll_event() {
            match e {
                CompassEvent::Reading(r) => {
                    self.readings.push((r.time_ns, r.heading_deg, r.error_bits))
                }
                CompassEvent::Silent => self.silent.push(self.now),
                CompassEvent::CommandError(c) => self.errors.push(c),
            }
        }
    }
}

#[test]
fn init_sequence_starts_standard_output_and_readings_follow_the_heading() {
    let cfg = Tcm2Config {
        noise_deg: 0.0,
        distortion_amplitude_deg: 0.0,
        ..Tcm2Config::default()
    };
    let mut b = Bench::new(cfg);
    let yaw = 0.3f64; // azimuth 90 - 17.19 = 72.81 deg
    for _ in 0..200 {
        b.step(yaw);
    }
    assert!(b.errors.is_empty(), "{:?}", b.errors);
    assert_eq!(b.emu.format(), vtm_proto::tcm2::OutputFormat::Standard);
    assert!(b.emu.continuous());
    // 8 Hz for ~1.9 s after the init.
    assert!(
        (13..=17).contains(&b.readings.len()),
        "{} readings",
        b.readings.len()
    );
    for (_, h, e) in &b.readings {
        assert_eq!(*e, 0);
        assert!(
            azimuth_diff_deg(*h, 90.0 - yaw.to_degrees()).abs() < 0.051,
            "{h}"
        );
    }
    assert!(b.silent.is_empty());
}

#[test]
fn silence_is_noticed_and_init_resent() {
    let mut b = Bench::new(Tcm2Config::default());
    for _ in 0..100 {
        b.step(0.0);
    }
    let n = b.readings.len();
    assert!(n > 0);
    b.connected = false;
    let cut = b.now;
    for _ in 0..150 {
        b.step(0.0);
    }
    let s = *b.silent.first().expect("silence not noticed");
    assert!(
        s - cut <= 1_100 * MS,
        "silence noticed after {} ms",
        (s - cut) / MS
    );
    assert!(b.client.inits() >= 2);
    // The compass comes back (power-cycled: halted, NMEA); the client brings it up again.
    b.emu.handle_bytes(b"sdo=n\rh\r", b.now, 0.0);
    b.connected = true;
    for _ in 0..300 {
        b.step(0.0);
    }
    assert!(
        b.readings.len() > n + 5,
        "no readings after the compass came back"
    );
    assert_eq!(b.silent.len(), 1, "one report per outage");
}
