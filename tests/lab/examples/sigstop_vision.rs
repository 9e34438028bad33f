//! SIGSTOP of vision in a real-process exploration (issue 10, "must show"):
//! how soon the robot is at rest, how soon the supervisor has a new vision
//! running, and whether the map is still correct.
//!
//! `cargo run --release -p vtm-lab --example sigstop_vision -- [WORLD] [SEED] [TIME_SCALE] [STOP_S] [MIN_MPS]`
//! (defaults `worlds/default.toml`, 1, 4, 10, 0.15). It needs the service binaries
//! next to it (`cargo build --release --workspace --bins`).
//!
//! The launch runs `launch/sim.toml` in a namespace of its own. Once vision
//! is traversing a path (its state file says `Traverse`) with the robot
//! moving at least `MIN_MPS` (the simulator's ground truth), vision is
//! SIGSTOPped and, `STOP_S` seconds of wall time later, SIGCONTed (by then
//! the watchdog has killed it). Printed: simulated time from the stop to the
//! robot at rest (|v| < 0.01 m/s and |w| < 0.01 rad/s in the simulator's
//! ground truth), wall time from SIGSTOP to the new vision process, and the
//! run's summary and the scorer's verdict. A measurement, not a test: the
//! figures go into `docs/reliability.md` with the command and commit.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

use nix::sys::signal::{kill, Signal};
use nix::unistd::Pid;
use vtm_lab::launch_state::{pid_of, vision_phase};
use vtm_runtime::ports::Subscriber;
use vtm_runtime::runtime::create_node;
use vtm_shared::payloads::GroundTruthPose;
use vtm_shared::topics::GROUND_TRUTH;

/// The service binaries the launch needs beside the example.
const BINARIES: [&str; 7] = [
    "vtm-launch",
    "vtm-sim",
    "vtm-base",
    "vtm-camera",
    "vtm-vision",
    "vtm-explorer",
    "vtm-score",
];

/// The command line: `[WORLD] [SEED] [TIME_SCALE] [STOP_S] [MIN_MPS]`.
struct Args {
    world: PathBuf,
    seed: String,
    scale: f64,
    stop_s: f64,
    min_mps: f64,
}

impl Args {
    /// The command line's arguments, `WORLD` relative to `root`.
    fn parse(root: &Path) -> anyhow::Result<Args> {
        let args: Vec<String> = std::env::args().skip(1).collect();
        Ok(Args {
            world: root.join(args.first().map_or("worlds/default.toml", |s| s.as_str())),
            seed: args.get(1).map_or("1", |s| s.as_str()).to_string(),
            scale: args.get(2).map_or(Ok(4.0), |s| s.parse())?,
            stop_s: args.get(3).map_or(Ok(10.0), |s| s.parse())?,
            min_mps: args.get(4).map_or(Ok(0.15), |s| s.parse())?,
        })
    }
}

/// What the stop showed.
struct Stopped {
    /// Simulated time from the stop to the robot at rest, s.
    at_rest_s: Option<f64>,
    /// Wall time from the stop to a new vision process.
    restarted: Option<Duration>,
}

fn main() -> anyhow::Result<()> {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..");
    let args = Args::parse(&root)?;
    let bin_dir = bin_dir()?;
    let ns = format!("sigstop{}", std::process::id());
    let dir = std::env::temp_dir().join(format!("vtm-sigstop-{}", std::process::id()));
    let (out, run_dir) = (dir.join("out"), dir.join("run"));
    std::fs::create_dir_all(&out)?;
    std::env::set_var("VTM_NS", &ns);
    let mut child = launch(&root, &bin_dir, &args, &ns, &run_dir, &out)?;
    let status = run_dir.join("launch-status.json");
    let node = create_node("vtm-sigstop-probe")?;
    let truth = Subscriber::new(&node, &GROUND_TRUTH)?;
    let (victim, before) = wait_for_traverse(&mut child, &truth, &run_dir, &status, args.min_mps)?;
    let stopped = stop_vision(victim, &before, &truth, &status, args.stop_s)?;
    let exit = wait_for_end(&mut child)?;
    let verdict = Command::new(bin_dir.join("vtm-score"))
        .arg("--world")
        .arg(&args.world)
        .arg("--map")
        .arg(out.join("map.json"))
        .output()?;
    print_measurement(&args, &before, &stopped, exit, &out);
    print!("{}", String::from_utf8_lossy(&verdict.stdout));
    let _ = std::fs::remove_dir_all(&dir);
    Ok(())
}

/// The directory above the example's (`target/release`), where the
/// service binaries are built; an error when one of them is missing.
fn bin_dir() -> anyhow::Result<PathBuf> {
    let bin_dir = std::env::current_exe()?
        .parent()
        .and_then(|p| p.parent())
        .map(Path::to_path_buf)
        .ok_or_else(|| anyhow::anyhow!("no binary directory beside the example"))?;
    for b in BINARIES {
        anyhow::ensure!(
            bin_dir.join(b).exists(),
            "{} not found: build the binaries first (cargo build --release --workspace --bins)",
            bin_dir.join(b).display()
        );
    }
    Ok(bin_dir)
}

/// Starts `launch/sim.toml` in namespace `ns` on the world, seed and time
/// scale of `args`, its output silenced.
fn launch(
    root: &Path,
    bin_dir: &Path,
    args: &Args,
    ns: &str,
    run_dir: &Path,
    out: &Path,
) -> anyhow::Result<Child> {
    let child = Command::new(bin_dir.join("vtm-launch"))
        .arg(root.join("launch/sim.toml"))
        .args(["--bin-dir", bin_dir.to_str().unwrap()])
        .args(["--namespace", ns, "--run-dir", run_dir.to_str().unwrap()])
        .args(["--set", &format!("world={}", args.world.display())])
        .args(["--set", &format!("out={}", out.display())])
        .args(["--set", &format!("seed={}", args.seed)])
        .args([
            "--time-scale",
            &args.scale.to_string(),
            "--time-limit",
            "3000",
        ])
        .args(["--progress", "lines"])
        .env("VTM_LOG", "warn")
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()?;
    Ok(child)
}

/// Waits (bounded) for vision traversing with the robot under way at
/// `min_mps` at least: vision's pid and the ground truth then.
fn wait_for_traverse(
    child: &mut Child,
    truth: &Subscriber<GroundTruthPose>,
    run_dir: &Path,
    status: &Path,
    min_mps: f64,
) -> anyhow::Result<(i32, GroundTruthPose)> {
    let deadline = Instant::now() + Duration::from_secs(300);
    loop {
        anyhow::ensure!(
            Instant::now() < deadline,
            "vision never traversed within 300 s"
        );
        anyhow::ensure!(child.try_wait()?.is_none(), "the launch ended early");
        std::thread::sleep(Duration::from_millis(20));
        let Some(t) = truth.latest()? else { continue };
        if vision_phase(run_dir).is_some_and(|(p, _)| p == "Traverse") && t.forward_mps >= min_mps {
            if let Some(p) = pid_of(status, "vision") {
                return Ok((p as i32, t));
            }
        }
    }
}

/// SIGSTOPs vision (`victim`), watches the robot come to rest and the
/// supervisor start a new vision for `stop_s` seconds, then SIGCONTs it.
fn stop_vision(
    victim: i32,
    before: &GroundTruthPose,
    truth: &Subscriber<GroundTruthPose>,
    status: &Path,
    stop_s: f64,
) -> anyhow::Result<Stopped> {
    let t0 = Instant::now();
    kill(Pid::from_raw(victim), Signal::SIGSTOP)?;
    let mut at_rest_s = None;
    let mut restarted = None;
    while t0.elapsed() < Duration::from_secs_f64(stop_s) {
        std::thread::sleep(Duration::from_millis(5));
        if at_rest_s.is_none() {
            let mut last = None;
            truth.drain(|t| {
                if last.is_none() && t.forward_mps.abs() < 0.01 && t.turn_rate_radps.abs() < 0.01 {
                    last = Some(t.time_ns);
                }
            })?;
            if let Some(ns) = last {
                at_rest_s = Some((ns.saturating_sub(before.time_ns)) as f64 * 1e-9);
            }
        }
        if restarted.is_none() && pid_of(status, "vision").is_some_and(|p| p as i32 != victim) {
            restarted = Some(t0.elapsed());
        }
    }
    let _ = kill(Pid::from_raw(victim), Signal::SIGCONT);
    Ok(Stopped {
        at_rest_s,
        restarted,
    })
}

/// Waits up to 30 minutes for the launch to end, then kills it: its exit
/// status, `None` on the time out.
fn wait_for_end(child: &mut Child) -> anyhow::Result<Option<ExitStatus>> {
    let end = Instant::now() + Duration::from_secs(1800);
    loop {
        if let Some(e) = child.try_wait()? {
            return Ok(Some(e));
        }
        if Instant::now() > end {
            let _ = child.kill();
            return Ok(None);
        }
        std::thread::sleep(Duration::from_millis(200));
    }
}

/// Prints the stop's figures, the launch's exit and the run's summary.
fn print_measurement(
    args: &Args,
    before: &GroundTruthPose,
    stopped: &Stopped,
    exit: Option<ExitStatus>,
    out: &Path,
) {
    println!(
        "world {}, seed {}, time scale {}: vision SIGSTOPped at {:.1} m/s",
        args.world.display(),
        args.seed,
        args.scale,
        before.forward_mps
    );
    println!(
        "robot at rest {} after the stop (simulated time, from the last ground-truth sample before it)",
        stopped.at_rest_s.map_or("NEVER".into(), |s| format!("{s:.2} s"))
    );
    println!(
        "new vision process {} after SIGSTOP (wall time)",
        stopped
            .restarted
            .map_or("NOT within the stop".into(), |d| format!(
                "{:.2} s",
                d.as_secs_f64()
            ))
    );
    println!(
        "launch exit: {}",
        exit.map_or("time out".into(), |e| e.to_string())
    );
    println!(
        "summary: {}",
        std::fs::read_to_string(out.join("summary.txt"))
            .unwrap_or_default()
            .trim()
    );
}
