use std::path::Path;

use super::scan::scan_tree;
use super::*;

/// A hand-made registry: world seeds far from any real set's.
const REGISTRY: &str = r#"
format = "vtm-sets/1"

# A tuning set, run.
[[set]]
name = "tune"
kind = "tuning"
worlds = ["gen:all:10,20:900001-900002", "table1"]
seeds = "3"
strategies = ["default"]
max_sim_s = 7200.0
fixed_at = "2c89608"
status = "run"
results = "docs/experiments/tune"
run_at = "2c89608"

[[set]]
name = "eval"
kind = "evaluation"
worlds = ["gen:all:10,80:900011-900012"]
seeds = "1-2"
strategies = ["default"]
errors = "none"
miss = 0.02
max_sim_s = 10800.0
fixed_at = "2c89608"
status = "fixed"
note = "not run"
"#;

fn registry() -> Registry {
    Registry::parse(REGISTRY, "sets.toml").unwrap()
}

#[test]
fn a_registry_parses_and_keeps_its_rules() {
    let r = registry();
    assert_eq!(r.problems(), Vec::<String>::new());
    let e = r.get("eval", "sets.toml").unwrap();
    assert_eq!(
        (e.kind, e.status, e.miss),
        (SetKind::Evaluation, SetStatus::Fixed, Some(0.02))
    );
    assert_eq!(e.run_seeds(), Some((1, 2)));
    assert_eq!(e.world_seeds(), [(900011, 900012)]);
    assert_eq!(r.get("tune", "x").unwrap().run_seeds(), Some((1, 3)));
    assert_eq!(r.evaluation_seeds(), [("eval", (900011, 900012))]);
    let err = r.get("nope", "sets.toml").unwrap_err().to_string();
    assert!(
        err.contains("sets.toml") && err.contains("tune, eval"),
        "{err}"
    );
    // An unknown field is named.
    let bad = REGISTRY.replace("note = ", "notes = ");
    let err = Registry::parse(&bad, "sets.toml").unwrap_err().to_string();
    assert!(err.contains("sets.toml") && err.contains("notes"), "{err}");
}

#[test]
fn broken_rules_are_each_named() {
    let mut r = registry();
    // The evaluation set shares a world seed with the tuning set, and names
    // a shipped world.
    r.sets[1].worlds = vec!["gen:grid:20:900002-900003".into(), "large".into()];
    r.sets[0].status = SetStatus::Burned;
    let p = r.problems().join("\n");
    assert!(
        p.contains("world seeds 900002-900002, which set \"tune\" (tuning)"),
        "{p}"
    );
    assert!(
        p.contains("world \"large\" is not drawn by the generator"),
        "{p}"
    );
    assert!(p.contains("burned needs burned_by"), "{p}");
    let mut r = registry();
    r.sets.push(r.sets[0].clone());
    r.sets[1].seeds = "0".into();
    r.sets[1].results = Some("x".into());
    r.sets[1].fixed_at = "HEAD".into();
    let p = r.problems().join("\n");
    assert!(p.contains("\"tune\" is registered 2 times"), "{p}");
    assert!(p.contains("seeds \"0\""), "{p}");
    assert!(
        p.contains("status fixed (not run) but it names results"),
        "{p}"
    );
    assert!(p.contains("fixed_at \"HEAD\""), "{p}");
    let err = r.validate("sets.toml").unwrap_err().to_string();
    assert!(err.starts_with("sets.toml: "), "{err}");
}

#[test]
fn a_set_may_name_camera_looks_and_without_them_runs_the_worlds_own() {
    let r = registry();
    assert_eq!(r.get("tune", "x").unwrap().looks().unwrap(), [Look::Own]);
    let text = REGISTRY.replace(
        "note = \"not run\"",
        "appearance = [\"none\", \"random:4-5\", \"looks/sunny.toml\"]",
    );
    let r = Registry::parse(&text, "sets.toml").unwrap();
    assert_eq!(r.problems(), Vec::<String>::new());
    let looks = r.get("eval", "x").unwrap().looks().unwrap();
    assert_eq!(
        looks,
        [
            Look::Own,
            Look::Random(4),
            Look::Random(5),
            Look::File("looks/sunny.toml".into())
        ]
    );
    let bad = text.replace("random:4-5", "random:5-4");
    let problems = Registry::parse(&bad, "sets.toml").unwrap().problems();
    assert!(
        problems.len() == 1
            && problems[0].contains("set \"eval\": appearance")
            && problems[0].contains("random:5-4"),
        "{problems:?}"
    );
}

fn checkout() -> Checkout {
    Checkout {
        head: Some("abc1234".into()),
        clean: true,
        descends_from_fixed: true,
        built: "abc1234".into(),
        results_exist: false,
    }
}

#[test]
fn an_evaluation_set_runs_once_from_a_clean_checkout_after_its_commit() {
    let r = registry();
    let (tune, eval) = (&r.sets[0], &r.sets[1]);
    assert_eq!(check_runnable(eval, &checkout()), Ok(()));
    let why = |at: Checkout, set: &RunSet| check_runnable(set, &at).unwrap_err().to_string();
    let w = why(
        Checkout {
            clean: false,
            ..checkout()
        },
        eval,
    );
    assert!(
        w.contains("changes to tracked files") && w.contains("commit or stash"),
        "{w}"
    );
    let w = why(
        Checkout {
            descends_from_fixed: false,
            ..checkout()
        },
        eval,
    );
    assert!(
        w.contains("nor a descendant of it") && w.contains("2c89608"),
        "{w}"
    );
    let w = why(
        Checkout {
            built: "abc1234-dirty".into(),
            ..checkout()
        },
        eval,
    );
    assert!(w.contains("rebuild"), "{w}");
    let w = why(
        Checkout {
            head: None,
            ..checkout()
        },
        eval,
    );
    assert!(w.contains("not in a git checkout"), "{w}");
    let w = why(
        Checkout {
            results_exist: true,
            ..checkout()
        },
        eval,
    );
    assert!(w.contains("already holds a results.json"), "{w}");
    let mut done = eval.clone();
    done.status = SetStatus::Run;
    done.run_at = Some("def5678".into());
    let w = why(checkout(), &done);
    assert!(
        w.starts_with("evaluation set \"eval\" may not run: its status is run (run at def5678)"),
        "{w}"
    );
    // Burned: tuning now, runs anywhere; so does a tuning set.
    done.status = SetStatus::Burned;
    assert_eq!(done.counts_as(), SetKind::Tuning);
    let dirty = Checkout {
        clean: false,
        descends_from_fixed: false,
        ..checkout()
    };
    assert_eq!(check_runnable(&done, &dirty), Ok(()));
    assert_eq!(check_runnable(tune, &dirty), Ok(()));
}

#[test]
fn a_run_is_recorded_in_the_registry_with_its_comments_kept() {
    let text = mark_run(
        REGISTRY,
        "sets.toml",
        "eval",
        "docs/experiments/eval",
        "abc1234",
    )
    .unwrap();
    assert!(text.contains("# A tuning set, run."), "{text}");
    let r = Registry::parse(&text, "sets.toml").unwrap();
    let e = r.get("eval", "x").unwrap();
    assert_eq!(e.status, SetStatus::Run);
    assert_eq!(e.results.as_deref(), Some("docs/experiments/eval"));
    assert_eq!(e.run_at.as_deref(), Some("abc1234"));
    assert_eq!(r.problems(), Vec::<String>::new());
    // The other set is untouched; a burned set stays burned.
    assert_eq!(r.sets[0], registry().sets[0]);
    let burned = REGISTRY.replace(
        "status = \"run\"",
        "status = \"burned\"\nburned_by = [\"0a7c465\"]",
    );
    let text = mark_run(&burned, "s", "tune", "out/t", "fff0000").unwrap();
    let t = Registry::parse(&text, "s").unwrap().sets.remove(0);
    assert_eq!(
        (t.status, t.run_at.as_deref()),
        (SetStatus::Burned, Some("fff0000"))
    );
    assert!(mark_run(REGISTRY, "s", "nope", "x", "y").is_err());
    assert_eq!(
        run_lines(&registry().sets[1], "out/e", "abc1234"),
        "status = \"run\"\nresults = \"out/e\"\nrun_at = \"abc1234\"\n"
    );
}

#[test]
fn the_scan_finds_world_arguments_names_and_generator_calls() {
    let src = r#"
        let w = expand_world("gen:grid,ring:10,20:900101-900103", &root);
        // the fault of gen-lattice-50-s900104 is fixed
        let g = vtm_worldgen::generate(vtm_worldgen::Kind::Grid, 50, 900105).unwrap();
        for ws in 900106..=900107 {
            let g = generate(kind, n, ws);
        }
        for s in 900108..900110 { generate_with(Kind::Ring, 20, s, Variety::Garden); }
        let g = generate(kind, n, seed_from_args);
        format!("gen:{}:{n}:{seed}"); "gen:KINDS:SIZES:SEEDS"
        let g = expand_world("gen:every@garden:10,80:900111-900112", &root);
    "#;
    let pins = scan("x.rs", src);
    let got: Vec<(usize, (u64, u64))> = pins.iter().map(|p| (p.line, p.seeds)).collect();
    assert_eq!(
        got,
        [
            (2, (900101, 900103)),
            (3, (900104, 900104)),
            (4, (900105, 900105)),
            (6, (900106, 900107)),
            (8, (900108, 900109)),
            (11, (900111, 900112)),
        ]
    );
    assert_eq!(pins[0].file, "x.rs");
    assert_eq!(world_seeds("gen:all:10:3"), Some((1, 3)));
    assert_eq!(world_seeds("large"), None);
}

fn root() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// The repository's registry keeps the rules, and no test, example or
/// library source pins a world of one of its evaluation sets.
#[test]
fn the_registry_keeps_the_rules_and_no_source_pins_an_evaluation_world() {
    let file = root().join(REGISTRY_FILE);
    let text = std::fs::read_to_string(&file).unwrap();
    let reg = Registry::parse(&text, REGISTRY_FILE).unwrap();
    reg.validate(REGISTRY_FILE).unwrap();
    let pins = scan_tree(&root(), &["tests", "services", "shared", "launch"]).unwrap();
    // The scan finds what is known to be pinned (a sanity check of it),
    // the lab's sources under tests/lab among what it reads.
    assert!(
        pins.iter()
            .any(|p| p.file == "tests/lab/src/stepped.rs" && p.seeds == (6, 6)),
        "{pins:?}"
    );
    for (set, (lo, hi)) in reg.evaluation_seeds() {
        if let Some(p) = pins.iter().find(|p| p.seeds.0 <= hi && lo <= p.seeds.1) {
            panic!(
                "{}:{}: {:?} names world seeds {}-{} of evaluation set {set:?}: tests may pin \
                 tuning worlds only (docs/evaluation.md)",
                p.file, p.line, p.text, p.seeds.0, p.seeds.1
            );
        }
    }
}
