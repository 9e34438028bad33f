//! Exit matching and fusing, the exit order and the long legs verified.

use super::*;
use crate::model::Slot;
use crate::strategy::metric::exits::match_one_to_one;

/// Recorded from the real vision on a generated lattice (issue 13,
/// `gen-lattice-40-s4` seed 2, reports 29 and 35 of its trace): one
/// five-exit crossing (true exits near 24, 88, 147, 213, 271 degrees)
/// reported as 26, 86, 168, 213 and the way in 274, then from another
/// side as 30, 143, 185, 265 and the way in 91. All five are the same
/// exits; nearest pairs first matched 185 with 168, left 143 and 213
/// alone and gave the crossing a sixth exit.
#[test]
fn exits_are_matched_as_a_whole_not_nearest_pair_first() {
    let slots = [26.0, 86.0, 168.0, 213.0, 274.0];
    let seen = [30.0, 143.0, 185.0, 265.0, 91.0];
    let of = match_one_to_one(&seen, &slots, MetricConfig::default().match_tol_deg);
    assert_eq!(of, vec![Some(0), Some(2), Some(3), Some(4), Some(1)]);
    // Nothing within the tolerance, nothing matched; wrap-around works.
    assert_eq!(match_one_to_one(&[90.0], &[180.0], 35.0), vec![None]);
    assert_eq!(
        match_one_to_one(&[355.0, 10.0], &[5.0], 35.0),
        vec![None, Some(0)]
    );
    assert_eq!(
        match_one_to_one(&[], &[5.0], 35.0),
        Vec::<Option<usize>>::new()
    );
}

/// A ring of five crossings whose fifth edge is twice as long as the
/// others (a crossing between them driven through unreported), every
/// edge driven once: before completing, the long edge is driven again —
/// from anywhere, the route leads to one of its ends, and there the
/// exit to take is that edge. Driven twice, it is left alone.
#[test]
fn a_long_edge_driven_once_is_driven_again_before_completing() {
    let mut g = Graph::default();
    let pos = [
        [0.0, 0.0],
        [10.0, 0.0],
        [15.0, 9.0],
        [5.0, 16.0],
        [-5.0, 9.0],
    ];
    let n = pos.len();
    for p in pos {
        g.add_vertex(p, false);
    }
    for i in 0..n {
        let j = (i + 1) % n;
        let len = if j == 0 { 22.0 } else { 10.0 };
        for (a, b) in [(i, j), (j, i)] {
            let mut s = Slot::new(bearing_deg(vec2(pos[a]), vec2(pos[b])));
            s.to = Some(id(b));
            s.length_m = Some(len);
            s.traversals = 1;
            g[id(a)].slots.push(s);
        }
        g[id(i)].reports = 1;
    }
    let m = Metric::new(MetricConfig::default());
    let long = m.long_legs(&g);
    assert_eq!(long.len(), 2, "{long:?}");
    let (k, to) = m.verify_route(&g, id(0)).expect("drive the long edge");
    assert_eq!((g[id(0)].slots[k].to, to), (Some(id(4)), id(4)));
    let (k, _) = m.verify_route(&g, id(2)).expect("toward the long edge");
    let to = g[id(2)].slots[k].to;
    assert!(to == Some(id(1)) || to == Some(id(3)), "{to:?}");
    for v in [0, 4] {
        for s in &mut g[id(v)].slots {
            s.traversals = 2;
        }
    }
    assert_eq!(m.verify_route(&g, id(2)), None);
    let off = Metric::new(MetricConfig {
        verify_long_legs: 0.0,
        ..MetricConfig::default()
    });
    for s in &mut g[id(0)].slots {
        s.traversals = 1;
    }
    assert_eq!(off.verify_route(&g, id(2)), None);
    // Gated by evidence: not before the map found a missed crossing.
    let gated = Metric::new(MetricConfig {
        verify_long_legs_after: 1,
        ..MetricConfig::default()
    });
    assert_eq!(gated.verify_route(&g, id(2)), None);
    g.missed_found = 1;
    assert!(gated.verify_route(&g, id(2)).is_some());
}

/// A phantom exit vision reported once beside a real one (recorded on a
/// generated lattice: slots at 33.8 and 72.5 degrees both led to the
/// same neighbour), driven along the real path: the two slots are one.
#[test]
fn two_exits_of_one_side_to_the_same_vertex_are_fused() {
    let mut g = Graph::default();
    let a = vertex(
        &mut g,
        [0.0, 0.0],
        &[(33.8, Some(id(1))), (72.5, Some(id(1))), (200.0, None)],
    );
    g[a].slots[slot(0)].seen = 4;
    let b = vertex(&mut g, [8.0, 12.0], &[(214.0, Some(a))]);
    let cfg = MetricConfig::default();
    MetricMap {
        g: &mut g,
        cfg: &cfg,
    }
    .dedupe_slots(a);
    assert_eq!(g[a].slots.len(), 2, "{:#?}", g[a].slots);
    assert!(
        (g[a].slots[slot(0)].azimuth_deg - 33.8).abs() < 1e-9,
        "the better-seen azimuth"
    );
    assert_eq!(g[a].slots[slot(0)].to, Some(b));
}

/// Two paths between one pair of crossings whose exits at one end vision
/// measured 35 degrees apart (a generated random world of 20, world seed
/// 1, a tuning world: three paths joined the pair, one of them curving,
/// 46 degrees apart where the map contract measures): they enter the far
/// end by two exits, so they are two paths, not a phantom beside a real
/// one. Fused, one path was lost from the map.
#[test]
fn two_exits_to_one_vertex_entering_it_by_two_are_kept() {
    let mut g = Graph::default();
    let a = vertex(
        &mut g,
        [0.0, 0.0],
        &[(162.0, Some(id(1))), (197.0, Some(id(1))), (250.0, None)],
    );
    g[a].slots[slot(0)].seen = 4;
    let b = vertex(
        &mut g,
        [-13.0, -19.0],
        &[(85.0, Some(a)), (47.0, Some(a)), (350.0, None)],
    );
    let cfg = MetricConfig::default();
    MetricMap {
        g: &mut g,
        cfg: &cfg,
    }
    .dedupe_slots(a);
    let az: Vec<f64> = g[a].slots.iter().map(|s| s.azimuth_deg).collect();
    assert_eq!(az, [162.0, 197.0, 250.0]);
    assert!([0, 1].iter().all(|&k| g[a].slots[slot(k)].to == Some(b)));
}

/// `sharpest_turn` takes the unexplored exit farthest from straight on
/// (the way in counts 180 degrees), whatever the seed; `random` takes
/// each of them for some seed.
#[test]
fn the_sharpest_turn_is_taken_first() {
    use rand::SeedableRng;
    let mut g = Graph::default();
    let back = vertex(&mut g, [0.0, -15.0], &[(0.0, Some(id(1)))]);
    let at = vertex(
        &mut g,
        [0.0, 0.0],
        &[
            (180.0, Some(back)),
            (10.0, None),
            (95.0, None),
            (300.0, None),
        ],
    );
    let open = g.unexplored(at);
    assert_eq!(open, vec![slot(1), slot(2), slot(3)]);
    let pick = |order: ExitOrder, entry: Option<f64>, seed: u64| {
        let m = Metric::new(MetricConfig {
            exit_order: order,
            ..MetricConfig::default()
        });
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        m.choose(&g, &mut rng, at, &open, entry, 0.0)
    };
    for seed in 0..20 {
        assert_eq!(pick(ExitOrder::SharpestTurn, Some(180.0), seed), slot(2));
    }
    let mut seen: Vec<SlotId> = (0..40)
        .map(|seed| pick(ExitOrder::Random, Some(180.0), seed))
        .collect();
    seen.sort_unstable();
    seen.dedup();
    assert_eq!(seen, vec![slot(1), slot(2), slot(3)]);
    // The way in still unexplored (the first crossing) comes first.
    let sharpest = Metric::new(MetricConfig {
        exit_order: ExitOrder::SharpestTurn,
        ..MetricConfig::default()
    });
    let first = vertex(
        &mut g,
        [50.0, 0.0],
        &[(90.0, None), (200.0, None), (270.0, None)],
    );
    let open = g.unexplored(first);
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let k = sharpest.choose(&g, &mut rng, first, &open, Some(270.0), 0.0);
    assert_eq!(g[first].slots[k].azimuth_deg, 270.0);
}

/// Turn and outward: of two exits turning equally sharply, the one
/// pointing away from the first crossing first; a gentler turn
/// pointing away loses to both.
#[test]
fn turning_alike_the_exit_pointing_away_from_the_first_crossing_is_taken_first() {
    use rand::SeedableRng;
    let mut g = Graph::default();
    let first = vertex(&mut g, [0.0, 0.0], &[(0.0, None)]);
    let east = vertex(&mut g, [15.0, 20.0], &[(270.0, None)]);
    let at = vertex(
        &mut g,
        [0.0, 20.0],
        &[
            (90.0, Some(east)),
            (0.0, None),
            (180.0, None),
            (300.0, None),
        ],
    );
    assert_eq!(first, id(0));
    let open = g.unexplored(at);
    assert_eq!(open, vec![slot(1), slot(2), slot(3)]);
    let m = Metric::new(MetricConfig {
        exit_order: ExitOrder::TurnAndOutward,
        ..MetricConfig::default()
    });
    for seed in 0..20 {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        // Came in from the east: north and south both turn 90 degrees.
        assert_eq!(m.choose(&g, &mut rng, at, &open, Some(90.0), 0.0), slot(1));
    }
}

/// Issue 30's garden corridor (`gen-corridor-80-s1-garden`, both seeds):
/// real vision reported crossings of two and three paths as dead ends
/// (the robot turned back), each reported once, at edges as long as the
/// others; the map was completed with them and asserted. A hub with three
/// such dead ends, 10 m out each: by default none is driven again (none
/// is short, no spurious report was found); with `verify_every_dead_end`
/// each is, until every one has a second report; with
/// `doubt_once_seen_dead_ends` each is a doubt in the finished map.
#[test]
fn a_dead_end_seen_once_is_driven_again_or_doubted() {
    let mut g = Graph::default();
    let hub = g.add_vertex([0.0, 0.0], false);
    let ends: Vec<VertexId> = [[10.0, 0.0], [0.0, 10.0], [-10.0, 0.0]]
        .into_iter()
        .map(|p| g.add_vertex(p, false))
        .collect();
    for &e in &ends {
        for (a, b) in [(hub, e), (e, hub)] {
            let mut s = Slot::new(bearing_deg(vec2(g[a].pos), vec2(g[b].pos)));
            s.to = Some(b);
            s.length_m = Some(10.0);
            s.traversals = 1;
            g[a].slots.push(s);
        }
        g[e].reports = 1;
    }
    g[hub].reports = 1;
    let plain = Metric::new(MetricConfig::default());
    assert_eq!(plain.verify_route(&g, hub), None);
    assert!(plain.doubts(&g).is_empty(), "{:?}", plain.doubts(&g));
    let every = Metric::new(MetricConfig {
        verify_every_dead_end: true,
        ..MetricConfig::default()
    });
    for _ in &ends {
        let (k, to) = every.verify_route(&g, hub).expect("a dead end to verify");
        assert!(ends.contains(&to), "{to:?}");
        assert_eq!(g[hub].slots[k].to, Some(to));
        g[to].reports = 2;
    }
    assert_eq!(every.verify_route(&g, hub), None);
    for &e in &ends {
        g[e].reports = 1;
    }
    let doubt = Metric::new(MetricConfig {
        doubt_once_seen_dead_ends: true,
        ..MetricConfig::default()
    });
    let mut doubted: Vec<VertexId> = doubt.doubts(&g).into_iter().map(|d| d.0).collect();
    doubted.sort_unstable();
    assert_eq!(doubted, ends);
}

/// An exit two reports showed and that vision then could not find when
/// sent there is a doubt on its crossing, not a fact the map drops (a
/// generated tree of 20, world seed 1, a tuning world: a 0.8 m exit seen
/// from two ways in, not found after the turn from a third, and the map
/// asserted complete without it). Seen once and refuted, it is no doubt:
/// the check caught a phantom. Driven after all, the doubt goes.
#[test]
fn an_exit_seen_twice_and_not_found_is_a_doubt() {
    let mut g = Graph::default();
    let v = g.add_vertex([0.0, 0.0], true);
    let w = g.add_vertex([20.0, 0.0], false);
    for _ in 0..2 {
        g.observe_slot(v, 90.0, 15.0, Some(180.0));
        g.observe_slot(v, 245.0, 15.0, Some(180.0));
    }
    g.observe_slot(w, 45.0, 15.0, Some(270.0));
    g[v].reports = 2;
    g[w].reports = 1;
    g.refute(v, 247.0, 15.0, Some(0.0));
    g.refute(w, 45.0, 15.0, Some(270.0));
    let m = Metric::new(MetricConfig::default());
    let doubts = m.doubts(&g);
    assert_eq!(doubts.len(), 1, "{doubts:?}");
    assert_eq!(doubts[0].0, v);
    assert!(
        doubts[0].1.contains("245 deg seen in 2 reports"),
        "{doubts:?}"
    );
    // Reported once more after it: still doubted, with three sightings.
    assert_eq!(g.observe_slot(v, 243.0, 15.0, Some(0.0)), None);
    assert!(
        m.doubts(&g)[0].1.contains("seen in 3 reports"),
        "{:?}",
        m.doubts(&g)
    );
    g.unrefute(v, 245.0, 15.0);
    assert!(m.doubts(&g).is_empty(), "{:?}", m.doubts(&g));
}

/// Recorded from the real vision on a tuning garden (`gen-garden-20-s1`,
/// garden variety, run seed 2): an exit at 164 degrees seen at 198 from
/// one way in and at 171 from another. The map's mean, 184.7, was 20.6
/// degrees off, and the map was asserted complete. With
/// `doubt_spread_deg` at 20, sightings of one exit that far apart are a
/// doubt on the crossing; sightings within it are not; at 0, nothing is.
#[test]
fn an_exit_seen_far_apart_is_a_doubt() {
    let mut g = Graph::default();
    let v = g.add_vertex([0.0, 0.0], true);
    let w = g.add_vertex([20.0, 0.0], false);
    let tol = MetricConfig::default().match_tol_deg;
    for az in [198.2, 171.2] {
        g.observe_slot(v, az, tol, None);
    }
    for az in [40.0, 52.0, 47.0] {
        g.observe_slot(w, az, tol, None);
    }
    assert_eq!((g[v].slots.len(), g[w].slots.len()), (1, 1));
    let m = Metric::new(MetricConfig {
        doubt_spread_deg: 20.0,
        ..MetricConfig::default()
    });
    let doubts = m.doubts(&g);
    assert_eq!(doubts.len(), 1, "{doubts:?}");
    assert_eq!(doubts[0].0, v);
    assert!(doubts[0].1.contains("27 deg apart"), "{doubts:?}");
    let off = Metric::new(MetricConfig::default());
    assert!(off.doubts(&g).is_empty());
}
