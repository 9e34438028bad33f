use super::*;
use vtm_explorer::{ExitOrder, MetricConfig};

fn file(name: &str, text: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("vtm-experiment-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

#[test]
fn a_strategy_takes_its_tunables_from_a_file_and_is_named_after_it() {
    let (name, cfg) = strategy_of("default").unwrap();
    assert_eq!(name, "default");
    assert_eq!(cfg, ExplorerConfig::Default(MetricConfig::default()));
    let p = file("turn.toml", "exit_order = \"sharpest_turn\"\n");
    let (name, cfg) = strategy_of(&format!("default:{}", p.display())).unwrap();
    assert_eq!(name, "default:turn");
    let ExplorerConfig::Default(m) = cfg else {
        panic!("{cfg:?}")
    };
    assert_eq!(m.exit_order, ExitOrder::SharpestTurn);
    // The other tunables keep their defaults.
    assert_eq!(m.verify_long_legs, MetricConfig::default().verify_long_legs);
}

#[test]
fn a_bad_strategy_file_says_which_and_why() {
    let p = file("bad.toml", "exit_ordre = \"sharpest_turn\"\n");
    let e = format!(
        "{:#}",
        strategy_of(&format!("default:{}", p.display())).unwrap_err()
    );
    assert!(e.contains("bad.toml") && e.contains("exit_ordre"), "{e}");
    let e = format!(
        "{:#}",
        strategy_of("default:/no/such/file.toml").unwrap_err()
    );
    assert!(e.contains("/no/such/file.toml"), "{e}");
    assert!(strategy_of("greedy").is_err());
}

// ---------------------------------------------------------------------------
// Camera looks (`--appearance`)

use vtm_lab::stepped::{self, RunConfig};
use vtm_render::Renderer;
use vtm_world::world::Appearance;
use vtm_world::World;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn minimal() -> World {
    World::load(&root().join("worlds/minimal.toml")).unwrap()
}

#[test]
fn the_appearance_list_takes_none_seeds_ranges_and_files() {
    assert_eq!(Look::parse_list("none").unwrap(), [Look::Own]);
    let looks = Look::parse_list("none, random:3,random:5-7,looks/sunny.toml").unwrap();
    let names: Vec<String> = looks.iter().map(Look::name).collect();
    assert_eq!(
        names,
        ["none", "random:3", "random:5", "random:6", "random:7", "sunny"]
    );
    assert_eq!(looks[5], Look::File("looks/sunny.toml".into()));
    // The default: the world's own look alone.
    let a = Args::try_parse_from(["vtm-experiment", "minimal"]).unwrap();
    assert_eq!(Plan::of_args(&a).unwrap().looks, [Look::Own]);
    let a = Args::try_parse_from(["vtm-experiment", "--appearance", "random:1-2"]).unwrap();
    assert_eq!(
        Plan::of_args(&a).unwrap().looks,
        [Look::Random(1), Look::Random(2)]
    );
}

#[test]
fn a_bad_appearance_list_says_what_and_what_to_do() {
    let err = |list: &str| Look::parse_list(list).unwrap_err().to_string();
    for bad in ["", "none,", "sunny", "random", "randon:3"] {
        let e = err(bad);
        assert!(e.starts_with("--appearance: "), "{bad:?}: {e}");
        assert!(
            e.contains("not a look") && e.contains("random:A-B"),
            "{bad:?}: {e}"
        );
    }
    for bad in ["random:x", "random:5-3", "random:-2", "random:1-20000"] {
        let e = err(bad);
        assert!(
            e.contains(bad) && e.contains("give a seed (random:7)"),
            "{bad:?}: {e}"
        );
    }
    let e = err("none,random:1-3,random:2");
    assert!(e.contains("\"random:2\" is named twice"), "{e}");
    let e = err("a/sunny.toml,b/sunny.toml");
    assert!(
        e.contains("\"sunny\" is named twice") && e.contains("file names"),
        "{e}"
    );
    // One look only where a tool draws one (vtm-picture).
    let e = Look::parse("random:1-3").unwrap_err().to_string();
    assert!(e.contains("names 3 looks; give one, e.g. random:1"), "{e}");
    // The experiment says which option.
    let a = Args::try_parse_from(["vtm-experiment", "--appearance", "sunny"]).unwrap();
    let e = format!("{:#}", Plan::of_args(&a).err().unwrap());
    assert!(e.contains("--appearance") && e.contains("\"sunny\""), "{e}");
}

#[test]
fn an_appearance_file_reads_as_the_world_loader_reads_the_table_and_errors_name_it() {
    let world = minimal();
    let table = "[appearance.sun]\nelevation_deg = 20.0\novercast = 0.1\n";
    let look = Look::parse(&file("low-sun.toml", table).display().to_string()).unwrap();
    assert_eq!(look.name(), "low-sun");
    let text = std::fs::read_to_string(root().join("worlds/minimal.toml")).unwrap();
    let in_world = World::from_toml_str(&format!("{text}\n{table}")).unwrap();
    let got = look.appearance_for(&world).unwrap();
    assert!(got.is_some());
    assert_eq!(got, in_world.appearance);
    // A value out of range: the file, its line, the key and the range.
    let p = file(
        "too-high.toml",
        "# a look\n[appearance.sun]\nelevation_deg = 100.0\n",
    );
    let e = Look::File(p.clone()).apply(&world).unwrap_err().to_string();
    assert!(e.starts_with(&format!("{}:3:", p.display())), "{e}");
    assert!(e.contains("elevation_deg = 100 is outside 5..=90"), "{e}");
    assert!(e.contains("drawn on world \"minimal\""), "{e}");
    // No table, no file, not TOML.
    let p = file("empty.toml", "[sun]\nelevation_deg = 20.0\n");
    let e = Look::File(p.clone()).apply(&world).unwrap_err().to_string();
    assert!(
        e.contains("empty.toml") && e.contains("no [appearance] table"),
        "{e}"
    );
    let e = Look::File("no/such/look.toml".into())
        .apply(&world)
        .unwrap_err();
    assert!(
        e.to_string().contains("no/such/look.toml: cannot read"),
        "{e}"
    );
    let p = file("broken.toml", "[appearance\n");
    let e = Look::File(p).apply(&world).unwrap_err().to_string();
    assert!(e.contains("broken.toml:1:") && e.contains("TOML"), "{e}");
}

/// The plan of a short run of `minimal` (seed 1, the default strategy)
/// under `--appearance LIST` (none: no option), results in a fresh `out`.
fn short_plan(looks: Option<&str>, out: &str) -> Plan {
    let out = std::env::temp_dir().join(format!("vtm-experiment-{}-{out}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    std::fs::create_dir_all(out.join("maps")).unwrap();
    let mut argv = vec!["vtm-experiment", "minimal", "--seeds", "1"];
    argv.extend(["--strategies", "default", "--max-sim-s", "60"]);
    let out = out.display().to_string();
    argv.extend(["--out", &out]);
    if let Some(l) = looks {
        argv.extend(["--appearance", l]);
    }
    Plan::of_args(&Args::try_parse_from(argv).unwrap()).unwrap()
}

/// Runs the plan on `minimal`: each run's result and map file text.
fn run_plan(plan: &Plan) -> Vec<(RunResult, String)> {
    let worlds = expand_world("minimal", &root()).unwrap();
    let strategies = vec![strategy_of("default").unwrap()];
    let jobs = run::jobs_of(&worlds, &strategies, plan).unwrap();
    let camera = CameraModel::default();
    jobs.iter()
        .map(|j| {
            let r = run::run_one(j, &camera, plan, false).unwrap();
            let map = std::fs::read_to_string(plan.out.join(&r.map_file)).unwrap();
            (r, map)
        })
        .collect()
}

/// The map `stepped::run` makes of `world` as the runner runs it.
fn map_of(world: &World, plan: &Plan) -> String {
    let mut cfg = RunConfig::new(vtm_explorer::StrategyKind::Default, 1);
    cfg.max_sim_s = plan.max_sim_s;
    let out = stepped::run(world, &CameraModel::default(), &cfg);
    serde_json::to_string_pretty(&out.map).unwrap()
}

#[test]
fn a_run_under_random_n_renders_that_look() {
    let plan = short_plan(Some("random:3"), "random");
    let world = minimal();
    let mut by_hand = world.clone();
    by_hand.appearance = Some(Appearance::random(3, &world));
    // The camera sees the look: the start frame differs from the own look's.
    let worlds = expand_world("minimal", &root()).unwrap();
    let strategies = vec![strategy_of("default").unwrap()];
    let jobs = run::jobs_of(&worlds, &strategies, &plan).unwrap();
    let frame = |w: &World| {
        let r = Renderer::new(w, &CameraModel::default(), 1);
        let mut f = vec![0u8; r.frame_len()];
        r.render_into(&w.start_pose(), 0, &mut f);
        f
    };
    assert_eq!(frame(&jobs[0].seen), frame(&by_hand));
    assert_ne!(frame(&by_hand), frame(&world));
    // The run drives by what it sees under the look, and says so.
    let runs = run_plan(&plan);
    let [(r, map)] = &runs[..] else {
        panic!("one run")
    };
    assert_eq!(
        (r.appearance.as_str(), r.map_file.as_str()),
        ("random:3", "maps/minimal-default-1-random:3.json")
    );
    assert!(r.reports > 0, "no crossing reached in {} s", plan.max_sim_s);
    assert_eq!(*map, map_of(&by_hand, &plan));
    assert_ne!(
        *map,
        map_of(&world, &plan),
        "the look changed nothing vision saw"
    );
}

#[test]
fn none_leaves_a_run_as_it_is_without_the_option() {
    let without = run_plan(&short_plan(None, "without"));
    let with = run_plan(&short_plan(Some("none"), "none"));
    assert_eq!((without.len(), with.len()), (1, 1));
    let ((a, map_a), (mut b, map_b)) = (&without[0], with[0].clone());
    assert_eq!(map_a, &map_b);
    assert_eq!(*map_a, map_of(&minimal(), &short_plan(None, "direct")));
    assert_eq!(a.map_file, "maps/minimal-default-1.json");
    assert!(!serde_json::to_string(a).unwrap().contains("appearance"));
    b.wall_time_s = a.wall_time_s;
    assert_eq!(*a, b);
}

#[test]
fn a_set_fixes_the_looks_and_refuses_them_on_the_command_line() {
    let a = Args::try_parse_from([
        "vtm-experiment",
        "--set",
        "table1",
        "--appearance",
        "random:1",
    ])
    .unwrap();
    let e = format!("{:#}", set::plan_of_set(&a, "table1").err().unwrap());
    assert!(e.contains("drop --appearance"), "{e}");
}
