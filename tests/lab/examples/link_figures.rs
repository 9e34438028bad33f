//! The default strategy in the graph simulator on the sets the explore and
//! parallel tests run, with the calibration's four figures per set: maps
//! correct, asserted wrong (complete, no doubt, wrong), flagged (a doubt or
//! incomplete) and correct maps flagged, and the crossings traversed. For
//! checking a change to how legs are linked against every set at once.
//!
//! `cargo run --release -p vtm-lab --example link_figures -- [SETS]`
//! SETS a comma list of `shipped`, `generated`, `garden`, `parallel`
//! (default all of them).

use vtm_explorer::StrategyKind;
use vtm_lab::graphsim::{run, start_of, OdomDrift, RunResult, SimConfig, VisionErrors};
use vtm_world::score::GroundTruth;
use vtm_world::World;
use vtm_worldgen::{generate_with, Kind, Variety};

/// One set's figures.
#[derive(Default)]
struct Figures {
    runs: u64,
    correct: u64,
    asserted_wrong: u64,
    flagged: u64,
    correct_flagged: u64,
    traversals: u64,
    /// Per run (`"world seed"`) that is wrong or flagged: why.
    notes: Vec<String>,
}

impl Figures {
    fn add(&mut self, name: &str, r: &RunResult) {
        let doubts: Vec<&str> = r
            .map
            .vertices
            .iter()
            .filter_map(|v| v.doubt.as_deref())
            .collect();
        let flagged = !r.complete || !doubts.is_empty();
        self.runs += 1;
        self.traversals += r.traversals;
        self.correct += u64::from(r.correct);
        self.flagged += u64::from(flagged);
        self.correct_flagged += u64::from(r.correct && flagged);
        self.asserted_wrong += u64::from(!r.correct && !flagged);
        if !r.correct || flagged {
            self.notes.push(format!(
                "{name}: correct {} complete {} doubts {doubts:?} reasons {:?}",
                r.correct, r.complete, r.score.reasons
            ));
        }
    }

    fn print(&self, label: &str) {
        println!(
            "{label}: runs {} correct {} asserted-wrong {} flagged {} correct-flagged {} \
             traversals {}",
            self.runs,
            self.correct,
            self.asserted_wrong,
            self.flagged,
            self.correct_flagged,
            self.traversals
        );
        if std::env::var_os("VERBOSE").is_some() {
            for n in &self.notes {
                println!("  {n}");
            }
        }
    }
}

fn shipped(name: &str) -> World {
    let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .join(name)
        .with_extension("toml");
    World::load(&p).unwrap_or_else(|e| panic!("{e}"))
}

/// `worlds` x run seeds `0..seeds` under `errors`, with odometry drift.
fn sweep(worlds: &[(String, World)], seeds: u64, errors: VisionErrors) -> Figures {
    let sim = SimConfig::new(errors, OdomDrift::TYPICAL);
    let mut f = Figures::default();
    let only = std::env::var("ONLY").ok();
    for (name, w) in worlds {
        if only.as_deref().is_some_and(|o| !name.contains(o)) {
            continue;
        }
        let t = GroundTruth::from_world(w);
        for seed in 0..seeds {
            let cfg = vtm_lab::graphsim::explorer_config_from_env(StrategyKind::Default);
            let r = run(&t, start_of(w), cfg, seed, &sim);
            if std::env::var_os("TRAV").is_some() {
                println!("  trav {name} seed {seed} {}", r.traversals);
            }
            if std::env::var_os("EVENTS").is_some() && !r.correct {
                println!(
                    "  {name} seed {seed} events {:?} visited {:?}",
                    r.events, r.visited
                );
            }
            f.add(&format!("{name} seed {seed}"), &r);
        }
    }
    f
}

/// Generated worlds of `kinds` x `sizes` x world seeds 1-3.
fn generated(kinds: &[Kind], sizes: &[usize], variety: Variety) -> Vec<(String, World)> {
    let mut out = Vec::new();
    for &kind in kinds {
        for &n in sizes {
            for ws in 1..=3 {
                let g = generate_with(kind, n, ws, variety).unwrap_or_else(|e| panic!("{e}"));
                let name = format!("{}{}-{n}-s{ws}", kind.name(), variety.spec_suffix());
                out.push((name, g.world));
            }
        }
    }
    out
}

/// A set's worlds, its run seeds and the vision error modes it runs.
type Set = (Vec<(String, World)>, u64, Vec<(&'static str, VisionErrors)>);

fn main() {
    let sets = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "shipped,generated,garden,parallel".into());
    let every = VisionErrors::EVERY;
    let t = VisionErrors::TYPICAL;
    let miss = VisionErrors::by_name("miss").expect("the miss mode");
    let spurious = VisionErrors {
        spurious_p: 3.0 * t.spurious_p,
        azimuth_sigma_deg: t.azimuth_sigma_deg,
        ..VisionErrors::NONE
    };
    for set in sets.split(',') {
        let (worlds, seeds, modes): Set = match set {
            "shipped" => (
                ["minimal", "small", "middle", "large", "rosarium", "default"]
                    .iter()
                    .map(|n| (n.to_string(), shipped(&format!("worlds/{n}"))))
                    .collect(),
                30,
                vec![
                    ("none", VisionErrors::NONE),
                    ("typical", t),
                    ("miss", miss),
                    ("spurious", spurious),
                ],
            ),
            "generated" => (
                generated(&Kind::ALL, &[10, 20, 40, 60], Variety::Plain),
                3,
                vec![
                    ("none", VisionErrors::NONE),
                    ("typical", t),
                    ("miss", miss),
                    ("every", every),
                ],
            ),
            "garden" => (
                generated(&Kind::EVERY, &[10, 20, 40], Variety::Garden),
                2,
                vec![("none", VisionErrors::NONE), ("typical", t), ("miss", miss)],
            ),
            "parallel" => (
                ["parallel-bed", "long-short", "lollipop"]
                    .iter()
                    .map(|n| (n.to_string(), shipped(&format!("tests/worlds/{n}"))))
                    .collect(),
                12,
                vec![("none", VisionErrors::NONE), ("typical", t)],
            ),
            other => panic!("unknown set {other:?}: shipped, generated, garden, parallel"),
        };
        for (mode, errors) in modes {
            sweep(&worlds, seeds, errors).print(&format!("{set} {mode}"));
        }
    }
}
