//! The `vtm-replay` binary on bad input, in a namespace of its own with no
//! consumer: a truncated recording is replayed as far as it is readable and
//! the error names the file and the byte offset (exit 0: what was readable
//! went out); a recording of another frame size is refused by name (exit 1);
//! a file that is not MCAP at all is an error naming it (exit 1).

use std::io::Cursor;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::Duration;

use foxglove::schemas::RawImage;
use vtm_record::channels::{self, Chan, ImageMode, Record};
use vtm_record::writer::{McapSink, SinkOptions};
use vtm_shared::payloads::{source_kind, FrameHeader, Odometry, FRAME_BYTES};

mod common;

fn scratch(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// `vtm-replay FILE --replace camera,base --rate 1000`, bounded to 60 s.
fn replay(tag: &str, file: &Path) -> Output {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_vtm-replay"));
    cmd.arg(file)
        .args(["--replace", "camera,base", "--rate", "1000"])
        .env("VTM_NS", format!("vtmrep{tag}{}", std::process::id()))
        .env("VTM_LOG", "warn");
    common::run_bounded(&mut cmd, Duration::from_secs(60), "vtm-replay")
}

/// A recording of `n` frames of noise (they do not compress, so a cut
/// lands inside a chunk), each with an odometry message.
fn recording(n: u64) -> Vec<u8> {
    let opts = SinkOptions {
        chunk_bytes: 1 << 20,
        ..Default::default()
    };
    let mut sink = McapSink::new(Cursor::new(Vec::new()), opts).unwrap();
    let mut x = 0x2545_F491_4F6C_DD1Du64;
    for i in 0..n {
        let t = i * 66_000_000;
        let o = Odometry {
            seq: i,
            time_ns: t,
            ..Default::default()
        };
        for r in channels::odometry_records(&o, t) {
            sink.write(&r).unwrap();
        }
        let px: Vec<u8> = (0..FRAME_BYTES)
            .map(|_| {
                x ^= x << 13;
                x ^= x >> 7;
                x ^= x << 17;
                x as u8
            })
            .collect();
        let h = FrameHeader::rgb8(i, t, source_kind::SIM);
        sink.write(&channels::frame_record(&h, &px, t, ImageMode::Raw).unwrap())
            .unwrap();
    }
    sink.finish().unwrap().into_inner()
}

fn text(o: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

#[test]
fn a_truncated_recording_is_replayed_as_far_as_it_is_readable() {
    let dir = scratch("replay-truncated");
    let file = dir.join("cut.mcap");
    let bytes = recording(8);
    std::fs::write(&file, &bytes[..bytes.len() / 2]).unwrap();
    let out = replay("cut", &file);
    let t = text(&out);
    assert!(out.status.success(), "{t}");
    assert!(
        t.contains("cut.mcap: corrupt or truncated MCAP at byte "),
        "{t}"
    );
    // Whole chunks before the cut went out: a few frames, not all eight.
    let frames: u64 = t
        .split("messages (")
        .nth(1)
        .and_then(|r| r.split_whitespace().next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("no summary line: {t}"));
    assert!((2..8).contains(&frames), "{frames} frames: {t}");
}

#[test]
fn a_recording_of_another_frame_size_is_refused_by_name() {
    let dir = scratch("replay-size");
    let file = dir.join("small.mcap");
    let img = RawImage {
        timestamp: Some(channels::timestamp(5)),
        frame_id: "camera".into(),
        width: 320,
        height: 240,
        encoding: "rgb8".into(),
        step: 960,
        data: vec![0u8; 320 * 240 * 3].into(),
    };
    let mut data = Vec::new();
    foxglove::Encode::encode(&img, &mut data).unwrap();
    let mut sink = McapSink::new(Cursor::new(Vec::new()), SinkOptions::default()).unwrap();
    sink.write(&Record {
        chan: Chan::Frame,
        sequence: 1,
        log_time_ns: 5,
        publish_time_ns: 5,
        data,
    })
    .unwrap();
    std::fs::write(&file, sink.finish().unwrap().into_inner()).unwrap();
    let out = replay("size", &file);
    let t = text(&out);
    assert_eq!(out.status.code(), Some(1), "{t}");
    assert!(
        t.contains("small.mcap") && t.contains("320x240") && t.contains("640x480"),
        "{t}"
    );
}

#[test]
fn a_file_that_is_not_mcap_is_an_error_naming_it() {
    let dir = scratch("replay-garbage");
    let file = dir.join("notes.mcap");
    std::fs::write(&file, b"these are not the bytes of a recording").unwrap();
    let out = replay("junk", &file);
    let t = text(&out);
    assert_eq!(out.status.code(), Some(1), "{t}");
    assert!(
        t.contains("notes.mcap: corrupt or truncated MCAP at byte"),
        "{t}"
    );
}
