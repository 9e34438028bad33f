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
    let back = vertex(&mut g, [-9.0, -0.5], &[(36.0, Some(1))]);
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
    let to = |az: f64| g.v[u].slots[g.slot_near(u, az, 5.0).unwrap()].to;
    assert_eq!(
        (to(275.0), to(311.0)),
        (Some(v), None),
        "{:#?}",
        g.v[u].slots
    );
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
        &[(77.7, None), (181.4, Some(1)), (272.8, None), (358.1, None)],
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
    let to_b: Vec<f64> = g.v[a]
        .slots
        .iter()
        .filter(|s| s.to == Some(b))
        .map(|s| s.azimuth_deg)
        .collect();
    assert_eq!(to_b.len(), 1, "{:#?}", g.v[a].slots);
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
        &[(270.0, None), (90.0, None), (0.0, Some(2))],
    );
    let c = vertex(&mut g, [15.0, 15.0], &[(180.0, Some(x))]);
    let mut m = Metric::new(MetricConfig {
        relax: false,
        ..MetricConfig::default()
    });
    let r = report(9, &[90.0], Some(270.0), [30.0, 0.0]);
    let b = m.arrive(&mut g, leg(a, 90.0, [0.0, 0.0]), &r, 30.0).vertex;
    assert!(![a, x, c].contains(&b), "a new vertex: {g:#?}");
    let to = |v: usize, az: f64| g.v[v].slots[g.slot_near(v, az, 15.0).unwrap()].to;
    assert_eq!(to(a, 90.0), Some(x), "{:#?}", g.v[a].slots);
    assert_eq!(to(x, 90.0), Some(b), "{:#?}", g.v[x].slots);
    assert_eq!(to(b, 270.0), Some(x), "{:#?}", g.v[b].slots);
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
    let b = vertex(&mut g, [43.9, 8.9], &[(88.0, Some(1))]);
    let c = vertex(
        &mut g,
        [57.9, 10.0],
        &[(116.0, Some(2)), (341.0, None), (270.0, Some(b))],
    );
    let d = vertex(
        &mut g,
        [75.3, 12.0],
        &[(211.0, Some(3)), (262.0, Some(c)), (328.0, None)],
    );
    let e = vertex(&mut g, [66.8, 0.0], &[(319.0, None), (35.0, Some(d))]);
    assert_eq!((b, c, d, e), (0, 1, 2, 3));
    g.v[c].slots[0].through = true;
    g.v[d].slots[1].through = true;
    let mut m = Metric::new(MetricConfig::default());
    let leg = leg(e, 319.0, [66.8, 0.0]);
    let r = report(36, &[85.0, 267.0, 338.0], Some(137.0), [58.0, 9.3]);
    let placed = m.arrive(&mut g, leg, &r, 13.0);
    assert_eq!(placed.vertex, c, "{g:#?}");
    let to = |v: usize, az: f64| g.v[v].slots[g.slot_near(v, az, 15.0).unwrap()].to;
    assert_eq!(to(c, 137.0), Some(e), "{:#?}", g.v[c].slots);
    assert_eq!(to(e, 319.0), Some(c), "{:#?}", g.v[e].slots);
    assert_eq!(to(d, 262.0), None, "the guess undone: {:#?}", g.v[d].slots);
    assert_eq!(to(c, 85.0), None, "{:#?}", g.v[c].slots);
    // A link that was measured is not a guess: the same leg is refused.
    let mut g2 = Graph::default();
    let b = vertex(&mut g2, [43.9, 8.9], &[(88.0, Some(1))]);
    vertex(
        &mut g2,
        [57.9, 10.0],
        &[(116.0, Some(2)), (341.0, None), (270.0, Some(b))],
    );
    vertex(
        &mut g2,
        [75.3, 12.0],
        &[(211.0, Some(3)), (262.0, Some(1)), (328.0, None)],
    );
    vertex(&mut g2, [66.8, 0.0], &[(319.0, None), (35.0, Some(2))]);
    m.arrive(&mut g2, leg, &r, 13.0);
    assert_eq!(g2.v[2].slots[1].to, Some(1), "{:#?}", g2.v[2].slots);
    assert_eq!(
        g2.v[3].slots[0].to, None,
        "driven again: {:#?}",
        g2.v[3].slots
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
            &[(172.0, None), (330.0, Some(1)), (75.0, None)],
        );
        let b = vertex(&mut g, [-2.4, -42.9], &[(151.0, None), (80.0, Some(0))]);
        (g, a, b)
    };
    let (mut g, a, b) = edge();
    g.v[a].slots[1].measure([-19.1, 10.4]);
    g.v[b].slots[1].measure([19.1, -10.4]);
    let mut m = Metric::new(MetricConfig {
        relax: false,
        ..MetricConfig::default()
    });
    let r = report(31, &[161.0], Some(262.0), [10.8, -40.9]);
    let x = m
        .arrive(&mut g, leg(b, 80.0, [-2.4, -42.9]), &r, 13.6)
        .vertex;
    assert_eq!(x, 2, "a new vertex: {g:#?}");
    let to = |g: &Graph, v: usize, az: f64| g.v[v].slots[g.slot_near(v, az, 15.0).unwrap()].to;
    assert_eq!(to(&g, b, 80.0), Some(x), "{:#?}", g.v[b].slots);
    assert_eq!(to(&g, x, 262.0), Some(b), "{:#?}", g.v[x].slots);
    assert_eq!(to(&g, x, 161.0), Some(a), "{:#?}", g.v[x].slots);
    assert_eq!(to(&g, a, 330.0), Some(x), "{:#?}", g.v[a].slots);
    assert_eq!(g.missed_found, 1, "X was driven through unreported");
    // The link on to A is inferred, not measured: a measured leg that
    // contradicts it undoes it.
    let on = &g.v[x].slots[g.slot_near(x, 161.0, 15.0).unwrap()];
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
    assert_eq!(to(&g, a, 330.0), Some(b), "{:#?}", g.v[a].slots);
    assert_eq!(to(&g, x, 100.0), None, "{:#?}", g.v[x].slots);
    assert_eq!(g.missed_found, 0);
}
