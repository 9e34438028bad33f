//! Accuracy of GeNav against ground truth over world files, in closed loop.
//!
//! `cargo run --release -p vtm-lab --example accuracy -- [--sensors true|sim|both] [--gt] [--seed N] [--max-time S] [--config FILE] [--appearance LIST] [--lag] [--quality] [-v] [worlds/*.toml]`
//!
//! Frames come from `vtm_render::Renderer` (or, with `--gt`, from the flat
//! ground-truth renderer of the harness). `--sensors` says what GeNav's
//! odometry and compass are: `true` the true pose (exact odometry, 1 degree
//! of compass noise), `sim` the simulated robot's (the odometry error model
//! of `vtm_world::robot`, the TCM2 emulator's compass model: 3 degrees of
//! local distortion, 0.5 degrees of noise, and 2 frames, 0.13 s, of sensor
//! latency), `both` (default) each in turn and the two side by side.
//! `--appearance LIST` runs every world under each camera look of the list
//! (`none`, `random:A-B`, look files: `vtm_world::world::Look`), a row per
//! world and look (`WORLD@LOOK`). `--quality` prints under each row the
//! distribution of GeNav's segmentation quality over the run's frames
//! (`vtm_vision::quality`: minimum, 1st and 10th percentiles, median) and
//! the share of frames below `supervision.min_segmentation_quality`.
//! Prints one table row per world and the totals.

use std::path::PathBuf;
use vtm_lab::harness::{run, FrameSource, GtRenderer, HarnessOptions, HarnessReport, Rendered};
use vtm_sim::{Tcm2Config, Tcm2Emulator};
use vtm_vision::VisionConfig;
use vtm_world::robot::OdometryErrorModel;
use vtm_world::world::Look;
use vtm_world::{CameraModel, World};

fn main() {
    vtm_runtime::runtime::init_logging();
    let mut gt = false;
    let mut max_time = 3600.0;
    let mut worlds = Vec::new();
    let mut config: Option<PathBuf> = None;
    let mut args = std::env::args().skip(1);
    let mut verbose = false;
    let mut quality = false;
    let mut seed = 7u64;
    let mut sensors = "both".to_string();
    let mut looks = "none".to_string();
    // --lag: the real pipeline's conditions, roughly: 0.2 s actuator lag,
    // 0.13 s sensor latency, the P3AT's 0.3 m/s^2 and a slow rotation.
    let mut lag = false;
    while let Some(a) = args.next() {
        match a.as_str() {
            "--gt" => gt = true,
            "-v" => verbose = true,
            "--quality" => quality = true,
            "--lag" => lag = true,
            "--max-time" => max_time = args.next().and_then(|s| s.parse().ok()).unwrap_or(max_time),
            "--config" => config = args.next().map(PathBuf::from),
            "--seed" => seed = args.next().and_then(|s| s.parse().ok()).unwrap_or(seed),
            "--sensors" => sensors = args.next().unwrap_or_default(),
            "--appearance" => looks = args.next().unwrap_or_default(),
            _ => worlds.push(PathBuf::from(a)),
        }
    }
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..");
    if worlds.is_empty() {
        let mut w: Vec<PathBuf> = std::fs::read_dir(root.join("worlds"))
            .expect("worlds/ exists")
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|x| x == "toml"))
            .collect();
        w.sort();
        worlds = w;
    }
    let worlds = worlds_under_looks(&worlds, &looks);
    let camera = CameraModel::load(&root.join("launch/config/camera.toml")).unwrap_or_else(|e| {
        eprintln!("{e}");
        std::process::exit(2)
    });
    let cfg = match config {
        Some(p) => VisionConfig::load(&p).unwrap_or_else(|e| {
            eprintln!("{e}");
            std::process::exit(2)
        }),
        None => VisionConfig::default(),
    };
    let modes: &[Sensors] = match sensors.as_str() {
        "true" => &[Sensors::True],
        "sim" => &[Sensors::Simulated],
        "both" => &[Sensors::True, Sensors::Simulated],
        m => {
            eprintln!("--sensors {m:?}: one of true, sim, both");
            std::process::exit(2)
        }
    };
    let opts = RunOptions {
        gt,
        lag,
        seed,
        max_time,
        verbose,
        quality,
    };
    let mut summaries = Vec::new();
    for &mode in modes {
        println!("sensors: {}", mode.describe());
        summaries.push(table(&worlds, &camera, &cfg, mode, &opts));
    }
    if let [t, s] = &summaries[..] {
        print_side_by_side(t, s);
    }
}

/// The two sensor modes' rows side by side.
fn print_side_by_side(t: &[(String, HarnessReport)], s: &[(String, HarnessReport)]) {
    println!("\nside by side: true pose | simulated odometry and compass");
    println!(
        "{:<10} {:>15} {:>15} {:>17} {:>15} {:>15}",
        "world", "recall", "false", "exits <=15deg", "mean_deg", "max_deg"
    );
    for (a, b) in t.iter().zip(s) {
        println!(
            "{:<10} {:>7}|{:<7} {:>7}|{:<7} {:>8}|{:<8} {:>7.1}|{:<7.1} {:>7.1}|{:<7.1}",
            a.0,
            format!("{}/{}", a.1.recognised, a.1.visits),
            format!("{}/{}", b.1.recognised, b.1.visits),
            a.1.false_reports,
            b.1.false_reports,
            format!(
                "{}/{}",
                a.1.exits_within(15.0),
                a.1.exits_matched() + a.1.exits_missing()
            ),
            format!(
                "{}/{}",
                b.1.exits_within(15.0),
                b.1.exits_matched() + b.1.exits_missing()
            ),
            a.1.mean_error_deg(),
            b.1.mean_error_deg(),
            a.1.max_error_deg(),
            b.1.max_error_deg(),
        );
    }
}

/// Every world of `paths` under every look of `looks` (a `--appearance`
/// list), named `WORLD@LOOK` but under `none`; exits with the error on a
/// world or look that does not load.
fn worlds_under_looks(paths: &[PathBuf], looks: &str) -> Vec<World> {
    let fail = |e: vtm_world::WorldError| -> ! {
        eprintln!("{e}");
        std::process::exit(2)
    };
    let looks = Look::parse_list(looks).unwrap_or_else(|e| fail(e));
    let mut out = Vec::new();
    for path in paths {
        let world = World::load(path).unwrap_or_else(|e| fail(e));
        for look in &looks {
            let mut w = look.apply(&world).unwrap_or_else(|e| fail(e));
            if *look != Look::Own {
                w.name = format!("{}@{}", world.name, look.name());
            }
            out.push(w);
        }
    }
    out
}

/// What GeNav's odometry and compass are.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Sensors {
    /// Exact odometry, 1 degree of compass noise.
    True,
    /// The simulated robot's odometry errors and the TCM2 emulator's compass
    /// (distortion, noise), with 2 frames of sensor latency.
    Simulated,
}

impl Sensors {
    fn describe(self) -> &'static str {
        match self {
            Sensors::True => "true pose (exact odometry, compass noise 1 deg)",
            Sensors::Simulated => {
                "simulated (odometry error model, TCM2 compass: distortion 3 deg, noise 0.5 deg; 2 frames latency)"
            }
        }
    }

    fn apply(self, opts: &mut HarnessOptions) {
        if self == Sensors::Simulated {
            opts.odometry = OdometryErrorModel::default();
            opts.compass = Tcm2Emulator::new(Tcm2Config::default()).model();
            opts.sensor_delay_frames = opts.sensor_delay_frames.max(2);
        }
    }
}

/// How each world of a table runs, and what is printed of it.
#[derive(Debug, Clone, Copy)]
struct RunOptions {
    /// Frames from the flat ground-truth renderer of the harness.
    gt: bool,
    /// The real pipeline's actuator lag, sensor latency and accelerations.
    lag: bool,
    seed: u64,
    max_time: f64,
    /// Print every crossing check of every world.
    verbose: bool,
    /// Print the distribution of the segmentation quality of every world.
    quality: bool,
}

/// One table over the worlds; the per-world reports and the total.
fn table(
    worlds: &[World],
    camera: &CameraModel,
    cfg: &VisionConfig,
    mode: Sensors,
    opts: &RunOptions,
) -> Vec<(String, HarnessReport)> {
    print_header();
    let mut rows = Vec::new();
    let mut tot = HarnessReport::default();
    let mut fails = 0;
    for world in worlds {
        let mut src = frame_source(world, camera, cfg, opts);
        let harness = harness_options(mode, opts);
        let r = run(world, camera, cfg, src.as_mut(), &harness);
        print_row(&r, world);
        if r.lost.is_some() {
            fails += 1;
        }
        if opts.verbose {
            print_checks(&r, world);
        }
        if opts.quality {
            print_quality(&r, cfg.supervision.min_segmentation_quality);
        }
        tot.visits += r.visits;
        tot.recognised += r.recognised;
        tot.false_reports += r.false_reports;
        tot.checks.extend(r.checks.iter().cloned());
        rows.push((world.name.clone(), r));
    }
    print_total(&tot, fails);
    rows.push(("TOTAL".to_string(), tot));
    rows
}

/// Where a run's frames come from: the real renderer, or with `--gt` the
/// harness's ground-truth one.
fn frame_source(
    world: &World,
    camera: &CameraModel,
    cfg: &VisionConfig,
    opts: &RunOptions,
) -> Box<dyn FrameSource> {
    if opts.gt {
        Box::new(GtRenderer::new(world, camera, opts.seed as u32))
    } else {
        let r = vtm_render::Renderer::new(world, camera, opts.seed);
        let runs = r.pixel_runs(&vtm_vision::Genav::new(cfg.clone(), *camera).pixels_read());
        Box::new(Rendered::partial(r, runs))
    }
}

/// The harness's options for one run with `mode`'s sensors.
fn harness_options(mode: Sensors, opts: &RunOptions) -> HarnessOptions {
    let mut h = HarnessOptions {
        max_time_s: opts.max_time,
        seed: opts.seed,
        ..Default::default()
    };
    if opts.lag {
        h.command_delay_frames = 3;
        h.sensor_delay_frames = 2;
        h.accel_mps2 = 0.3;
        h.rot_accel_radps2 = 0.5;
    }
    mode.apply(&mut h);
    h
}

/// The table's column heads.
fn print_header() {
    println!(
        "{:<10} {:>7} {:>6} {:>6} {:>5} {:>7} {:>7} {:>5} {:>5} {:>8} {:>8} {:>7} {:>7} {:>6}",
        "world",
        "sim_s",
        "visits",
        "recog",
        "false",
        "exits",
        "<=15deg",
        "miss",
        "extra",
        "mean_deg",
        "max_deg",
        "deadend",
        "base",
        "taken"
    );
}

/// A world's row, and the lines on false bases and a lost run under it.
fn print_row(r: &HarnessReport, world: &World) {
    let (de_ok, de_n) = r.dead_ends(world);
    let (b_ok, b_n) = r.bases(world);
    println!(
        "{:<10} {:>7.0} {:>6} {:>6} {:>5} {:>7} {:>7} {:>5} {:>5} {:>8.1} {:>8.1} {:>7} {:>7} {:>6}",
        r.world,
        r.sim_time_s,
        r.visits,
        r.recognised,
        r.false_reports,
        r.exits_matched(),
        r.exits_within(15.0),
        r.exits_missing(),
        r.exits_extra(),
        r.mean_error_deg(),
        r.max_error_deg(),
        format!("{de_ok}/{de_n}"),
        format!("{b_ok}/{b_n}"),
        format!("{}/{}", r.exits_taken, r.exits_total),
    );
    if r.base_false(world) > 0 {
        println!(
            "  {} reports claimed the base at another crossing",
            r.base_false(world)
        );
    }
    if let Some(l) = &r.lost {
        println!("  LOST: {l}");
    }
}

/// Every crossing check of a run (`-v`).
fn print_checks(r: &HarnessReport, world: &World) {
    for c in &r.checks {
        println!(
            "  t={:7.1} x={:?} dc={:.2} rep={:?} truth={:?} err={:?} entry_err={:.1} de={} base={} unavail={} frames={}/{}",
            c.time_s,
            c.crossing.map(|k| world.crossings[k].id.clone()),
            c.centre_error_m,
            c.reported.iter().map(|a| a.round()).collect::<Vec<_>>(),
            c.truth.iter().map(|a| a.round()).collect::<Vec<_>>(),
            c.errors_deg.iter().map(|a| (a * 10.0).round() / 10.0).collect::<Vec<_>>(),
            c.entry_error_deg,
            c.dead_end_ok,
            c.base_ok,
            c.unavailable,
            c.centre_frames,
            c.frames
        );
    }
}

/// The distribution of a run's segmentation quality (`--quality`).
fn print_quality(r: &HarnessReport, threshold: f64) {
    let mut q = r.quality.clone();
    q.sort_by(f32::total_cmp);
    let at = |p: f64| {
        q.get(((q.len() as f64 - 1.0) * p).round() as usize)
            .copied()
            .unwrap_or(f32::NAN)
    };
    let below = q.iter().filter(|&&x| f64::from(x) < threshold).count();
    println!(
        "  quality: min {:.3}, p1 {:.3}, p10 {:.3}, median {:.3}; below {threshold}: {below}/{} frames",
        at(0.0),
        at(0.01),
        at(0.1),
        at(0.5),
        q.len()
    );
}

/// The table's total line.
fn print_total(tot: &HarnessReport, fails: usize) {
    println!(
        "TOTAL recall {}/{} = {:.1}%, false {}, exits within 15 deg {}/{} (missing {}, extra {}), max error {:.1} deg, lost runs {}",
        tot.recognised,
        tot.visits,
        100.0 * tot.recognised as f64 / tot.visits.max(1) as f64,
        tot.false_reports,
        tot.exits_within(15.0),
        tot.exits_matched() + tot.exits_missing(),
        tot.exits_missing(),
        tot.exits_extra(),
        tot.max_error_deg(),
        fails
    );
}
