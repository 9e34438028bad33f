//! GeNav per-frame costs on 640x480 frames rendered by `vtm_render`:
//! path traversing with the RGB lookup table, the same traversing with a
//! naive per-pixel HSV conversion (the ratio), the full crossing analysis,
//! a whole `Genav::step`, and whole-frame classification both ways.
//!
//! `taskset -c 0 cargo bench -p vtm-vision --bench genav` (release, one core).

use std::hint::black_box;
use std::time::Instant;

use vtm_vision::color::{classify_naive, ColorLut};
use vtm_vision::crossing::{analyze_frame, AnalysisParams, GroundGrid, OdomPose, Scratch};
use vtm_vision::traverse::{features, traverse, traverse_with, Traversal, ViewGeometry};
use vtm_vision::{Genav, StepInput, VisionConfig};
use vtm_world::{CameraModel, Pose2, World};

/// Median time per call in microseconds over `batches` batches of `iters` calls.
fn time_us(batches: usize, iters: usize, mut f: impl FnMut()) -> (f64, f64) {
    for _ in 0..iters {
        f();
    }
    let mut per: Vec<f64> = (0..batches)
        .map(|_| {
            let t = Instant::now();
            for _ in 0..iters {
                f();
            }
            t.elapsed().as_secs_f64() * 1e6 / iters as f64
        })
        .collect();
    per.sort_by(f64::total_cmp);
    (per[per.len() / 2], per[per.len() * 9 / 10])
}

/// A path stretch and a crossing 4 m ahead (crossing B of the large world,
/// from A), rendered.
fn frames(world: &World, renderer: &vtm_render::Renderer) -> (Vec<u8>, Vec<u8>) {
    let a = world.crossing_index("A").expect("A");
    let b = world.crossing_index("B").expect("B");
    let path = world
        .paths
        .iter()
        .position(|p| (p.a == a && p.b == b) || (p.a == b && p.b == a))
        .expect("A-B path");
    let len = world.paths[path].length_m;
    let pose_at = |s: f64| {
        let (p, yaw) = world.point_along(path, a, s);
        Pose2::new(p.x, p.y, yaw)
    };
    let mut stretch = vec![0u8; 640 * 480 * 3];
    renderer.render_into(&pose_at(len / 2.0), 1, &mut stretch);
    let mut crossing = vec![0u8; 640 * 480 * 3];
    renderer.render_into(&pose_at(len - 4.0), 2, &mut crossing);

    (stretch, crossing)
}

/// Whole-frame classification through the table and per pixel, and the
/// cost of touching every byte: median microseconds.
fn whole_frame(lut: &ColorLut, cfg: &VisionConfig, stretch: &[u8]) -> (f64, f64, f64) {
    let mut classes = vec![0u8; 640 * 480];
    let (full_lut, _) = time_us(20, 20, || {
        for (c, p) in classes.iter_mut().zip(stretch.chunks_exact(3)) {
            *c = lut.class(p[0], p[1], p[2]);
        }
        black_box(&classes);
    });
    let (full_naive, _) = time_us(10, 3, || {
        for (c, p) in classes.iter_mut().zip(stretch.chunks_exact(3)) {
            *c = classify_naive(
                [p[0], p[1], p[2]],
                &cfg.colour.path_hsv,
                &cfg.colour.base_hsv,
            );
        }
        black_box(&classes);
    });
    let (touch, _) = time_us(20, 50, || {
        black_box(stretch.iter().fold(0u32, |a, &b| a.wrapping_add(b as u32)));
    });

    (full_lut, full_naive, touch)
}

/// Prints the per-frame table: rows with p50 and p90, then rows with p50.
fn print_table(with_p90: &[(&str, f64, f64)], p50_only: &[(&str, f64)]) {
    println!(
        "{:<46} {:>10} {:>10}",
        "per 640x480 frame", "p50 us", "p90 us"
    );
    for (what, p50, p90) in with_p90 {
        println!("{what:<46} {p50:>10.1} {p90:>10.1}");
    }
    for (what, p50) in p50_only {
        println!("{what:<46} {p50:>10.1}");
    }
}

/// Path traversing of `frame` with the lookup table, as vision calls it.
fn traverse_lut(frame: &[u8], lut: &ColorLut, geo: &ViewGeometry, t: &mut Traversal) {
    traverse(black_box(frame), lut, geo, 4, 40, 4, 40, t)
}

/// Path traversing on the stretch through the table and with a naive
/// per-pixel HSV conversion: p50 and p90 microseconds of each.
fn traversing(
    stretch: &[u8],
    lut: &ColorLut,
    geo: &ViewGeometry,
    cfg: &VisionConfig,
    t: &mut Traversal,
) -> ((f64, f64), (f64, f64)) {
    let with_lut = time_us(50, 400, || traverse_lut(stretch, lut, geo, t));
    println!(
        "rows traversed on the stretch: {} (r = {})",
        t.rows.len(),
        t.last_row
    );
    let naive =
        |r: u8, g: u8, b: u8| classify_naive([r, g, b], &cfg.colour.path_hsv, &cfg.colour.base_hsv);
    let with_naive = time_us(30, 100, || {
        traverse_with(black_box(stretch), naive, geo, 4, 40, 4, 40, t)
    });
    (with_lut, with_naive)
}

/// The full crossing analysis of the crossing frame, traversing and then
/// the analysis with the lines traversed: p50 and p90 microseconds.
fn crossing_analysis(
    crossing: &[u8],
    lut: &ColorLut,
    geo: &ViewGeometry,
    grid: &GroundGrid,
    cfg: &VisionConfig,
    t: &mut Traversal,
) -> (f64, f64) {
    traverse_lut(crossing, lut, geo, t);
    let f = features(t, geo);
    let params = AnalysisParams {
        line_a_m: f.line_a_m,
        line_b: f.line_b,
        path_width_m: 1.6,
        template_ratio: cfg.crossing.centre_template_ratio,
        centre_guess: None,
    };
    let mut scratch = Scratch::default();
    let cf = analyze_frame(crossing, lut, geo, grid, &params, &mut scratch);
    println!(
        "crossing frame: centre {:?}, {} regions",
        cf.centre.map(|c| (c.x * 100.0).round() / 100.0),
        cf.regions.len()
    );
    time_us(30, 100, || {
        traverse_lut(crossing, lut, geo, t);
        let f = features(t, geo);
        let p = AnalysisParams {
            line_a_m: f.line_a_m,
            line_b: f.line_b,
            ..params
        };
        black_box(analyze_frame(
            black_box(crossing),
            lut,
            geo,
            grid,
            &p,
            &mut scratch,
        ));
    })
}

/// A whole `Genav::step` on the stretch: p50 and p90 microseconds.
fn genav_step(cfg: &VisionConfig, camera: CameraModel, stretch: &[u8]) -> (f64, f64) {
    let mut genav = Genav::new(cfg.clone(), camera);
    let inp = StepInput {
        now_ns: 1,
        compass_deg: Some(90.0),
        odom: Some(OdomPose::default()),
    };
    time_us(30, 200, || {
        black_box(genav.step(black_box(stretch), &inp));
    })
}

fn main() {
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/../..");
    let world =
        World::load(std::path::Path::new(&format!("{root}/worlds/large.toml"))).expect("world");
    let camera = CameraModel::load(std::path::Path::new(&format!(
        "{root}/launch/config/camera.toml"
    )))
    .expect("camera");
    let cfg = VisionConfig::default();
    let renderer = vtm_render::Renderer::new(&world, &camera, 7);
    let lut = ColorLut::compile(&cfg.colour.path_hsv, &cfg.colour.base_hsv);
    let geo = ViewGeometry::new(&camera, cfg.traverse.max_range_m);
    let grid = GroundGrid::new(&camera, &geo);

    let (stretch, crossing) = frames(&world, &renderer);

    let mut t = Traversal::default();
    let ((trav_p50, trav_p90), (naive_p50, naive_p90)) =
        traversing(&stretch, &lut, &geo, &cfg, &mut t);
    let (cross_p50, cross_p90) = crossing_analysis(&crossing, &lut, &geo, &grid, &cfg, &mut t);
    let (step_p50, step_p90) = genav_step(&cfg, camera, &stretch);
    let (full_lut, full_naive, touch) = whole_frame(&lut, &cfg, &stretch);

    print_table(
        &[
            ("path traversing (RGB lookup table)", trav_p50, trav_p90),
            (
                "path traversing (naive per-pixel HSV)",
                naive_p50,
                naive_p90,
            ),
            (
                "full crossing analysis (traverse + analysis)",
                cross_p50,
                cross_p90,
            ),
            ("Genav::step on a path stretch", step_p50, step_p90),
        ],
        &[
            ("classify whole frame, lookup table", full_lut),
            ("classify whole frame, naive HSV", full_naive),
            ("touch whole frame (sum of bytes)", touch),
        ],
    );
    println!(
        "ratio naive/LUT: traversing {:.1}x, whole frame {:.1}x",
        naive_p50 / trav_p50,
        full_naive / full_lut
    );
    println!(
        "targets: traversing <= 100 us: {}; crossing analysis <= 1000 us: {}",
        if trav_p50 <= 100.0 { "met" } else { "MISSED" },
        if cross_p50 <= 1000.0 { "met" } else { "MISSED" }
    );
}
