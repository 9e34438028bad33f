//! Arrivals associated with known vertices, and dead ends seen short of a
//! crossing.

use super::*;

/// Recorded from the real vision on a generated garden (issue 13,
/// `gen-garden-20-s1`, reports 18 and 21): one crossing reported from
/// its west side as 95, 167, 338 and the way in 269 degrees, then from
/// the east side as 2, 142, 263 and the way in 97, 0.4 m apart — its
/// paths curve, so two exits moved by 25 degrees. It is the same
/// vertex (before: a second vertex, the map wrong), and its exits stay
/// four.
#[test]
fn a_crossing_seen_from_its_other_side_is_the_same_vertex() {
    let mut g = Graph::default();
    let c3 = vertex(
        &mut g,
        [43.5, 2.7],
        &[
            (95.0, None),
            (167.0, None),
            (338.0, None),
            (269.0, Some(id(1))),
        ],
    );
    let c12 = vertex(
        &mut g,
        [29.9, 4.3],
        &[(111.0, Some(c3)), (268.0, None), (224.0, None)],
    );
    let c2 = vertex(&mut g, [56.0, 1.6], &[(275.0, None), (213.0, None)]);
    assert_eq!((c3, c12), (id(0), id(1)));
    let mut m = Metric::new(MetricConfig::default());
    let leg = leg(c2, 275.0, [56.0, 1.6]);
    let r = report(21, &[2.0, 142.0, 263.0], Some(97.0), [43.9, 2.9]);
    let placed = m.arrive(&mut g, leg, &r, 12.2);
    assert_eq!(placed.vertex, c3, "{g:#?}");
    assert_eq!(g[c3].slots.len(), 4, "{:#?}", g[c3].slots);
    let east = g.slot_near(c3, 97.0, 20.0).expect("the way in");
    assert_eq!(g[c3].slots[east].to, Some(c2));
    assert_eq!(g[c2].slots[slot(0)].to, Some(c3));
}

/// Recorded from the real vision on a generated lattice (issue 13,
/// `gen-lattice-50-s4` seed 2 with the exits ordered by turn and
/// outward, reports 104 and 112): a crossing reported from the west as
/// 79, 192 and the way in 272, then from the east, 0.8 m from it, as
/// 155, 230, 277 and the way in 79. One of its exits showed 38 degrees
/// apart (its path curves), beyond the matching tolerance: three
/// azimuths unpaired. So close, it is the same vertex (before: a second
/// vertex, never merged, and the map wrong); 2.6 m away (beyond 0.3 of
/// the drift gate, 1.9 m) it is not.
#[test]
fn a_crossing_reported_very_close_is_the_same_vertex_with_three_exits_unpaired() {
    for farther in [false, true] {
        let mut g = Graph::default();
        let west = vertex(&mut g, [63.0, 4.3], &[(88.0, Some(id(1))), (275.0, None)]);
        let c = vertex(
            &mut g,
            [78.9, 4.2],
            &[(79.0, None), (192.0, Some(id(2))), (272.0, Some(west))],
        );
        vertex(
            &mut g,
            [71.7, -8.1],
            &[(33.0, Some(c)), (81.0, None), (278.0, None)],
        );
        let east = vertex(&mut g, [92.9, 5.2], &[(266.0, None), (210.0, None)]);
        let mut m = Metric::new(MetricConfig::default());
        let at = if farther { [81.2, 5.5] } else { [79.7, 4.2] };
        let r = report(112, &[155.0, 230.0, 277.0], Some(79.0), at);
        let placed = m.arrive(&mut g, leg(east, 266.0, [92.9, 5.2]), &r, 13.3);
        if farther {
            assert_eq!(placed.vertex, id(4), "{g:#?}");
            continue;
        }
        assert_eq!(placed.vertex, c, "{g:#?}");
        assert_eq!(g[c].slots[slot(0)].to, Some(east), "{:#?}", g[c].slots);
        assert_eq!(g[east].slots[slot(0)].to, Some(c), "{:#?}", g[east].slots);
        assert_eq!(g[c].slots[slot(2)].to, Some(west), "{:#?}", g[c].slots);
    }
}

/// Recorded from the real vision on a generated lattice (issue 13,
/// `gen-lattice-30-s4` seed 3, reports 2, 3 and 10 of its trace): from
/// crossing A (exits 30, 153, 270, 304, the way in 211) the robot drove
/// out at 153 degrees and vision reported a dead end 4.3 m before
/// crossing B (the way in 333). Later B was reached from the west and
/// reported with its five exits (22, 87, 216, 326, the way in 267). B
/// is the dead end's vertex, not a second one (before: two vertices for
/// B, the map wrong and asserted). When A has a second exit toward B,
/// the dead end may be a path of its own and stays.
#[test]
fn a_dead_end_seen_short_of_a_crossing_is_that_crossing() {
    for second_exit in [false, true] {
        let mut g = Graph::default();
        let mut a_slots = vec![
            (30.0, None),
            (153.0, Some(id(1))),
            (270.0, None),
            (304.0, None),
            (211.0, None),
        ];
        if second_exit {
            a_slots.push((175.0, None));
        }
        let a = vertex(&mut g, [-4.0, 33.6], &a_slots);
        let dead = vertex(&mut g, [1.4, 24.7], &[(333.0, Some(a))]);
        let west = vertex(
            &mut g,
            [-12.3, 20.9],
            &[(28.0, None), (82.0, None), (143.0, None), (219.0, None)],
        );
        let mut m = Metric::new(MetricConfig::default());
        let leg = leg(west, 82.0, [-12.3, 20.9]);
        let r = report(10, &[22.0, 87.0, 216.0, 326.0], Some(267.0), [3.1, 20.8]);
        let placed = m.arrive(&mut g, leg, &r, 15.4);
        if second_exit {
            assert_ne!(placed.vertex, dead, "{g:#?}");
            continue;
        }
        assert_eq!(placed.vertex, dead, "{g:#?}");
        let b = &g[dead];
        assert_eq!(b.slots.len(), 5, "{:#?}", b.slots);
        assert!(dist(b.pos, [3.1, 20.8]) < 1.0, "{:?}", b.pos);
        let north = g.slot_near(dead, 326.0, 20.0).expect("the exit to A");
        assert_eq!(g[dead].slots[north].to, Some(a));
        assert_eq!(g[a].slots[slot(1)].to, Some(dead));
        let back = g.slot_near(dead, 267.0, 20.0).expect("the way in");
        assert_eq!(g[dead].slots[back].to, Some(west));
    }
}

/// Recorded from the real vision on a generated lattice (issue 13,
/// `gen-lattice-50-s4` seed 3 with the sharpest turn first, reports 62
/// and 85-86): from crossing A (exits 33, 92, 146, 328, the way in 211)
/// the robot drove out at 328 toward crossing B (16 m on, five exits,
/// 161 unexplored and pointing back at A) and vision reported a dead end
/// (the way in 139) half way, 7.9 m short of B by odometry, beyond the
/// drift gate (5.8 m). It is B, seen short of it (before: a vertex of
/// its own, a loop left open and the map wrong). A dead end 9.5 m short
/// of B stays a vertex of its own.
#[test]
fn a_dead_end_half_way_along_the_way_to_a_known_crossing_is_that_crossing() {
    for too_far in [false, true] {
        let mut g = Graph::default();
        let a = vertex(
            &mut g,
            [63.0, -48.1],
            &[
                (33.0, None),
                (92.0, None),
                (146.0, None),
                (328.0, None),
                (211.0, None),
            ],
        );
        let b = vertex(
            &mut g,
            [55.8, -33.7],
            &[
                (93.0, None),
                (161.0, None),
                (212.0, None),
                (321.0, None),
                (273.0, None),
            ],
        );
        let mut m = Metric::new(MetricConfig::default());
        let at = if too_far {
            [59.5, -42.5]
        } else {
            [58.8, -41.0]
        };
        let r = report(86, &[], Some(139.0), at);
        let placed = m.arrive(&mut g, leg(a, 328.0, [63.0, -48.1]), &r, 8.2);
        if too_far {
            assert_eq!(placed.vertex, id(2), "{g:#?}");
            assert_eq!(g[b].slots[slot(1)].to, None, "{:#?}", g[b].slots);
            continue;
        }
        assert_eq!(placed.vertex, b, "{g:#?}");
        assert!(placed.short_of_m.is_some());
        assert_eq!(g[a].slots[slot(3)].to, Some(b), "{:#?}", g[a].slots);
        assert_eq!(g[b].slots[slot(1)].to, Some(a), "{:#?}", g[b].slots);
    }
}

/// Built from the reports of a generated lattice (issue 13,
/// `gen-lattice-40-s4` seed 1, reports 89-90, a trial exit order): from
/// crossing A (exits reported at 27, 90, 149, 276, 345) the robot drove
/// out at 27 toward crossing B (14.7 m on, five exits, 201 unexplored
/// and pointing back at A) and vision reported a dead end 4 m short of
/// B. An exit of A 37 degrees off the bearing to B, inside the geometry
/// tolerance, is not a second way there; one within the matching
/// tolerance still is. (In that run A's exit had a mean of 334 degrees,
/// outside the tolerance anyway, and the map went wrong because B's
/// exit toward A had been refuted: the test after next.)
#[test]
fn a_dead_end_short_of_a_crossing_beside_an_exit_that_points_past_it_is_that_crossing() {
    for second_way in [false, true] {
        let mut g = Graph::default();
        let a_slots = [
            27.0,
            90.0,
            149.0,
            276.0,
            if second_way { 352.0 } else { 345.0 },
        ];
        let a_slots: Vec<(f64, Option<VertexId>)> = a_slots.iter().map(|&z| (z, None)).collect();
        let a = vertex(&mut g, [50.5, 17.6], &a_slots);
        let b = vertex(
            &mut g,
            [56.0, 31.3],
            &[
                (33.0, None),
                (88.0, None),
                (201.0, None),
                (273.0, None),
                (338.0, None),
            ],
        );
        let mut m = Metric::new(MetricConfig::default());
        let r = report(90, &[], Some(203.0), [54.7, 27.5]);
        let placed = m.arrive(&mut g, leg(a, 27.0, [50.5, 17.6]), &r, 10.8);
        if second_way {
            assert_eq!(placed.vertex, id(2), "{g:#?}");
            continue;
        }
        assert_eq!(placed.vertex, b, "{g:#?}");
        assert!(placed.short_of_m.is_some());
        assert_eq!(g[a].slots[slot(0)].to, Some(b), "{:#?}", g[a].slots);
        assert_eq!(g[b].slots[slot(2)].to, Some(a), "{:#?}", g[b].slots);
    }
}

/// Recorded from the real vision on a generated lattice (issue 13,
/// `gen-lattice-40-s4` seed 1 with the exits ordered by turn and
/// outward, report 90): crossing B's exit at 201 degrees, toward A, was
/// refuted (vision, sent there, did not find it). Later, from A by its
/// exit at 25, vision reported a dead end 3.5 m short of B, its way in
/// at 203. The dead end is B and the exit is back (before: a 41st
/// vertex, the map wrong). Without the refuted exit the dead end stays
/// a vertex of its own.
#[test]
fn a_dead_end_short_of_a_crossing_along_an_exit_refuted_there_is_that_crossing() {
    for refuted in [true, false] {
        let mut g = Graph::default();
        let a = vertex(
            &mut g,
            [47.92, 16.76],
            &[
                (25.0, None),
                (91.0, Some(id(2))),
                (150.0, None),
                (334.0, Some(id(3))),
                (275.0, Some(id(2))),
            ],
        );
        let b = vertex(
            &mut g,
            [53.8, 29.79],
            &[
                (32.0, Some(id(2))),
                (273.0, Some(id(3))),
                (336.0, Some(id(3))),
                (88.0, Some(id(2))),
            ],
        );
        vertex(&mut g, [0.0, 100.0], &[(180.0, None)]);
        vertex(&mut g, [100.0, 0.0], &[(270.0, None)]);
        if refuted {
            g[b].refuted.push(201.0);
        }
        let mut m = Metric::new(MetricConfig::default());
        let r = report(91, &[], Some(203.3), [54.75, 27.49]);
        let placed = m.arrive(&mut g, leg(a, 25.1, [50.51, 17.59]), &r, 10.8);
        if !refuted {
            assert_eq!(placed.vertex, id(4), "{g:#?}");
            continue;
        }
        assert_eq!(placed.vertex, b, "{g:#?}");
        assert!(placed.short_of_m.is_some());
        let back = g.slot_near(b, 201.0, 1.0).expect("the exit is back");
        assert_eq!(g[b].slots[back].to, Some(a), "{:#?}", g[b].slots);
        assert_eq!(g[a].slots[slot(0)].to, Some(b), "{:#?}", g[a].slots);
        assert!(g[b].refuted.is_empty(), "{:?}", g[b].refuted);
    }
}

/// The square of 30 m sides of the tests below mapped as a chain A-B-C-D,
/// the loop from D to A not closed; the legs measured or not.
fn open_square(measured: bool) -> (Graph, [VertexId; 4]) {
    let mut g = Graph::default();
    let [a, b, c, d] = [id(0), id(1), id(2), id(3)];
    vertex(
        &mut g,
        [0.0, 0.0],
        &[(90.0, Some(b)), (0.0, None), (270.0, None)],
    );
    vertex(&mut g, [30.0, 0.0], &[(270.0, Some(a)), (0.0, Some(c))]);
    vertex(&mut g, [30.0, 30.0], &[(180.0, Some(b)), (270.0, Some(d))]);
    vertex(&mut g, [0.0, 30.0], &[(90.0, Some(c)), (180.0, None)]);
    if measured {
        for (v, k, dm) in [
            (a, 0, [30.0, 0.0]),
            (b, 0, [-30.0, 0.0]),
            (b, 1, [0.0, 30.0]),
            (c, 0, [0.0, -30.0]),
            (c, 1, [-30.0, 0.0]),
            (d, 0, [30.0, 0.0]),
        ] {
            g[v].slots[slot(k)].measure(dm);
        }
    }
    (g, [a, b, c, d])
}

/// A square of 30 m sides mapped as a chain A-B-C-D, the loop not closed:
/// the robot leaves D south for A and arrives 8.5 m from where A is
/// mapped, beyond the leg's drift gate (8 m) but within what the 90 m of
/// measured legs between D and A may have drifted (`loop_drift_frac` of
/// them more). Every exit of A
/// matches, the way in is A's exit not driven yet: it is A, the loop
/// closes. With a look-alike of A as near, or with the chain not
/// measured, it is a new vertex (crossings look alike).
#[test]
fn a_loop_drifted_beyond_the_leg_gate_closes_at_the_one_vertex_that_fits() {
    for case in ["alone", "look-alike", "unmeasured"] {
        let (mut g, [a, _, _, d]) = open_square(case != "unmeasured");
        if case == "look-alike" {
            vertex(
                &mut g,
                [14.5, 6.0],
                &[(90.0, None), (0.0, None), (270.0, None)],
            );
        }
        let mut m = Metric::new(MetricConfig {
            loop_drift_frac: 0.01,
            ..MetricConfig::default()
        });
        let r = report(9, &[90.0, 270.0], Some(0.0), [6.0, 6.0]);
        let placed = m.arrive(&mut g, leg(d, 180.0, [0.0, 30.0]), &r, 30.0);
        if case == "alone" {
            assert_eq!(placed.vertex, a, "{case}: {g:#?}");
            assert_eq!(g[a].slots[slot(1)].to, Some(d), "{case}: {:#?}", g[a].slots);
        } else {
            assert!(placed.vertex.index() >= 4, "{case}: {g:#?}");
        }
    }
}

/// A loop closed beyond the drift gate rests on the exits alone (crossings
/// look alike: in the graph simulator, a report with an exit at a wrong
/// angle closed a ring of 60 at a look-alike, asserted wrong): the vertex
/// is doubted until an arrival comes to it within the gate.
#[test]
fn a_loop_closed_beyond_the_gate_is_doubted_until_seen_within_it() {
    let (mut g, [a, b, _, d]) = open_square(true);
    let mut m = Metric::new(MetricConfig {
        loop_drift_frac: 0.01,
        ..MetricConfig::default()
    });
    let r = report(9, &[90.0, 270.0], Some(0.0), [6.0, 6.0]);
    assert_eq!(
        m.arrive(&mut g, leg(d, 180.0, [0.0, 30.0]), &r, 30.0)
            .vertex,
        a
    );
    let doubts = m.doubts(&g);
    assert_eq!(doubts.len(), 1, "{doubts:?}");
    assert_eq!(g.find(doubts[0].0), a);
    assert!(doubts[0].1.contains("beyond the drift gate"), "{doubts:?}");
    let back = report(10, &[0.0, 270.0], Some(90.0), [70.0, 100.0]);
    let placed = m.arrive(&mut g, leg(b, 270.0, [100.0, 100.0]), &back, 30.0);
    assert_eq!(placed.vertex, a);
    assert!(m.doubts(&g).is_empty(), "{:?}", m.doubts(&g));
}

/// From a generated lattice's run (issue 30, `gen-lattice-14-s3105`
/// seed 1, report 15): vision missed the base's blob arriving at it from
/// one side, reporting its exits right, 1.1 m from where the base was
/// mapped; the arrival became a second base vertex, and the run ran to
/// its time limit on a map with two. Within the drift gate, with every
/// exit as it has them, it is the base; with an exit unlike it, or
/// beyond the gate, it is not (crossings look alike, and only the blob
/// tells the base from one).
#[test]
fn the_base_unseen_is_the_base_only_where_it_is_with_its_exits() {
    for (case, at, exits) in [
        ("close", [30.8, 4.0], [86.0, 153.0, 211.0, 280.0]),
        ("an exit unlike", [30.8, 4.0], [86.0, 153.0, 211.0, 330.0]),
        ("3.8 m off", [33.0, 5.6], [86.0, 153.0, 211.0, 280.0]),
        ("beyond the gate", [38.0, 3.3], [86.0, 153.0, 211.0, 280.0]),
    ] {
        let mut g = Graph::default();
        let base = g.add_vertex([30.0, 3.3], true);
        for a in [86.0, 153.0, 211.0, 280.0, 31.0] {
            g[base].slots.push(Slot::new(a));
        }
        g[base].reports = 3;
        let from = vertex(&mut g, [14.0, -6.0], &[(60.0, None), (250.0, None)]);
        let mut m = Metric::new(MetricConfig::default());
        let r = report(15, &exits, Some(31.0), at);
        let placed = m.arrive(&mut g, leg(from, 60.0, [14.0, -6.0]), &r, 18.5);
        if case == "close" || case == "3.8 m off" {
            assert_eq!(placed.vertex, base, "{case}: {g:#?}");
        } else {
            assert_ne!(placed.vertex, base, "{case}: {g:#?}");
        }
    }
}
