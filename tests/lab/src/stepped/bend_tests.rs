//! The map contract end to end: worlds whose tail to the base bends at a
//! crossing of two paths turning by 5, 15, 25 and 60 degrees, explored by the
//! stepped pipeline with real vision, and the maps scored by the contract
//! (`vtm_world::contract`: a bend inside one edge is no vertex; the grey band
//! may be either; a sharper turn is a vertex).

use super::*;
use vtm_world::contract::{classify_two_path, TwoPathKind};
use vtm_world::geometry::bearing_deg;

/// Unit vector of azimuth `az_deg` (`[east, north]`).
fn unit(az_deg: f64) -> (f64, f64) {
    let a = az_deg.to_radians();
    (a.sin(), a.cos())
}

/// A triangle loop C-D-E (corners of 60 degrees), and a tail from C to the
/// base, a dead end A, through X: the path runs north from A to X and turns
/// there by `turn_deg` to the right toward C. The robot starts on C-D.
fn tail_bend_world(turn_deg: f64) -> World {
    let (ux, uy) = unit(turn_deg);
    let c = (11.0 * ux, 11.0 * uy);
    let (dx, dy) = unit(turn_deg - 30.0);
    let (ex, ey) = unit(turn_deg + 30.0);
    let d = (c.0 + 12.0 * dx, c.1 + 12.0 * dy);
    let e = (c.0 + 12.0 * ex, c.1 + 12.0 * ey);
    let toml = format!(
        r#"format = "vtm-world/1"
name = "tail-bend-{turn_deg:.0}"
[[crossing]]
id = "A"
at = [0.0, -11.0]
[[crossing]]
id = "X"
at = [0.0, 0.0]
[[crossing]]
id = "C"
at = [{:.3}, {:.3}]
[[crossing]]
id = "D"
at = [{:.3}, {:.3}]
[[crossing]]
id = "E"
at = [{:.3}, {:.3}]
[[path]]
between = ["A", "X"]
width_m = 1.5
[[path]]
between = ["X", "C"]
width_m = 1.5
[[path]]
between = ["C", "D"]
width_m = 1.6
[[path]]
between = ["D", "E"]
width_m = 1.4
[[path]]
between = ["E", "C"]
width_m = 1.8
[base]
crossing = "A"
[start]
from = "C"
toward = "D"
fraction = 0.3
"#,
        c.0, c.1, d.0, d.1, e.0, e.1
    );
    World::from_toml_str(&toml).expect("the tail-bend world loads")
}

/// Explores the tail-bend world turning by `turn_deg` and checks the map by
/// the contract; returns the map's vertex count.
fn explore_tail_bend(turn_deg: f64) -> usize {
    let world = tail_bend_world(turn_deg);
    let x = world.crossing_index("X").unwrap();
    let turn = world.two_path_turn_deg(x).unwrap();
    assert!((turn - turn_deg).abs() < 0.5, "X turns {turn} deg");
    let mut cfg = RunConfig::new(StrategyKind::Default, 1);
    cfg.max_sim_s = 900.0;
    let out = run(&world, &CameraModel::default(), &cfg);
    assert!(
        out.complete,
        "{turn_deg} deg: not complete after {} s",
        out.sim_s
    );
    assert!(
        out.score.correct,
        "{turn_deg} deg: {:?} ({} vertices)",
        out.score.reasons,
        out.map.vertices.len()
    );
    // Every report is made at a crossing the map has: none at a bend.
    let truth = vtm_world::score::GroundTruth::from_world(&world);
    for r in &out.reports {
        assert!(r.distance_m < 1.5, "{turn_deg} deg: {r:?}");
    }
    let bend = classify_two_path(turn_deg, world.widest_path_m(x)) == TwoPathKind::Bend;
    assert_eq!(truth.vertex_of(x).is_none(), bend, "{turn_deg} deg");
    out.map.vertices.len()
}

#[test]
fn a_tail_turning_5_degrees_is_one_edge() {
    assert_eq!(explore_tail_bend(5.0), 4);
}

#[test]
fn a_tail_turning_15_degrees_is_one_edge() {
    assert_eq!(explore_tail_bend(15.0), 4);
}

#[test]
fn a_tail_turning_25_degrees_is_mapped_by_the_contract() {
    let n = explore_tail_bend(25.0);
    let w = tail_bend_world(25.0);
    let x = w.crossing_index("X").unwrap();
    let expected = match classify_two_path(25.0, w.widest_path_m(x)) {
        TwoPathKind::Bend => 4..=4,
        TwoPathKind::Either => 4..=5,
        TwoPathKind::Vertex => 5..=5,
    };
    assert!(expected.contains(&n), "{n} vertices");
}

#[test]
fn a_tail_turning_60_degrees_has_its_corner_as_a_vertex() {
    assert_eq!(explore_tail_bend(60.0), 5);
}

/// The world's geometry is as drawn: C's three exits well apart.
#[test]
fn the_tail_bend_worlds_load_with_their_notes() {
    for t in [5.0, 15.0, 25.0, 60.0] {
        let w = tail_bend_world(t);
        let c = w.crossing_index("C").unwrap();
        assert_eq!(w.exits(c).len(), 3);
        let a = w.crossings[w.crossing_index("A").unwrap()].at;
        let x = w.crossings[w.crossing_index("X").unwrap()].at;
        assert!((bearing_deg(a, x)).abs() < 1e-9);
        let noted = w.notes().iter().any(|n| n.contains("crossing X"));
        assert_eq!(
            noted,
            classify_two_path(t, w.widest_path_m(w.crossing_index("X").unwrap()))
                != TwoPathKind::Vertex,
            "{t}"
        );
    }
}
