use super::*;

/// A hand-made run (the other modules' tests build theirs from it).
pub(crate) fn result(group: &str, n: usize, strategy: &str, seed: u64, ok: bool) -> RunResult {
    RunResult {
        world: group.into(),
        group: group.into(),
        source: format!("worlds/{group}.toml"),
        crossings: n,
        paths: n + 2,
        strategy: strategy.into(),
        seed,
        errors: VisionErrors::NONE,
        appearance: OWN_LOOK.into(),
        complete: true,
        given_up: None,
        map_correct: ok,
        crossings_traversed: 10 + seed,
        exploration_time_s: 100.0 * seed as f64,
        wall_time_s: 1.0,
        frames: 10,
        map_file: format!("maps/{group}-{strategy}-{seed}.json"),
        reasons: if ok { vec![] } else { vec!["wrong".into()] },
        injected: InjectedCounts::default(),
        reports_off: 0,
        reports: 5,
        doubted_vertices: 0,
        confidence: None,
        greedy_traversals: None,
        oracle_traversals: None,
    }
}

#[test]
fn rows_group_by_world_and_strategy_in_map_size_order() {
    let runs = vec![
        result("large", 14, "default", 1, true),
        result("minimal", 4, "paper", 1, true),
        result("minimal", 4, "default", 1, true),
        result("minimal", 4, "default", 2, false),
    ];
    let rows = summarise(&runs);
    let keys: Vec<(&str, &str)> = rows
        .iter()
        .map(|r| (r.group.as_str(), r.strategy.as_str()))
        .collect();
    assert_eq!(
        keys,
        [
            ("minimal", "default"),
            ("minimal", "paper"),
            ("large", "default")
        ]
    );
    let r = &rows[0];
    assert_eq!((r.runs, r.failures, r.wrong, r.asserted), (2, 1, 1, 1));
    // A wrong map with a doubted vertex said so: not asserted.
    let mut said = runs.clone();
    for r in said.iter_mut().filter(|r| !r.map_correct) {
        r.doubted_vertices = 2;
    }
    let r2 = &summarise(&said)[0];
    assert_eq!((r2.failures, r2.wrong, r2.asserted), (1, 1, 0));
    assert!((r.traversed - 11.5).abs() < 1e-9);
    assert!((r.traversed_per_path - 11.5 / 6.0).abs() < 1e-9);
    assert!((r.time_s - 150.0).abs() < 1e-9);
    let md = table_markdown(&rows);
    assert!(
        md.contains(
            "| minimal (4) | 6.0 | default | 2 | 11.5 | 1.92 | 1 (1) | 1 | 150 | 11, 0, 365 |"
        ),
        "{md}"
    );
    assert!(
        md.contains("| large (14) | 16.0 | default | 1 | 11.0 |"),
        "{md}"
    );
}

#[test]
fn several_looks_get_rows_and_a_column_of_their_own() {
    let mut runs = vec![
        result("minimal", 4, "default", 1, true),
        result("minimal", 4, "default", 1, false),
        result("minimal", 4, "default", 2, true),
    ];
    runs[0].appearance = "random:10".into();
    runs[1].appearance = "random:2".into();
    let rows = summarise(&runs);
    let looks: Vec<&str> = rows.iter().map(|r| r.appearance.as_str()).collect();
    assert_eq!(looks, ["none", "random:2", "random:10"]);
    let md = table_markdown(&rows);
    assert!(md.contains("| strategy | look | runs |"), "{md}");
    assert!(md.contains("| default | random:2 | 1 |"), "{md}");
    let res = Results {
        format: RESULTS_FORMAT.into(),
        provenance: Provenance {
            commit: "abc".into(),
            started: "now".into(),
            command: "vtm-experiment".into(),
            jobs: 1,
            wall_time_s: 1.0,
        },
        set: None,
        runs,
        calibration: None,
    };
    let text = results_markdown(&res);
    assert!(
        text.contains(
            "Camera looks (`--appearance`; `none` is the world's own): none, random:2, random:10."
        ),
        "{text}"
    );
    assert!(
        text.contains("minimal default seed 1 under look random:2: complete"),
        "{text}"
    );
    // One look, the world's own: the table and results.md as before looks.
    let own = summarise(&res.runs[2..]);
    assert!(!table_markdown(&own).contains("look"));
}

#[test]
fn a_run_of_the_worlds_own_look_is_written_as_before_looks_and_read_back() {
    let r = result("minimal", 4, "default", 1, true);
    let json = serde_json::to_string(&r).unwrap();
    assert!(!json.contains("appearance"), "{json}");
    assert_eq!(serde_json::from_str::<RunResult>(&json).unwrap(), r);
    let mut other = r.clone();
    other.appearance = "random:3".into();
    let json = serde_json::to_string(&other).unwrap();
    assert!(json.contains(r#""appearance":"random:3""#), "{json}");
    assert_eq!(serde_json::from_str::<RunResult>(&json).unwrap(), other);
}

#[test]
fn plots_are_svg_with_every_series() {
    let runs = vec![
        result("minimal", 4, "default", 1, true),
        result("large", 14, "paper", 1, false),
    ];
    let rows = summarise(&runs);
    for p in Plot::ALL {
        let svg = plot_svg(&rows, p).unwrap();
        assert!(svg.starts_with("<svg"), "{p:?}");
        assert!(svg.contains("paper&apos;s Table 1") || svg.contains("paper's Table 1"));
        assert!(svg.contains("default strategy"));
    }
}

#[test]
fn world_arguments_expand_to_shipped_and_generated_worlds() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let t1 = expand_world("table1", &root).unwrap();
    let names: Vec<&str> = t1.iter().map(|w| w.name.as_str()).collect();
    assert_eq!(names, TABLE_1);
    let g = expand_world("gen:grid,ring:10:2", &root).unwrap();
    assert_eq!(g.len(), 4);
    assert!(g.iter().all(|w| w.world.crossings.len() == 10));
    assert_eq!(g[0].group, "grid-10");
    assert_eq!(g[0].source, "gen:grid:10:1");
    let err = expand_world("nowhere", &root).unwrap_err().to_string();
    assert!(err.contains("nowhere") && err.contains("gen:"), "{err}");
    assert!(expand_world("gen:grid:10", &root).is_err());
    assert_eq!(parse_range("4-6"), Some((4, 6)));
    assert_eq!(parse_range("0"), None);
}

#[test]
fn the_committed_results_read_runs_without_a_look_as_the_worlds_own() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs/experiments");
    let mut read = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let file = entry.unwrap().path().join("results.json");
        let Ok(text) = std::fs::read_to_string(&file) else {
            continue;
        };
        let res: Results =
            serde_json::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", file.display()));
        // Runs written without the key (before looks, or under the own look)
        // read as the world's own look; runs under a look keep theirs.
        let raw: serde_json::Value = serde_json::from_str(&text).unwrap();
        let raw_runs = raw["runs"].as_array().expect("runs");
        assert_eq!(raw_runs.len(), res.runs.len(), "{}", file.display());
        for (r, v) in res.runs.iter().zip(raw_runs) {
            match v.get("appearance").and_then(|a| a.as_str()) {
                None => assert_eq!(r.appearance, OWN_LOOK, "{}", file.display()),
                Some(a) => assert_eq!(r.appearance, a, "{}", file.display()),
            }
        }
        read += 1;
    }
    assert!(read >= 5, "only {read} results files in {}", dir.display());
}
