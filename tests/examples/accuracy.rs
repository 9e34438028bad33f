//! Accuracy of GeNav against ground truth over world files, in closed loop.
//!
//! `cargo run --release -p vtm-tests --example accuracy -- [--gt] [--seed N] [--max-time S] [--config FILE] [--lag] [-v] [worlds/*.toml]`
//!
//! Frames come from `vtm_render::Renderer` (or, with `--gt`, from the flat
//! ground-truth renderer of the harness). Prints one table row per world and
//! the totals.

use std::path::PathBuf;
use vtm_tests::harness::{run, FrameSource, GtRenderer, HarnessOptions, HarnessReport};
use vtm_vision::VisionConfig;
use vtm_world::{CameraModel, Pose2, World};

struct Sim(vtm_render::Renderer);
impl FrameSource for Sim {
    fn render(&mut self, pose: &Pose2, seq: u64, out: &mut [u8]) {
        self.0.render_into(pose, seq, out);
    }
}

fn main() {
    vtm_shared::runtime::init_logging();
    let mut gt = false;
    let mut max_time = 3600.0;
    let mut worlds = Vec::new();
    let mut config: Option<PathBuf> = None;
    let mut args = std::env::args().skip(1);
    let mut verbose = false;
    let mut seed = 7u64;
    // --lag: the real pipeline's conditions, roughly: 0.2 s actuator lag,
    // 0.13 s sensor latency, the P3AT's 0.3 m/s^2 and a slow rotation.
    let mut lag = false;
    while let Some(a) = args.next() {
        match a.as_str() {
            "--gt" => gt = true,
            "-v" => verbose = true,
            "--lag" => lag = true,
            "--max-time" => max_time = args.next().and_then(|s| s.parse().ok()).unwrap_or(max_time),
            "--config" => config = args.next().map(PathBuf::from),
            "--seed" => seed = args.next().and_then(|s| s.parse().ok()).unwrap_or(seed),
            _ => worlds.push(PathBuf::from(a)),
        }
    }
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..");
    if worlds.is_empty() {
        let mut w: Vec<PathBuf> = std::fs::read_dir(root.join("worlds"))
            .expect("worlds/ exists")
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|x| x == "toml"))
            .collect();
        w.sort();
        worlds = w;
    }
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
    let mut tot = HarnessReport::default();
    let mut fails = 0;
    for path in &worlds {
        let world = World::load(path).unwrap_or_else(|e| {
            eprintln!("{e}");
            std::process::exit(2)
        });
        let mut src: Box<dyn FrameSource> = if gt {
            Box::new(GtRenderer::new(&world, &camera, seed as u32))
        } else {
            Box::new(Sim(vtm_render::Renderer::new(&world, &camera, seed)))
        };
        let mut opts = HarnessOptions {
            max_time_s: max_time,
            seed,
            ..Default::default()
        };
        if lag {
            opts.command_delay_frames = 3;
            opts.sensor_delay_frames = 2;
            opts.accel_mps2 = 0.3;
            opts.rot_accel_radps2 = 0.5;
        }
        let r = run(&world, &camera, &cfg, src.as_mut(), &opts);
        let (de_ok, de_n) = r.dead_ends(&world);
        let (b_ok, b_n) = r.bases(&world);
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
        if r.base_false(&world) > 0 {
            println!(
                "  {} reports claimed the base at another crossing",
                r.base_false(&world)
            );
        }
        if let Some(l) = &r.lost {
            println!("  LOST: {l}");
            fails += 1;
        }
        if verbose {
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
        tot.visits += r.visits;
        tot.recognised += r.recognised;
        tot.false_reports += r.false_reports;
        tot.checks.extend(r.checks);
    }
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
