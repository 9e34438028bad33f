//! The loader and the generator agree on what a vertex is (issue 30): every
//! generated world, each kind of both varieties at a few sizes and world
//! seeds 1-3, loads from its text with no refused via point; each two-path
//! crossing is a vertex by the map contract or named in the loader's notes;
//! each via point of the grey band is named too (the garden variety draws
//! none); and the exact map is correct with and without a vertex at each
//! of those via points.

use super::*;
use vtm_geom::contract::{VERTEX_MIN_TURN_DEG, VIA_REFUSE_TURN_DEG};
use vtm_world::score::{score, GroundTruth};
use vtm_world::CrossingKind;

/// Checks one generated world; returns (crossings noted, grey via points).
fn check(g: &Generated) -> (usize, usize) {
    let name = &g.world.name;
    let w = World::from_toml_str(&g.toml).unwrap_or_else(|e| panic!("{name}: {e}"));
    let notes = w.notes();
    let mut noted = 0;
    for c in 0..w.crossings.len() {
        let prefix = format!("crossing {} turns", w.crossings[c].id);
        let named = notes.iter().filter(|l| l.starts_with(&prefix)).count();
        let vertex = w.crossing_kind(c) == CrossingKind::Vertex;
        assert_eq!(named, usize::from(!vertex), "{name}: {prefix}: {notes:?}");
        if let (Some(turn), false) = (w.two_path_turn_deg(c), c == w.base.crossing) {
            assert_eq!(
                vertex,
                turn >= VERTEX_MIN_TURN_DEG,
                "{name}: {prefix} {turn}"
            );
        }
        noted += named;
    }
    let grey = w.grey_vias();
    assert!(
        grey.iter().all(|s| s.turn_deg <= VIA_REFUSE_TURN_DEG),
        "{name}"
    );
    let via_notes = notes
        .iter()
        .filter(|l| l.contains("at its via point"))
        .count();
    assert_eq!(via_notes, grey.len(), "{name}: {notes:?}");
    assert_eq!(noted + via_notes, notes.len(), "{name}: {notes:?}");
    for t in [GroundTruth::from_world(&w), GroundTruth::with_grey_vias(&w)] {
        let s = score(&t.exact_map(), &w);
        assert!(
            s.correct,
            "{name}, {} vertices: {:?}",
            t.exits.len(),
            s.reasons
        );
    }
    (noted, grey.len())
}

#[test]
fn generated_worlds_load_and_name_every_crossing_off_the_vertex_rule() {
    for variety in [Variety::Plain, Variety::Garden] {
        let (mut worlds, mut noted, mut vias) = (0, 0, 0);
        for kind in Kind::EVERY {
            for n in [10, 30, 60] {
                for seed in 1..=3 {
                    let g = generate_with(kind, n, seed, variety)
                        .unwrap_or_else(|e| panic!("{} n={n} seed={seed}: {e}", kind.name()));
                    let (c, v) = check(&g);
                    if variety == Variety::Garden {
                        assert_eq!(
                            v, 0,
                            "{}: the garden variety rounds its curves",
                            g.world.name
                        );
                    }
                    (worlds, noted, vias) = (worlds + 1, noted + c, vias + v);
                }
            }
        }
        eprintln!("{variety:?}: {worlds} worlds, {noted} crossings noted, {vias} grey via points");
    }
}
