//! The garden variety and the new kinds: every world loads at every size,
//! and a set has the quotas an evaluation set asks for (issue 30: at least
//! 15% of worlds with parallel paths, 15% with near-straight two-path
//! crossings, widths over 0.8-4 m).

use super::*;
use vtm_geom::contract::TwoPathKind;
use vtm_world::score::{exact_map, score};

const SIZES: [usize; 6] = [6, 10, 17, 30, 60, 100];

fn share(hits: usize, of: usize) -> f64 {
    hits as f64 / of as f64
}

#[test]
fn every_kind_with_the_garden_variety_loads_at_every_size_and_meets_the_quotas() {
    let (mut worlds, mut parallel, mut near) = (0, 0, 0);
    let (mut narrowest, mut widest) = (f64::INFINITY, 0.0f64);
    for kind in Kind::EVERY {
        let (mut kp, mut kn) = (0, 0);
        for n in SIZES {
            for seed in 1..=3 {
                let g = generate_with(kind, n, seed, Variety::Garden)
                    .unwrap_or_else(|e| panic!("{} n={n} seed={seed}: {e}", kind.name()));
                assert_eq!(g.world.crossings.len(), n, "{}", g.world.name);
                assert_eq!(World::from_toml_str(&g.toml).unwrap(), g.world);
                let s = Summary::of(&g.world);
                assert!(g.world.description.contains(&s.note()), "{}", g.world.name);
                worlds += 1;
                kp += usize::from(s.has_parallel());
                kn += usize::from(s.has_near_straight());
                narrowest = narrowest.min(s.width_range_m.0);
                widest = widest.max(s.width_range_m.1);
            }
        }
        eprintln!("{}: parallel {kp}/18, near-straight {kn}/18", kind.name());
        parallel += kp;
        near += kn;
    }
    eprintln!("{worlds} worlds: parallel {parallel}, near-straight {near}");
    assert!(share(parallel, worlds) >= 0.15, "{parallel} of {worlds}");
    assert!(share(near, worlds) >= 0.15, "{near} of {worlds}");
    assert!(narrowest <= 0.9 && widest >= 3.8, "{narrowest}-{widest}");
}

#[test]
fn the_new_kinds_plain_load_at_every_size_with_their_shape() {
    for kind in [Kind::Corridor, Kind::Web, Kind::Campus] {
        for n in SIZES {
            for seed in 1..=3 {
                let g = generate(kind, n, seed)
                    .unwrap_or_else(|e| panic!("{} n={n} seed={seed}: {e}", kind.name()));
                let w = &g.world;
                assert_eq!(w.crossings.len(), n);
                assert_eq!(straight_corner(w), None, "{}", w.name);
                let s = Summary::of(w);
                assert!(!s.has_parallel(), "{}", w.name);
                let sc = score(&exact_map(w), w);
                assert!(sc.correct, "{}: {:?}", w.name, sc.reasons);
                let deg: Vec<usize> = (0..n).map(|c| w.degree(c)).collect();
                let dead_ends = deg.iter().filter(|&&d| d == 1).count();
                match kind {
                    Kind::Corridor => assert!(dead_ends >= 2, "{}: both ends", w.name),
                    Kind::Web => {
                        assert!(w.paths.len() >= n, "{}: rings close loops", w.name);
                        assert!(deg.iter().any(|&d| d >= 5), "{}: the hub", w.name);
                    }
                    _ => assert!(w.paths.len() >= n - 1),
                }
            }
        }
    }
}

#[test]
fn garden_worlds_are_reproducible_and_differ_from_plain_ones() {
    for kind in Kind::EVERY {
        let a = generate_with(kind, 24, 9, Variety::Garden).unwrap();
        assert_eq!(
            a.toml,
            generate_with(kind, 24, 9, Variety::Garden).unwrap().toml
        );
        assert_ne!(a.toml, generate(kind, 24, 9).unwrap().toml);
        assert!(a.toml.contains("--variety garden"), "{}", a.world.name);
        assert!(a.world.name.ends_with("-garden"), "{}", a.world.name);
    }
}

#[test]
fn set_specs_name_kinds_and_the_variety() {
    assert_eq!(
        parse_kinds_spec("all").unwrap(),
        (Kind::ALL.to_vec(), Variety::Plain)
    );
    assert_eq!(parse_kinds_spec("every@garden").unwrap().0.len(), 9);
    assert_eq!(
        parse_kinds_spec("grid,web@garden").unwrap(),
        (vec![Kind::Grid, Kind::Web], Variety::Garden)
    );
    let e = parse_kinds_spec("grid@maze").unwrap_err();
    assert!(e.0.contains("plain (the default) or garden"), "{e}");
    let e = parse_kinds_spec("maze").unwrap_err();
    assert!(e.0.contains("corridor, web, campus"), "{e}");
}

/// A hand-drawn world: A-B joined twice (straight, and round a bed: an arc
/// 12 m high, 1.8 times as long), B-C-D with C turning by 20 degrees, widths
/// 0.8 and 4 m.
const HAND: &str = r#"
format = "vtm-world/1"
name = "hand"
[[crossing]]
id = "A"
at = [0.0, 0.0]
[[crossing]]
id = "B"
at = [20.0, 0.0]
[[crossing]]
id = "C"
at = [40.0, 0.0]
[[crossing]]
id = "D"
at = [58.79, 6.84]
[[path]]
between = ["A", "B"]
width_m = 0.8
[[path]]
between = ["A", "B"]
width_m = 1.5
via = [[-0.16, 1.47], [-0.10, 2.96], [0.17, 4.41], [0.65, 5.82], [1.33, 7.14], [2.19, 8.34], [3.22, 9.41], [4.39, 10.31], [5.69, 11.04], [7.07, 11.57], [8.52, 11.89], [10.00, 12.00], [11.48, 11.89], [12.93, 11.57], [14.31, 11.04], [15.61, 10.31], [16.78, 9.41], [17.81, 8.34], [18.67, 7.14], [19.35, 5.82], [19.83, 4.41], [20.10, 2.96], [20.16, 1.47]]
[[path]]
between = ["B", "C"]
width_m = 4.0
[[path]]
between = ["C", "D"]
[base]
crossing = "A"
[start]
from = "A"
toward = "B"
"#;

#[test]
fn the_summary_reads_a_hand_drawn_world() {
    let w = World::from_toml_str(HAND).unwrap();
    let s = Summary::of(&w);
    assert_eq!(
        (s.parallel_pairs, s.triple_pairs, s.long_short_pairs),
        (1, 0, 1)
    );
    // C turns by 20 degrees (D is 20 m away at 20 degrees left of east); B
    // has three exits, D is a dead end.
    assert_eq!(s.two_path_turns_deg.len(), 1);
    assert!((s.two_path_turns_deg[0] - 20.0).abs() < 0.1, "{s:?}");
    // B-C is 4 m wide: wider than a bend may be, C is in the grey band.
    assert_eq!(s.two_path(TwoPathKind::Either), 1);
    assert!(s.has_near_straight() && s.has_parallel());
    assert_eq!(s.width_range_m, (0.8, 4.0));
    assert_eq!(s.curved_paths, 1);
    assert!(
        s.note().contains("turning under 60 degrees: 20;"),
        "{}",
        s.note()
    );
}
