//! The main job, end to end: `vtm-launch` runs `launch/sim.toml` (simulator,
//! base driver over a pseudo-terminal, rendered camera, vision, explorer) on
//! a small world until the exploration is complete. The final map is scored
//! against the world, and while it runs the test measures what the pipeline
//! costs: the shared memory the services map (`/proc/PID/maps` entries under
//! `/dev/shm`, each file counted once) and each process's resident memory.
//!
//! Timing is a recorded figure, not a check: the wall and simulated times
//! are printed. The only clock bound is the launch's own generous time limit
//! (a run that cannot finish fails with exit status 3 instead of hanging),
//! and the test's wait is that limit plus the launcher's stop.

use std::collections::BTreeMap;
use std::path::Path;
use std::process::Stdio;
use std::time::{Duration, Instant};

use serde_json::Value;

use crate::common::{collect, wait_child, SimRun};

/// Shared-memory files mapped by `pid`, with their sizes.
fn shm_maps(pid: u32, files: &mut BTreeMap<String, u64>) {
    let Ok(maps) = std::fs::read_to_string(format!("/proc/{pid}/maps")) else {
        return;
    };
    for line in maps.lines() {
        let Some(path) = line.split_whitespace().nth(5) else {
            continue;
        };
        if !path.starts_with("/dev/shm/") {
            continue;
        }
        let Some((a, b)) = line
            .split_whitespace()
            .next()
            .and_then(|r| r.split_once('-'))
        else {
            continue;
        };
        let (Ok(a), Ok(b)) = (u64::from_str_radix(a, 16), u64::from_str_radix(b, 16)) else {
            continue;
        };
        let e = files.entry(path.to_string()).or_default();
        *e = (*e).max(b - a);
    }
}

pub(crate) fn rss_kib(pid: u32) -> Option<u64> {
    let s = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    s.lines()
        .find_map(|l| l.strip_prefix("VmRSS:"))
        .and_then(|v| v.split_whitespace().next())
        .and_then(|v| v.parse().ok())
}

pub(crate) fn services(status: &Path) -> Vec<(String, u32)> {
    let Ok(text) = std::fs::read_to_string(status) else {
        return vec![];
    };
    let Ok(v) = serde_json::from_str::<Value>(&text) else {
        return vec![];
    };
    v["services"]
        .as_array()
        .map(|a| {
            a.iter()
                .filter_map(|s| Some((s["name"].as_str()?.to_string(), s["pid"].as_u64()? as u32)))
                .collect()
        })
        .unwrap_or_default()
}

/// The launch's time limit (real seconds): ~10x what the run takes on an
/// idle machine, so a loaded one does not fail it.
const TIME_LIMIT_S: u64 = 1200;

#[test]
fn simulated_exploration_ends_with_a_correct_map_within_the_memory_budget() {
    let (run, mut cmd) = SimRun::new("pipe", "worlds/minimal.toml");
    let (out, run_dir) = (&run.out, &run.run_dir);
    let mut child = cmd
        .args([
            "--time-scale",
            "2",
            "--time-limit",
            &TIME_LIMIT_S.to_string(),
        ])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start vtm-launch");
    let log = collect(child.stderr.take().unwrap());
    let status_file = run_dir.join("launch-status.json");
    let mut peak_shm = 0u64;
    let mut peak_rss: BTreeMap<String, u64> = BTreeMap::new();
    // Bounded: the launch's own time limit ends it first; then the launcher
    // stops the services (a few seconds each at most).
    let t0 = Instant::now();
    let status = wait_child(
        &mut child,
        Duration::from_secs(TIME_LIMIT_S + 120),
        Duration::from_millis(250),
        "vtm-launch (time limit plus 120 s)",
        || {
            let mut files = BTreeMap::new();
            for (name, pid) in services(&status_file) {
                shm_maps(pid, &mut files);
                if let Some(r) = rss_kib(pid) {
                    let e = peak_rss.entry(name).or_default();
                    *e = (*e).max(r);
                }
            }
            peak_shm = peak_shm.max(files.values().sum());
        },
    );
    let log = log.join().unwrap();
    let summary = std::fs::read_to_string(out.join("summary.txt")).unwrap_or_default();
    eprintln!("summary: {summary}");
    eprintln!(
        "launch to exit: {:.0} s wall (time scale 2)",
        t0.elapsed().as_secs_f64()
    );
    eprintln!(
        "peak shared memory mapped by the pipeline: {:.1} MiB",
        peak_shm as f64 / (1024.0 * 1024.0)
    );
    for (name, kib) in &peak_rss {
        eprintln!(
            "peak resident memory of {name}: {:.1} MiB",
            *kib as f64 / 1024.0
        );
    }
    assert!(
        status.success(),
        "vtm-launch exited with {status}; summary: {summary}\nlog tail:\n{}",
        log.lines().rev().take(40).collect::<Vec<_>>().join("\n")
    );
    run.assert_map_correct();
    assert!(out.join("map.dot").exists() && out.join("map.svg").exists());
    assert!(
        peak_shm > 0,
        "no shared memory seen: were the services measured?"
    );
    assert!(
        peak_shm < 64 * 1024 * 1024,
        "the pipeline maps {peak_shm} bytes of shared memory, over the 64 MiB budget"
    );
}
