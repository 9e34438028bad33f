//! `vtm-score --world W --map M`: is the explorer's map correct for the
//! world it explored? The explorer never sees the world, so a simulated
//! run's verdict comes from here (`launch/vtm sim` runs it at the end).
//!
//! First prints the world's notes, one line per two-path crossing that the
//! map contract does not make a vertex (`W: crossing K turns 12 deg: ...`)
//! and one per via point sharp enough that a map may have a vertex there
//! (`W: path #3 (B-C) turns 47 deg at its via point 2 ...`,
//! [`World::notes`]; the scorer accepts the map either way), then one
//! line, `map correct for world "NAME" (N
//! paths)` or `map WRONG for world "NAME" (N paths): REASONS`. Without
//! `--map` it prints the notes alone (`launch/vtm sim` does so at the start
//! of a run). Exit status: 0 correct (or notes only); 3 wrong (the
//! scorer's reasons, or the map is not complete); 2 a file is missing or
//! unreadable.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context, Result};
use clap::Parser;
use vtm_world::map::TopoMap;
use vtm_world::World;

/// Scores an explorer's map (`vtm-map/1`) against a world (`vtm-world/1`).
#[derive(Debug, Parser)]
#[command(name = "vtm-score", version, about)]
struct Args {
    /// The world file the map was explored in.
    #[arg(long)]
    world: PathBuf,
    /// The explorer's map (`out/map.json`); without it, only the world's
    /// notes are printed.
    #[arg(long)]
    map: Option<PathBuf>,
}

/// Whether `map` is complete and correct for `world`, and the verdict line.
fn verdict(map: &TopoMap, world: &World) -> (bool, String) {
    let s = vtm_world::score::score(map, world);
    let mut reasons = s.reasons;
    if !map.complete {
        reasons.push("the map is not complete".to_string());
    }
    let correct = s.correct && map.complete;
    let mut line = format!(
        "map {} for world {:?} ({} paths)",
        if correct { "correct" } else { "WRONG" },
        world.name,
        world.paths.len()
    );
    if !correct {
        line.push_str(&format!(": {}", reasons.join("; ")));
    }
    (correct, line)
}

/// The world, and the map when one is given.
fn load(args: &Args) -> Result<(Option<TopoMap>, World)> {
    let world =
        World::load(&args.world).with_context(|| format!("the world {}", args.world.display()))?;
    let Some(path) = &args.map else {
        return Ok((None, world));
    };
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("reading the map {}", path.display()))?;
    let map =
        TopoMap::from_json_str(&text).with_context(|| format!("the map {}", path.display()))?;
    Ok((Some(map), world))
}

fn main() -> ExitCode {
    let args = Args::parse();
    match load(&args) {
        Ok((map, world)) => {
            for note in world.notes() {
                println!("{}: {note}", args.world.display());
            }
            let Some(map) = map else {
                return ExitCode::SUCCESS;
            };
            let (correct, line) = verdict(&map, &world);
            println!("{line}");
            if correct {
                ExitCode::SUCCESS
            } else {
                ExitCode::from(3)
            }
        }
        Err(e) => {
            eprintln!("vtm-score: {e:#}");
            ExitCode::from(2)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn world() -> World {
        shipped("minimal")
    }

    fn shipped(name: &str) -> World {
        let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join(format!("../../worlds/{name}.toml"));
        World::load(&p).unwrap()
    }

    /// `worlds/middle.toml` has via points of the grey band (47 and 54
    /// degrees): its notes say a map may have them or not, and a map with
    /// a vertex at each is as correct as one without.
    #[test]
    fn a_map_with_or_without_vertices_at_grey_via_points_is_correct() {
        let w = shipped("middle");
        let notes: Vec<String> = w.notes();
        let via_notes: Vec<&String> = notes.iter().filter(|n| n.contains("via point")).collect();
        assert!(!via_notes.is_empty(), "{notes:?}");
        assert!(via_notes.iter().all(|n| n.contains("as a vertex or not")));
        let without = vtm_world::score::exact_map(&w);
        let with = vtm_world::score::GroundTruth::with_grey_vias(&w).exact_map();
        assert_eq!(
            with.vertices.len(),
            without.vertices.len() + via_notes.len()
        );
        for map in [with, without] {
            let (ok, line) = verdict(&map, &w);
            assert!(ok, "{line}");
        }
    }

    #[test]
    fn the_true_map_is_correct_and_a_broken_or_unfinished_one_is_not() {
        let w = world();
        let good = vtm_world::score::exact_map(&w);
        let (ok, line) = verdict(&good, &w);
        assert!(ok, "{line}");
        assert_eq!(
            line,
            format!(
                "map correct for world {:?} ({} paths)",
                w.name,
                w.paths.len()
            )
        );

        let mut broken = good.clone();
        broken.edges[0].to = None;
        let (ok, line) = verdict(&broken, &w);
        assert!(!ok && line.starts_with("map WRONG for world"), "{line}");

        let mut unfinished = good;
        unfinished.complete = false;
        let (ok, line) = verdict(&unfinished, &w);
        assert!(!ok && line.ends_with("the map is not complete"), "{line}");
    }
}
