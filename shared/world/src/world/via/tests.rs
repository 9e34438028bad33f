use super::*;
use crate::contract::VIA_REFUSE_TURN_DEG;
use crate::world::PathSeg;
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
    // points 3 m either side the arc turns by 6 m / radius, within the rule.
    let turn = (VIA_REFUSE_TURN_DEG + 5.0).to_radians();
    let r = 6.0 / (0.9 * VIA_MAX_TURN_DEG.to_radians());
    let n = (r * turn).ceil() as usize;
    let arc: Vec<[f64; 2]> = (0..=n)
        .map(|k| {
            let phi = turn * k as f64 / n as f64;
            [r - r * phi.cos(), r * phi.sin()]
        })
        .collect();
    let end = arc[n];
    let b = [end[0] + 12.0 * turn.sin(), end[1] + 12.0 * turn.cos()];
    let w = world(&arc, b).unwrap();
    assert!(w.sharp_vias().is_empty() && w.notes().is_empty());
    // The curve turns the whole way: B lies where the kink's would.
    let e = w.exits(w.crossing_index("B").unwrap());
    let back = (e[0].azimuth_deg - (turn.to_degrees() + 180.0)).rem_euclid(360.0);
    assert!(back.min(360.0 - back) < 1.0, "{e:?}");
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
/// load, their sharper single-via bows named in their notes.
#[test]
fn tuning_worlds_curve_within_the_rule_and_shipped_worlds_load() {
    for (name, w) in worlds_in("tests/worlds") {
        assert!(w.sharp_vias().is_empty(), "{name}: {:?}", w.sharp_vias());
    }
    for (name, w) in worlds_in("worlds") {
        let noted = w.notes().iter().filter(|n| n.contains("via point")).count();
        assert_eq!(noted, w.sharp_vias().len(), "{name}");
    }
}
