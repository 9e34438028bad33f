//! Fault injection in a real-process exploration: `vtm-launch --chaos SEED
//! --faults N` on `launch/sim.toml`, on two worlds with fixed seeds. Checks
//! what the launcher guarantees: the faults are injected and logged, every
//! faulted service is started again (unless the run ended within a few
//! seconds of its fault), the report is printed, the launcher ends (no
//! livelock); and that the exploration recovers: the run completes and its
//! map is correct (`SimRun::assert_map_correct`, and `vtm-score` agrees). A
//! wrong map or the time limit is a bug to fix, never a flake to allow.
//! `it::recovery` asserts the map after kills aimed at every vision phase.

use std::process::Stdio;
use std::time::{Duration, Instant};

use crate::common::{collect, wait_for, SimRun};

/// A fault injected later than this before the run's end may not be back yet.
const LATE_S: f64 = 5.0;

/// One chaos run: the world (explored with sim seed 1), the fault schedule's
/// seed and size, the time scale and the wall-clock time limit.
struct Case {
    tag: &'static str,
    world: &'static str,
    chaos_seed: u64,
    faults: usize,
    time_scale: u32,
    time_limit_s: u64,
}

/// `minimal` at 2x (about 105 s of wall time for its 210 s fault-free run;
/// 2x is what a debug build keeps up with on a loaded machine).
const MINIMAL: Case = Case {
    tag: "chaosmin",
    world: "worlds/minimal.toml",
    chaos_seed: 5,
    faults: 3,
    time_scale: 2,
    time_limit_s: 300,
};

/// `small` at 2x (about 185 s of wall time for its 367 s fault-free run).
const SMALL: Case = Case {
    tag: "chaossmall",
    world: "worlds/small.toml",
    chaos_seed: 3,
    faults: 4,
    time_scale: 2,
    time_limit_s: 480,
};

#[test]
fn chaos_on_minimal_injects_restarts_reports_and_recovers_a_correct_map() {
    chaos_run_recovers(&MINIMAL);
}

#[test]
fn chaos_on_small_injects_restarts_reports_and_recovers_a_correct_map() {
    chaos_run_recovers(&SMALL);
}

/// What the launcher printed and how it ended.
struct Ended {
    code: Option<i32>,
    log: String,
    wall: Duration,
}

fn launch(case: &Case, run: &SimRun, mut cmd: std::process::Command) -> Ended {
    let t0 = Instant::now();
    let mut child = cmd
        .args(["--time-scale", &case.time_scale.to_string()])
        .args(["--time-limit", &case.time_limit_s.to_string()])
        .args(["--chaos", &case.chaos_seed.to_string()])
        .args(["--faults", &case.faults.to_string()])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start vtm-launch");
    let out_thread = collect(child.stdout.take().unwrap());
    let err_thread = collect(child.stderr.take().unwrap());
    // Bounded: the launch's own time limit plus its stop ends it first.
    let bound = Duration::from_secs(case.time_limit_s + 120);
    let status = wait_for(bound, || child.try_wait().ok().flatten());
    let Some(status) = status else {
        let _ = child.kill();
        let _ = child.wait();
        panic!(
            "{}: vtm-launch did not end within {bound:?} (livelock of the launcher?); run dir {}",
            case.world,
            run.dir.display()
        );
    };
    let _ = out_thread.join().unwrap();
    Ended {
        code: status.code(),
        log: err_thread.join().unwrap(),
        wall: t0.elapsed(),
    }
}

fn chaos_run_recovers(case: &Case) {
    let (run, cmd) = SimRun::new(case.tag, case.world);
    let Ended { code, log, wall } = launch(case, &run, cmd);
    let seed = case.chaos_seed;
    let head = format!("chaos report (seed {seed})");
    let report: Vec<&str> = log
        .lines()
        .skip_while(|l| !l.contains(&head))
        .map(|l| l.trim_start_matches("[vtm-launch] "))
        .take_while(|l| !l.starts_with("full log: "))
        .collect();
    let what = format!(
        "{} (sim seed 1, --chaos {seed} --faults {}, {}x)",
        case.world, case.faults, case.time_scale
    );
    eprintln!(
        "chaos run {what}: exit {code:?} after {:.0} s wall\n{}",
        wall.as_secs_f64(),
        report.join("\n")
    );
    let tail = || log.lines().rev().take(60).collect::<Vec<_>>().join("\n");
    assert!(
        !report.is_empty(),
        "{what}: no chaos report; log tail:\n{}",
        tail()
    );
    check_faults(case, &log, &report, &tail);
    let summary = std::fs::read_to_string(run.out.join("summary.txt")).unwrap_or_default();
    eprintln!("summary: {}", summary.trim());
    // The full log is in out/run.log.
    let run_log = std::fs::read_to_string(run.out.join("run.log")).unwrap_or_default();
    assert!(run_log.contains(&head), "{what}: run.log lacks the report");
    // Recovery: the run completed (not the time limit, not a failed
    // service) and its map is correct.
    let verdict = report
        .iter()
        .find(|l| l.starts_with("map: "))
        .copied()
        .unwrap_or_default();
    assert!(
        code == Some(0) && verdict.starts_with("map: the run completed"),
        "{what}: the exploration did not recover (exit {code:?}, {verdict:?}):\n{}\nlog tail:\n{}",
        report.join("\n"),
        tail()
    );
    eprintln!("{what}: map scored against the world");
    run.assert_map_correct();
}

/// The plan and each injected fault are logged; never the simulator; every
/// faulted service came back (unless the run ended right after); a SIGSTOP
/// is ended by the watchdog.
fn check_faults(case: &Case, log: &str, report: &[&str], tail: &dyn Fn() -> String) {
    let faults = case.faults;
    assert!(
        log.contains(&format!(
            "chaos seed {}: {faults} faults planned",
            case.chaos_seed
        )),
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
    assert!(!log.contains("SIGKILL sim (") && !log.contains("SIGSTOP sim ("));
    assert!(!report.iter().any(|l| l.contains(" sim ")), "{report:?}");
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
    for l in report
        .iter()
        .filter(|l| l.contains("SIGSTOP") && l.contains("(pid "))
    {
        assert!(
            l.contains("watchdog kill after") || l.contains("not restarted"),
            "{l}"
        );
    }
}
