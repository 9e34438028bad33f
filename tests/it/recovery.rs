//! Restart is recovery (issue 10): the real process pipeline under
//! `vtm-launch` explores `worlds/minimal.toml` while the test SIGKILLs
//! vision, base and camera at chosen moments, among them crossing passage
//! (vision turning at a crossing, approaching one). The supervisor restarts
//! each; the exploration must go on and end with a correct map (the launch
//! exits 0, `SimRun::assert_map_correct` and `vtm-score` agree) in at most 3x
//! the fault-free number of crossings traversed.
//!
//! The phase is read from vision's own state file (`vision-state.json`,
//! rewritten at every phase change); pids from `launch-status.json`. Every
//! wait is bounded; the launch's own time limit bounds the whole run.

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use crate::common::{collect, wait_for, SimRun};
use vtm_lab::launch_state::{pid_of, vision_phase};

/// Crossings traversed by the fault-free pipeline on minimal, seed 1 (the
/// `pipeline` test; `docs/speed.md`, "The whole pipeline").
const FAULT_FREE_TRAVERSALS: u64 = 5;

fn traversals(out: &Path) -> Option<u64> {
    let s = std::fs::read_to_string(out.join("summary.txt")).ok()?;
    let i = s.find(" crossings traversed")?;
    s[..i].rsplit(' ').next()?.parse().ok()
}

#[test]
fn exploration_survives_sigkill_of_vision_base_and_camera_with_a_correct_map() {
    let (run, mut cmd) = SimRun::new("recov", "worlds/minimal.toml");
    let (out, run_dir) = (&run.out, &run.run_dir);
    let mut child = cmd
        // The time limit is wall-clock seconds (300 s, 900 s simulated at 3x).
        .args(["--time-scale", "3", "--time-limit", "300"])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start vtm-launch");
    let log = collect(child.stderr.take().unwrap());
    let status = run_dir.join("launch-status.json");
    let started = Instant::now();
    // (service, vision phase to kill it in, only after this many reports)
    let plan = [
        ("vision", "Turn", 1),
        ("base", "Approach", 2),
        ("camera", "Traverse", 2),
        ("vision", "Approach", 3),
        ("vision", "Depart", 3),
    ];
    let mut kills = Vec::new();
    for (service, phase, min_seq) in plan {
        // Bounded: a phase of the exploration comes within two minutes or never.
        let pid = wait_for(Duration::from_secs(120), || {
            if child.try_wait().ok().flatten().is_some() {
                return Some(None);
            }
            let (p, seq) = vision_phase(run_dir)?;
            (p == phase && seq >= min_seq).then_some(())?;
            pid_of(&status, service).map(Some)
        })
        .unwrap_or_else(|| panic!("vision never {phase} after report {min_seq}"));
        let Some(pid) = pid else {
            panic!("the launch ended before {service} was killed while vision was in {phase}");
        };
        let killed = Command::new("kill")
            .args(["-9", &pid.to_string()])
            .status()
            .expect("run kill");
        assert!(killed.success(), "kill -9 {pid} ({service})");
        let back = wait_for(Duration::from_secs(10), || {
            pid_of(&status, service).filter(|p| *p != pid)
        })
        .unwrap_or_else(|| panic!("{service} not restarted within 10 s"));
        eprintln!(
            "{:>6.1} s: killed {service} (pid {pid}) while vision was in {phase}; back as {back}",
            started.elapsed().as_secs_f64()
        );
        kills.push(service);
    }
    // Bounded by the launch's time limit (300 s of wall time).
    let end = wait_for(Duration::from_secs(400), || child.try_wait().ok().flatten());
    let Some(exit) = end else {
        let _ = child.kill();
        panic!("the launch did not end within its time limit");
    };
    let log = log.join().unwrap();
    let summary = std::fs::read_to_string(out.join("summary.txt")).unwrap_or_default();
    eprintln!(
        "summary after {} kills, {:.0} s: {summary}",
        kills.len(),
        started.elapsed().as_secs_f64()
    );
    assert!(
        exit.success(),
        "vtm-launch exited with {exit} (3: map wrong, 4: given up); summary: {summary}\nlog tail:\n{}",
        log.lines().rev().take(40).collect::<Vec<_>>().join("\n")
    );
    run.assert_map_correct();
    let n = traversals(out).expect("traversals in summary.txt");
    assert!(
        n <= 3 * FAULT_FREE_TRAVERSALS,
        "{n} crossings traversed, over 3x the fault-free {FAULT_FREE_TRAVERSALS}"
    );
}
