//! Which shape of vision error ends in which kind of wrong map: the
//! default strategy in the graph simulator on generated worlds (every
//! kind of `vtm-worldgen`, 10-60 crossings, three worlds, three seeds:
//! the 216 runs of the `explore` test), under one error profile. Prints
//! every asserted wrong map (complete, no doubt) with the errors that
//! happened and the scorer's first reasons, every correct map with a
//! doubt and its doubts, and the totals: correct, asserted wrong, wrong
//! and flagged (a doubt), incomplete, runs at the simulator's limit,
//! traversals per path, and per shape of error the asserted wrong maps
//! it happened in.
//!
//! `cargo run --release -p vtm-lab --example errors -- [PROFILE] [SIZES] [WORLD_SEEDS] [RUN_SEEDS]`
//! PROFILE a name of [`VisionErrors::by_name`] (default `every`).

use std::collections::BTreeMap;
use vtm_explorer::StrategyKind;
use vtm_lab::graphsim::{run, start_of, OdomDrift, RunResult, SimConfig, VisionErrors};
use vtm_world::score::GroundTruth;
use vtm_worldgen::{generate, Kind};

#[derive(Default)]
struct Totals {
    runs: u64,
    correct: u64,
    correct_flagged: u64,
    asserted: u64,
    flagged: u64,
    incomplete: u64,
    at_limit: u64,
    ratio: f64,
    by_shape: BTreeMap<String, u64>,
}

fn shapes(r: &RunResult) -> BTreeMap<String, u64> {
    let mut out = BTreeMap::new();
    for e in &r.events {
        let s = format!("{e:?}");
        let s = s.split([' ', '{']).next().unwrap_or("?").to_string();
        *out.entry(s).or_default() += 1;
    }
    out
}

fn doubts(r: &RunResult) -> Vec<String> {
    r.map
        .vertices
        .iter()
        .filter_map(|v| v.doubt.as_ref().map(|d| format!("v{}: {d}", v.id)))
        .collect()
}

impl Totals {
    fn add(&mut self, name: &str, r: &RunResult, paths: usize, sim: &SimConfig) {
        self.runs += 1;
        self.ratio += r.traversals as f64 / paths as f64;
        self.at_limit += u64::from(r.traversals >= sim.max_steps);
        let doubted = r.map.vertices.iter().any(|v| v.doubt.is_some());
        match (r.correct, r.complete, doubted) {
            (true, _, false) => self.correct += 1,
            (true, _, true) => {
                self.correct += 1;
                self.correct_flagged += 1;
                println!("CORRECT FLAGGED {name}: {:?}", doubts(r));
            }
            (false, false, _) => {
                self.incomplete += 1;
                let gave_up: Vec<_> = doubts(r)
                    .into_iter()
                    .filter(|d| d.contains("given up"))
                    .collect();
                println!("INCOMPLETE {name} after {}: {gave_up:?}", r.traversals);
            }
            (false, true, true) => self.flagged += 1,
            (false, true, false) => {
                self.asserted += 1;
                let sh = shapes(r);
                for s in sh.keys() {
                    *self.by_shape.entry(s.clone()).or_default() += 1;
                }
                let why: Vec<_> = r.score.reasons.iter().take(3).collect();
                println!("ASSERTED WRONG {name}: errors {sh:?} reasons {why:?}");
            }
        }
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let a = vtm_lab::sweep::SweepArgs::from_env("every")?;
    let (profile, sizes, world_seeds, run_seeds) =
        (a.mode.as_str(), a.sizes, a.world_seeds, a.run_seeds);
    let errors =
        VisionErrors::by_name(profile).ok_or_else(|| format!("unknown profile {profile:?}"))?;
    let sim = SimConfig::new(errors, OdomDrift::TYPICAL);
    let mut t = Totals::default();
    for kind in Kind::ALL {
        for &n in &sizes {
            for ws in 1..=world_seeds {
                let g = generate(kind, n, ws)?;
                let truth = GroundTruth::from_world(&g.world);
                for seed in 0..run_seeds {
                    let cfg = vtm_lab::graphsim::explorer_config_from_env(StrategyKind::Default);
                    let r = run(&truth, start_of(&g.world), cfg, seed, &sim);
                    let name = format!("{}-{n}-s{ws} seed {seed}", kind.name());
                    t.add(&name, &r, truth.paths(), &sim);
                }
            }
        }
    }
    println!(
        "{profile}: {} runs: {} correct ({} of them flagged), {} asserted wrong, {} wrong and flagged, \
         {} incomplete, {} at the simulator's limit, {:.2} traversals per path",
        t.runs,
        t.correct,
        t.correct_flagged,
        t.asserted,
        t.flagged,
        t.incomplete,
        t.at_limit,
        t.ratio / t.runs as f64
    );
    println!(
        "asserted wrong maps per shape of error that happened in them: {:?}",
        t.by_shape
    );
    Ok(())
}
