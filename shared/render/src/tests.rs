//! Renderer tests against ground truth: pixels projected through the
//! calibration to the world and classified by a plain colour rule, compared
//! with `World::surface_at`.

use super::*;
use vtm_world::{azimuth_to_yaw, CameraCalibration, Surface};

fn world(name: &str) -> World {
    let p = format!("{}/../../worlds/{name}.toml", env!("CARGO_MANIFEST_DIR"));
    World::load(std::path::Path::new(&p)).unwrap()
}

/// What a pixel neighbourhood looks like, by a colour rule that knows nothing
/// of the renderer: green-dominant is grass, a strongly red-dominant blob is
/// the (red) base marker, anything else (sand, grey-brown) is path.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Looks {
    Grass,
    Path,
    Marker,
}

fn looks(frame: &[u8], w: usize, h: usize, u: usize, v: usize) -> Looks {
    // Mean over a 5x5 window to see through grain and sensor noise.
    let (mut r, mut g, mut b, mut n) = (0u32, 0u32, 0u32, 0u32);
    for y in v.saturating_sub(2)..(v + 3).min(h) {
        for x in u.saturating_sub(2)..(u + 3).min(w) {
            let k = 3 * (y * w + x);
            r += frame[k] as u32;
            g += frame[k + 1] as u32;
            b += frame[k + 2] as u32;
            n += 1;
        }
    }
    let (r, g, b) = (
        r as f64 / n as f64,
        g as f64 / n as f64,
        b as f64 / n as f64,
    );
    if r > 1.8 * g && r > 1.8 * b {
        Looks::Marker
    } else if g > 1.15 * r {
        Looks::Grass
    } else {
        Looks::Path
    }
}

fn expected(s: Surface) -> Looks {
    match s {
        Surface::Grass => Looks::Grass,
        Surface::Path => Looks::Path,
        Surface::BaseMarker => Looks::Marker,
    }
}

/// Poses to test in a world: the start, every crossing facing every exit,
/// points along every path at both travel directions and offset sideways,
/// and an approach to the base.
fn poses(w: &World) -> Vec<Pose2> {
    let mut out = vec![w.start_pose()];
    for c in 0..w.crossings.len() {
        let at = w.crossings[c].at;
        for e in w.exits(c) {
            out.push(Pose2::new(at.x, at.y, azimuth_to_yaw(e.azimuth_deg)));
        }
    }
    for (i, p) in w.paths.iter().enumerate() {
        for from in [p.a, p.b] {
            for (k, side) in [(0.3, 0.0), (0.6, 0.4), (0.8, -0.3)] {
                let (q, yaw) = w.point_along(i, from, k * p.length_m);
                let l = Vector2::new(-yaw.sin(), yaw.cos());
                let q = q + l * side;
                out.push(Pose2::new(q.x, q.y, yaw + 0.15 * side));
            }
        }
    }
    let b = w.crossings[w.base.crossing].at;
    let e = w.exits(w.base.crossing)[0];
    let (q, yaw) = w.point_along(e.path, w.base.crossing, 2.0);
    let _ = b;
    out.push(Pose2::new(q.x, q.y, yaw + std::f64::consts::PI));
    out
}

/// Pixels seeing ground further ahead than this are not compared.
const MAX_COMPARE_M: f64 = 7.0;

struct Agreement {
    agree: usize,
    total: usize,
    per_class: [usize; 3],
}

fn agreement(world: &World, seed: u64, step: usize) -> Agreement {
    let cam = CameraModel::default();
    let r = Renderer::new(world, &cam, seed);
    let (w, h) = (r.width(), r.height());
    let mut frame = vec![0u8; r.frame_len()];
    let mut a = Agreement {
        agree: 0,
        total: 0,
        per_class: [0; 3],
    };
    let ring: Vec<Vector2<f64>> = (0..8)
        .map(|k| {
            let t = k as f64 * std::f64::consts::TAU / 8.0;
            Vector2::new(t.cos(), t.sin()) * 0.18
        })
        .collect();
    for (fi, pose) in poses(world).iter().enumerate() {
        r.render_into(pose, fi as u64, &mut frame);
        for v in (2..h - 2).step_by(step) {
            for u in (2..w - 2).step_by(step) {
                // Sky, and ground further than the vision service looks
                // (where a 5x5 window spans decimetres), are not compared.
                let Some(g) = cam.pixel_to_ground(u as f64, v as f64) else {
                    continue;
                };
                if g.x > MAX_COMPARE_M {
                    continue;
                }
                let p = pose.to_world(g);
                let s = world.surface_at(p);
                // Away from edges: the class is the same 18 cm around.
                if ring.iter().any(|d| world.surface_at(p + d) != s) {
                    continue;
                }
                a.total += 1;
                a.per_class[s as usize] += 1;
                if looks(&frame, w, h, u, v) == expected(s) {
                    a.agree += 1;
                }
            }
        }
    }
    a
}

#[test]
fn rendered_classes_match_ground_truth_in_small_world() {
    let a = agreement(&world("small"), 3, 23);
    let frac = a.agree as f64 / a.total as f64;
    eprintln!(
        "small: agreement {frac:.4} over {} samples {:?}",
        a.total, a.per_class
    );
    assert!(frac >= 0.98, "agreement {frac:.4} over {} samples", a.total);
    // Both classes and the marker are actually sampled.
    assert!(
        a.per_class[0] > 1000 && a.per_class[1] > 1000,
        "{:?}",
        a.per_class
    );
    assert!(
        a.per_class[2] > 10,
        "base marker not seen: {:?}",
        a.per_class
    );
}

#[test]
fn rendered_classes_match_ground_truth_in_rosarium_other_seed() {
    let a = agreement(&world("rosarium"), 99, 29);
    let frac = a.agree as f64 / a.total as f64;
    assert!(frac >= 0.98, "agreement {frac:.4} over {} samples", a.total);
}

#[test]
fn deterministic_and_noise_depends_on_frame_seq() {
    let w = world("minimal");
    let cam = CameraModel::default();
    let r1 = Renderer::new(&w, &cam, 5);
    let r2 = Renderer::new(&w, &cam, 5);
    let pose = w.start_pose();
    let mut a = vec![0u8; r1.frame_len()];
    let mut b = vec![0xffu8; r1.frame_len()];
    r1.render_into(&pose, 17, &mut a);
    r2.render_into(&pose, 17, &mut b);
    // Same inputs, same bytes; and every byte was written (the buffers
    // started out different).
    assert!(a == b);
    let mut c = vec![0u8; r1.frame_len()];
    r1.render_into(&pose, 18, &mut c);
    let differ = a.iter().zip(&c).filter(|(x, y)| x != y).count();
    assert!(
        differ > a.len() / 2,
        "sensor noise should change most bytes"
    );
    // ... but only as noise and exposure jitter (+-3%): the mean stays close.
    let mean = |f: &[u8]| f.iter().map(|&x| x as f64).sum::<f64>() / f.len() as f64;
    assert!((mean(&a) - mean(&c)).abs() < 0.07 * mean(&a));
    // A different seed gives a different texture.
    let r3 = Renderer::new(&w, &cam, 6);
    r3.render_into(&pose, 17, &mut c);
    assert!(a != c);
}

#[test]
fn uninit_variant_writes_the_same_frame() {
    let w = world("minimal");
    let r = Renderer::new(&w, &CameraModel::default(), 1);
    let pose = Pose2::new(3.0, 0.3, 0.2);
    let mut a = vec![0u8; r.frame_len()];
    r.render_into(&pose, 4, &mut a);
    let mut u = vec![MaybeUninit::<u8>::uninit(); r.frame_len()];
    r.render_into_uninit(&pose, 4, &mut u).unwrap();
    // SAFETY: render_into_uninit returned Ok: it wrote every byte.
    let b: Vec<u8> = u.iter().map(|x| unsafe { x.assume_init() }).collect();
    assert!(a == b);
}

#[test]
fn uninit_variant_refuses_a_buffer_of_another_size() {
    // A camera calibrated at 320x240 renders 230400-byte frames; the frame
    // transport loans 640x480x3. That must be an error, never a half-written loan.
    let w = world("minimal");
    let cal = CameraCalibration {
        width_px: 320,
        height_px: 240,
        ..*CameraModel::default().calibration()
    };
    let r = Renderer::new(&w, &CameraModel::new(cal).unwrap(), 1);
    let pose = Pose2::new(3.0, 0.3, 0.2);
    for len in [640 * 480 * 3, 320 * 240 * 3 - 1, 320 * 240 * 3 + 3, 0] {
        let mut u = vec![MaybeUninit::<u8>::new(7); len];
        let e = r.render_into_uninit(&pose, 4, &mut u).unwrap_err();
        assert_eq!(e.buffer_bytes, len);
        assert!(e.to_string().contains("320x240"), "{e}");
        // SAFETY: every element was initialised to 7 above.
        assert!(
            u.iter().all(|x| unsafe { x.assume_init() } == 7),
            "nothing written"
        );
    }
}

#[test]
fn short_or_long_buffers_do_not_panic() {
    let w = world("minimal");
    let r = Renderer::new(&w, &CameraModel::default(), 1);
    let pose = w.start_pose();
    let mut short = vec![7u8; 1000];
    r.render_into(&pose, 0, &mut short);
    let mut long = vec![7u8; r.frame_len() + 5];
    r.render_into(&pose, 0, &mut long);
    assert_eq!(&long[r.frame_len()..], &[7u8; 5]);
    r.render_into(&pose, 0, &mut []);
    // Poses far outside the world see grass, not a panic.
    let far = Pose2::new(1e6, -1e6, 1.0);
    r.render_into(&far, 0, &mut long);
    let non_finite = Pose2::new(f64::NAN, 0.0, f64::INFINITY);
    r.render_into(&non_finite, 0, &mut long);
}

#[test]
fn sky_above_the_horizon() {
    let w = world("minimal");
    let cal = CameraCalibration {
        tilt_deg: 5.0,
        ..CameraCalibration::default()
    };
    let cam = CameraModel::new(cal).unwrap();
    let r = Renderer::new(&w, &cam, 1);
    let mut f = vec![0u8; r.frame_len()];
    r.render_into(&w.start_pose(), 0, &mut f);
    // Top-left pixel looks up: sky blue.
    assert!(cam.pixel_to_ground(0.0, 0.0).is_none());
    let (red, green, blue) = (f[0], f[1], f[2]);
    assert!(blue > green && green > red && blue > 200, "{:?}", &f[..3]);
    // Bottom row sees the ground.
    let k = r.frame_len() - 3;
    assert!(f[k + 2] < 200);
}

#[test]
fn base_marker_colour_follows_the_world() {
    let text = std::fs::read_to_string(format!(
        "{}/../../worlds/rosarium.toml",
        env!("CARGO_MANIFEST_DIR")
    ))
    .unwrap()
    .replace("#d22828", "#2040e0")
    .replace("radius_m = 0.5", "radius_m = 0.6");
    let w = World::from_toml_str(&text).unwrap();
    let cam = CameraModel::default();
    let r = Renderer::new(&w, &cam, 2);
    // Stand 3 m before the base facing it: the base centre is in view.
    let b = w.crossings[w.base.crossing].at;
    let pose = Pose2::new(b.x - 3.0, b.y, 0.0);
    let mut f = vec![0u8; r.frame_len()];
    r.render_into(&pose, 0, &mut f);
    let (u, v) = cam.ground_to_pixel(pose.to_robot(b)).unwrap();
    let (u, v) = (u.round() as usize, v.round() as usize);
    let k = 3 * (v * r.width() + u);
    let px = &f[k..k + 3];
    assert!(px[2] as u32 > 2 * px[0] as u32 && px[2] > px[1], "{px:?}");
}

#[test]
fn row_rays_match_the_calibration_at_every_pixel() {
    let w = world("minimal");
    let cam = CameraModel::default();
    let r = Renderer::new(&w, &cam, 1);
    let mut worst: f64 = 0.0;
    for v in 0..r.height() {
        for u in (0..r.width()).step_by(7) {
            let truth = cam.pixel_to_ground(u as f64, v as f64);
            match (r.rows[v], truth) {
                (None, None) => {}
                (Some(_), Some(g)) if g.x > MAX_VIEW_M => {}
                (Some(ray), Some(g)) => {
                    let p = Vector2::new(ray.x_m, ray.y0_m + ray.dy_m * u as f64);
                    worst = worst.max((p - g).norm() / g.norm().max(1.0));
                }
                (a, b) => panic!("row {v}: renderer {a:?} vs calibration {b:?}"),
            }
        }
    }
    assert!(worst < 1e-9, "relative error {worst}");
}

/// Column where the rendered path's left edge lies on row `v` (first
/// path-looking 5x5 window scanning right from the left image border).
fn left_edge(frame: &[u8], w: usize, h: usize, v: usize) -> Option<usize> {
    (2..w - 2).find(|&u| looks(frame, w, h, u, v) == Looks::Path)
}

#[test]
fn path_edges_are_irregular_but_close_to_the_geometry() {
    // Straight 1.6 m path A-B of minimal, robot on its centreline facing B:
    // the geometric edge is the line 0.8 m to the left.
    let w = world("minimal");
    let cam = CameraModel::default();
    let r = Renderer::new(&w, &cam, 4);
    let half = 0.5 * w.paths[0].width_m;
    let mut frame = vec![0u8; r.frame_len()];
    let mut devs = Vec::new();
    for k in 0..6 {
        let pose = Pose2::new(3.0 + 1.1 * k as f64, 0.0, 0.0);
        r.render_into(&pose, k, &mut frame);
        for v in (300..r.height() - 2).step_by(6) {
            let g = cam.pixel_to_ground(0.0, v as f64).unwrap();
            let (u_edge, _) = cam.ground_to_pixel(Vector2::new(g.x, half)).unwrap();
            let Some(u) = left_edge(&frame, r.width(), r.height(), v) else {
                continue;
            };
            // Metres per pixel on this row, to express the deviation on the ground.
            let m_per_px = (cam.pixel_to_ground(1.0, v as f64).unwrap() - g).norm();
            devs.push((u as f64 - u_edge) * m_per_px);
        }
    }
    assert!(devs.len() > 100);
    let mean = devs.iter().sum::<f64>() / devs.len() as f64;
    let sd = (devs.iter().map(|d| (d - mean).powi(2)).sum::<f64>() / devs.len() as f64).sqrt();
    let worst = devs.iter().fold(0.0f64, |a, d| a.max(d.abs()));
    // Irregular: centimetres of wobble; close: never beyond the noise band.
    eprintln!(
        "edge: n {} mean {mean:.4} sd {sd:.4} worst {worst:.4}",
        devs.len()
    );
    assert!(sd > 0.01, "edge too regular: sd {sd:.4} m");
    assert!(
        worst < 0.2 && mean.abs() < 0.05,
        "edge off the geometry: mean {mean:.3} worst {worst:.3} m"
    );
}

#[test]
fn illumination_is_uneven_with_shadows() {
    // Mean brightness of 32x32 blocks of the path over many frames along the
    // paths spans a wide range (shadows, low-frequency field) while staying
    // clear of black and white.
    let w = world("small");
    let cam = CameraModel::default();
    let r = Renderer::new(&w, &cam, 8);
    let mut frame = vec![0u8; r.frame_len()];
    let (mut lo, mut hi) = (f64::INFINITY, 0.0f64);
    for (i, p) in w.paths.iter().enumerate() {
        for k in [0.25, 0.5, 0.75] {
            let (q, yaw) = w.point_along(i, p.a, k * p.length_m);
            r.render_into(&Pose2::new(q.x, q.y, yaw), i as u64, &mut frame);
            // The bottom-centre block is on the path.
            let (u0, v0) = (304, 440);
            let mut sum = 0.0;
            for v in v0..v0 + 32 {
                for u in u0..u0 + 32 {
                    let k = 3 * (v * r.width() + u);
                    sum += frame[k..k + 3].iter().map(|&b| b as f64).sum::<f64>() / 3.0;
                }
            }
            let mean = sum / 1024.0;
            lo = lo.min(mean);
            hi = hi.max(mean);
        }
    }
    eprintln!("brightness {lo:.1}..{hi:.1}");
    assert!(hi / lo > 1.3, "brightness range {lo:.1}..{hi:.1} too even");
    assert!(lo > 40.0 && hi < 230.0, "brightness range {lo:.1}..{hi:.1}");
}

/// A small deterministic generator for the pixel sets below.
fn lcg(state: &mut u64) -> u64 {
    *state = state
        .wrapping_mul(6_364_136_223_846_793_005)
        .wrapping_add(1_442_695_040_888_963_407);
    *state >> 33
}

#[test]
fn pixels_rendered_alone_equal_the_whole_frame() {
    // The stepped pipeline renders only the pixels vision reads. Every one
    // of them must be the byte the whole-frame reference gives, wherever
    // the run starts in a row (noise index, fixed-point stepping), in sky
    // rows and ground rows, on every level of detail; the rest is untouched.
    let cam = CameraModel::default();
    let mut st = 5u64;
    for name in ["minimal", "large", "rosarium"] {
        let w = world(name);
        let r = Renderer::new(&w, &cam, 3);
        let n = r.frame_len() / 3;
        let mut full = vec![0u8; r.frame_len()];
        for (i, c) in w.crossings.iter().enumerate().take(4) {
            let pose = Pose2::new(c.at.x + 0.7, c.at.y - 0.3, i as f64 * 1.3);
            let seq = 100 + i as u64;
            r.render_into(&pose, seq, &mut full);
            // Random pixels, whole rows and single pixels at row ends.
            let mut px: Vec<u32> = (0..5000)
                .map(|_| (lcg(&mut st) % n as u64) as u32)
                .collect();
            let w_px = cam.width_px();
            px.extend((0..w_px).map(|u| 240 * w_px + u));
            px.extend([0, w_px - 1, n as u32 - 1, n as u32 + 5]);
            let runs = r.pixel_runs(&px);
            let mut part = vec![0xA5u8; r.frame_len()];
            r.render_pixels_into(&pose, seq, &runs, &mut part).unwrap();
            let mut drawn = vec![false; n];
            for &(v, u0, u1) in runs.runs() {
                for u in u0..u1 {
                    drawn[(v * w_px + u) as usize] = true;
                }
            }
            assert_eq!(drawn.iter().filter(|&&d| d).count(), runs.pixels());
            for (k, d) in drawn.iter().enumerate() {
                let (a, b) = (&full[3 * k..3 * k + 3], &part[3 * k..3 * k + 3]);
                if *d {
                    assert_eq!(a, b, "{name}: pixel {k} differs from the whole frame");
                } else {
                    assert_eq!(b, [0xA5; 3], "{name}: pixel {k} was not asked for");
                }
            }
        }
    }
}

#[test]
fn pixels_rendered_alone_refuse_another_frame_size() {
    let w = world("minimal");
    let r = Renderer::new(&w, &CameraModel::default(), 1);
    let runs = r.pixel_runs(&[0, 1, 2]);
    let pose = Pose2::new(3.0, 0.3, 0.2);
    let mut short = vec![7u8; r.frame_len() - 3];
    assert!(r.render_pixels_into(&pose, 1, &runs, &mut short).is_err());
    assert!(short.iter().all(|&b| b == 7), "nothing written");
}
