//! Decoder throughput: a stream of standard SIPs (with 5 % garbage bytes) through
//! `ArcosDecoder`, and TCM2 words through `Tcm2Parser`. Plain `harness = false` bench:
//! `cargo bench -p vtm-proto --bench decode`.

use std::time::Instant;
use vtm_proto::arcos::{ArcosDecoder, ArcosEvent, Sip, SipTail};
use vtm_proto::tcm2::{format_standard, Tcm2Parser, Tcm2Reading};

fn main() {
    let mut stream = Vec::new();
    let mut x: u32 = 12345;
    for i in 0..20_000u16 {
        let s = Sip {
            moving: true,
            x_raw: i,
            y_raw: i / 2,
            th_raw: (i % 4096) as i16 - 2048,
            left_vel: 300,
            right_vel: 310,
            battery: 130,
            flags: 1,
            sonars: vec![(0, 5000), (1, 4000)],
            tail: SipTail {
                grip_state: Some(0),
                anport: Some(0),
                analog: Some(0),
                digin: Some(0),
                digout: Some(0),
                battery_x10: Some(1300),
                charge_state: Some(0),
                rot_vel: Some(5),
                ..Default::default()
            },
            ..Default::default()
        };
        s.encode(&mut stream);
        // Some garbage between packets.
        x ^= x << 13;
        x ^= x >> 17;
        x ^= x << 5;
        if x.is_multiple_of(20) {
            stream.extend_from_slice(&x.to_le_bytes());
        }
    }
    let mut best = f64::MAX;
    let mut packets = 0;
    for _ in 0..5 {
        let mut dec = ArcosDecoder::new();
        let t = Instant::now();
        packets = 0;
        for ev in dec.consume(&stream) {
            if let ArcosEvent::Packet(p) = ev {
                if Sip::parse(p.payload()).is_ok() {
                    packets += 1;
                }
            }
        }
        best = best.min(t.elapsed().as_secs_f64());
    }
    println!(
        "arcos: {} bytes, {} SIPs decoded+parsed in {:.2} ms: {:.1} MB/s, {:.2} M SIPs/s",
        stream.len(),
        packets,
        best * 1e3,
        stream.len() as f64 / best / 1e6,
        packets as f64 / best / 1e6
    );

    let mut words = String::new();
    for i in 0..20_000 {
        words.push_str(&format_standard(&Tcm2Reading {
            heading_deg: Some(f64::from(i % 3600) / 10.0),
            pitch_deg: Some(-1.5),
            roll_deg: Some(0.7),
            temp_c: Some(21.5),
            ..Default::default()
        }));
    }
    let mut best = f64::MAX;
    let mut n = 0;
    for _ in 0..5 {
        let mut p = Tcm2Parser::new();
        let t = Instant::now();
        n = p.consume(words.as_bytes()).len();
        best = best.min(t.elapsed().as_secs_f64());
    }
    println!(
        "tcm2: {} bytes, {} words in {:.2} ms: {:.1} MB/s",
        words.len(),
        n,
        best * 1e3,
        words.len() as f64 / best / 1e6
    );
}
