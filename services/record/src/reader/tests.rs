use super::*;
use crate::channels::{self, ImageMode, Record};
use crate::writer::{McapSink, SinkOptions};
use std::io::Cursor;

/// A frame of noise (xorshift, seeded by `seq`): chunks do not compress,
/// so the file is mostly chunks and a cut lands inside one.
fn frame(seq: u64, t: u64) -> (FrameHeader, Vec<u8>) {
    let mut x = seq.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
    let px = (0..FRAME_BYTES)
        .map(|_| {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            x as u8
        })
        .collect();
    (FrameHeader::rgb8(seq, t, source_kind::SIM), px)
}

/// A recording of `n` frames, each with an odometry message before it,
/// in chunks of about one frame.
fn recording(n: u64, image: ImageMode) -> Vec<u8> {
    let opts = SinkOptions {
        image,
        chunk_bytes: 1 << 20,
        ..Default::default()
    };
    let mut sink = McapSink::new(Cursor::new(Vec::new()), opts).unwrap();
    for i in 0..n {
        let o = Odometry {
            seq: i,
            time_ns: i * 66_000_000,
            x_m: i as f64 * 0.1,
            ..Default::default()
        };
        for r in channels::odometry_records(&o, i * 66_000_000 + 5) {
            sink.write(&r).unwrap();
        }
        let (h, px) = frame(i, i * 66_000_000 + 1);
        sink.write(&channels::frame_record(&h, &px, i * 66_000_000 + 9, image).unwrap())
            .unwrap();
    }
    sink.finish().unwrap().into_inner()
}

/// Every step of decoding `bytes` (file `rec.mcap`), fed `piece` bytes at a
/// time at most, up to the end; the bytes asked for checked on the way.
fn steps(bytes: &[u8], piece: usize) -> Vec<Step> {
    let mut d = Decoder::new(Path::new("rec.mcap"));
    let (mut at, mut out) = (0, vec![]);
    loop {
        match d.step() {
            Step::NeedBytes(n) => {
                assert!(n > 0 && n <= RECORD_LIMIT + 64, "asked for {n} bytes");
                let end = bytes.len().min(at + piece.min(n));
                at += d.feed(&bytes[at..end]);
                assert_eq!(d.offset(), at as u64);
            }
            Step::End => return out,
            s => out.push(s),
        }
    }
}

fn read_pieces(bytes: &[u8], piece: usize) -> (Vec<Item>, Vec<ReadError>) {
    let (mut items, mut errs) = (vec![], vec![]);
    for s in steps(bytes, piece) {
        match s {
            Step::Item(i) => items.push(i),
            Step::Error(e) => errs.push(e),
            Step::NeedBytes(_) | Step::End => unreachable!(),
        }
    }
    (items, errs)
}

fn read_all(bytes: &[u8]) -> (Vec<Item>, Vec<ReadError>) {
    read_pieces(bytes, usize::MAX)
}

#[test]
fn round_trip_gives_back_the_payloads() {
    let bytes = recording(5, ImageMode::Raw);
    let (items, errs) = read_all(&bytes);
    assert!(errs.is_empty(), "{errs:?}");
    assert_eq!(items.len(), 10);
    let Replayed::Frame(h, px) = &items[3].msg else {
        panic!("{:?}", items[3].msg)
    };
    assert_eq!(
        (h.seq, h.capture_time_ns, h.source_kind),
        (1, 66_000_001, source_kind::REPLAY)
    );
    assert_eq!(px, &frame(1, 0).1);
    assert_eq!(items[3].log_time_ns, 66_000_009);
    let Replayed::Odometry(o) = &items[2].msg else {
        panic!()
    };
    assert_eq!(o.x_m, 0.1);
}

#[test]
fn jpeg_frames_come_back_at_the_frame_size() {
    let bytes = recording(2, ImageMode::Jpeg { quality: 90 });
    let (items, errs) = read_all(&bytes);
    assert!(errs.is_empty(), "{errs:?}");
    let Replayed::Frame(h, px) = &items[1].msg else {
        panic!()
    };
    assert_eq!(px.len(), FRAME_BYTES);
    assert_eq!(h.capture_time_ns, 1);
}

#[test]
fn a_truncated_file_names_file_and_offset_and_keeps_what_is_readable() {
    let bytes = recording(8, ImageMode::Raw);
    let cut = &bytes[..bytes.len() * 6 / 10];
    let (items, errs) = read_all(cut);
    assert_eq!(errs.len(), 1, "{errs:?}");
    let msg = errs[0].to_string();
    assert!(
        msg.starts_with("rec.mcap: corrupt or truncated MCAP at byte "),
        "{msg}"
    );
    let ReadError::Corrupt { offset, .. } = &errs[0] else {
        panic!()
    };
    assert!(*offset <= cut.len() as u64);
    // Whole chunks before the cut are all there.
    assert!(items.len() >= 6, "{} items", items.len());
    assert!(items.len() < 16);
}

#[test]
fn corrupt_bytes_are_an_error_not_a_crash() {
    let mut bytes = recording(4, ImageMode::Raw);
    let mid = bytes.len() / 2;
    for b in &mut bytes[mid..mid + 64] {
        *b ^= 0x5a;
    }
    let (_, errs) = read_all(&bytes);
    assert!(errs.iter().any(|e| e.is_fatal()), "{errs:?}");
    let (_, errs) = read_all(b"not an mcap file at all");
    assert!(errs[0].to_string().contains("rec.mcap"), "{errs:?}");
}

#[test]
fn another_frame_size_is_refused_by_name() {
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
    let bytes = sink.finish().unwrap().into_inner();
    let (items, errs) = read_all(&bytes);
    assert!(items.is_empty());
    let msg = errs[0].to_string();
    assert!(msg.contains("320x240") && msg.contains("640x480"), "{msg}");
}

#[test]
fn unknown_channels_and_wrong_sizes_are_skipped_with_an_error() {
    assert!(matches!(
        decode("lidar/scan", "x", 1, b"{}"),
        Err(DecodeError::Unknown(e)) if e.contains("unknown channel")
    ));
    assert!(matches!(
        decode("base/odometry", "vtm.Odometry.v1", 1, b"{\"seq\":1}"),
        Err(DecodeError::Unknown(_))
    ));
    let img = RawImage {
        width: 640,
        height: 480,
        encoding: "rgb8".into(),
        step: 1920,
        data: vec![0u8; 100].into(),
        ..Default::default()
    };
    let mut data = Vec::new();
    foxglove::Encode::encode(&img, &mut data).unwrap();
    let e = decode("camera/frame", "foxglove.RawImage", 1, &data).unwrap_err();
    assert!(
        matches!(&e, DecodeError::Unknown(m) if m.contains("100 bytes")),
        "{e:?}"
    );
}

/// The golden recordings, written by the Python `mcap` writer
/// (`tests/golden/make.py`), read as that script says they must be: in
/// order, the unknown channel and the odometry that is not JSON skipped
/// with an error naming the channel, the map left out.
#[test]
fn the_golden_recordings_read_as_written() {
    for (name, bytes) in [
        (
            "zstd",
            &include_bytes!("../../tests/golden/recording-zstd.mcap")[..],
        ),
        (
            "lz4",
            &include_bytes!("../../tests/golden/recording-lz4.mcap")[..],
        ),
    ] {
        for piece in [1, 7, 4096, usize::MAX] {
            let (items, errs) = read_pieces(bytes, piece);
            let want = vec![
                Item {
                    log_time_ns: 10,
                    msg: Replayed::Odometry(Odometry {
                        seq: 7,
                        time_ns: 1_000_000_000,
                        x_m: 1.5,
                        y_m: -0.25,
                        heading_rad: 0.5,
                        forward_mps: 0.3,
                        turn_rate_radps: -0.1,
                        left_wheel_mps: 0.28,
                        right_wheel_mps: 0.32,
                        battery_v: 12.5,
                        stall_bumpers: 0,
                        flags: 3,
                        session: 2,
                    }),
                },
                Item {
                    log_time_ns: 20,
                    msg: Replayed::Compass(CompassHeading {
                        seq: 8,
                        time_ns: 1_050_000_000,
                        azimuth_deg: 271.5,
                        pitch_deg: 1.0,
                        roll_deg: -2.0,
                        error_bits: 0,
                        flags: 1,
                    }),
                },
                Item {
                    log_time_ns: 40,
                    msg: Replayed::Decision(ExitDecision {
                        crossing_seq: 3,
                        vision_session: 2,
                        time_ns: 1_100_000_000,
                        kind: 1,
                        _reserved: 0,
                        azimuth_deg: 90.0,
                    }),
                },
                Item {
                    log_time_ns: 70,
                    msg: Replayed::GroundTruth(GroundTruthPose {
                        seq: 9,
                        time_ns: 1_150_000_000,
                        east_m: 4.0,
                        north_m: 5.0,
                        yaw_rad: 1.25,
                        forward_mps: 0.3,
                        turn_rate_radps: 0.0,
                    }),
                },
            ];
            assert_eq!(items, want, "{name}, pieces of {piece}");
            let topics: Vec<_> = errs
                .iter()
                .map(|e| match e {
                    ReadError::BadMessage { topic, offset, .. } => {
                        assert!(*offset <= bytes.len() as u64);
                        topic.as_str()
                    }
                    e => panic!("{name}: {e}"),
                })
                .collect();
            assert_eq!(topics, ["lidar/scan", "base/odometry"], "{name}");
        }
    }
}

/// A file cut anywhere gives what its whole chunks hold, in order, and one
/// fatal error naming the file; the zstd golden file has three chunks.
#[test]
fn a_golden_recording_cut_anywhere_gives_a_prefix() {
    let bytes = include_bytes!("../../tests/golden/recording-zstd.mcap");
    let (whole, _) = read_all(bytes);
    for cut in 0..bytes.len() {
        let (items, errs) = read_all(&bytes[..cut]);
        assert_eq!(items[..], whole[..items.len()], "cut at {cut}");
        let fatal: Vec<_> = errs.iter().filter(|e| e.is_fatal()).collect();
        assert_eq!(fatal.len(), 1, "cut at {cut}: {errs:?}");
        assert!(
            fatal[0].to_string().starts_with("rec.mcap: "),
            "{}",
            fatal[0]
        );
    }
}

/// A record that claims more than [`RECORD_LIMIT`] is refused before
/// anything is allocated for it.
#[test]
fn a_huge_record_length_is_refused() {
    let mut bytes = b"\x89MCAP0\r\n".to_vec();
    bytes.push(0x01); // a header record
    bytes.extend_from_slice(&(1u64 << 40).to_le_bytes());
    let s = steps(&bytes, usize::MAX);
    assert!(
        matches!(&s[..], [Step::Error(ReadError::Corrupt { offset: 17, .. })]),
        "{s:?}"
    );
}

proptest::proptest! {
    /// Garbage never panics the decoder, and it ends: at most one step per
    /// byte fed, the last a fatal error (no garbage is a whole recording).
    #[test]
    fn garbage_is_an_error_not_a_panic(
        bytes in proptest::collection::vec(proptest::num::u8::ANY, 0..2048),
        piece in 1usize..64,
    ) {
        let s = steps(&bytes, piece);
        proptest::prop_assert!(s.len() <= bytes.len() + 1);
        proptest::prop_assert!(
            matches!(s.last(), Some(Step::Error(e)) if e.is_fatal()),
            "{:?}", s.last()
        );
    }

    /// Bytes of a golden recording flipped anywhere never panic the decoder.
    #[test]
    fn a_damaged_golden_recording_is_an_error_not_a_panic(
        flips in proptest::collection::vec((0usize..4096, 1u8..=255), 1..8),
    ) {
        let mut bytes = include_bytes!("../../tests/golden/recording-zstd.mcap").to_vec();
        for (at, x) in flips {
            let at = at % bytes.len();
            bytes[at] ^= x;
        }
        let (items, _) = read_all(&bytes);
        proptest::prop_assert!(items.len() <= 7);
    }
}

#[test]
fn a_ros2_recording_is_refused_naming_its_profile() {
    let ros2 = crate::ros2::Ros2 {
        image: ImageMode::Raw,
        camera: Default::default(),
    };
    let mut sink = McapSink::with_profile(
        Cursor::new(Vec::new()),
        SinkOptions::default(),
        crate::profile::Profile::Ros2,
    )
    .unwrap();
    sink.write(&ros2.static_tf_record(1).unwrap()).unwrap();
    let o = Odometry::default();
    for r in ros2.odometry_records(&o, 2).unwrap() {
        sink.write(&r).unwrap();
    }
    let bytes = sink.finish().unwrap().into_inner();
    let (items, errors) = read_all(&bytes);
    assert!(items.is_empty());
    assert_eq!(errors.len(), 1, "{errors:?}");
    let e = errors[0].to_string();
    assert!(errors[0].is_fatal());
    assert!(
        e.contains("ros2-profile recording") && e.contains("--profile foxglove"),
        "{e}"
    );
}
