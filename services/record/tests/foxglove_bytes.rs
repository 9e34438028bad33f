//! The foxglove profile is unchanged by the ros2 one, byte for byte: a
//! recording of fixed payloads hashes to the digest the recorder wrote
//! before the ros2 profile was merged (commit dcd52c0, whose channel table
//! has the map scene, overlay and annotation channels; the same test run
//! there; at e63bfd4, before those channels, the ros2 branch alone gave the
//! same digests as e63bfd4). A change of the channel table, or an upgrade
//! of the zstd or JPEG encoder, changes the bytes by itself: then take the
//! digests from this test run at the commit before the change. The
//! overlay's type becoming `vtm.VisionOverlay.v2` (its
//! `segmentation_quality`, issue 31) changed the channel table's overlay
//! schema, and these digests with it; nothing else in the bytes moved.

use std::io::Cursor;

use vtm_record::channels::{self, ImageMode};
use vtm_record::writer::{McapSink, SinkOptions};
use vtm_shared::payloads::{
    source_kind, CompassHeading, CrossingDescription, ExitDecision, FrameHeader, GroundTruthPose,
    Odometry, Steering, FRAME_BYTES,
};

/// FNV-1a, 64 bits.
fn fnv(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| {
        (h ^ b as u64).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

fn recording(image: ImageMode) -> Vec<u8> {
    let opts = SinkOptions {
        image,
        ..Default::default()
    };
    let mut sink = McapSink::new(Cursor::new(Vec::new()), opts).unwrap();
    for i in 1..4u64 {
        let t = i * 66_000_000;
        let o = Odometry {
            seq: i,
            time_ns: t,
            x_m: i as f64 / 3.0,
            heading_rad: 0.1 * i as f64,
            ..Default::default()
        };
        let g = GroundTruthPose {
            seq: i,
            time_ns: t,
            east_m: -(i as f64),
            ..Default::default()
        };
        let mut recs = channels::odometry_records(&o, t + 1);
        recs.extend(channels::ground_truth_records(&g, t + 2));
        let px: Vec<u8> = (0..FRAME_BYTES)
            .map(|k| ((k as u64 + i) % 253) as u8)
            .collect();
        let h = FrameHeader::rgb8(i, t + 3, source_kind::SIM);
        recs.push(channels::frame_record(&h, &px, t + 4, image).unwrap());
        recs.push(channels::compass_record(&CompassHeading::default(), t + 5));
        recs.push(channels::steering_record(&Steering::default(), t + 6));
        recs.push(channels::crossing_record(
            &CrossingDescription::default(),
            t + 7,
        ));
        recs.push(channels::decision_record(&ExitDecision::default(), t + 8));
        recs.push(channels::map_record(b"{\"format\":\"vtm-map/1\"}", i, t + 9).unwrap());
        for r in &recs {
            sink.write(r).unwrap();
        }
    }
    sink.finish().unwrap().into_inner()
}

#[test]
fn foxglove_recordings_are_byte_for_byte_as_before() {
    let raw = fnv(&recording(ImageMode::Raw));
    let jpeg = fnv(&recording(ImageMode::Jpeg { quality: 80 }));
    eprintln!("digests: raw {raw:#018x}, jpeg {jpeg:#018x}");
    assert_eq!((raw, jpeg), (RAW, JPEG));
}

const RAW: u64 = 0xd693134de4138d72;
const JPEG: u64 = 0x0b50677bdfa0d1f9;
