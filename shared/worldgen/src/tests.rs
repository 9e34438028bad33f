use super::*;
use vtm_world::score::{exact_map, score};

fn degrees(w: &World) -> Vec<usize> {
    (0..w.crossings.len()).map(|c| w.degree(c)).collect()
}

#[test]
fn every_kind_and_size_loads_and_its_own_map_scores_correct() {
    for kind in Kind::ALL {
        for n in [6, 10, 17, 30, 60, 100] {
            for seed in 1..=3 {
                let g = generate(kind, n, seed)
                    .unwrap_or_else(|e| panic!("{} n={n} seed={seed}: {e}", kind.name()));
                let w = &g.world;
                assert_eq!(w.crossings.len(), n, "{}", kind.name());
                // The text round-trips through the loader (every rule holds).
                assert_eq!(World::from_toml_str(&g.toml).unwrap(), *w);
                // The scorer's sanity: the true map of the world is correct for it.
                let s = score(&exact_map(w), w);
                assert!(
                    s.correct,
                    "{} n={n} seed={seed}: {:?}",
                    kind.name(),
                    s.reasons
                );
                assert_eq!(straight_corner(w), None, "every corner is visible");
                let m = w.paths.len();
                let d = degrees(w);
                match kind {
                    Kind::Tree => assert_eq!(m, n - 1, "a tree has no loop"),
                    Kind::Grid if n >= 9 => assert!(d.contains(&4), "four-way crossings"),
                    Kind::Lattice => assert!(m >= n, "loops"),
                    Kind::Ring => {
                        assert!(m >= n, "the ring closes a loop");
                        assert!(d.contains(&1), "dead ends");
                        // The base is at the end of the corridor, off the ring.
                        assert_eq!(w.degree(w.base.crossing), 1);
                    }
                    _ => assert!(m >= n - 1),
                }
            }
        }
    }
}

#[test]
fn garden_and_random_worlds_have_curved_paths_and_loops() {
    for kind in [Kind::Garden, Kind::Random] {
        let g = generate(kind, 30, 4).unwrap();
        let curved = g.world.paths.iter().filter(|p| p.points.len() > 2).count();
        assert!(curved >= 5, "{}: {curved} curved paths", kind.name());
        assert!(g.world.paths.len() > 30, "{}: loops", kind.name());
    }
}

#[test]
fn the_same_seed_gives_the_same_world_and_another_seed_another() {
    for kind in Kind::ALL {
        let a = generate(kind, 20, 7).unwrap().toml;
        assert_eq!(a, generate(kind, 20, 7).unwrap().toml);
        assert_ne!(a, generate(kind, 20, 8).unwrap().toml, "{}", kind.name());
    }
}

#[test]
fn sizes_out_of_range_and_unknown_kinds_are_clear_errors() {
    assert!(generate(Kind::Grid, 5, 1)
        .unwrap_err()
        .0
        .contains("outside 6..100"));
    assert!(generate(Kind::Grid, 101, 1).is_err());
    let e = "maze".parse::<Kind>().unwrap_err();
    assert!(e.0.contains("grid, lattice"), "{e}");
}
