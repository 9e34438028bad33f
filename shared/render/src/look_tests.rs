//! The appearance model against ground truth: an empty `[appearance]` is the
//! built-in look, hard shadows fall where the sun and the caster put them,
//! patches cover about their share of the grass, and partial frames still
//! equal whole ones.

use super::*;
use vtm_world::geometry::closest_on_segment;

/// A shipped world with `table` appended (and `top` after its name).
fn world_with(name: &str, top: &str, table: &str) -> World {
    let p = format!("{}/../../worlds/{name}.toml", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(p).unwrap();
    let name_line = format!("name = \"{name}\"\n");
    let text = text.replacen(&name_line, &format!("{name_line}{top}\n"), 1);
    World::from_toml_str(&format!("{text}\n{table}")).unwrap()
}

fn frame(world: &World, seed: u64, pose: &Pose2, seq: u64) -> Vec<u8> {
    let r = Renderer::new(world, &CameraModel::default(), seed);
    let mut f = vec![0u8; r.frame_len()];
    r.render_into(pose, seq, &mut f);
    f
}

#[test]
fn an_empty_appearance_table_is_the_built_in_look() {
    let plain = world_with("middle", "", "");
    let empty = world_with("middle", "", "[appearance]\n");
    assert!(plain.appearance.is_none() && empty.appearance.is_some());
    for (k, pose) in [plain.start_pose(), Pose2::new(3.0, -2.0, 1.0)]
        .iter()
        .enumerate()
    {
        assert!(frame(&plain, 4, pose, k as u64) == frame(&empty, 4, pose, k as u64));
    }
}

/// World points seen by the pixels of the default camera within `max_m`.
fn ground_pixels(pose: &Pose2, max_m: f64) -> Vec<(usize, Vector2<f64>)> {
    let cam = CameraModel::default();
    let (w, h) = (cam.width_px() as usize, cam.height_px() as usize);
    let mut out = Vec::new();
    for v in 0..h {
        for u in 0..w {
            if let Some(g) = cam
                .pixel_to_ground(u as f64, v as f64)
                .filter(|g| g.x < max_m)
            {
                out.push((v * w + u, pose.to_world(g)));
            }
        }
    }
    out
}

#[test]
fn a_tree_shadow_falls_across_the_path_where_the_sun_puts_it() {
    // Tree 3 m north of the A-B path (y = 0), canopy at 3 m, sun due north
    // at 45 degrees: the canopy's shadow is centred on the path at (8, 0).
    let sun = "[appearance.sun]\nazimuth_deg = 0.0\nelevation_deg = 45.0\novercast = 0.0\n";
    let tree = "[[appearance.shadow_caster]]\nkind = \"tree\"\nat = [8.0, 3.0]\nheight_m = 3.0\nradius_m = 1.2\n";
    let lit = world_with("minimal", "", sun);
    let shaded = world_with("minimal", "", &format!("{sun}{tree}"));
    let pose = Pose2::new(4.5, 0.0, 0.0);
    let (a, b) = (frame(&lit, 2, &pose, 5), frame(&shaded, 2, &pose, 5));
    let (centre, trunk) = (Vector2::new(8.0, 0.0), Vector2::new(8.0, 3.0));
    let (mut core, mut core_lit, mut changed_outside) = (0.0, 0.0, 0);
    for (i, p) in ground_pixels(&pose, 7.0) {
        let lum = |f: &[u8]| f[3 * i..3 * i + 3].iter().map(|&c| c as f64).sum::<f64>();
        let off_trunk = (p - closest_on_segment(p, trunk, centre).0).norm();
        if (p - centre).norm() < 0.85 * 1.2 {
            core += lum(&b);
            core_lit += lum(&a);
        } else if (p - centre).norm() > 1.2 * 1.15 && off_trunk > 0.25 {
            changed_outside += usize::from(a[3 * i..3 * i + 3] != b[3 * i..3 * i + 3]);
        }
    }
    // Clear sun: a hard shadow keeps 1 - 0.6 = 40% of the light.
    let ratio = core / core_lit;
    assert!(
        (0.34..0.47).contains(&ratio),
        "shadow keeps {ratio:.3} of the light"
    );
    assert_eq!(changed_outside, 0, "pixels outside the shadow changed");
}

#[test]
fn patches_cover_about_their_share_of_the_grass() {
    let share = |density: f64| {
        let table = format!("[appearance.ground]\npatch_density = {density}\npatch_size_m = 0.6\n");
        let w = world_with("minimal", "", &table);
        let pose = Pose2::new(4.0, 2.5, 0.0); // beside the A-B path, over grass
        let f = frame(&w, 3, &pose, 1);
        let (mut grass, mut pathlike) = (0, 0);
        for (i, p) in ground_pixels(&pose, 5.0) {
            if w.nearest_path(p).1 < 2.0 || (p - Vector2::new(0.0, 0.0)).norm() < 3.0 {
                continue;
            }
            let px = &f[3 * i..3 * i + 3];
            grass += 1;
            pathlike += usize::from((px[1] as f64) < 1.15 * px[0] as f64);
        }
        pathlike as f64 / grass as f64
    };
    let (none, some) = (share(0.0), share(0.2));
    assert!(none < 0.03, "{none}");
    assert!((0.08..0.4).contains(&some), "{some}");
}

#[test]
fn pixels_rendered_alone_equal_the_whole_frame_under_a_random_look() {
    let cam = CameraModel::default();
    for (name, seed) in [("minimal", 3u64), ("rosarium", 11)] {
        let w = world_with(name, &format!("appearance = \"random:{seed}\""), "");
        let a = w.appearance.as_ref().unwrap();
        assert!(!a.shadow_casters.is_empty(), "{name}: a look with shadows");
        let r = Renderer::new(&w, &cam, seed);
        let n = (r.width() * r.height()) as u32;
        let px: Vec<u32> = (0..n)
            .filter(|k| k % 7 == 0 || (k / 640) % 97 == 5)
            .collect();
        let runs = r.pixel_runs(&px);
        for (i, pose) in [w.start_pose(), Pose2::new(1.0, 0.5, 2.0)]
            .iter()
            .enumerate()
        {
            let mut full = vec![0u8; r.frame_len()];
            r.render_into(pose, 40 + i as u64, &mut full);
            let mut part = full.iter().map(|b| !b).collect::<Vec<u8>>();
            r.render_pixels_into(pose, 40 + i as u64, &runs, &mut part)
                .unwrap();
            for &k in &px {
                let k = k as usize;
                assert_eq!(
                    full[3 * k..3 * k + 3],
                    part[3 * k..3 * k + 3],
                    "{name}: pixel {k}"
                );
            }
        }
    }
}

#[test]
fn the_example_appearance_worlds_load_and_render() {
    for name in ["appearance-sunny", "appearance-random"] {
        let p = format!(
            "{}/../../tests/worlds/{name}.toml",
            env!("CARGO_MANIFEST_DIR")
        );
        let w = World::load(std::path::Path::new(&p)).unwrap();
        let a = w.appearance.as_ref().expect("an [appearance]");
        assert!(
            a.random_seed.is_some() || !a.shadow_casters.is_empty(),
            "{name}"
        );
        let plain = World {
            appearance: None,
            ..w.clone()
        };
        let pose = w.start_pose();
        assert!(
            frame(&w, 1, &pose, 0) != frame(&plain, 1, &pose, 0),
            "{name} changes the look"
        );
    }
}

/// Mean level `(r + g + b) / 3` of the ground within 12 m.
fn ground_mean(f: &[u8], pose: &Pose2) -> f64 {
    let px = ground_pixels(pose, 12.0);
    let sum: f64 = (px.iter())
        .map(|&(i, _)| f[3 * i..3 * i + 3].iter().map(|&c| c as f64).sum::<f64>() / 3.0)
        .sum();
    sum / px.len() as f64
}

#[test]
fn without_auto_exposure_an_exposure_state_changes_nothing() {
    let w = world_with("middle", "", "");
    let r = Renderer::new(&w, &CameraModel::default(), 2);
    let pose = w.start_pose();
    assert!(!r.auto_exposure());
    assert_eq!(r.exposure_target(&pose), Exposure::NEUTRAL);
    let mut a = vec![0u8; r.frame_len()];
    let mut b = vec![1u8; r.frame_len()];
    r.render_into(&pose, 3, &mut a);
    r.render_exposed_into(&pose, 3, Exposure { gain: 2.0 }, &mut b);
    assert!(a == b);
}

#[test]
fn auto_exposure_levels_the_ground_and_follows_it_with_a_lag() {
    let look = |overcast: f64, ae_s: f64| {
        let t = format!(
            "[appearance.sun]\novercast = {overcast}\n[appearance.camera]\nauto_exposure_lag_s = {ae_s}\n"
        );
        Renderer::new(&world_with("minimal", "", &t), &CameraModel::default(), 4)
    };
    let path_pose = Pose2::new(3.0, 0.0, 0.0);
    let mean = |r: &Renderer, pose: &Pose2, e: Option<Exposure>| {
        let mut f = vec![0u8; r.frame_len()];
        match e {
            Some(e) => r.render_exposed_into(pose, 1, e, &mut f),
            None => r.render_into(pose, 1, &mut f),
        }
        ground_mean(&f, pose)
    };
    // Fixed exposure: clear sun is far brighter than heavy overcast; with
    // auto-exposure both are near the reference level.
    let (sun, dull) = (
        mean(&look(0.0, 0.0), &path_pose, None),
        mean(&look(1.0, 0.0), &path_pose, None),
    );
    assert!(sun > 1.5 * dull, "{sun} {dull}");
    for overcast in [0.0, 1.0] {
        let m = mean(&look(overcast, 0.5), &path_pose, None);
        assert!(
            (m - AUTO_EXPOSURE_REF).abs() < 12.0,
            "overcast {overcast}: {m}"
        );
    }
    // From a settled gain on the bright path to a view of darker grass: a
    // first-order lag, and frames exposed by the lagging gain.
    let r = look(0.5, 0.5);
    let grass_pose = Pose2::new(4.0, -4.0, -std::f64::consts::FRAC_PI_2);
    let (on_path, on_grass) = (
        r.exposure_target(&path_pose),
        r.exposure_target(&grass_pose),
    );
    assert!(
        on_grass.gain > 1.2 * on_path.gain,
        "{on_path:?} {on_grass:?}"
    );
    let after = r.exposure_after(on_path, &grass_pose, 0.5);
    let want = on_path.gain + (on_grass.gain - on_path.gain) * (1.0 - (-1.0f64).exp());
    assert!((after.gain - want).abs() < 1e-9, "{after:?} {want}");
    let settled = r.exposure_after(on_path, &grass_pose, 10.0);
    assert!((settled.gain / on_grass.gain - 1.0).abs() < 1e-3);
    let (lagging, steady) = (
        mean(&r, &grass_pose, Some(after)),
        mean(&r, &grass_pose, None),
    );
    let ratio = lagging / steady;
    assert!((ratio - after.gain / on_grass.gain).abs() < 0.04, "{ratio}");
    // Partial frames under a state equal whole frames under it.
    let runs = r.pixel_runs(&(0..307_200).step_by(11).collect::<Vec<u32>>());
    let mut full = vec![0u8; r.frame_len()];
    r.render_exposed_into(&grass_pose, 8, after, &mut full);
    let mut part = full.iter().map(|b| !b).collect::<Vec<u8>>();
    r.render_pixels_exposed_into(&grass_pose, 8, after, &runs, &mut part)
        .unwrap();
    for k in (0..307_200usize).step_by(11) {
        assert_eq!(full[3 * k..3 * k + 3], part[3 * k..3 * k + 3], "pixel {k}");
    }
}

/// First image row whose pixels are not all alike (the sky is uniform per row).
fn horizon_row(f: &[u8], w: usize) -> usize {
    (0..f.len() / (3 * w))
        .find(|&v| {
            let row = &f[3 * v * w..3 * (v + 1) * w];
            row.chunks_exact(3).any(|p| p != &row[..3])
        })
        .unwrap()
}

#[test]
fn a_tilting_camera_moves_the_horizon_within_its_tilt() {
    let cam = CameraModel::default();
    let v_h = (0..cam.height_px())
        .find(|&v| cam.pixel_to_ground(320.0, v as f64).is_some())
        .unwrap() as i64;
    let max_shift = (cam.calibration().fy_px * 2f64.to_radians().tan()).ceil() as i64;
    let horizons = |table: &str| {
        let w = world_with("minimal", "", table);
        let r = Renderer::new(&w, &cam, 5);
        let mut f = vec![0u8; r.frame_len()];
        (0..40)
            .map(|seq| {
                r.render_into(&w.start_pose(), seq, &mut f);
                horizon_row(&f, r.width()) as i64 - v_h
            })
            .collect::<Vec<i64>>()
    };
    assert!(horizons("").iter().all(|&d| d.abs() <= 1), "steady camera");
    let tilted = horizons("[appearance.camera]\ntilt_deg = 2.0\n");
    assert!(
        tilted.iter().all(|&d| d.abs() <= max_shift + 1),
        "{tilted:?}"
    );
    let (lo, hi) = (tilted.iter().min().unwrap(), tilted.iter().max().unwrap());
    assert!(hi - lo > max_shift, "the horizon moves: {tilted:?}");
}

#[test]
fn a_running_auto_exposure_starts_settled_and_lags_by_the_time_between_frames() {
    let t = "[appearance.sun]\novercast = 0.5\n[appearance.camera]\nauto_exposure_lag_s = 0.5\n";
    let r = Renderer::new(&world_with("minimal", "", t), &CameraModel::default(), 4);
    let path_pose = Pose2::new(3.0, 0.0, 0.0);
    let grass_pose = Pose2::new(4.0, -4.0, -std::f64::consts::FRAC_PI_2);
    let mut ae = AutoExposure::new();
    assert_eq!(ae.at(&r, &path_pose, 1_000), r.exposure_target(&path_pose));
    // Half a second later, looking at grass: one lag's step, not the target.
    let on_path = r.exposure_target(&path_pose);
    let e = ae.at(&r, &grass_pose, 500_001_000);
    assert_eq!(e, r.exposure_after(on_path, &grass_pose, 0.5));
    assert!(e.gain < r.exposure_target(&grass_pose).gain);
    // The exposed uninit variant writes exactly the exposed frame.
    let mut a = vec![0u8; r.frame_len()];
    r.render_exposed_into(&grass_pose, 5, e, &mut a);
    let mut u = vec![std::mem::MaybeUninit::<u8>::uninit(); r.frame_len()];
    r.render_exposed_into_uninit(&grass_pose, 5, e, &mut u)
        .unwrap();
    // SAFETY: render_exposed_into_uninit returned Ok: it wrote every byte.
    let b: Vec<u8> = u.iter().map(|x| unsafe { x.assume_init() }).collect();
    assert!(a == b);
    let mut short = vec![std::mem::MaybeUninit::<u8>::uninit(); r.frame_len() - 1];
    assert!(r
        .render_exposed_into_uninit(&grass_pose, 5, e, &mut short)
        .is_err());
    // Without auto-exposure the running state is neutral throughout.
    let plain = Renderer::new(&world_with("minimal", "", ""), &CameraModel::default(), 4);
    let mut ae = AutoExposure::new();
    for k in 0..3u64 {
        assert_eq!(
            ae.at(&plain, &grass_pose, k * 66_666_667),
            Exposure::NEUTRAL
        );
    }
}
