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

/// The turn of a polyline at its point `k`, by dense resampling: the
/// bearings from the point to the samples 5 m back and ahead (an
/// independent reading of the loader's via-point rule, `VIA_PROBE_M`).
fn turn_by_samples(pts: &[nalgebra::Vector2<f64>], k: usize) -> f64 {
    let mut dense = vec![pts[0]];
    for w in pts.windows(2) {
        let n = ((w[1] - w[0]).norm() / 0.01).ceil() as usize;
        dense.extend((1..=n).map(|i| w[0] + (w[1] - w[0]) * (i as f64 / n as f64)));
    }
    let here = dense
        .iter()
        .position(|p| (p - pts[k]).norm() < 1e-9)
        .expect("the point is sampled");
    let arc = |i: usize, j: usize| -> f64 {
        let (i, j) = (i.min(j), i.max(j));
        dense[i..=j].windows(2).map(|w| (w[1] - w[0]).norm()).sum()
    };
    let mut back = here;
    while back > 0 && arc(back, here) < 5.0 {
        back -= 1;
    }
    let mut ahead = here;
    while ahead + 1 < dense.len() && arc(here, ahead) < 5.0 {
        ahead += 1;
    }
    let (u, v) = (dense[here] - dense[back], dense[ahead] - dense[here]);
    (u.x * v.y - u.y * v.x).atan2(u.dot(&v)).to_degrees().abs()
}

/// Every generated path turns at its via points by at most the contract's
/// `VIA_MAX_TURN_DEG`, but the plain garden and random kinds: their worlds
/// are pinned byte for byte (`tests_digest`) and keep their single-via
/// bows, within `VIA_REFUSE_TURN_DEG` (the loader names them in the notes).
#[test]
fn generated_paths_turn_at_via_points_within_the_contract() {
    use vtm_world::contract::{VIA_MAX_TURN_DEG, VIA_REFUSE_TURN_DEG};
    for variety in [Variety::Plain, Variety::Garden] {
        for kind in Kind::EVERY {
            let pinned = variety == Variety::Plain && matches!(kind, Kind::Garden | Kind::Random);
            let limit = if pinned {
                VIA_REFUSE_TURN_DEG
            } else {
                VIA_MAX_TURN_DEG
            };
            let mut vias = 0;
            for n in [10, 30, 60] {
                for seed in 1..=4 {
                    let g = generate_with(kind, n, seed, variety)
                        .unwrap_or_else(|e| panic!("{} n={n} seed={seed}: {e}", kind.name()));
                    for p in &g.world.paths {
                        for k in 1..p.points.len() - 1 {
                            let t = turn_by_samples(&p.points, k);
                            assert!(
                                t <= limit + 0.1,
                                "{}: {t:.1} deg at {:?}",
                                g.world.name,
                                p.points[k]
                            );
                            vias += 1;
                        }
                    }
                }
            }
            eprintln!("{variety:?} {}: {vias} via points", kind.name());
        }
    }
}
