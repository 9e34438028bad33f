//! Loader rules (one bad document each), geometry by hand, shipped worlds.

use super::*;
use crate::geometry::azimuth_diff_deg;

/// A 12 m square A(0,0) B(12,0) C(12,12) D(0,12), base A, start A->B.
const SQUARE: &str = r##"
format = "vtm-world/1"
name = "square"

[[crossing]]
id = "A"
at = [0.0, 0.0]

[[crossing]]
id = "B"
at = [12.0, 0.0]

[[crossing]]
id = "C"
at = [12.0, 12.0]

[[crossing]]
id = "D"
at = [0.0, 12.0]

[[path]]
between = ["A", "B"]

[[path]]
between = ["B", "C"]
width_m = 2.0

[[path]]
between = ["C", "D"]

[[path]]
between = ["D", "A"]

[base]
crossing = "A"
color = "#1020f0"

[start]
from = "A"
toward = "B"
fraction = 0.25
"##;

fn err_of(text: &str) -> WorldError {
    World::from_toml_str(text).expect_err("document must be rejected")
}

fn replace(text: &str, from: &str, to: &str) -> String {
    assert!(text.contains(from), "test fixture lacks {from:?}");
    text.replacen(from, to, 1)
}

fn line_of(text: &str, needle: &str, nth: usize) -> usize {
    text.lines()
        .enumerate()
        .filter(|(_, l)| l.trim() == needle)
        .nth(nth)
        .map(|(i, _)| i + 1)
        .unwrap()
}

#[test]
fn square_loads_with_hand_computed_geometry() {
    let w = World::from_toml_str(SQUARE).unwrap();
    assert_eq!(w.name, "square");
    assert_eq!(w.crossings.len(), 4);
    assert_eq!(w.paths.len(), 4);
    assert_eq!(w.paths[0].width_m, DEFAULT_WIDTH_M);
    assert_eq!(w.paths[1].width_m, 2.0);
    assert!((w.paths[0].length_m - 12.0).abs() < 1e-12);
    assert_eq!(w.base.color_rgb, [0x10, 0x20, 0xf0]);
    assert_eq!(w.base.radius_m, DEFAULT_BASE_RADIUS_M);
    assert_eq!(w.crossing_index("C"), Some(2));
    assert_eq!(w.crossing_index("Z"), None);

    // Exits of A: north to D (0 deg), east to B (90 deg), sorted.
    let ex = w.exits(0);
    assert_eq!(ex.len(), 2);
    assert!((ex[0].azimuth_deg - 0.0).abs() < 1e-9 && ex[0].to == 3);
    assert!((ex[1].azimuth_deg - 90.0).abs() < 1e-9 && ex[1].to == 1);
    // Back azimuths: from D the path to A leads south; from B it leads west.
    assert!((ex[0].back_azimuth_deg - 180.0).abs() < 1e-9);
    assert!((ex[1].back_azimuth_deg - 270.0).abs() < 1e-9);
    assert!((ex[1].length_m - 12.0).abs() < 1e-12);

    // Start 3 m from A toward B, facing east.
    let s = w.start_pose();
    assert!((s.east_m - 3.0).abs() < 1e-12 && s.north_m.abs() < 1e-12);
    assert!((s.azimuth_deg() - 90.0).abs() < 1e-9);

    // point_along from the b end runs backwards.
    let (p, yaw) = w.point_along(0, 1, 2.0);
    assert!((p - Vector2::new(10.0, 0.0)).norm() < 1e-12);
    assert!((crate::geometry::yaw_to_azimuth(yaw) - 270.0).abs() < 1e-9);
    // Clamped beyond the end.
    let (p, _) = w.point_along(0, 0, 99.0);
    assert!((p - Vector2::new(12.0, 0.0)).norm() < 1e-12);

    // Surfaces.
    assert_eq!(w.surface_at(Vector2::new(0.1, 0.1)), Surface::BaseMarker);
    assert_eq!(w.surface_at(Vector2::new(6.0, 0.7)), Surface::Path); // half width 0.75
    assert_eq!(w.surface_at(Vector2::new(6.0, 0.8)), Surface::Grass);
    assert_eq!(w.surface_at(Vector2::new(12.95, 6.0)), Surface::Path); // width 2
    assert_eq!(w.surface_at(Vector2::new(6.0, 6.0)), Surface::Grass);
    // Crossing disc at C: 0.75 * 2.0 = 1.5 m.
    assert!((w.crossing_radius_m(2) - 1.5).abs() < 1e-12);
    assert_eq!(w.surface_at(Vector2::new(11.0, 11.0)), Surface::Path);

    let (i, d, s) = w.nearest_path(Vector2::new(5.0, 1.0));
    assert_eq!(i, 0);
    assert!((d - 1.0).abs() < 1e-12 && (s - 5.0).abs() < 1e-12);

    let (lo, hi) = w.bounds();
    assert!((lo - Vector2::new(-BOUNDS_MARGIN_M, -BOUNDS_MARGIN_M)).norm() < 1e-12);
    assert!((hi - Vector2::new(12.0 + BOUNDS_MARGIN_M, 12.0 + BOUNDS_MARGIN_M)).norm() < 1e-12);
    assert_eq!(w.degree(0), 2);
}

#[test]
fn curved_path_exit_uses_point_three_metres_along() {
    // A -> via (3,-2) -> B: the first 3 m run toward the via point, so the exit
    // azimuth is that of A -> (3,-2), not of A -> B (east).
    let text = replace(
        SQUARE,
        "between = [\"A\", \"B\"]\n",
        "between = [\"A\", \"B\"]\nvia = [[3.0, -2.0]]\n",
    );
    let w = World::from_toml_str(&text).unwrap();
    let ex = w.exits(0);
    let to_b = ex.iter().find(|e| e.to == 1).unwrap();
    // Direction A -> (3,-2): azimuth atan2(3, -2).
    let expect = wrap_deg(3f64.atan2(-2.0).to_degrees());
    assert!(
        (to_b.azimuth_deg - expect).abs() < 1e-9,
        "{}",
        to_b.azimuth_deg
    );
    // From B the path first runs toward (3,-2).
    let back = wrap_deg((3.0f64 - 12.0).atan2(-2.0).to_degrees());
    assert!(azimuth_diff_deg(to_b.back_azimuth_deg, back).abs() < 1e-9);
    let len = 13f64.sqrt() + (81.0f64 + 4.0).sqrt();
    assert!((w.paths[0].length_m - len).abs() < 1e-9);
    // Travel yaw at a via point going forward is along the next segment.
    let (p, yaw) = w.point_along(0, 0, 13f64.sqrt());
    assert!((p - Vector2::new(3.0, -2.0)).norm() < 1e-9);
    let d = Vector2::new(9.0f64, 2.0).normalize();
    assert!((yaw - d.y.atan2(d.x)).abs() < 1e-9);
}

#[test]
fn two_paths_between_the_same_pair_are_allowed() {
    let text = replace(
        SQUARE,
        "[base]",
        "[[path]]\nbetween = [\"B\", \"A\"]\nvia = [[8.0, -4.0], [4.0, -4.0]]\n\n[base]",
    );
    let w = World::from_toml_str(&text).unwrap();
    assert_eq!(w.paths.len(), 5);
    let ex = w.exits(0);
    assert_eq!(ex.len(), 3);
    assert!((ex[2].azimuth_deg - 135.0).abs() < 1e-9 && ex[2].to == 1);
    assert!((ex[2].back_azimuth_deg - 225.0).abs() < 1e-9);
    assert_eq!(w.exits(1).len(), 3);
}

#[test]
fn rejects_unknown_key_with_line() {
    let text = replace(SQUARE, "width_m = 2.0", "width_m = 2.0\ncolour = 3");
    let e = err_of(&text);
    assert_eq!(e.kind, WorldErrorKind::Syntax);
    assert!(e.message.contains("colour"), "{e}");
    assert_eq!(e.line, Some(line_of(&text, "colour = 3", 0)));
}

#[test]
fn rejects_wrong_format_tag() {
    let e = err_of(&replace(SQUARE, "vtm-world/1", "vtm-world/2"));
    assert_eq!(e.kind, WorldErrorKind::Invalid);
    assert_eq!(e.line, Some(2));
    assert!(e.message.contains("vtm-world/2"));
}

#[test]
fn rejects_unknown_id_in_path() {
    let text = replace(
        SQUARE,
        "between = [\"C\", \"D\"]",
        "between = [\"C\", \"X\"]",
    );
    let e = err_of(&text);
    assert_eq!(e.kind, WorldErrorKind::Invalid);
    assert!(e.message.contains("unknown crossing id \"X\""), "{e}");
    assert_eq!(e.line, Some(line_of(&text, "[[path]]", 2)));
    assert!(e.item.as_deref().unwrap().contains("path #3"));
}

#[test]
fn rejects_bad_id_characters() {
    let e = err_of(&replace(SQUARE, "id = \"D\"", "id = \"D 1\""));
    assert!(e.message.contains("letters, digits"), "{e}");
}

#[test]
fn rejects_duplicate_id() {
    let text = replace(SQUARE, "id = \"D\"", "id = \"B\"");
    let e = err_of(&text);
    assert!(e.message.contains("duplicate id"), "{e}");
    assert_eq!(e.line, Some(line_of(&text, "[[crossing]]", 3)));
    assert_eq!(e.item.as_deref(), Some("crossing \"B\""));
}

/// A lollipop drawn as one path back to the crossing it left is refused,
/// naming the line and saying how to draw it instead.
#[test]
fn rejects_path_to_itself() {
    let text = replace(
        SQUARE,
        "between = [\"C\", \"D\"]",
        "between = [\"C\", \"C\"]",
    );
    let e = err_of(&text);
    assert!(e.message.contains("two different crossings"), "{e}");
    assert!(
        e.message.contains("two paths through a crossing on it"),
        "{e}"
    );
    assert_eq!(e.line, Some(line_of(&text, "[[path]]", 2)));
}

#[test]
fn rejects_between_of_wrong_length() {
    let e = err_of(&replace(
        SQUARE,
        "between = [\"C\", \"D\"]",
        "between = [\"C\"]",
    ));
    assert!(e.message.contains("exactly two"), "{e}");
}

#[test]
fn rejects_crossing_with_no_path() {
    let text = replace(
        SQUARE,
        "[[path]]",
        "[[crossing]]\nid = \"E\"\nat = [30.0, 30.0]\n\n[[path]]",
    );
    let e = err_of(&text);
    assert!(e.message.contains("no path leads"), "{e}");
    assert_eq!(e.item.as_deref(), Some("crossing \"E\""));
    assert_eq!(e.line, Some(line_of(&text, "[[crossing]]", 4)));
}

#[test]
fn rejects_short_path() {
    // Move B to 7 m east: A-B is 7 m long.
    let text = replace(SQUARE, "at = [12.0, 0.0]", "at = [7.0, 0.0]");
    let e = err_of(&text);
    assert!(e.message.contains("shorter than 8"), "{e}");
    assert_eq!(e.line, Some(line_of(&text, "[[path]]", 0)));
}

#[test]
fn rejects_exits_closer_than_40_degrees() {
    // A second A-C path leaving A at 30 deg from the A-D path (north).
    let text = replace(
        SQUARE,
        "[base]",
        "[[path]]\nbetween = [\"A\", \"C\"]\nvia = [[3.0, 5.196]]\n\n[base]",
    );
    let e = err_of(&text);
    assert!(e.message.contains("degrees apart"), "{e}");
    assert_eq!(e.item.as_deref(), Some("crossing \"A\""));
    assert_eq!(e.line, Some(line_of(&text, "[[crossing]]", 0)));
}

#[test]
fn rejects_paths_crossing_away_from_crossings() {
    // Diagonals A-C and B-D cross at (6, 6).
    let text = replace(
        SQUARE,
        "[base]",
        "[[path]]\nbetween = [\"A\", \"C\"]\n\n[[path]]\nbetween = [\"B\", \"D\"]\n\n[base]",
    );
    let e = err_of(&text);
    assert!(e.message.contains("crosses or touches"), "{e}");
    assert!(e.item.as_deref().unwrap().contains("A-C"), "{e}");
    assert_eq!(e.line, Some(line_of(&text, "[[path]]", 4)));
}

#[test]
fn rejects_path_through_a_crossing_it_does_not_join() {
    // E sits on the straight A-B path.
    let text = replace(
        SQUARE,
        "[[path]]",
        "[[crossing]]\nid = \"E\"\nat = [6.0, 0.5]\n\n[[crossing]]\nid = \"F\"\nat = [6.0, -12.0]\n\n[[path]]\nbetween = [\"E\", \"F\"]\n\n[[path]]",
    );
    let e = err_of(&text);
    assert!(
        e.message.contains("does not join") || e.message.contains("crosses or touches"),
        "{e}"
    );
}

#[test]
fn rejects_disconnected_network() {
    let text = replace(
        SQUARE,
        "[[path]]",
        "[[crossing]]\nid = \"E\"\nat = [40.0, 0.0]\n\n[[crossing]]\nid = \"F\"\nat = [52.0, 0.0]\n\n[[path]]\nbetween = [\"E\", \"F\"]\n\n[[path]]",
    );
    let e = err_of(&text);
    assert!(e.message.contains("not connected"), "{e}");
    assert_eq!(e.item.as_deref(), Some("crossing \"E\""));
}

#[test]
fn rejects_missing_or_unknown_base() {
    let no_base = replace(
        SQUARE,
        "[base]\ncrossing = \"A\"\ncolor = \"#1020f0\"\n",
        "",
    );
    assert!(err_of(&no_base).message.contains("missing [base]"));
    let text = replace(SQUARE, "crossing = \"A\"", "crossing = \"Q\"");
    let e = err_of(&text);
    assert!(e.message.contains("\"Q\" does not exist"), "{e}");
    assert_eq!(e.line, Some(line_of(&text, "[base]", 0)));
    assert!(err_of(&replace(SQUARE, "#1020f0", "blue"))
        .message
        .contains("#rrggbb"));
    let big = replace(SQUARE, "color = \"#1020f0\"", "radius_m = 9.0");
    assert!(err_of(&big).message.contains("radius_m"));
}

#[test]
fn rejects_missing_or_unknown_start() {
    let no_start = replace(
        SQUARE,
        "[start]\nfrom = \"A\"\ntoward = \"B\"\nfraction = 0.25\n",
        "",
    );
    assert!(err_of(&no_start).message.contains("missing [start]"));
    let e = err_of(&replace(SQUARE, "toward = \"B\"", "toward = \"Z\""));
    assert!(e.message.contains("\"Z\" does not exist"), "{e}");
    // A and C are not joined by a path.
    let e = err_of(&replace(SQUARE, "toward = \"B\"", "toward = \"C\""));
    assert!(e.message.contains("no path joins"), "{e}");
}

#[test]
fn rejects_width_out_of_range() {
    for w in ["0.7", "4.5", "nan"] {
        let e = err_of(&replace(SQUARE, "width_m = 2.0", &format!("width_m = {w}")));
        assert!(e.message.contains("width_m"), "{w}: {e}");
    }
    assert!(World::from_toml_str(&replace(SQUARE, "width_m = 2.0", "width_m = 4.0")).is_ok());
    assert!(World::from_toml_str(&replace(SQUARE, "width_m = 2.0", "width_m = 0.8")).is_ok());
}

#[test]
fn rejects_fraction_out_of_range() {
    for f in ["0.0", "1.0", "1.5", "-0.2"] {
        let e = err_of(&replace(
            SQUARE,
            "fraction = 0.25",
            &format!("fraction = {f}"),
        ));
        assert!(e.message.contains("fraction"), "{f}: {e}");
    }
}

#[test]
fn syntax_errors_and_io_errors_name_the_place() {
    let e = err_of("format = \"vtm-world/1\"\nname = \n");
    assert_eq!(e.kind, WorldErrorKind::Syntax);
    assert_eq!(e.line, Some(2));
    let e = World::load(Path::new("/nonexistent/w.toml")).unwrap_err();
    assert_eq!(e.kind, WorldErrorKind::Io);
    assert!(e.to_string().starts_with("/nonexistent/w.toml: "), "{e}");
    // Garbage never panics.
    for junk in [
        "",
        "\u{0}\u{1}",
        "[[path]]\nbetween = 3",
        "format = 1",
        "[[crossing]]\nat=[1]",
    ] {
        assert!(World::from_toml_str(junk).is_err());
    }
}

fn shipped() -> Vec<(String, World)> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../worlds");
    let mut out = Vec::new();
    for entry in std::fs::read_dir(&dir).unwrap() {
        let p = entry.unwrap().path();
        if p.extension().is_some_and(|e| e == "toml") {
            let w = World::load(&p).unwrap_or_else(|e| panic!("{e}"));
            out.push((p.file_stem().unwrap().to_string_lossy().into_owned(), w));
        }
    }
    out.sort_by(|a, b| a.0.cmp(&b.0));
    out
}

/// Number of independent cycles (edges - vertices + 1 for a connected graph)
/// and of independent cycles avoiding the base crossing.
fn cycles(w: &World) -> (usize, usize) {
    let all = w.paths.len() + 1 - w.crossings.len();
    // Without the base vertex and its edges: components via union-find.
    let n = w.crossings.len();
    let mut parent: Vec<usize> = (0..n).collect();
    fn find(p: &mut [usize], x: usize) -> usize {
        let mut x = x;
        while p[x] != x {
            p[x] = p[p[x]];
            x = p[x];
        }
        x
    }
    let mut edges = 0;
    for p in &w.paths {
        if p.a == w.base.crossing || p.b == w.base.crossing {
            continue;
        }
        edges += 1;
        let (x, y) = (find(&mut parent, p.a), find(&mut parent, p.b));
        if x != y {
            parent[x] = y;
        }
    }
    let comps = (0..n)
        .filter(|&c| c != w.base.crossing)
        .filter(|&c| find(&mut parent, c) == c)
        .count();
    (all, edges + comps - (n - 1))
}

#[test]
fn shipped_worlds_load_and_meet_the_design_rules() {
    let worlds = shipped();
    let names: Vec<&str> = worlds.iter().map(|(n, _)| n.as_str()).collect();
    for need in ["default", "large", "middle", "minimal", "rosarium", "small"] {
        assert!(
            names.contains(&need),
            "worlds/{need}.toml missing: {names:?}"
        );
    }
    for (name, w) in &worlds {
        let expect = match name.as_str() {
            "minimal" | "rosarium" => Some(4),
            "small" => Some(5),
            "middle" => Some(8),
            "large" => Some(14),
            _ => None,
        };
        if let Some(n) = expect {
            assert_eq!(w.crossings.len(), n, "{name}");
        }
        for (i, p) in w.paths.iter().enumerate() {
            assert!(
                (10.0..=30.0).contains(&p.length_m),
                "{name} path {i} length {}",
                p.length_m
            );
            assert!((1.2..=2.0).contains(&p.width_m), "{name} path {i}");
            for s in p.points.windows(2) {
                assert!(
                    (s[1] - s[0]).norm() >= 4.9,
                    "{name} path {i} has a short segment"
                );
            }
        }
        for c in 0..w.crossings.len() {
            let ex = w.exits(c);
            for k in 0..ex.len() {
                if ex.len() < 2 {
                    break;
                }
                let gap = wrap_deg(ex[(k + 1) % ex.len()].azimuth_deg - ex[k].azimuth_deg);
                assert!(
                    gap >= 50.0,
                    "{name} crossing {} gap {gap}",
                    w.crossings[c].id
                );
            }
        }
        let (all, off_base) = cycles(w);
        if name == "rosarium" {
            assert_eq!((all, w.paths.len()), (1, 4), "rosarium is a cycle of four");
            continue;
        }
        assert!(all >= 1, "{name} has no loop");
        let dead_ends = (0..w.crossings.len()).filter(|&c| w.degree(c) == 1).count();
        let curved = w.paths.iter().filter(|p| p.points.len() > 2).count();
        if name != "minimal" {
            assert!(off_base >= 1, "{name}: no loop avoiding the base");
            assert!(dead_ends >= 1, "{name}: no dead end");
        }
        assert!(curved >= 1, "{name}: no curved path");
        if matches!(name.as_str(), "middle" | "large") {
            assert!(
                off_base >= 2,
                "{name}: fewer than two loops avoiding the base"
            );
            assert!(dead_ends >= 2, "{name}: fewer than two dead ends");
        }
    }
}

/// Vision sees a few metres to each side: shipped paths keep their distance.
#[test]
fn shipped_paths_keep_clear_of_each_other() {
    for (name, w) in shipped() {
        for (i, p) in w.paths.iter().enumerate() {
            for (j, q) in w.paths.iter().enumerate() {
                if i == j {
                    continue;
                }
                let shared: Vec<usize> = [p.a, p.b]
                    .into_iter()
                    .filter(|c| *c == q.a || *c == q.b)
                    .collect();
                // Sample path i every 0.25 m.
                let n = (p.length_m / 0.25) as usize;
                for k in 0..=n {
                    let (pt, _) = w.point_along(i, p.a, k as f64 * 0.25);
                    let near_shared = shared
                        .iter()
                        .any(|&c| (pt - w.crossings[c].at).norm() < 7.0);
                    if near_shared {
                        continue;
                    }
                    let d = polyline_distance(&q.points, pt).0;
                    assert!(
                        d >= 4.0,
                        "{name}: path {} passes {d:.2} m from path {}",
                        w.path_item(i),
                        w.path_item(j)
                    );
                }
            }
        }
    }
}
