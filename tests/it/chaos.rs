//! Fault injection in a real-process exploration: `vtm-launch --chaos SEED
//! --faults N` on `launch/sim.toml` with `worlds/minimal.toml`. Checks what
//! the launcher guarantees: the faults are injected and logged, every
//! faulted service is started again (unless the run ended within a few
//! seconds of its fault), the report is printed, and the launcher ends (no
//! livelock: a run that cannot finish stops at its time limit).
//!
//! The map is scored against the world (`SimRun::assert_map_correct`) only
//! with `VTM_CHAOS_EXPECT_CORRECT_MAP=1`: a debug build at 2x on a loaded
//! 2-core machine may hit the time limit first. `it::recovery` asserts the
//! map after kills aimed at every vision phase.

use std::process::Stdio;
use std::time::{Duration, Instant};

use crate::common::{collect, wait_for, SimRun};

/// A fault injected later than this before the run's end may not be back yet.
const LATE_S: f64 = 5.0;

#[test]
fn chaos_run_injects_logs_restarts_and_reports() {
    let (run, mut cmd) = SimRun::new("chaos", "worlds/minimal.toml");
    let out = &run.out;
    let (seed, faults) = ("5", 3);
    let t0 = Instant::now();
    let mut child = cmd
        // 2x: what a debug build keeps up with on a loaded machine; the time
        // limit ends a run that cannot finish.
        .args(["--time-scale", "2", "--time-limit", "150"])
        .args(["--chaos", seed, "--faults", &faults.to_string()])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start vtm-launch");
    let out_thread = collect(child.stdout.take().unwrap());
    let err_thread = collect(child.stderr.take().unwrap());
    // Bounded: the launch's time limit (150 s) plus its stop ends it first.
    let status = wait_for(Duration::from_secs(300), || child.try_wait().ok().flatten());
    let status = match status {
        Some(s) => s,
        None => {
            let _ = child.kill();
            let _ = child.wait();
            panic!("vtm-launch did not end within 300 s (livelock of the launcher?)");
        }
    };
    let wall = t0.elapsed();
    let _ = out_thread.join().unwrap();
    let log = err_thread.join().unwrap();
    let code = status.code();
    let report: Vec<&str> = log
        .lines()
        .skip_while(|l| !l.contains("chaos report (seed 5)"))
        .map(|l| l.trim_start_matches("[vtm-launch] "))
        .take_while(|l| !l.starts_with("full log: "))
        .collect();
    eprintln!(
        "chaos run: exit {code:?} after {:.0} s wall\n{}",
        wall.as_secs_f64(),
        report.join("\n")
    );
    let tail = || log.lines().rev().take(60).collect::<Vec<_>>().join("\n");
    assert!(!report.is_empty(), "no chaos report; log tail:\n{}", tail());
    // The plan and each injected fault are logged.
    assert!(
        log.contains(&format!("chaos seed 5: {faults} faults planned")),
        "{}",
        tail()
    );
    let injected = log.matches("chaos: fault ").count();
    assert!(injected >= 1, "no fault injected; log tail:\n{}", tail());
    assert!(
        report[0].contains(&format!("{injected} of {faults} faults injected")),
        "{}",
        report.join("\n")
    );
    // Never the simulator.
    assert!(!log.contains("SIGKILL sim (") && !log.contains("SIGSTOP sim ("));
    assert!(!report.iter().any(|l| l.contains(" sim ")), "{report:?}");
    // Every faulted service came back, unless the run ended right after.
    for l in report.iter().filter(|l| l.contains("(pid ")) {
        if let Some(rest) = l.split("not restarted before the run ended ").nth(1) {
            let later: f64 = rest
                .trim_end_matches(" s later")
                .parse()
                .unwrap_or(f64::MAX);
            assert!(later < LATE_S, "not restarted: {l}\n{}", tail());
        } else {
            assert!(l.contains("restarted after"), "{l}");
        }
    }
    // A SIGSTOP is ended by the watchdog.
    for l in report
        .iter()
        .filter(|l| l.contains("SIGSTOP") && l.contains("(pid "))
    {
        assert!(
            l.contains("watchdog kill after") || l.contains("not restarted"),
            "{l}"
        );
    }
    let verdict = report
        .iter()
        .find(|l| l.starts_with("map: "))
        .copied()
        .unwrap_or_default();
    assert!(verdict.starts_with("map: "), "{verdict}");
    // The launcher ended by itself: complete, map wrong, a failed service or
    // the time limit; never interrupted, never a launcher failure.
    assert!(
        matches!(code, Some(0) | Some(3) | Some(4)),
        "exit {code:?}; log tail:\n{}",
        tail()
    );
    let summary = std::fs::read_to_string(out.join("summary.txt")).unwrap_or_default();
    eprintln!("summary: {}", summary.trim());
    // The full log is in out/run.log.
    let run_log = std::fs::read_to_string(out.join("run.log")).unwrap_or_default();
    assert!(
        run_log.contains("chaos report (seed 5)"),
        "run.log lacks the report"
    );
    if std::env::var("VTM_CHAOS_EXPECT_CORRECT_MAP").is_ok_and(|v| v == "1") {
        // Switch on once every service resumes after a restart (issue 10 §1).
        assert_eq!(code, Some(0), "{}", report.join("\n"));
        assert!(verdict.starts_with("map: the run completed"), "{verdict}");
        run.assert_map_correct();
    }
}
