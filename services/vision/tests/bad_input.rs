//! Bad input never panics and always stops the robot with a reason.

use proptest::prelude::*;
use vtm_shared::payloads::behaviour;
use vtm_vision::{Genav, InputFault, OdomPose, StepInput, VisionConfig};
use vtm_world::{CameraModel, World};

const N: usize = 640 * 480 * 3;

fn input() -> StepInput {
    StepInput {
        now_ns: 1_000_000_000,
        compass_deg: Some(90.0),
        odom: Some(OdomPose::default()),
    }
}

fn genav() -> Genav {
    Genav::new(VisionConfig::default(), CameraModel::default())
}

fn assert_stopped(g: &mut Genav, frame: &[u8], inp: &StepInput) -> InputFault {
    let out = g.step(frame, inp);
    assert_eq!(out.steering.forward_mps, 0.0);
    assert_eq!(out.steering.turn_rate_radps, 0.0);
    assert!(out.crossing.is_none());
    out.fault.expect("a reason for the stop")
}

fn world_frame() -> Vec<u8> {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../worlds/minimal.toml"
    ))
    .unwrap();
    let world = World::from_toml_str(&text).unwrap();
    let cam = CameraModel::default();
    let r = vtm_render::Renderer::new(&world, &cam, 3);
    let mut f = vec![0u8; N];
    r.render_into(&world.start_pose(), 1, &mut f);
    f
}

#[test]
fn wrong_size_frames_stop() {
    let mut g = genav();
    for len in [0, 1, 3, N - 1, N + 1, 320 * 240 * 3, 640 * 480 * 4] {
        let f = vec![128u8; len];
        match assert_stopped(&mut g, &f, &input()) {
            InputFault::FrameSize { got, want } => assert_eq!((got, want), (len, N)),
            other => panic!("{other:?}"),
        }
    }
}

#[test]
fn black_white_and_noise_frames_stop() {
    let mut g = genav();
    assert!(matches!(
        assert_stopped(&mut g, &vec![0u8; N], &input()),
        InputFault::Dark { .. }
    ));
    assert!(matches!(
        assert_stopped(&mut g, &vec![255u8; N], &input()),
        InputFault::Saturated { .. }
    ));
    let mut seed = 99u64;
    let noise: Vec<u8> = (0..N)
        .map(|_| {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 56) as u8
        })
        .collect();
    assert!(matches!(
        assert_stopped(&mut g, &noise, &input()),
        InputFault::Noise { .. }
    ));
    // A uniform grass-green frame has no path.
    let green: Vec<u8> = (0..N).map(|i| [70u8, 120, 50][i % 3]).collect();
    assert_eq!(assert_stopped(&mut g, &green, &input()), InputFault::NoPath);
}

#[test]
fn silent_compass_or_missing_odometry_stops_and_recovers() {
    let f = world_frame();
    let mut g = genav();
    // With everything present the robot drives on the path.
    let out = g.step(&f, &input());
    assert!(out.fault.is_none(), "{:?}", out.fault);
    assert!(out.steering.forward_mps > 0.1);
    assert_eq!(out.steering.mode, behaviour::TRAVERSE);
    let mut inp = input();
    inp.compass_deg = None;
    assert_eq!(assert_stopped(&mut g, &f, &inp), InputFault::CompassSilent);
    inp.compass_deg = Some(f64::NAN);
    assert_eq!(assert_stopped(&mut g, &f, &inp), InputFault::CompassSilent);
    let mut inp = input();
    inp.odom = None;
    assert_eq!(
        assert_stopped(&mut g, &f, &inp),
        InputFault::OdometryMissing
    );
    // Back to normal.
    assert!(g.step(&f, &input()).steering.forward_mps > 0.1);
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, .. ProptestConfig::default() })]
    #[test]
    fn arbitrary_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..4096), full in any::<bool>(), fill in any::<u8>()) {
        let mut g = genav();
        let frame: Vec<u8> = if full {
            (0..N).map(|i| if i < bytes.len() { bytes[i] } else { fill }).collect()
        } else {
            bytes
        };
        let out = g.step(&frame, &input());
        prop_assert!(out.steering.forward_mps.is_finite() && out.steering.turn_rate_radps.is_finite());
        prop_assert!(out.steering.forward_mps >= 0.0);
    }
}
