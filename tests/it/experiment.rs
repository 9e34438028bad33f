//! `vtm-experiment`, the Table 1 harness, end to end: two runs of the stepped
//! pipeline with real vision on `minimal` in parallel, their results scored
//! against the world, and every file a user reads (results.json, results.md,
//! the maps, the plots, the regenerated README block).

use std::process::Command;

use crate::common::{bin, root};

#[test]
fn the_harness_writes_scored_results_a_table_plots_and_the_readme_block() {
    let dir = std::env::temp_dir().join(format!("vtm-it-experiment-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let out = dir.join("exp");
    let readme = dir.join("README.md");
    std::fs::write(
        &readme,
        "# x\n<!-- vtm-experiment:begin -->\nstale\n<!-- vtm-experiment:end -->\ntail\n",
    )
    .unwrap();
    let run = Command::new(bin("vtm-experiment"))
        .current_dir(root())
        .args(["--seeds", "2", "--strategies", "default", "--jobs", "2"])
        .arg("--out")
        .arg(&out)
        .arg("--update-readme")
        .arg(&readme)
        .arg("minimal")
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&run.stdout);
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(run.status.success(), "{stdout}\n{stderr}");
    println!("{stdout}{stderr}");

    let results: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("results.json")).unwrap()).unwrap();
    assert_eq!(results["format"], "vtm-experiment/1");
    let runs = results["runs"].as_array().unwrap();
    assert_eq!(runs.len(), 2);
    for r in runs {
        // Scored against the world's ground truth by the harness.
        assert_eq!(r["complete"], true, "{r}");
        assert_eq!(r["map_correct"], true, "{r}");
        assert_eq!(r["crossings"], 4);
        let t = r["crossings_traversed"].as_u64().unwrap();
        assert!((4..=12).contains(&t), "{r}");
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
    let readme = std::fs::read_to_string(&readme).unwrap();
    assert!(!readme.contains("stale") && readme.ends_with("<!-- vtm-experiment:end -->\ntail\n"));
    assert!(readme.contains("| minimal (4) |"), "{readme}");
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
/// one-to-one exit matching it maps correctly in 26-27 traversals (18
/// paths).
#[test]
fn large_seed_1_maps_correctly_with_real_vision() {
    let r = real_vision_run("large-1", "large", 1);
    let t = r["crossings_traversed"].as_u64().unwrap();
    assert!(t <= 36, "{t} traversals for 18 paths: {r}");
}
