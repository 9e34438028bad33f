//! Vision's reports at crossings of wide paths, with and without the look
//! round at the centre (`passage.scan_min_disc_m`, `passage.scan_deg`).
//!
//! `cargo run --release -p vtm-lab --example wide -- [--seeds N] [--jobs N] [--sensors true|sim] [--write docs/vision/wide.md]`
//!
//! Each world is a junction (`vtm_lab::junction`): the way in from the
//! south to a crossing X, exits of 12 m to dead ends, every path one width
//! (1-4 m). Shapes: a T (exits east and west), a fork (60 degrees either
//! side of straight on), a cross, an arrow (exits 60 degrees either side of
//! the way back) and a trident (straight on and 60 degrees either side).
//! GeNav runs in closed loop (`vtm_lab::harness`, the simulator's
//! renderer) until its first report, on the true pose with 1 degree of
//! compass noise (`--sensors true`, the default) or on the simulated
//! robot's odometry errors and the TCM2 emulator's compass with 2 frames of
//! sensor latency (`--sensors sim`, as example `accuracy`).
//! A report is *right* when it is at X (the harness matches it to X's
//! centre) with X's exits, none extra, each within 15 degrees; *dead end*
//! when it is at X with no exit; *off* when it is not matched to X.

use rayon::prelude::*;
use std::fmt::Write as _;
use std::path::PathBuf;
use vtm_lab::harness::{run, HarnessOptions, Rendered};
use vtm_lab::junction::junction;
use vtm_sim::{Tcm2Config, Tcm2Emulator};
use vtm_vision::VisionConfig;
use vtm_world::robot::OdometryErrorModel;
use vtm_world::CameraModel;

const WIDTHS_M: [f64; 7] = [1.0, 1.5, 2.0, 2.5, 3.0, 3.5, 4.0];
const SHAPES: [(&str, &[f64]); 5] = [
    ("T", &[90.0, 270.0]),
    ("fork", &[300.0, 60.0]),
    ("cross", &[90.0, 0.0, 270.0]),
    ("arrow", &[120.0, 240.0]),
    ("trident", &[300.0, 0.0, 60.0]),
];

/// One run: the shape, the width, the seed, looking round or not.
#[derive(Debug, Clone, Copy)]
struct Case {
    shape: usize,
    width_m: f64,
    seed: u64,
    scan: bool,
}

/// What one run's first report was.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Outcome {
    Right,
    DeadEnd,
    Wrong,
    Off,
    None,
}

/// Runs `c` until GeNav's first report: the outcome and the simulated
/// time it took, s.
fn run_case(c: &Case, camera: &CameraModel, sim_sensors: bool) -> (Outcome, f64) {
    let world = junction(c.width_m, SHAPES[c.shape].1).expect("junction worlds load");
    let mut cfg = VisionConfig::default();
    if !c.scan {
        cfg.passage.scan_deg = 0.0;
    }
    let r = vtm_render::Renderer::new(&world, camera, c.seed);
    let runs = r.pixel_runs(&vtm_vision::Genav::new(cfg.clone(), *camera).pixels_read());
    let mut src = Rendered::partial(r, runs);
    let mut opts = HarnessOptions {
        max_time_s: 120.0,
        max_reports: 1,
        seed: c.seed,
        ..Default::default()
    };
    if sim_sensors {
        opts.odometry = OdometryErrorModel::default();
        opts.compass = Tcm2Emulator::new(Tcm2Config::default()).model();
        opts.sensor_delay_frames = 2;
    }
    let rep = run(&world, camera, &cfg, &mut src, &opts);
    let Some(ch) = rep.checks.first() else {
        return (Outcome::None, rep.sim_time_s);
    };
    let outcome = if ch.crossing != world.crossing_index("X") {
        Outcome::Off
    } else if ch.missing == 0 && ch.extra == 0 && ch.errors_deg.iter().all(|e| *e <= 15.0) {
        Outcome::Right
    } else if ch.reported.is_empty() {
        Outcome::DeadEnd
    } else {
        Outcome::Wrong
    };
    (outcome, ch.time_s)
}

/// `--name value` of the command line, parsed, or `default`.
fn arg<T: std::str::FromStr>(args: &[String], name: &str, default: T) -> T {
    match args.iter().position(|a| a == name) {
        Some(i) => args
            .get(i + 1)
            .and_then(|v| v.parse().ok())
            .unwrap_or_else(|| {
                eprintln!("{name} needs a value");
                std::process::exit(2)
            }),
        None => default,
    }
}

/// One table cell: right / runs, then what the others were.
fn cell(results: &[(Case, Outcome, f64)], shape: usize, width_m: f64, scan: bool) -> String {
    let of: Vec<Outcome> = results
        .iter()
        .filter(|(c, _, _)| c.shape == shape && c.width_m == width_m && c.scan == scan)
        .map(|r| r.1)
        .collect();
    let n = |o: Outcome| of.iter().filter(|x| **x == o).count();
    let mut s = format!("{}/{}", n(Outcome::Right), of.len());
    for (o, name) in [
        (Outcome::DeadEnd, "dead end"),
        (Outcome::Wrong, "wrong"),
        (Outcome::Off, "off"),
        (Outcome::None, "none"),
    ] {
        if n(o) > 0 {
            let _ = write!(s, ", {} {name}", n(o));
        }
    }
    s
}

/// The page: the command, the table, the look round's cost.
fn page(results: &[(Case, Outcome, f64)], seeds: u64, sim: bool, command: &str) -> String {
    let cfg = VisionConfig::default();
    let mut s = String::from("# Vision at crossings of wide paths\n\n");
    let _ = writeln!(
        s,
        "Written by `cargo run --release -p vtm-lab --example wide -- {command}` at commit {} \
         ({} runs, {seeds} seeds per cell; {}). GeNav's first report at a junction X of one path \
         width, the way in from the south; with the look round (`passage.scan_min_disc_m` = {}, \
         `scan_deg` = {}) and without (`scan_deg` = 0). Each cell: reports right (at X, its exits, \
         none extra, within 15 degrees) / runs; *dead end*: at X with no exit; *wrong*: at X with \
         an exit missing, extra or off; *off*: not at X (its centre misplaced).\n",
        env!("VTM_BUILD_COMMIT"),
        results.len(),
        if sim {
            "the simulated robot's odometry errors and the TCM2 emulator's compass, 2 frames of \
             sensor latency"
        } else {
            "the true pose, 1 degree of compass noise"
        },
        cfg.passage.scan_min_disc_m,
        cfg.passage.scan_deg,
    );
    let head: Vec<&str> = SHAPES.iter().map(|s| s.0).collect();
    let _ = writeln!(s, "| width m | look round | {} |", head.join(" | "));
    let _ = writeln!(s, "|---|---|{}", "---|".repeat(SHAPES.len()));
    for w in WIDTHS_M {
        for scan in [false, true] {
            let cells: Vec<String> = (0..SHAPES.len())
                .map(|k| cell(results, k, w, scan))
                .collect();
            let look = if scan { "yes" } else { "no" };
            let _ = writeln!(s, "| {w} | {look} | {} |", cells.join(" | "));
        }
    }
    let mean = |scan: bool| {
        let t: Vec<f64> = results
            .iter()
            .filter(|r| r.0.scan == scan)
            .map(|r| r.2)
            .collect();
        t.iter().sum::<f64>() / t.len().max(1) as f64
    };
    let _ = writeln!(
        s,
        "\nSimulated time to the first report, mean over every run: {:.1} s without the look \
         round, {:.1} s with it.",
        mean(false),
        mean(true)
    );
    s
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let seeds: u64 = arg(&args, "--seeds", 3);
    let jobs: usize = arg(&args, "--jobs", 0);
    let sim_sensors = match arg(&args, "--sensors", "true".to_string()).as_str() {
        "true" => false,
        "sim" => true,
        other => {
            eprintln!("--sensors {other:?}: one of true, sim");
            std::process::exit(2)
        }
    };
    let write: Option<PathBuf> = arg(&args, "--write", String::new())
        .parse()
        .ok()
        .filter(|p: &PathBuf| !p.as_os_str().is_empty());
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..");
    let camera = CameraModel::load(&root.join("launch/config/camera.toml")).unwrap_or_else(|e| {
        eprintln!("{e}");
        std::process::exit(2)
    });
    let mut cases = Vec::new();
    for shape in 0..SHAPES.len() {
        for width_m in WIDTHS_M {
            for seed in 1..=seeds {
                for scan in [false, true] {
                    cases.push(Case {
                        shape,
                        width_m,
                        seed,
                        scan,
                    });
                }
            }
        }
    }
    eprintln!("{} runs", cases.len());
    let pool = rayon::ThreadPoolBuilder::new().num_threads(jobs).build();
    let pool = pool.unwrap_or_else(|e| {
        eprintln!("cannot start {jobs} threads: {e}");
        std::process::exit(2)
    });
    let results: Vec<(Case, Outcome, f64)> = pool.install(|| {
        cases
            .par_iter()
            .map(|c| {
                let (o, t) = run_case(c, &camera, sim_sensors);
                eprintln!("{c:?}: {o:?} at {t:.1} s");
                (*c, o, t)
            })
            .collect()
    });
    let text = page(&results, seeds, sim_sensors, &args.join(" "));
    print!("{text}");
    if let Some(p) = write {
        std::fs::write(&p, &text).unwrap_or_else(|e| {
            eprintln!("cannot write {}: {e}", p.display());
            std::process::exit(2)
        });
        eprintln!("wrote {}", p.display());
    }
}
