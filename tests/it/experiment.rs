//! `vtm-experiment`, the Table 1 harness, end to end: a registered tuning
//! set of two runs of the stepped pipeline with real vision on `minimal` in
//! parallel, their results scored against the world, and every file a
//! user reads (results.json, results.md with the calibration and the greedy
//! bound, the maps, the plots, the registry recording the run).

use std::process::Command;

use crate::common::{bin, root};

const REGISTRY: &str = r#"format = "vtm-sets/1"

# kept when the run is recorded
[[set]]
name = "tiny"
kind = "tuning"
worlds = ["minimal"]
seeds = "2"
strategies = ["default"]
max_sim_s = 3600.0
fixed_at = "2c89608"
status = "fixed"

[[set]]
name = "spent"
kind = "evaluation"
worlds = ["gen:grid:10:900201-900201"]
seeds = "1"
strategies = ["default"]
max_sim_s = 3600.0
fixed_at = "2c89608"
status = "run"
results = "out/spent"
run_at = "2c89608"
"#;

#[test]
fn the_harness_runs_a_registered_set_into_scored_results_a_table_and_plots() {
    let dir = std::env::temp_dir().join(format!("vtm-it-experiment-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let out = dir.join("exp");
    let registry = dir.join("sets.toml");
    std::fs::write(&registry, REGISTRY).unwrap();
    let experiment = |args: &[&str]| {
        Command::new(bin("vtm-experiment"))
            .current_dir(root())
            .arg("--registry")
            .arg(&registry)
            .arg("--out")
            .arg(&out)
            .args(args)
            .output()
            .unwrap()
    };
    // A set runs as registered; an evaluation set that has run, never again.
    let refused = experiment(&["--set", "tiny", "--seeds", "3"]);
    let stderr = String::from_utf8_lossy(&refused.stderr);
    assert!(
        !refused.status.success() && stderr.contains("drop --seeds"),
        "{stderr}"
    );
    let refused = experiment(&["--set", "spent"]);
    let stderr = String::from_utf8_lossy(&refused.stderr);
    assert!(
        !refused.status.success() && stderr.contains("runs once"),
        "{stderr}"
    );
    assert!(!out.join("results.json").exists());
    let run = experiment(&["--set", "tiny", "--jobs", "2"]);
    let stdout = String::from_utf8_lossy(&run.stdout);
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(run.status.success(), "{stdout}\n{stderr}");
    println!("{stdout}{stderr}");

    let results: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("results.json")).unwrap()).unwrap();
    assert_eq!(results["format"], "vtm-experiment/1");
    assert_eq!(results["set"]["name"], "tiny");
    assert_eq!(results["set"]["kind"], "tuning");
    assert_eq!(results["calibration"]["bins"].as_array().unwrap().len(), 6);
    // The provenance names the commit the binary was built from, as git
    // names the checkout it was built in (run here, where it was built).
    let head = Command::new("git")
        .current_dir(root())
        .args(["rev-parse", "--short", "HEAD"])
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string());
    let commit = results["provenance"]["commit"].as_str().unwrap();
    if let Some(head) = head {
        assert!(commit.starts_with(&head), "{commit} against HEAD {head}");
        assert!(!commit.contains("built;"), "{commit}");
    }
    let runs = results["runs"].as_array().unwrap();
    assert_eq!(runs.len(), 2);
    for r in runs {
        // Scored against the world's ground truth by the harness.
        assert_eq!(r["complete"], true, "{r}");
        assert_eq!(r["map_correct"], true, "{r}");
        assert_eq!(r["crossings"], 4);
        let t = r["crossings_traversed"].as_u64().unwrap();
        assert!((4..=12).contains(&t), "{r}");
        // The yardsticks: the oracle drives each of the 4 paths at least
        // once after the first arrival, the greedy bound no fewer.
        let oracle = r["oracle_traversals"].as_u64().unwrap();
        assert!(
            oracle >= 5 && r["greedy_traversals"].as_f64().unwrap() >= oracle as f64,
            "{r}"
        );
        let map = out.join(r["map_file"].as_str().unwrap());
        let map =
            vtm_world::map::TopoMap::from_json_str(&std::fs::read_to_string(map).unwrap()).unwrap();
        assert!(map.complete);
    }
    let md = std::fs::read_to_string(out.join("results.md")).unwrap();
    assert!(md.contains("| minimal (4) | 4.0 | default | 2 |"), "{md}");
    assert!(md.contains("11, 0, 365"), "the paper's row: {md}");
    for p in ["traversals.svg", "failures.svg", "time.svg"] {
        let svg = std::fs::read_to_string(out.join(p)).unwrap();
        assert!(svg.starts_with("<svg"), "{p}");
    }
    assert!(md.contains("Run set `tiny` (tuning set"), "{md}");
    assert!(
        md.contains("## Calibration") && md.contains("**0 of 2**"),
        "{md}"
    );
    assert!(
        md.contains("| minimal | default | 2 | 4.0 |"),
        "the greedy bound: {md}"
    );
    // The registry records the run and keeps its comments.
    let reg = std::fs::read_to_string(&registry).unwrap();
    assert!(reg.contains("# kept when the run is recorded"), "{reg}");
    assert!(reg.contains("status = \"run\"\nresults = "), "{reg}");
    assert!(
        reg.contains(&format!("results = \"{}\"", out.display())),
        "{reg}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// One run of `vtm-experiment` (the default strategy, real vision, the
/// stepped pipeline) on `world` with `seed`, scored by the harness against
/// the world's ground truth: its result record.
fn real_vision_run(tag: &str, world: &str, seed: u64) -> serde_json::Value {
    let dir = std::env::temp_dir().join(format!("vtm-it-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let run = Command::new(bin("vtm-experiment"))
        .current_dir(root())
        .args(["--seeds", "1", "--first-seed", &seed.to_string()])
        .args([
            "--strategies",
            "default",
            "--jobs",
            "1",
            "--max-sim-s",
            "3600",
        ])
        .arg("--out")
        .arg(&dir)
        .arg(world)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&run.stdout);
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(run.status.success(), "{stdout}\n{stderr}");
    let results: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("results.json")).unwrap()).unwrap();
    let r = results["runs"][0].clone();
    assert_eq!(r["seed"], seed, "{r}");
    assert_eq!(r["complete"], true, "{r}\n{stdout}");
    assert_eq!(r["map_correct"], true, "{r}\n{stdout}");
    let _ = std::fs::remove_dir_all(&dir);
    r
}

/// Issue 13's regression: `large` with seed 1 explored with real vision in
/// the stepped pipeline failed deterministically (143 traversals, 7200 s,
/// 15 vertices for 14 crossings); since the pose-graph relaxation and the
/// one-to-one exit matching it maps correctly (its traversals:
/// `docs/experiments.md`, Table 1's `large` default row).
#[test]
fn large_seed_1_maps_correctly_with_real_vision() {
    let r = real_vision_run("large-1", "large", 1);
    let t = r["crossings_traversed"].as_u64().unwrap();
    assert!(t <= 36, "{t} traversals for 18 paths: {r}");
}

/// `--merge`: two results directories joined, the later one's run replacing
/// the same run of the earlier one, maps and traces copied, provenance
/// naming both commits, the table from the joined runs; nothing is run.
#[test]
fn merge_joins_results_directories_and_a_later_run_replaces_an_earlier_one() {
    let dir = std::env::temp_dir().join(format!("vtm-it-merge-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let run = |seed: u64, traversals: u64| {
        serde_json::json!({
            "world": "minimal", "group": "minimal", "source": "minimal",
            "crossings": 4, "paths": 4, "strategy": "default", "seed": seed,
            "errors": {"azimuth_sigma_deg": 0.0, "miss_p": 0.0, "spurious_p": 0.0, "wrong_count_p": 0.0},
            "complete": true, "map_correct": true, "crossings_traversed": traversals,
            "exploration_time_s": 200.0, "wall_time_s": 3.0, "frames": 3000,
            "map_file": format!("maps/minimal-default-{seed}.json"), "reasons": [],
            "injected": {"missed": 0, "spurious": 0, "dropped_exits": 0, "added_exits": 0},
            "reports_off": 0, "reports": traversals, "doubted_vertices": 0, "confidence": 0.9
        })
    };
    let write = |name: &str, commit: &str, runs: Vec<serde_json::Value>, trace: bool| {
        let d = dir.join(name);
        std::fs::create_dir_all(d.join("maps")).unwrap();
        std::fs::create_dir_all(d.join("traces")).unwrap();
        for r in &runs {
            let map = r["map_file"].as_str().unwrap();
            std::fs::write(d.join(map), format!("{{\"from\": \"{name}\"}}")).unwrap();
            if trace {
                std::fs::write(d.join(map.replace("maps/", "traces/")), "[]").unwrap();
            }
        }
        let results = serde_json::json!({
            "format": "vtm-experiment/1",
            "provenance": {"commit": commit, "started": "2026-12-21 03:00 UTC",
                           "command": "launch/vtm experiment minimal", "jobs": 2, "wall_time_s": 10.0},
            "runs": runs
        });
        std::fs::write(d.join("results.json"), results.to_string()).unwrap();
        d
    };
    let a = write("a", "aaa", vec![run(1, 5), run(2, 6)], false);
    let b = write("b", "bbb", vec![run(2, 9)], true);
    let out = dir.join("joined");
    let merged = Command::new(bin("vtm-experiment"))
        .current_dir(root())
        .arg("--merge")
        .arg(&a)
        .arg("--merge")
        .arg(&b)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&merged.stdout);
    assert!(
        merged.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&merged.stderr)
    );
    let res: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("results.json")).unwrap()).unwrap();
    assert_eq!(res["provenance"]["commit"], "aaa+bbb");
    assert_eq!(res["provenance"]["wall_time_s"], 20.0);
    let runs = res["runs"].as_array().unwrap();
    let seeds: Vec<(u64, u64)> = runs
        .iter()
        .map(|r| {
            (
                r["seed"].as_u64().unwrap(),
                r["crossings_traversed"].as_u64().unwrap(),
            )
        })
        .collect();
    assert_eq!(seeds, vec![(1, 5), (2, 9)]);
    let map2 = std::fs::read_to_string(out.join("maps/minimal-default-2.json")).unwrap();
    assert!(map2.contains("\"b\""), "the later directory's map: {map2}");
    assert!(out.join("maps/minimal-default-1.json").exists());
    assert!(out.join("traces/minimal-default-2.json").exists());
    let md = std::fs::read_to_string(out.join("results.md")).unwrap();
    assert!(
        md.contains("| minimal (4) | 4.0 | default | 2 | 7.0 |"),
        "{md}"
    );
    // Its own output directory is refused, and so are worlds to run.
    let again = Command::new(bin("vtm-experiment"))
        .current_dir(root())
        .arg("--merge")
        .arg(&out)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert!(!again.status.success());
    assert!(String::from_utf8_lossy(&again.stderr).contains("it is the --out directory"));
    let _ = std::fs::remove_dir_all(&dir);
}
