//! Vision's reports at a point X where the path turns, against the turn:
//! the measurement behind the map contract (`vtm_geom::contract`).
//!
//! `cargo run --release -p vtm-lab --example bends -- [--seeds N] [--step DEG | --turns 0,10,..] [--sweep crossing|kink|arc|both] [--arc-radius R,..] [--width W].. [--width-out W] [--log FILE] [--write docs/vision/bends.md]`
//!
//! With `--log`, every finished case is appended to FILE as a JSON line and
//! cases already there are not run again (a run cut short resumes); the
//! page is made from every case of the log that the arguments select.
//!
//! Each world is a dead end A (the base), a point X and a dead end B
//! (`worlds`): in the *crossing* sweep X is a crossing of two paths, in the
//! *kink* sweep a via point of the one path A-B (no crossing drawn), in the
//! *arc* sweep the middle of a circular arc of the one path A-B
//! (`--arc-radius`, 5 m by default) that turns by the turn in all, drawn
//! with a via point every metre (no crossing drawn). `--width-out` makes
//! the crossing sweep's X-B leg that wide (A-X keeps `--width`). The
//! robot starts on A-X toward X, passes X, turns at B, passes X again and
//! turns at A. The path turns at X by 0, 5, ..., 90 degrees (left or right
//! by seed), with widths 0.8, 1.5, 2.5 and 4 m, along a straight or a curved
//! (an arc of 10 m radius) approach A-X, and `--seeds` seeds (renderer,
//! compass noise). GeNav runs in closed loop (`vtm_lab::harness`, true
//! pose, 1 degree of compass noise).
//!
//! A pass of X is a visit of the harness's (`harness::visits`: from coming
//! within 6 m of X to leaving beyond 6.5 m) in which the robot came within
//! [`PASS_M`] of X; X is reported in a pass when GeNav made a crossing
//! report during the visit. A report outside every visit of X that is not a
//! dead end's report (no exits) during a visit of A or B is a false report.
//! Cases run coarse turns first (0, 90, 45, ...), so a run cut short has
//! the whole range. Prints, and with
//! `--write` writes as a docs page, per sweep the share of passes reported
//! per turn and width, the false reports, the reports' distance from X and
//! (crossing sweep) how many gave X's two exits right (within 15 degrees).

mod page;
mod worlds;

use rayon::prelude::*;
use std::io::Write as _;
use std::path::PathBuf;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::Instant;
use vtm_lab::harness::{run, visits, HarnessOptions, Rendered};
use vtm_vision::VisionConfig;
use vtm_world::CameraModel;
use worlds::{world_of, Case, Sweep, X_AT};

const WIDTHS_M: [f64; 4] = [0.8, 1.5, 2.5, 4.0];
/// A visit of X is a pass when the robot comes this near X's centre, m.
const PASS_M: f64 = 3.0;

/// What the runs of one case (or a group of cases) saw.
#[derive(Debug, Default, Clone, serde::Serialize, serde::Deserialize)]
pub struct Tally {
    pub passes: usize,
    /// Passes of X with a report.
    pub reported: usize,
    /// Passes of X with more than one report.
    pub twice: usize,
    /// Reports at X: the robot's distance from X, m.
    pub dist_m: Vec<f64>,
    /// Reports at X with X's exits right (crossing sweep).
    pub exits_ok: usize,
    pub false_reports: usize,
    pub lost: usize,
    pub runs: usize,
    pub wall_s: f64,
    pub sim_s: f64,
}

impl Tally {
    pub fn add(&mut self, o: &Tally) {
        self.passes += o.passes;
        self.reported += o.reported;
        self.twice += o.twice;
        self.dist_m.extend(&o.dist_m);
        self.exits_ok += o.exits_ok;
        self.false_reports += o.false_reports;
        self.lost += o.lost;
        self.runs += o.runs;
        self.wall_s += o.wall_s;
        self.sim_s += o.sim_s;
    }
    pub fn share(&self) -> f64 {
        self.reported as f64 / self.passes.max(1) as f64
    }
}

/// Runs one case and tallies what happened at X and away from it.
fn run_case(c: &Case, camera: &CameraModel, cfg: &VisionConfig) -> Tally {
    let started = Instant::now();
    let world = world_of(c);
    let r = vtm_render::Renderer::new(&world, camera, c.seed);
    let runs = r.pixel_runs(&vtm_vision::Genav::new(cfg.clone(), *camera).pixels_read());
    let mut src = Rendered::partial(r, runs);
    let opts = HarnessOptions {
        max_time_s: 260.0,
        seed: c.seed,
        record_track: true,
        ..Default::default()
    };
    let rep = run(&world, camera, cfg, &mut src, &opts);
    let mut t = Tally {
        lost: usize::from(rep.lost.is_some()),
        runs: 1,
        ..Default::default()
    };
    let at_x = visits(&rep.track, X_AT);
    let ends: Vec<_> = [0, world.crossings.len() - 1]
        .iter()
        .map(|&c| world.crossings[c].at)
        .flat_map(|p| visits(&rep.track, [p.x, p.y]))
        .collect();
    let mut in_visit = vec![0usize; at_x.len()];
    let x = world.crossing_index("X");
    for ch in &rep.checks {
        let Some(v) = at_x.iter().position(|v| v.holds(ch.time_s)) else {
            let at_end = ch.reported.is_empty() && ends.iter().any(|v| v.holds(ch.time_s));
            t.false_reports += usize::from(!at_end);
            continue;
        };
        in_visit[v] += 1;
        if std::env::var_os("VERBOSE").is_some() {
            eprintln!(
                "  {c:?} t {:.0} s at {:.2} m: reported {:.0?} true {:.0?} extra {} missing {}",
                ch.time_s,
                (ch.position_m[0] - X_AT[0]).hypot(ch.position_m[1] - X_AT[1]),
                ch.reported,
                ch.truth,
                ch.extra,
                ch.missing
            );
        }
        t.dist_m
            .push((ch.position_m[0] - X_AT[0]).hypot(ch.position_m[1] - X_AT[1]));
        let right = ch.crossing.is_some()
            && ch.crossing == x
            && ch.missing == 0
            && ch.extra == 0
            && ch.errors_deg.iter().all(|e| *e <= 15.0);
        t.exits_ok += usize::from(right);
    }
    for (v, n) in at_x.iter().zip(&in_visit) {
        if v.closest_m < PASS_M || *n > 0 {
            t.passes += 1;
            t.reported += usize::from(*n > 0);
            t.twice += usize::from(*n > 1);
        }
    }
    t.wall_s = started.elapsed().as_secs_f64();
    t.sim_s = rep.sim_time_s;
    if let Some(why) = &rep.lost {
        eprintln!("{c:?}: lost: {why}");
    }
    t
}

/// The command line.
struct Args {
    seeds: u64,
    step: usize,
    turns: Vec<f64>,
    sweeps: Vec<Sweep>,
    /// Only these widths (all when empty), for timing a few cases.
    widths: Vec<f64>,
    /// X-B's width when it differs from A-X's.
    width_out: Option<f64>,
    /// The arc sweep's radii (its default alone when empty).
    arc_radii: Vec<f64>,
    log: Option<PathBuf>,
    write: Option<PathBuf>,
}

fn args() -> Args {
    let mut a = Args {
        seeds: 2,
        step: 5,
        turns: Vec::new(),
        sweeps: vec![Sweep::Crossing, Sweep::Kink],
        widths: Vec::new(),
        width_out: None,
        arc_radii: Vec::new(),
        log: None,
        write: None,
    };
    let mut it = std::env::args().skip(1);
    while let Some(arg) = it.next() {
        match arg.as_str() {
            "--seeds" => a.seeds = it.next().and_then(|s| s.parse().ok()).unwrap_or(a.seeds),
            "--step" => a.step = it.next().and_then(|s| s.parse().ok()).unwrap_or(a.step),
            "--turns" => {
                let list = it.next().unwrap_or_default();
                a.turns = list.split(',').filter_map(|t| t.parse().ok()).collect();
            }
            "--width" => a
                .widths
                .extend(it.next().and_then(|s| s.parse::<f64>().ok())),
            "--width-out" => a.width_out = it.next().and_then(|s| s.parse().ok()),
            "--arc-radius" => {
                let list = it.next().unwrap_or_default();
                a.arc_radii = list.split(',').filter_map(|r| r.parse().ok()).collect();
            }
            "--log" => a.log = it.next().map(PathBuf::from),
            "--write" => a.write = it.next().map(PathBuf::from),
            "--sweep" => {
                a.sweeps = match it.next().as_deref() {
                    Some("crossing") => vec![Sweep::Crossing],
                    Some("kink") => vec![Sweep::Kink],
                    Some("arc") => vec![Sweep::Arc],
                    _ => vec![Sweep::Crossing, Sweep::Kink],
                }
            }
            other => {
                eprintln!("unknown argument {other:?}; see the example's doc comment");
                std::process::exit(2)
            }
        }
    }
    if a.turns.is_empty() {
        a.turns = (0..=90).step_by(a.step.max(1)).map(|t| t as f64).collect();
    }
    a
}

/// The cases the arguments select, coarse turns first: each turn ranked by
/// how finely it halves the range (0 and 90, then 45, then 20 and 70, ...).
fn cases(a: &Args) -> Vec<Case> {
    let rank = |t: f64| {
        (0..8)
            .find(|&k| {
                let q = 90.0 / 2f64.powi(k);
                ((t / q).round() * q - t).abs() < 2.6
            })
            .unwrap_or(8)
    };
    let mut turns = a.turns.clone();
    turns.sort_by_key(|&t| (rank(t), t as i64));
    let mut out = Vec::new();
    for &turn_deg in &turns {
        for &sweep in &a.sweeps {
            for &width_m in WIDTHS_M
                .iter()
                .filter(|w| a.widths.is_empty() || a.widths.contains(w))
            {
                // The arc sweep's approach is the straight leg before the arc.
                let curves: &[bool] = if sweep == Sweep::Arc {
                    &[false]
                } else {
                    &[false, true]
                };
                let radii: Vec<Option<f64>> = match sweep {
                    Sweep::Arc if a.arc_radii.is_empty() => vec![Some(worlds::ARC_SWEEP_R_M)],
                    Sweep::Arc => a.arc_radii.iter().map(|&r| Some(r)).collect(),
                    _ => vec![None],
                };
                for (&curved, &arc_radius_m) in curves
                    .iter()
                    .flat_map(|c| radii.iter().map(move |r| (c, r)))
                {
                    for seed in 1..=a.seeds {
                        out.push(Case {
                            sweep,
                            turn_deg,
                            width_m,
                            curved,
                            seed,
                            width_out_m: a.width_out,
                            arc_radius_m,
                        });
                    }
                }
            }
        }
    }
    out
}

/// The log's cases and tallies (none without a log or a file).
fn read_log(log: &Option<PathBuf>) -> Vec<(Case, Tally)> {
    let Some(text) = log.as_ref().and_then(|p| std::fs::read_to_string(p).ok()) else {
        return Vec::new();
    };
    text.lines()
        .filter_map(|l| serde_json::from_str(l).ok())
        .collect()
}

/// Runs `todo` in turn order on the pool's threads, appending each result
/// to the log.
fn run_all(todo: &[Case], log: &Option<PathBuf>, camera: &CameraModel) -> Vec<(Case, Tally)> {
    let cfg = VisionConfig::default();
    let next = AtomicUsize::new(0);
    let file = log.as_ref().map(|p| {
        let f = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(p);
        Mutex::new(f.unwrap_or_else(|e| {
            eprintln!("cannot open {}: {e}", p.display());
            std::process::exit(2)
        }))
    });
    let done = Mutex::new(Vec::new());
    (0..rayon::current_num_threads())
        .into_par_iter()
        .for_each(|_| {
            while let Some(c) = todo.get(next.fetch_add(1, Ordering::Relaxed)) {
                let t = run_case(c, camera, &cfg);
                eprintln!(
                    "{:?} turn {} width {} curved {} seed {}: {}/{} reported, {} twice, {} false, \
                 {:.0} s simulated in {:.0} s",
                    c.sweep,
                    c.turn_deg,
                    c.width_m,
                    c.curved,
                    c.seed,
                    t.reported,
                    t.passes,
                    t.twice,
                    t.false_reports,
                    t.sim_s,
                    t.wall_s
                );
                if let Some(f) = &file {
                    let line = serde_json::to_string(&(c, &t)).expect("a case serialises");
                    let mut f = f.lock().expect("log lock");
                    let _ = writeln!(f, "{line}").and_then(|_| f.flush());
                }
                done.lock().expect("results lock").push((*c, t));
            }
        });
    done.into_inner().expect("results lock")
}

fn main() {
    let a = args();
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..");
    let camera = CameraModel::load(&root.join("launch/config/camera.toml")).unwrap_or_else(|e| {
        eprintln!("{e}");
        std::process::exit(2)
    });
    let wanted = cases(&a);
    let logged = read_log(&a.log);
    let todo: Vec<Case> = (wanted.iter())
        .filter(|c| !logged.iter().any(|(l, _)| l == *c))
        .copied()
        .collect();
    eprintln!(
        "{} cases, {} in the log, {} to run",
        wanted.len(),
        wanted.len() - todo.len(),
        todo.len()
    );
    let mut tallies: Vec<(Case, Tally)> = logged
        .into_iter()
        .filter(|(c, _)| wanted.contains(c))
        .collect();
    tallies.extend(run_all(&todo, &a.log, &camera));
    let mut turns = a.turns.clone();
    turns.retain(|t| tallies.iter().any(|(c, _)| c.turn_deg == *t));
    let command: Vec<String> = std::env::args().skip(1).collect();
    let text = page::page(&a.sweeps, &turns, &tallies, &command.join(" "));
    print!("{text}");
    if let Some(p) = a.write {
        std::fs::write(&p, &text).unwrap_or_else(|e| {
            eprintln!("cannot write {}: {e}", p.display());
            std::process::exit(2)
        });
        eprintln!("wrote {}", p.display());
    }
}
