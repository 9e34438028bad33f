//! Vision's reports of a crossing of two paths against the path's turn
//! there: the measurement behind the map contract (`vtm_world::contract`).
//!
//! `cargo run --release -p vtm-tests --example bends -- [--seeds N] [--step DEG] [--write docs/vision/bends.md]`
//!
//! Each world is a dead end A (the base), a two-path crossing X and a dead
//! end B: the robot starts on A-X toward X, passes X (entering from A's
//! side), turns at B, passes X again (from B's side) and turns at A. The path
//! turns at X by 0, 5, ..., 90 degrees (left or right by seed), with widths
//! 0.8, 1.5, 2.5 and 4 m, along a straight or a curved (an arc of 10 m
//! radius) approach A-X, and `--seeds` seeds (renderer, compass noise).
//! GeNav runs in closed loop (`vtm_tests::harness`, true pose, 1 degree of
//! compass noise); every arrival at X counts, and it is reported when GeNav
//! reported a crossing there. Prints, and with `--write` writes as a docs
//! page, the share reported per turn and width, the reports' distance from
//! X's centre and how many gave X's two exits right (within 15 degrees).

use nalgebra::Vector2;
use rayon::prelude::*;
use std::fmt::Write as _;
use std::path::PathBuf;
use vtm_tests::harness::{run, FrameSource, HarnessOptions};
use vtm_vision::VisionConfig;
use vtm_world::geometry::bearing_deg;
use vtm_world::{Base, CameraModel, Crossing, PathSeg, Pose2, Start, World};

const WIDTHS_M: [f64; 4] = [0.8, 1.5, 2.5, 4.0];
/// Length of each of the two paths, m.
const LEG_M: f64 = 12.0;
/// Radius of the curved approach, m.
const ARC_R_M: f64 = 10.0;

/// The real renderer, drawing only the pixels GeNav reads.
struct Sim(vtm_render::Renderer, vtm_render::PixelRuns);
impl FrameSource for Sim {
    fn render(&mut self, pose: &Pose2, seq: u64, out: &mut [u8]) {
        if self.0.render_pixels_into(pose, seq, &self.1, out).is_err() {
            self.0.render_into(pose, seq, out);
        }
    }
}

/// One world of the sweep.
#[derive(Debug, Clone, Copy)]
struct Case {
    turn_deg: f64,
    width_m: f64,
    curved: bool,
    seed: u64,
}

/// What the runs of one case saw at X.
#[derive(Debug, Default, Clone)]
struct Tally {
    arrivals: usize,
    reported: usize,
    /// Reports at X: distance from the centre, m; exits right.
    centre_err_m: Vec<f64>,
    exits_ok: usize,
    lost: usize,
}

impl Tally {
    fn add(&mut self, o: &Tally) {
        self.arrivals += o.arrivals;
        self.reported += o.reported;
        self.centre_err_m.extend(&o.centre_err_m);
        self.exits_ok += o.exits_ok;
        self.lost += o.lost;
    }
}

/// The point `s` metres along a polyline from its first point.
fn along(points: &[Vector2<f64>], s: f64) -> Vector2<f64> {
    let mut left = s;
    for w in points.windows(2) {
        let seg = (w[1] - w[0]).norm();
        if left <= seg {
            return w[0] + (w[1] - w[0]) * (left / seg);
        }
        left -= seg;
    }
    *points.last().expect("a polyline has points")
}

/// The world of a case: A-X (straight, or an arc ending at X heading north)
/// and X-B straight, turning at X by the case's turn measured as the loader
/// measures exits (the bearing of the point 3 m along each path).
fn world_of(c: &Case) -> World {
    // A-X as points from X back to A.
    let from_x: Vec<Vector2<f64>> = if c.curved {
        (0..=6)
            .map(|k| {
                let phi = -(k as f64) * 10.0_f64.to_radians() * (LEG_M / ARC_R_M) * 0.955;
                Vector2::new(-ARC_R_M + ARC_R_M * phi.cos(), ARC_R_M * phi.sin())
            })
            .collect()
    } else {
        vec![Vector2::zeros(), Vector2::new(0.0, -LEG_M)]
    };
    let x = Vector2::zeros();
    let az_in = bearing_deg(x, along(&from_x, vtm_world::world::EXIT_PROBE_M));
    let side = if c.seed.is_multiple_of(2) { 1.0 } else { -1.0 };
    let az_out = (az_in + 180.0 + side * c.turn_deg).to_radians();
    let b = Vector2::new(LEG_M * az_out.sin(), LEG_M * az_out.cos());
    let a = *from_x.last().expect("points");
    // Built directly: the loader refuses a start toward a bend (the
    // contract's rule for worlds to map), and this world exists to measure
    // one. Its geometry is the loader's kind (paths 12 m, exits 90+ apart).
    let a_x: Vec<Vector2<f64>> = from_x.iter().rev().copied().collect();
    let seg = |points: Vec<Vector2<f64>>, a: usize, b: usize| {
        let length_m = points.windows(2).map(|w| (w[1] - w[0]).norm()).sum();
        PathSeg {
            a,
            b,
            width_m: c.width_m,
            points,
            length_m,
        }
    };
    let crossing = |id: &str, at: Vector2<f64>| Crossing {
        id: id.to_string(),
        at,
    };
    World {
        name: format!("bend-{:.0}", c.turn_deg),
        description: String::new(),
        crossings: vec![crossing("A", a), crossing("X", x), crossing("B", b)],
        paths: vec![seg(a_x, 0, 1), seg(vec![x, b], 1, 2)],
        base: Base {
            crossing: 0,
            color_rgb: vtm_world::world::DEFAULT_BASE_COLOR,
            radius_m: vtm_world::world::DEFAULT_BASE_RADIUS_M,
        },
        start: Start {
            path: 0,
            from: 0,
            toward: 1,
            fraction: 0.4,
        },
        appearance: None,
    }
}

/// Runs one case and tallies what happened at X.
fn run_case(c: &Case, camera: &CameraModel, cfg: &VisionConfig) -> Tally {
    let world = world_of(c);
    let x = world.crossing_index("X").expect("X");
    let r = vtm_render::Renderer::new(&world, camera, c.seed);
    let runs = r.pixel_runs(&vtm_vision::Genav::new(cfg.clone(), *camera).pixels_read());
    let mut src = Sim(r, runs);
    let opts = HarnessOptions {
        max_time_s: 400.0,
        seed: c.seed,
        ..Default::default()
    };
    let rep = run(&world, camera, cfg, &mut src, &opts);
    let mut t = Tally {
        lost: usize::from(rep.lost.is_some()),
        ..Default::default()
    };
    for &(k, reported) in &rep.arrivals {
        if k == x {
            t.arrivals += 1;
            t.reported += usize::from(reported);
        }
    }
    for ch in rep.checks.iter().filter(|ch| ch.crossing == Some(x)) {
        t.centre_err_m.push(ch.centre_error_m);
        let right = ch.missing == 0 && ch.extra == 0 && ch.errors_deg.iter().all(|e| *e <= 15.0);
        t.exits_ok += usize::from(right);
    }
    t
}

fn main() {
    let mut seeds = 2u64;
    let mut step = 5usize;
    let mut write: Option<PathBuf> = None;
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--seeds" => seeds = args.next().and_then(|s| s.parse().ok()).unwrap_or(seeds),
            "--step" => step = args.next().and_then(|s| s.parse().ok()).unwrap_or(step),
            "--write" => write = args.next().map(PathBuf::from),
            other => {
                eprintln!("unknown argument {other:?}; see the example's doc comment");
                std::process::exit(2)
            }
        }
    }
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..");
    let camera = CameraModel::load(&root.join("launch/config/camera.toml")).unwrap_or_else(|e| {
        eprintln!("{e}");
        std::process::exit(2)
    });
    let cfg = VisionConfig::default();
    let turns: Vec<f64> = (0..=90).step_by(step.max(1)).map(|t| t as f64).collect();
    let mut cases = Vec::new();
    for &turn_deg in &turns {
        for &width_m in &WIDTHS_M {
            for curved in [false, true] {
                for seed in 1..=seeds {
                    cases.push(Case {
                        turn_deg,
                        width_m,
                        curved,
                        seed,
                    });
                }
            }
        }
    }
    let tallies: Vec<(Case, Tally)> = cases
        .par_iter()
        .map(|c| (*c, run_case(c, &camera, &cfg)))
        .collect();
    let page = table(&turns, &tallies, seeds, step);
    print!("{page}");
    if let Some(p) = write {
        std::fs::write(&p, &page).unwrap_or_else(|e| {
            eprintln!("cannot write {}: {e}", p.display());
            std::process::exit(2)
        });
        eprintln!("wrote {}", p.display());
    }
}

/// The results as a Markdown page: the share of arrivals at X reported, per
/// turn and width, and per turn the reports' centre error and exits.
fn table(turns: &[f64], tallies: &[(Case, Tally)], seeds: u64, step: usize) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "# Two-path crossings: vision's reports against the turn\n"
    );
    let _ = writeln!(
        s,
        "Measured by `cargo run --release -p vtm-tests --example bends -- --seeds {seeds} --step {step}` \
         at commit {} (GeNav defaults, `through_tol_deg` = {}). Each cell: arrivals at the \
         two-path crossing X that GeNav reported / all arrivals at X (straight and curved \
         approach, entering from either side, {seeds} seeds).\n",
        env!("VTM_BUILD_COMMIT"),
        VisionConfig::default().passage.through_tol_deg
    );
    let mut shares = Vec::new();
    let _ = write!(s, "| turn (deg) |");
    for w in WIDTHS_M {
        let _ = write!(s, " width {w} m |");
    }
    let _ = writeln!(s, " all | mean dist (m) | exits right | lost runs |");
    let _ = writeln!(
        s,
        "|---:|{}---:|---:|---:|---:|",
        "---:|".repeat(WIDTHS_M.len())
    );
    for &turn in turns {
        let _ = write!(s, "| {turn:.0} |");
        let mut all = Tally::default();
        for w in WIDTHS_M {
            let mut cell = Tally::default();
            for (c, t) in tallies {
                if c.turn_deg == turn && c.width_m == w {
                    cell.add(t);
                }
            }
            let _ = write!(s, " {}/{} |", cell.reported, cell.arrivals);
            shares.push((turn, cell.reported as f64 / cell.arrivals.max(1) as f64));
            all.add(&cell);
        }
        let mean = if all.centre_err_m.is_empty() {
            "-".to_string()
        } else {
            format!(
                "{:.2}",
                all.centre_err_m.iter().sum::<f64>() / all.centre_err_m.len() as f64
            )
        };
        let share = 100.0 * all.reported as f64 / all.arrivals.max(1) as f64;
        let _ = writeln!(
            s,
            " {share:.0}% | {mean} | {}/{} | {} |",
            all.exits_ok,
            all.centre_err_m.len(),
            all.lost
        );
    }
    s.push_str(&choice(turns, &shares));
    s
}

/// The thresholds the measurement gives: the smallest turn from which every
/// width is reported at least 99% of the time, and the largest turn up to
/// which every width is reported at most 1%; against the contract's.
fn choice(turns: &[f64], shares: &[(f64, f64)]) -> String {
    let lo = |t: f64| {
        (shares.iter().filter(|s| s.0 == t))
            .map(|s| s.1)
            .fold(1.0, f64::min)
    };
    let hi = |t: f64| {
        (shares.iter().filter(|s| s.0 == t))
            .map(|s| s.1)
            .fold(0.0, f64::max)
    };
    let x = turns
        .iter()
        .copied()
        .find(|&t| turns.iter().filter(|&&u| u >= t).all(|&u| lo(u) >= 0.99));
    let g = turns.iter().copied().take_while(|&t| hi(t) <= 0.01).last();
    let show = |v: Option<f64>| v.map_or("none".to_string(), |v| format!("{v:.0} deg"));
    format!(
        "\nFrom this table: every width is reported at least 99% of the time from a turn of \
         {} on (X), and at most 1% up to a turn of {} (G). The contract \
         (`vtm_geom::contract`) has `VERTEX_MIN_TURN_DEG` = {} and `BEND_MAX_TURN_DEG` = {}.\n",
        show(x),
        show(g),
        vtm_geom::contract::VERTEX_MIN_TURN_DEG,
        vtm_geom::contract::BEND_MAX_TURN_DEG,
    )
}
