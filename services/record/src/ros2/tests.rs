//! The CDR encoders against golden bytes that the `rosbags` library's
//! serializer (PyPI `rosbags` 0.11.9, `get_typestore(Stores.ROS2_HUMBLE)
//! .serialize_cdr`) produced for the same messages, independently of this
//! crate; and a property test that no payload makes an encoder panic.

use proptest::prelude::*;
use vtm_shared::payloads::{
    CompassHeading, CrossingDescription, ExitDecision, FrameHeader, GroundTruthPose, Odometry,
    Steering, FRAME_BYTES,
};

use super::msgs::*;
use super::*;

fn hex(s: &str) -> Vec<u8> {
    (0..s.len())
        .step_by(2)
        .map(|i| u8::from_str_radix(&s[i..i + 2], 16).unwrap())
        .collect()
}

fn h(sec: i32, nanosec: u32, frame_id: &str) -> Header<'_> {
    Header {
        stamp: Time { sec, nanosec },
        frame_id,
    }
}

const GOLDEN_TF: &str = concat!(
    "0001000001000000030000000165cd1d050000006f646f6d000000000a000000626173655f6c696e6b000000",
    "000000000000f83f00000000000000c000000000000000000000000000000000000000000000000000000000",
    "0000e03f000000000000e83f",
);

const GOLDEN_ODOMETRY: &str = concat!(
    "000100000c00000022000000050000006f646f6d000000000a000000626173655f6c696e6b00000000000000",
    "000000000000f03f000000000000004000000000000000000000000000000000000000000000000000000000",
    "0000e03f000000000000d03f000000000000d03f000000000000000000000000000000000000000000000000",
    "0000000000000000000000000000000000000000000000000000000000000000000000000000000000000000",
    "0000000000000000000000000000000000000000000000000000000000000000000000000000000000000000",
    "0000000000000000000000000000000000000000000000000000000000000000000000000000000000000000",
    "0000000000000000000000000000000000000000000000000000000000000000000000000000000000000000",
    "0000000000000000000000000000000000000000000000000000000000000000000000000000000000000000",
    "00000000000000000000000000000000000000000000000000000000000000000000f0bf000000000000e03f",
    "0000000000000000000000000000000000000000000000000000000000000000000000000000c0bf00000000",
    "0000000000000000000000000000000000000000000000000000000000000000000000000000000000000000",
    "0000000000000000000000000000004000000000000000000000000000000000000000000000000000000000",
    "0000000000000000000000000000000000000000000000000000000000000000000000000000000000000000",
    "0000000000000000000000000000000000000000000000000000000000000000000000000000000000000000",
    "0000000000000000000000000000000000000000000000000000000000000000000000000000000000000000",
    "0000000000000000000000000000000000000000000000000000000000000000000000000000000000000000",
    "0000000000000000000000000000000000000000",
);

const GOLDEN_IMAGE: &str = concat!(
    "0001000001000000020000000400000063616d00010000000200000005000000726762380000000006000000",
    "06000000010203040506",
);

const GOLDEN_COMPRESSED: &str =
    "0001000001000000020000000400000063616d00050000006a7065670000000003000000ffd8ff";

const GOLDEN_CAMERA_INFO: &str = concat!(
    "0001000005000000060000000400000063616d00e0010000800200000a000000706c756d625f626f62000000",
    "0500000000000000000000000000000000000000000000000000000000000000000000000000000000000000",
    "00000000000000000000794000000000000000000000000000f8734000000000000000000000000000007940",
    "0000000000f06d4000000000000000000000000000000000000000000000f03f000000000000f03f00000000",
    "0000000000000000000000000000000000000000000000000000f03f00000000000000000000000000000000",
    "0000000000000000000000000000f03f000000000000794000000000000000000000000000f8734000000000",
    "00000000000000000000000000000000000079400000000000f06d4000000000000000000000000000000000",
    "0000000000000000000000000000f03f00000000000000000000000000000000010000000200000003000000",
    "0400000001",
);

const GOLDEN_TWIST: &str = concat!(
    "00010000000000000000e03f0000000000000000000000000000000000000000000000000000000000000000",
    "000000000000d03f",
);

const GOLDEN_STRING: &str = "00010000080000007b2261223a317d00";

#[test]
fn a_transform_message_is_rosbags_bytes() {
    let tf = TfMessage {
        transforms: vec![TransformStamped {
            header: h(3, 500_000_001, "odom"),
            child_frame_id: "base_link",
            translation: Vector3 {
                x: 1.5,
                y: -2.0,
                z: 0.0,
            },
            rotation: Quaternion {
                x: 0.0,
                y: 0.0,
                z: 0.5,
                w: 0.75,
            },
        }],
    };
    assert_eq!(tf.encode().unwrap(), hex(GOLDEN_TF));
}

#[test]
fn odometry_is_rosbags_bytes() {
    let mut pose_covariance = [0.0; 36];
    (pose_covariance[0], pose_covariance[35]) = (0.25, -1.0);
    let mut twist_covariance = [0.0; 36];
    twist_covariance[7] = 2.0;
    let o = msgs::Odometry {
        header: h(12, 34, "odom"),
        child_frame_id: "base_link",
        position: Vector3 {
            x: 1.0,
            y: 2.0,
            z: 0.0,
        },
        orientation: Quaternion {
            x: 0.0,
            y: 0.0,
            z: 0.5,
            w: 0.25,
        },
        pose_covariance,
        linear: Vector3 {
            x: 0.5,
            ..Default::default()
        },
        angular: Vector3 {
            z: -0.125,
            ..Default::default()
        },
        twist_covariance,
    };
    assert_eq!(o.encode().unwrap(), hex(GOLDEN_ODOMETRY));
}

#[test]
fn images_are_rosbags_bytes() {
    let img = Image {
        header: h(1, 2, "cam"),
        height: 1,
        width: 2,
        encoding: "rgb8",
        is_bigendian: 0,
        step: 6,
        data: &[1, 2, 3, 4, 5, 6],
    };
    assert_eq!(img.encode().unwrap(), hex(GOLDEN_IMAGE));
    let jpeg = CompressedImage {
        header: h(1, 2, "cam"),
        format: "jpeg",
        data: &[0xff, 0xd8, 0xff],
    };
    assert_eq!(jpeg.encode().unwrap(), hex(GOLDEN_COMPRESSED));
}

#[test]
fn camera_info_is_rosbags_bytes() {
    let info = CameraInfo {
        header: h(5, 6, "cam"),
        height: 480,
        width: 640,
        distortion_model: "plumb_bob",
        d: &[0.0; 5],
        k: [400.0, 0.0, 319.5, 0.0, 400.0, 239.5, 0.0, 0.0, 1.0],
        r: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
        p: [
            400.0, 0.0, 319.5, 0.0, 0.0, 400.0, 239.5, 0.0, 0.0, 0.0, 1.0, 0.0,
        ],
        binning_x: 0,
        binning_y: 0,
        roi: RegionOfInterest {
            x_offset: 1,
            y_offset: 2,
            height: 3,
            width: 4,
            do_rectify: true,
        },
    };
    assert_eq!(info.encode().unwrap(), hex(GOLDEN_CAMERA_INFO));
    // The recorder's camera info of the shipped calibration is this message
    // but for its header and region of interest.
    let ros2 = Ros2 {
        image: ImageMode::Raw,
        camera: CameraCalibration::default(),
    };
    let ours = CameraInfo {
        header: h(5, 6, OPTICAL_FRAME),
        roi: RegionOfInterest::default(),
        ..info
    };
    assert_eq!(
        ros2.camera_info(5_000_000_006).unwrap(),
        ours.encode().unwrap()
    );
}

#[test]
fn twist_and_string_are_rosbags_bytes() {
    let t = Twist {
        linear: Vector3 {
            x: 0.5,
            ..Default::default()
        },
        angular: Vector3 {
            z: 0.25,
            ..Default::default()
        },
    };
    assert_eq!(t.encode().unwrap(), hex(GOLDEN_TWIST));
    let s = StringMsg { data: "{\"a\":1}" };
    assert_eq!(s.encode().unwrap(), hex(GOLDEN_STRING));
}

#[test]
fn payloads_become_the_profile_messages() {
    let ros2 = Ros2 {
        image: ImageMode::Raw,
        camera: CameraCalibration::default(),
    };
    let o = Odometry {
        seq: 4,
        time_ns: 12_000_000_034,
        x_m: 1.0,
        y_m: 2.0,
        forward_mps: 0.5,
        turn_rate_radps: -0.125,
        ..Default::default()
    };
    let rs = ros2.odometry_records(&o, 99).unwrap();
    assert_eq!((rs[0].chan, rs[1].chan), (Chan::Odometry, Chan::Tf));
    assert_eq!((rs[0].sequence, rs[0].log_time_ns), (4, 99));
    assert_eq!(rs[0].publish_time_ns, 12_000_000_034);
    // The golden odometry but for the orientation (heading 0) and covariances.
    let golden = hex(GOLDEN_ODOMETRY);
    let q_at = 4 + 64; // after header, child frame id and position
    assert_eq!(rs[0].data[..q_at], golden[..q_at]);
    let s = Steering {
        seq: 9,
        time_ns: 5,
        forward_mps: 0.5,
        turn_rate_radps: 0.25,
        ..Default::default()
    };
    let r = ros2.steering_record(&s, 7).unwrap();
    assert_eq!((r.chan, r.data), (Chan::Steering, hex(GOLDEN_TWIST)));
    let c = ros2.compass_record(&CompassHeading::default(), 7).unwrap();
    let json = serde_json::to_string(&CompassHeading::default()).unwrap();
    assert_eq!(c.data, StringMsg { data: &json }.encode().unwrap());
}

#[test]
fn the_channel_table_declares_ros2_types() {
    for image in [ImageMode::Raw, ImageMode::Jpeg { quality: 80 }] {
        let t = channel_table(image);
        assert_eq!(t.len(), CHANNELS.len());
        for (d, _) in &t {
            assert_eq!(
                (d.schema_encoding.as_str(), d.message_encoding.as_str()),
                ("ros2msg", "cdr")
            );
            assert!(d.topic.starts_with('/'), "{}", d.topic);
            assert!(d.schema_name.contains("/msg/"), "{}", d.schema_name);
        }
        let frame = &t[0].0;
        let want = match image {
            ImageMode::Raw => ("/camera/image_raw", "sensor_msgs/msg/Image"),
            ImageMode::Jpeg { .. } => (
                "/camera/image_raw/compressed",
                "sensor_msgs/msg/CompressedImage",
            ),
        };
        assert_eq!((frame.topic, frame.schema_name.as_str()), want);
    }
}

#[test]
fn a_frame_is_an_image_and_its_camera_info() {
    let ros2 = Ros2 {
        image: ImageMode::Raw,
        camera: CameraCalibration::default(),
    };
    let hd = FrameHeader::rgb8(42, 3_500_000_001, 1);
    let px: Vec<u8> = (0..FRAME_BYTES).map(|i| (i % 251) as u8).collect();
    let rs = ros2.frame_records(&hd, &px, 9).unwrap();
    assert_eq!((rs[0].chan, rs[1].chan), (Chan::Frame, Chan::CameraInfo));
    let d = &rs[0].data;
    // Header (stamp 3 s 500000001 ns, frame id), 480, 640, "rgb8", 0, 1920.
    assert_eq!(d[4..12], [3, 0, 0, 0, 0x01, 0x65, 0xcd, 0x1d]);
    assert_eq!(
        d.len() - FRAME_BYTES,
        4 + 8 + 4 + 21 + 3 + 8 + 4 + 8 + 4 + 4
    );
    assert_eq!(&d[d.len() - FRAME_BYTES..], px.as_slice());
    let mut bad = hd;
    bad.width_px = 320;
    assert!(ros2.frame_records(&bad, &px, 9).is_err());
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn no_payload_makes_an_encoder_panic(
        f in proptest::collection::vec(any::<f64>(), 8),
        n in proptest::collection::vec(any::<u64>(), 6),
        bytes in proptest::collection::vec(any::<u8>(), 0..200),
        w in any::<u32>(),
        jpeg in any::<bool>(),
    ) {
        let image = if jpeg { ImageMode::Jpeg { quality: (w % 101) as u8 } } else { ImageMode::Raw };
        let ros2 = Ros2 { image, camera: CameraCalibration { fx_px: f[0], tilt_deg: f[1], ..Default::default() } };
        let o = Odometry { seq: n[0], time_ns: n[1], x_m: f[2], y_m: f[3], heading_rad: f[4], forward_mps: f[5], turn_rate_radps: f[6], ..Default::default() };
        prop_assert!(ros2.odometry_records(&o, n[2]).is_ok());
        let g = GroundTruthPose { seq: n[0], time_ns: n[1], east_m: f[2], north_m: f[3], yaw_rad: f[7], ..Default::default() };
        prop_assert!(ros2.ground_truth_records(&g, n[2]).is_ok());
        let s = Steering { seq: n[3], time_ns: n[4], forward_mps: f[5], turn_rate_radps: f[6], ..Default::default() };
        prop_assert!(ros2.steering_record(&s, n[5]).is_ok());
        let _ = ros2.crossing_record(&CrossingDescription::default(), n[5]);
        let _ = ros2.decision_record(&ExitDecision::default(), n[5]);
        let _ = ros2.map_record(&bytes, n[0], n[1]);
        let _ = ros2.static_tf_record(n[2]);
        let _ = ros2.camera_info(n[3]);
        // A header of any fields over any bytes is refused or recorded.
        let hd = FrameHeader { seq: n[0], capture_time_ns: n[1], width_px: w % 2048, height_px: (w >> 11) % 2048, stride_bytes: w, ..FrameHeader::rgb8(0, 0, 1) };
        let _ = ros2.frame_records(&hd, &bytes, n[2]);
    }
}
