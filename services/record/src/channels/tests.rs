use super::*;
use foxglove::Decode;
use vtm_shared::payloads::{source_kind, FRAME_BYTES};

#[test]
fn every_channel_has_a_named_schema() {
    let t = channel_table(ImageMode::Raw);
    assert_eq!(t.len(), Chan::ALL.len());
    let name = |c: Chan| t.iter().find(|d| d.chan == c).unwrap().schema_name.clone();
    assert_eq!(name(Chan::Frame), "foxglove.RawImage");
    assert_eq!(name(Chan::OdometryPose), "foxglove.PoseInFrame");
    assert_eq!(name(Chan::Tf), "foxglove.FrameTransform");
    assert_eq!(name(Chan::Compass), "vtm.CompassHeading.v1");
    let jpeg = channel_def(Chan::Frame, ImageMode::Jpeg { quality: 80 }).unwrap();
    assert_eq!(jpeg.schema_name, "foxglove.CompressedImage");
    for d in &t {
        assert!(!d.schema_data.is_empty(), "{}", d.topic);
        if d.schema_encoding == "jsonschema" {
            let v: serde_json::Value = serde_json::from_slice(&d.schema_data).unwrap();
            assert_eq!(v["title"], d.schema_name.as_str());
        }
        assert_eq!(Chan::by_topic(d.topic), Some(d.chan));
    }
    // The crossing's schema names its exits, as Foxglove's panels show them.
    let c = channel_def(Chan::Crossing, ImageMode::Raw).unwrap();
    let text = String::from_utf8(c.schema_data).unwrap();
    assert!(text.contains("exits_azimuth_deg"), "{text}");
    // The ros2 profile's own channels are not the foxglove table's.
    for c in [Chan::CameraInfo, Chan::TfStatic] {
        assert!(channel_def(c, ImageMode::Raw).is_none(), "{c:?}");
        assert!(!Chan::ALL.contains(&c), "{c:?}");
    }
}

#[test]
fn a_frame_is_a_raw_image_with_its_capture_time() {
    let h = FrameHeader::rgb8(42, 3_500_000_001, source_kind::SIM);
    let px: Vec<u8> = (0..FRAME_BYTES).map(|i| (i % 251) as u8).collect();
    let r = frame_record(&h, &px, 9, ImageMode::Raw).unwrap();
    assert_eq!(
        (r.sequence, r.log_time_ns, r.publish_time_ns),
        (42, 9, 3_500_000_001)
    );
    let img = RawImage::decode(r.data.as_slice()).unwrap();
    assert_eq!((img.width, img.height, img.step), (640, 480, 1920));
    assert_eq!(img.encoding, "rgb8");
    assert_eq!(img.data.as_ref(), px.as_slice());
    let ts = img.timestamp.unwrap();
    assert_eq!((ts.sec(), ts.nsec()), (3, 500_000_001));
    // A frame the pipeline refuses is not recorded.
    let mut bad = h;
    bad.width_px = 320;
    assert!(frame_record(&bad, &px, 9, ImageMode::Raw)
        .unwrap_err()
        .to_string()
        .contains("320x480"));
}

#[test]
fn a_jpeg_frame_decodes_to_the_frame_size() {
    let h = FrameHeader::rgb8(1, 5, source_kind::SIM);
    let px = vec![120u8; FRAME_BYTES];
    let r = frame_record(&h, &px, 9, ImageMode::Jpeg { quality: 75 }).unwrap();
    let img = CompressedImage::decode(r.data.as_slice()).unwrap();
    assert_eq!(img.format, "jpeg");
    let d = image::load_from_memory(&img.data).unwrap().to_rgb8();
    assert_eq!(d.dimensions(), (640, 480));
    assert!(img.data.len() < FRAME_BYTES / 10);
}

#[test]
fn odometry_is_lossless_json_and_a_pose() {
    let o = Odometry {
        seq: 7,
        time_ns: 123,
        x_m: 1.0 / 3.0,
        y_m: -2.5,
        heading_rad: std::f64::consts::FRAC_PI_2,
        session: 2,
        ..Default::default()
    };
    let rs = odometry_records(&o, 200);
    assert_eq!(rs.len(), 3);
    let back: Odometry = serde_json::from_slice(&rs[0].data).unwrap();
    assert_eq!(back, o);
    let p = PoseInFrame::decode(rs[1].data.as_slice()).unwrap();
    assert_eq!(p.frame_id, "odom");
    let q = p.pose.unwrap().orientation.unwrap();
    // A quarter turn about z.
    assert!((q.z - (0.5f64).sqrt()).abs() < 1e-12 && (q.w - (0.5f64).sqrt()).abs() < 1e-12);
    let tf = FrameTransform::decode(rs[2].data.as_slice()).unwrap();
    assert_eq!(
        (tf.parent_frame_id.as_str(), tf.child_frame_id.as_str()),
        ("odom", "base_link")
    );
}

#[test]
fn topics_are_selected_by_name() {
    let all: TopicSelection = "all".parse().unwrap();
    assert!(all.contains("camera/frame") && all.contains("explorer/map"));
    let some: TopicSelection = "vision/crossing, explorer/decision".parse().unwrap();
    assert!(some.contains("vision/crossing") && !some.contains("camera/frame"));
    let e = "vision/crossings".parse::<TopicSelection>().unwrap_err();
    assert!(
        e.contains("\"vision/crossings\" is not a topic") && e.contains("camera/frame"),
        "{e}"
    );
    assert!("".parse::<TopicSelection>().is_err());
}

#[test]
fn the_map_must_be_a_json_object() {
    assert!(map_record(b"{\"format\":\"vtm-map/1\"}", 1, 5).is_ok());
    assert!(map_record(b"{\"format\":", 1, 5)
        .unwrap_err()
        .to_string()
        .contains("not JSON"));
    assert!(map_record(b"[1]", 1, 5).is_err());
}
