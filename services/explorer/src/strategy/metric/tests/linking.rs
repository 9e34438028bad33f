//! Legs linked: by the exit really left, along a known edge, through
//! missed crossings, guesses undone and edges split.

use super::*;

/// Recorded from the real vision on a held-out generated lattice
/// (issue 13, `gen-lattice-40-s5` seed 1, reports 6 and 7): sent to
/// the exit at 311 degrees of a crossing with exits at 30, 275 and 311
/// (the last one truly at 328), vision followed the path at 275 and
/// arrived 15 m due west. The leg left by the exit at 275: linking it
/// to the one at 311 made an edge to the wrong crossing.
#[test]
fn a_leg_that_left_by_the_neighbouring_exit_is_linked_to_it() {
    let mut g = Graph::default();
    let back = vertex(&mut g, [-9.0, -0.5], &[(36.0, Some(id(1)))]);
    let u = vertex(
        &mut g,
        [-1.6, 12.1],
        &[
            (30.0, None),
            (275.0, None),
            (311.0, None),
            (212.0, Some(back)),
        ],
    );
    let mut m = Metric::new(MetricConfig::default());
    let leg = leg(u, 311.0, [-1.6, 12.12]);
    let r = report(
        8,
        &[36.1, 152.6, 203.9, 263.5, 333.6],
        Some(95.6),
        [-16.71, 13.52],
    );
    let v = m.arrive(&mut g, leg, &r, 15.2).vertex;
    assert!(v > u, "a new vertex");
    let to = |az: f64| g[u].slots[g.slot_near(u, az, 5.0).unwrap()].to;
    assert_eq!((to(275.0), to(311.0)), (Some(v), None), "{:#?}", g[u].slots);
}

/// Recorded from the real vision on a held-out generated lattice
/// (issue 13, `gen-lattice-50-s5` seed 1, reports 96, 97, 113 and 114
/// of its trace): crossing A (true exits near 217, 269, 319 degrees)
/// was reported 2.1 m short of its centre as 78, 181, 358 and the way
/// in 273; the robot drove out "at 181" and reached B, whose way in
/// (35) says the path leaves A at about 215. Later the robot drove
/// that edge back from B and saw the way in at A at 217. The edge's
/// slot at A moves toward it (before: 217 was 35.4 degrees from 181,
/// outside the matching tolerance, became a second slot to B that was
/// fused away, and the map kept the edge 35 degrees off, asserted).
#[test]
fn the_way_in_along_a_known_edge_corrects_that_edge_at_its_end() {
    let mut g = Graph::default();
    let a = vertex(
        &mut g,
        [47.9, 34.0],
        &[
            (77.7, None),
            (181.4, Some(id(1))),
            (272.8, None),
            (358.1, None),
        ],
    );
    let b = vertex(
        &mut g,
        [41.0, 21.4],
        &[(149.9, None), (212.7, None), (269.3, None), (35.1, Some(a))],
    );
    let mut m = Metric::new(MetricConfig::default());
    let leg = leg(b, 36.5, [41.1, 21.2]);
    let r = report(114, &[268.9, 319.3], Some(216.8), [49.9, 33.6]);
    let placed = m.arrive(&mut g, leg, &r, 13.0);
    assert_eq!(placed.vertex, a, "{g:#?}");
    let to_b: Vec<f64> = g[a]
        .slots
        .iter()
        .filter(|s| s.to == Some(b))
        .map(|s| s.azimuth_deg)
        .collect();
    assert_eq!(to_b.len(), 1, "{:#?}", g[a].slots);
    // Within the scorer's tolerance (20 degrees) of the true exit.
    assert!(
        azimuth_diff_deg(to_b[0], 217.0).abs() < 20.0,
        "the edge to B leaves A at {:.1}",
        to_b[0]
    );
}

/// A leg that passed a known crossing unreported is linked through it,
/// and the map counts the missed crossing (the evidence that gates
/// `verify_long_legs_after`).
#[test]
fn a_leg_through_a_known_crossing_is_linked_through_it_and_counted() {
    let mut g = Graph::default();
    let a = vertex(&mut g, [0.0, 0.0], &[(90.0, None)]);
    let x = vertex(
        &mut g,
        [15.0, 0.0],
        &[(270.0, None), (90.0, None), (0.0, Some(id(2)))],
    );
    let c = vertex(&mut g, [15.0, 15.0], &[(180.0, Some(x))]);
    let mut m = Metric::new(MetricConfig {
        relax: false,
        ..MetricConfig::default()
    });
    let r = report(9, &[90.0], Some(270.0), [30.0, 0.0]);
    let b = m.arrive(&mut g, leg(a, 90.0, [0.0, 0.0]), &r, 30.0).vertex;
    assert!(![a, x, c].contains(&b), "a new vertex: {g:#?}");
    let to = |v: VertexId, az: f64| g[v].slots[g.slot_near(v, az, 15.0).unwrap()].to;
    assert_eq!(to(a, 90.0), Some(x), "{:#?}", g[a].slots);
    assert_eq!(to(x, 90.0), Some(b), "{:#?}", g[x].slots);
    assert_eq!(to(b, 270.0), Some(x), "{:#?}", g[b].slots);
    assert_eq!(g.missed_found, 1);
}

/// Recorded from the real vision on a generated network with 2% missed
/// crossings (issue 13, `gen-random-20-s4` seed 2, reports 14, 19 and
/// 36): crossing C (true exits 85, 137, 267, 338) was first reported
/// with 116, 341 and the way in 270 (two exits seen as one). Later a
/// leg from D drove through C unreported and was linked through it by
/// C's exit nearest its bearing, 116. Then a leg from E arrived at C by
/// 137: that exit is E's, measured, and pointing both ways; the guess
/// is undone at both ends (before: E's leg was refused, linked one way
/// after the second try, and the map made a false closure).
#[test]
fn a_through_link_a_measured_leg_contradicts_is_undone() {
    let mut g = Graph::default();
    let b = vertex(&mut g, [43.9, 8.9], &[(88.0, Some(id(1)))]);
    let c = vertex(
        &mut g,
        [57.9, 10.0],
        &[(116.0, Some(id(2))), (341.0, None), (270.0, Some(b))],
    );
    let d = vertex(
        &mut g,
        [75.3, 12.0],
        &[(211.0, Some(id(3))), (262.0, Some(c)), (328.0, None)],
    );
    let e = vertex(&mut g, [66.8, 0.0], &[(319.0, None), (35.0, Some(d))]);
    assert_eq!((b, c, d, e), (id(0), id(1), id(2), id(3)));
    g[c].slots[slot(0)].through = true;
    g[d].slots[slot(1)].through = true;
    let mut m = Metric::new(MetricConfig::default());
    let leg = leg(e, 319.0, [66.8, 0.0]);
    let r = report(36, &[85.0, 267.0, 338.0], Some(137.0), [58.0, 9.3]);
    let placed = m.arrive(&mut g, leg, &r, 13.0);
    assert_eq!(placed.vertex, c, "{g:#?}");
    let to = |v: VertexId, az: f64| g[v].slots[g.slot_near(v, az, 15.0).unwrap()].to;
    assert_eq!(to(c, 137.0), Some(e), "{:#?}", g[c].slots);
    assert_eq!(to(e, 319.0), Some(c), "{:#?}", g[e].slots);
    assert_eq!(to(d, 262.0), None, "the guess undone: {:#?}", g[d].slots);
    assert_eq!(to(c, 85.0), None, "{:#?}", g[c].slots);
    // A link that was measured is not a guess: the same leg is refused.
    let mut g2 = Graph::default();
    let b = vertex(&mut g2, [43.9, 8.9], &[(88.0, Some(id(1)))]);
    vertex(
        &mut g2,
        [57.9, 10.0],
        &[(116.0, Some(id(2))), (341.0, None), (270.0, Some(b))],
    );
    vertex(
        &mut g2,
        [75.3, 12.0],
        &[(211.0, Some(id(3))), (262.0, Some(id(1))), (328.0, None)],
    );
    vertex(&mut g2, [66.8, 0.0], &[(319.0, None), (35.0, Some(id(2)))]);
    m.arrive(&mut g2, leg, &r, 13.0);
    assert_eq!(
        g2[id(2)].slots[slot(1)].to,
        Some(id(1)),
        "{:#?}",
        g2[id(2)].slots
    );
    assert_eq!(
        g2[id(3)].slots[slot(0)].to,
        None,
        "driven again: {:#?}",
        g2[id(3)].slots
    );
}

/// Recorded from the real vision on a generated tree with 2% missed
/// crossings (issue 13, `gen-tree-50-s4` seed 2, reports 18-31): the
/// leg from A (exits 172, 330, 75) by 330 drove through a corridor
/// crossing X unreported and was linked to B (exits 151, 80) 21.8 m
/// away. The next leg from B along that edge found X 13.5 m on, its
/// way in (262) pointing back at B and its other exit (161) on at A,
/// 5.4 m off the straight line from A to B (the path bends 80 degrees
/// at X). The edge is split at X (before: the leg was left unlinked,
/// the map fell into two parts and the run never ended).
#[test]
fn a_crossing_found_along_a_known_edge_splits_it_where_the_path_bends() {
    // A and B, the edge between them recorded by the leg through X.
    let edge = || {
        let mut g = Graph::default();
        let a = vertex(
            &mut g,
            [16.7, -53.3],
            &[(172.0, None), (330.0, Some(id(1))), (75.0, None)],
        );
        let b = vertex(&mut g, [-2.4, -42.9], &[(151.0, None), (80.0, Some(id(0)))]);
        (g, a, b)
    };
    let (mut g, a, b) = edge();
    g[a].slots[slot(1)].measure([-19.1, 10.4]);
    g[b].slots[slot(1)].measure([19.1, -10.4]);
    let mut m = Metric::new(MetricConfig {
        relax: false,
        ..MetricConfig::default()
    });
    let r = report(31, &[161.0], Some(262.0), [10.8, -40.9]);
    let x = m
        .arrive(&mut g, leg(b, 80.0, [-2.4, -42.9]), &r, 13.6)
        .vertex;
    assert_eq!(x, id(2), "a new vertex: {g:#?}");
    let to = |g: &Graph, v: VertexId, az: f64| g[v].slots[g.slot_near(v, az, 15.0).unwrap()].to;
    assert_eq!(to(&g, b, 80.0), Some(x), "{:#?}", g[b].slots);
    assert_eq!(to(&g, x, 262.0), Some(b), "{:#?}", g[x].slots);
    assert_eq!(to(&g, x, 161.0), Some(a), "{:#?}", g[x].slots);
    assert_eq!(to(&g, a, 330.0), Some(x), "{:#?}", g[a].slots);
    assert_eq!(g.missed_found, 1, "X was driven through unreported");
    // The link on to A is inferred, not measured: a measured leg that
    // contradicts it undoes it.
    let on = &g[x].slots[g.slot_near(x, 161.0, 15.0).unwrap()];
    assert!(on.through, "{on:?}");
    // It carries the rest of the edge's measured displacement, so that
    // the loops the edge closed stay closed.
    let d = on.delta_m.expect("the rest of the edge");
    assert!(
        (d[0] - 5.9).abs() < 1e-9 && (d[1] + 12.4).abs() < 1e-9,
        "{d:?}"
    );
    // A new crossing whose other exit does not lead on toward A (64
    // degrees off the bearing) is not on the edge: the edge stays.
    let (mut g, a, b) = edge();
    let r = report(31, &[100.0], Some(262.0), [10.8, -33.0]);
    let x = m
        .arrive(&mut g, leg(b, 80.0, [-2.4, -42.9]), &r, 13.6)
        .vertex;
    assert_eq!(to(&g, a, 330.0), Some(b), "{:#?}", g[a].slots);
    assert_eq!(to(&g, x, 100.0), None, "{:#?}", g[x].slots);
    assert_eq!(g.missed_found, 0);
}

/// Two crossings 20 m apart, C south of D, and a path between them curving
/// round a bed to the east (as `tests/worlds/parallel-bed.toml`): it leaves
/// C at 72 degrees and enters D from 108, 72 degrees off the bearing
/// between them at both ends, and is 33.8 m long. The map has a pace of 2
/// seconds a metre from the legs that fitted. Returns the map, C and D.
pub(super) fn curved_pair() -> (Graph, VertexId, VertexId) {
    let mut g = Graph::default();
    let c = vertex(
        &mut g,
        [40.0, 0.0],
        &[(71.6, None), (0.0, None), (270.0, None)],
    );
    let d = vertex(
        &mut g,
        [40.0, 20.0],
        &[(108.4, None), (180.0, None), (270.0, None)],
    );
    g.pace_s_per_m = vec![2.0; 4];
    (g, c, d)
}

/// A leg out of C by the curved path's exit, timed (`Leg::time_ns`).
pub(super) fn curved_leg(c: VertexId) -> Leg {
    Leg {
        time_ns: 1_000_000_000,
        ..leg(c, 71.6, [40.0, 0.0])
    }
}

/// A report at D entering by `entry`, `metres` of driving after the leg
/// left C at the pace of [`curved_pair`].
pub(super) fn report_at_d<'a>(exits: &'a [f64], entry: f64, metres: f64) -> Report<'a> {
    Report {
        time_ns: 1_000_000_000 + (metres * 2.0 * 1e9) as u64,
        ..report(7, exits, Some(entry), [40.0, 20.0])
    }
}

/// The curved path is linked on its first drive, by its own exits at both
/// ends (before: left unexplored, driven again and linked with a doubt).
#[test]
fn a_curved_leg_is_linked_on_its_first_drive() {
    let (mut g, c, d) = curved_pair();
    let mut m = Metric::new(MetricConfig::default());
    let r = report_at_d(&[180.0, 270.0], 108.4, 33.8);
    let placed = m.arrive(&mut g, curved_leg(c), &r, 20.0);
    assert_eq!(placed.vertex, d, "{g:#?}");
    let k = |v: VertexId, az: f64| g.slot_near(v, az, 5.0).unwrap();
    assert_eq!(g[c].slots[k(c, 71.6)].to, Some(d), "{:#?}", g[c].slots);
    assert_eq!(g[d].slots[k(d, 108.4)].to, Some(c), "{:#?}", g[d].slots);
    assert_eq!(g[c].slots[k(c, 71.6)].suspect, 0);
    assert!(m.doubts(&g).is_empty(), "{:?}", m.doubts(&g));
}

/// Drives the curved path's exit out of C into D, reported with `exits`
/// and the way in `entry` after `metres`, and checks that the leg is left
/// unlinked the first time (the exit stays unexplored, to be driven again).
fn left_unlinked(exits: &[f64], entry: f64, metres: f64) {
    let (mut g, c, d) = curved_pair();
    let mut m = Metric::new(MetricConfig::default());
    let r = report_at_d(exits, entry, metres);
    assert_eq!(m.arrive(&mut g, curved_leg(c), &r, 20.0).vertex, d);
    let s = &g[c].slots[g.slot_near(c, 71.6, 5.0).unwrap()];
    assert_eq!((s.to, s.suspect), (None, 1), "{s:?}");
}

/// The same exits and displacement, but the leg took as long as the two
/// straight paths through the corner where the exits' lines meet (31.6 m
/// out, 31.6 m in): a crossing driven through unreported there.
#[test]
fn a_leg_as_long_as_the_corner_is_not_linked_the_first_time() {
    left_unlinked(&[180.0, 270.0], 108.4, 63.2);
}

/// A leg that drove nearly straight (20.5 m for the 20 m chord) with exits
/// 72 degrees off it: an exit measured wrong, not a curve.
#[test]
fn a_straight_leg_with_exits_far_off_it_is_not_linked_the_first_time() {
    left_unlinked(&[180.0, 270.0], 108.4, 20.5);
}

/// A mis-arrival: the leg, timed as the curve, arrived at a crossing that
/// looks like D from three of its exits, but entered it from 60 degrees,
/// where D has no exit (a look-alike crossing near D, taken for D).
#[test]
fn a_curved_leg_into_a_way_the_crossing_never_showed_is_not_linked() {
    left_unlinked(&[108.4, 180.0, 270.0], 60.0, 33.8);
}
