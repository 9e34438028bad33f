use super::*;
use crate::contract::VIA_REFUSE_TURN_DEG;
use crate::score::{score, GroundTruth};
use crate::WorldError;

/// Dead ends A and B joined by one path through `via` (east, north).
fn world(via: &[[f64; 2]], b: [f64; 2]) -> Result<World, WorldError> {
    let via: Vec<String> = via
        .iter()
        .map(|v| format!("[{}, {}]", v[0], v[1]))
        .collect();
    World::from_toml_str(&format!(
        r#"format = "vtm-world/1"
name = "kink"
[[crossing]]
id = "A"
at = [0.0, -12.0]
[[crossing]]
id = "B"
at = [{}, {}]
[[path]]
between = ["A", "B"]
via = [{}]
[base]
crossing = "A"
[start]
from = "A"
toward = "B"
"#,
        b[0],
        b[1],
        via.join(", ")
    ))
}

/// B 12 m from the origin, the path A-origin-B turning there by `turn_deg`.
fn b_after(turn_deg: f64) -> [f64; 2] {
    let t = turn_deg.to_radians();
    [12.0 * t.sin(), 12.0 * t.cos()]
}

#[test]
fn the_turn_at_a_via_point_is_zero_straight_on_and_the_kink_angle_at_a_corner() {
    let straight = world(&[[0.0, 0.0]], b_after(0.0)).unwrap();
    assert!(straight.via_turn_deg(0, 1).abs() < 1e-9);
    let w = World {
        paths: vec![PathSeg {
            points: vec![
                Vector2::new(0.0, -12.0),
                Vector2::zeros(),
                Vector2::new(12.0, 0.0),
            ],
            ..straight.paths[0].clone()
        }],
        ..straight
    };
    assert!((w.via_turn_deg(0, 1) - 90.0).abs() < 1e-9);
}

#[test]
fn a_via_point_kinking_more_than_the_contract_allows_is_refused_with_what_to_do() {
    let turn = VIA_REFUSE_TURN_DEG + 5.0;
    let e = world(&[[0.0, 0.0]], b_after(turn)).unwrap_err().to_string();
    assert!(e.starts_with("line 9: path #1 (A-B): "), "{e}");
    assert!(
        e.contains(&format!(
            "turns {turn:.0} deg at its via point 1 ([0.00, 0.00])"
        )),
        "{e}"
    );
    assert!(e.contains("make it a crossing"), "{e}");
    assert!(e.contains("round the curve with more via points"), "{e}");
}

#[test]
fn a_via_point_sharper_than_vision_ignores_is_noted_and_one_within_is_not() {
    let turn = 0.5 * (VIA_MAX_TURN_DEG + VIA_REFUSE_TURN_DEG);
    let w = world(&[[0.0, 0.0]], b_after(turn)).unwrap();
    assert_eq!(w.notes().len(), 1, "{:?}", w.notes());
    assert!(
        w.notes()[0].starts_with(&format!(
            "path #1 (A-B) turns {turn:.0} deg at its via point 1"
        )),
        "{:?}",
        w.notes()
    );
    let w = world(&[[0.0, 0.0]], b_after(VIA_MAX_TURN_DEG - 0.5)).unwrap();
    assert!(w.notes().is_empty(), "{:?}", w.notes());
}

#[test]
fn the_same_turn_rounded_into_a_curve_loads() {
    // The turn of the refused kink spread over a circular arc: between
    // points VIA_PROBE_M either side the arc turns by twice that over the
    // radius, within the rule.
    let turn = (VIA_REFUSE_TURN_DEG + 5.0).to_radians();
    let r = 2.0 * VIA_PROBE_M / (0.9 * VIA_MAX_TURN_DEG.to_radians());
    let w = arc_world(r, turn.to_degrees());
    assert!(w.sharp_vias().is_empty() && w.notes().is_empty());
    // The curve turns the whole way: B lies where the kink's would.
    let e = w.exits(w.crossing_index("B").unwrap());
    let back = (e[0].azimuth_deg - (turn.to_degrees() + 180.0)).rem_euclid(360.0);
    assert!(back.min(360.0 - back) < 1.0, "{e:?}");
}

/// A path from dead end A north to the origin, where it kinks by 50
/// degrees (in the grey band of via points) toward dead end B, with a
/// straight via point 6 m before the kink.
fn kinked_50() -> World {
    world(&[[0.0, -6.0], [0.0, 0.0]], b_after(50.0)).unwrap()
}

#[test]
fn a_grey_band_via_point_is_noted_as_a_map_may_have_it_or_not() {
    const { assert!(VIA_MAX_TURN_DEG < 50.0 && 50.0 <= VIA_REFUSE_TURN_DEG) };
    let w = kinked_50();
    let vias = w.grey_vias();
    assert_eq!(vias.len(), 1, "{vias:?}");
    assert_eq!((vias[0].path, vias[0].via), (0, 2));
    assert!((vias[0].turn_deg - 50.0).abs() < 1e-6, "{vias:?}");
    assert_eq!(
        w.notes(),
        vec![format!(
            "path #1 (A-B) turns 50 deg at its via point 2 ([0.00, 0.00]): in the grey band of \
             via points ({VIA_MAX_TURN_DEG:.0}-{VIA_REFUSE_TURN_DEG:.0} deg), vision may take \
             the kink for a crossing, and a map may have it as a vertex or not; round the curve \
             with more via points to keep it out of maps"
        )]
    );
}

#[test]
fn cutting_a_path_at_its_via_points_keeps_its_geometry() {
    let w = kinked_50();
    let cut = w.with_vias_as_crossings(&w.grey_vias());
    assert_eq!(cut.crossings.len(), 3);
    assert_eq!(cut.crossings[2].id, "~1.2");
    assert_eq!(cut.crossings[2].at, Vector2::zeros());
    assert_eq!(cut.paths.len(), 2);
    let (p, q) = (&cut.paths[0], &cut.paths[1]);
    assert_eq!((p.a, p.b, q.a, q.b), (0, 2, 2, 1));
    assert!((p.length_m + q.length_m - w.paths[0].length_m).abs() < 1e-9);
    assert_eq!(p.points.last(), q.points.first());
    // The new crossing turns as the via point does.
    assert!((cut.two_path_turn_deg(2).unwrap() - 50.0).abs() < 1e-6);
}

/// The ground truth of the kinked world against maps with a vertex at the
/// kink, without one, and with one where the path runs straight.
#[test]
fn a_map_with_or_without_a_vertex_at_a_grey_band_via_point_is_correct() {
    let w = kinked_50();
    let plain = GroundTruth::from_world(&w);
    assert_eq!(plain.exits.len(), 2);
    let t = GroundTruth::with_grey_vias(&w);
    assert_eq!(t.exits.len(), 3);
    assert_eq!(t.optional, vec![2]);
    assert_eq!(t.crossing_of(2), 2);
    let kink = &t.exits[2];
    assert_eq!(kink.len(), 2);
    assert!((kink[0].azimuth_deg - 50.0).abs() < 1e-6, "{kink:?}");
    assert!((kink[1].azimuth_deg - 180.0).abs() < 1e-6, "{kink:?}");
    // With the vertex at the kink, and without one: correct.
    for (what, map) in [("with", t.exact_map()), ("without", plain.exact_map())] {
        let s = score(&map, &w);
        assert!(s.correct, "{what}: {:?}", s.reasons);
    }
    // A vertex at the straight via point 6 m before the kink instead: wrong
    // (its exit ahead runs north, the kink's 50 degrees east of it).
    let at = Vector2::new(0.0, -6.0);
    let straight = SharpVia {
        path: 0,
        via: 1,
        at,
        turn_deg: w.via_turn_deg(0, 1),
    };
    let elsewhere = GroundTruth::every_crossing(&w.with_vias_as_crossings(&[straight]));
    let s = score(&elsewhere.exact_map(), &w);
    assert!(!s.correct);
    assert!(
        s.reasons.iter().any(|r| r.contains("matches no exit")),
        "{:?}",
        s.reasons
    );
    // Two vertices, at the kink and before it: wrong.
    let both = w.with_vias_as_crossings(&[straight, w.grey_vias()[0]]);
    assert!(!score(&GroundTruth::every_crossing(&both).exact_map(), &w).correct);
}

/// The worlds of a directory of the repository, loaded.
fn worlds_in(dir: &str) -> Vec<(String, World)> {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .join(dir);
    let mut out = Vec::new();
    for entry in std::fs::read_dir(&dir).unwrap() {
        let p = entry.unwrap().path();
        if p.extension().is_some_and(|e| e == "toml") {
            let w = World::load(&p).unwrap_or_else(|e| panic!("{e}"));
            out.push((p.display().to_string(), w));
        }
    }
    assert!(!out.is_empty(), "{}", dir.display());
    out
}

/// The tuning worlds draw their curves within the rule; the shipped worlds
/// load, their sharper single-via bows named in their notes, and their
/// exact maps with and without a vertex at each are correct.
#[test]
fn tuning_worlds_curve_within_the_rule_and_shipped_worlds_load() {
    for (name, w) in worlds_in("tests/worlds") {
        assert!(w.sharp_vias().is_empty(), "{name}: {:?}", w.sharp_vias());
    }
    let mut grey = 0;
    for (name, w) in worlds_in("worlds") {
        let noted = w.notes().iter().filter(|n| n.contains("via point")).count();
        assert_eq!(noted, w.grey_vias().len(), "{name}");
        grey += noted;
        let plain = GroundTruth::from_world(&w);
        let t = GroundTruth::with_grey_vias(&w);
        assert_eq!(t.exits.len(), plain.exits.len() + noted, "{name}");
        for map in [plain.exact_map(), t.exact_map()] {
            let s = score(&map, &w);
            assert!(s.correct, "{name}: {:?}", s.reasons);
        }
    }
    assert!(grey > 0, "the shipped worlds have grey-band via points");
}

/// The path from A north to an arc of `radius_m` starting at the origin
/// and turning right by `turn_deg` in all, a via point every metre, then
/// 12 m on to B.
fn arc_world(radius_m: f64, turn_deg: f64) -> World {
    let turn = turn_deg.to_radians();
    let n = (radius_m * turn).ceil() as usize;
    let arc: Vec<[f64; 2]> = (0..=n)
        .map(|k| {
            let phi = turn * k as f64 / n as f64;
            [radius_m - radius_m * phi.cos(), radius_m * phi.sin()]
        })
        .collect();
    let end = arc[n];
    world(
        &arc,
        [end[0] + 12.0 * turn.sin(), end[1] + 12.0 * turn.cos()],
    )
    .unwrap()
}

/// Arcs as vision sees them (`docs/vision/arcs.md`): one of 5 m radius
/// turning 90 degrees in all, reported by vision on 19% of passes, is in
/// the via points' grey band (its turn between points 3 m either side is
/// 35 degrees, within `VIA_MAX_TURN_DEG`); one of 8 m radius turning 120
/// degrees, never reported, and one of 5 m turning 50, never reported,
/// are not.
#[test]
fn an_arc_vision_may_report_is_in_the_grey_band_and_one_it_never_reports_is_not() {
    let w = arc_world(5.0, 90.0);
    assert!(!w.grey_vias().is_empty(), "{:?}", w.notes());
    assert!(
        w.notes().iter().any(|n| n.contains("grey band")),
        "{:?}",
        w.notes()
    );
    for (radius_m, turn_deg) in [(8.0, 120.0), (5.0, 50.0)] {
        let w = arc_world(radius_m, turn_deg);
        assert!(
            w.grey_vias().is_empty(),
            "{radius_m} m, {turn_deg} deg: {:?}",
            w.notes()
        );
    }
}

/// A map of the grey arc above with a vertex at any one of its grey via
/// points (vision reports an arc once, somewhere along it), or with none,
/// is correct.
#[test]
fn a_map_with_one_vertex_anywhere_on_a_grey_arc_is_correct() {
    let w = arc_world(5.0, 90.0);
    let grey = w.grey_vias();
    assert!(grey.len() >= 2, "{grey:?}");
    let s = score(&GroundTruth::from_world(&w).exact_map(), &w);
    assert!(s.correct, "without: {:?}", s.reasons);
    for g in &grey {
        let one = GroundTruth::every_crossing(&w.with_vias_as_crossings(&[*g]));
        let s = score(&one.exact_map(), &w);
        assert!(s.correct, "a vertex at via {}: {:?}", g.via, s.reasons);
    }
}
