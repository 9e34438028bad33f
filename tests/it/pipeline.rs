//! The main job, end to end: `vtm-launch` runs `launch/sim.toml` (simulator,
//! base driver over a pseudo-terminal, rendered camera, vision, explorer) on
//! a small world until the exploration is complete. The final map is scored
//! against the world, and while it runs the test measures what the pipeline
//! costs: the shared memory the services map (`/proc/PID/maps` entries under
//! `/dev/shm`, each file counted once) and each process's resident memory.

use std::collections::BTreeMap;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use serde_json::Value;

use crate::common::{bin, bin_dir, root, scratch, unique_ns};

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

fn rss_kib(pid: u32) -> Option<u64> {
    let s = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    s.lines()
        .find_map(|l| l.strip_prefix("VmRSS:"))
        .and_then(|v| v.split_whitespace().next())
        .and_then(|v| v.parse().ok())
}

fn services(status: &Path) -> Vec<(String, u32)> {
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

#[test]
fn simulated_exploration_ends_with_a_correct_map_within_the_memory_budget() {
    for b in [
        "vtm-sim",
        "vtm-base",
        "vtm-camera",
        "vtm-vision",
        "vtm-explorer",
    ] {
        bin(b);
    }
    let ns = unique_ns("pipe");
    let dir = scratch(&ns);
    let out = dir.join("out");
    let run_dir = dir.join("run");
    let world = root().join("worlds/minimal.toml");
    let mut child = Command::new(bin("vtm-launch"))
        .arg(root().join("launch/sim.toml"))
        .args(["--bin-dir", bin_dir().to_str().unwrap()])
        .args(["--namespace", &ns])
        .args(["--run-dir", run_dir.to_str().unwrap()])
        .args(["--time-scale", "2", "--time-limit", "1500"])
        .args(["--set", &format!("world={}", world.display())])
        .args(["--set", &format!("out={}", out.display())])
        .args(["--set", "seed=1"])
        .env("VTM_LOG", "warn")
        .current_dir(root())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start vtm-launch");
    let stderr = child.stderr.take().unwrap();
    let log = std::thread::spawn(move || {
        use std::io::Read;
        let mut s = String::new();
        let _ = std::io::BufReader::new(stderr).read_to_string(&mut s);
        s
    });
    let status_file = run_dir.join("launch-status.json");
    let mut peak_shm = 0u64;
    let mut peak_rss: BTreeMap<String, u64> = BTreeMap::new();
    // Bounded: the launch's own time limit ends it first.
    let deadline = Instant::now() + Duration::from_secs(900);
    let status = loop {
        if let Some(st) = child.try_wait().unwrap() {
            break st;
        }
        assert!(
            Instant::now() < deadline,
            "the pipeline did not finish in 900 s"
        );
        let mut files = BTreeMap::new();
        for (name, pid) in services(&status_file) {
            shm_maps(pid, &mut files);
            if let Some(r) = rss_kib(pid) {
                let e = peak_rss.entry(name).or_default();
                *e = (*e).max(r);
            }
        }
        peak_shm = peak_shm.max(files.values().sum());
        std::thread::sleep(Duration::from_millis(250));
    };
    let log = log.join().unwrap();
    let summary = std::fs::read_to_string(out.join("summary.txt")).unwrap_or_default();
    eprintln!("summary: {summary}");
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
    let map = std::fs::read_to_string(out.join("map.json")).expect("map.json written");
    let map = vtm_world::map::TopoMap::from_json_str(&map).unwrap();
    let w = vtm_world::World::load(&world).unwrap();
    let s = vtm_world::score::score(&map, &w);
    assert!(s.correct && map.complete, "map wrong: {:?}", s.reasons);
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
