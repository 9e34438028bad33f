//! A shifted copy of the map closed onto it (`MetricMap::close_copy`).

use super::*;

/// A chain Z-A-B-C (Z and C dead ends, C north of B) and a copy Z'-A'-B'
/// of all but C 14 m away, as dead reckoning left a ring of 32 crossings
/// (`gen-ring-32`, world seed 3106, seed 1): nothing joins the copy to
/// the original by a measured leg. `case` adds what must stop the merge.
fn chain_and_copy(case: &str) -> (Graph, [VertexId; 5]) {
    let mut g = Graph::default();
    let [a, b, c, a2, b2] = [id(0), id(1), id(2), id(3), id(4)];
    let extra = match case {
        "joins disagree" => 2,
        "look-alike" => 4,
        _ => 0,
    };
    let [z, z2] = [id(5 + extra), id(6 + extra)];
    let a_to = if case == "joins disagree" {
        Some(id(5))
    } else {
        None
    };
    vertex(
        &mut g,
        [0.0, 0.0],
        &[(90.0, Some(b)), (0.0, a_to), (270.0, Some(z))],
    );
    vertex(
        &mut g,
        [30.0, 0.0],
        &[(270.0, Some(a)), (0.0, Some(c)), (180.0, None)],
    );
    vertex(&mut g, [30.0, 15.0], &[(180.0, Some(b))]);
    let a2_to = (case == "joins disagree").then(|| id(6));
    vertex(
        &mut g,
        [10.0, -10.0],
        &[(90.0, Some(b2)), (0.0, a2_to), (270.0, Some(z2))],
    );
    vertex(
        &mut g,
        [40.0, -10.0],
        &[(270.0, Some(a2)), (0.0, None), (180.0, None)],
    );
    if case == "joins disagree" {
        // North of A a four-way crossing, north of the copy of A a dead end.
        let four = [(180.0, Some(a)), (90.0, None), (0.0, None), (270.0, None)];
        vertex(&mut g, [0.0, 20.0], &four);
        vertex(&mut g, [10.0, 10.0], &[(180.0, Some(a2))]);
    }
    if case == "look-alike" {
        // Another chain like A-B-C, as far from the copy the other way.
        let [a3, b3, c3, z3] = [id(5), id(6), id(7), id(8)];
        vertex(
            &mut g,
            [20.0, -20.0],
            &[(90.0, Some(b3)), (0.0, None), (270.0, Some(z3))],
        );
        vertex(
            &mut g,
            [50.0, -20.0],
            &[(270.0, Some(a3)), (0.0, Some(c3)), (180.0, None)],
        );
        vertex(&mut g, [50.0, -5.0], &[(180.0, Some(b3))]);
        vertex(&mut g, [5.0, -20.0], &[(90.0, Some(a3))]);
    }
    vertex(&mut g, [-15.0, 0.0], &[(90.0, Some(a))]);
    vertex(&mut g, [-5.0, -10.0], &[(90.0, Some(a2))]);
    (g, [a, b, c, a2, b2])
}

/// Leaving the copy of B north, the robot finds a dead end 14 m from C,
/// beyond every gate: a fourth vertex of the copy, joined as C is, shifted
/// as Z', A' and B' are. The copy is merged onto Z-A-B-C (one vertex per
/// crossing), doubted as a loop closed beyond the gate. With a second
/// original as like it, or a join of the copy unlike the original's, it
/// stays a new vertex (crossings look alike).
#[test]
fn a_shifted_copy_of_four_crossings_is_merged_onto_the_one_original() {
    for case in ["alone", "look-alike", "joins disagree"] {
        let (mut g, [_, _, c, _, b2]) = chain_and_copy(case);
        let before = g.alive().count();
        let mut m = Metric::new(MetricConfig::default());
        let r = report(9, &[], Some(180.0), [40.0, 5.0]);
        let placed = m.arrive(&mut g, leg(b2, 0.0, [40.0, -10.0]), &r, 15.0);
        if case == "alone" {
            assert_eq!(g.find(placed.vertex), c, "{case}: {g:#?}");
            assert_eq!(g.alive().count(), 4, "{case}: {g:#?}");
            let doubts = m.doubts(&g);
            assert_eq!(doubts.len(), 1, "{doubts:?}");
            assert!(doubts[0].1.contains("beyond the drift gate"), "{doubts:?}");
        } else {
            assert_eq!(placed.vertex.index(), before, "{case}: {g:#?}");
            assert_eq!(g.alive().count(), before + 1, "{case}: {g:#?}");
        }
    }
}
