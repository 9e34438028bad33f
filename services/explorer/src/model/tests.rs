//! The map's unit tests: refuted exits, old state files, the relaxation.

use super::*;

/// A refuted exit is ignored when reported again from the way in it was
/// refuted from, or with no way in; from another way in it is tried
/// again, once per way in; driving it forgets the refutations; merged
/// vertices keep them; a vertex of an older state file (no ways in
/// recorded) keeps ignoring its refuted exits.
#[test]
fn a_refuted_exit_is_tried_again_only_from_another_way_in() {
    let tol = 35.0;
    let mut g = Graph::default();
    let v = g.add_vertex([0.0, 0.0], false);
    for a in [45.0, 152.0, 270.0] {
        g.observe_slot(v, a, tol, None);
    }
    g.refute(v, 53.0, tol, Some(152.0));
    assert_eq!(g[v].slots.len(), 2, "the refuted slot is removed");
    assert_eq!(
        g.observe_slot(v, 50.0, tol, Some(160.0)),
        None,
        "same way in"
    );
    assert_eq!(g.observe_slot(v, 50.0, tol, None), None, "no way in");
    let k = g.observe_slot(v, 46.5, tol, Some(95.0));
    assert!(k.is_some(), "another way in: tried again");
    assert!(g[v].refuted.is_empty());
    // The retry fails too: each way in now has had its try.
    g.refute(v, 46.5, tol, Some(95.0));
    assert_eq!(g.observe_slot(v, 46.0, tol, Some(152.0)), None);
    assert_eq!(g.observe_slot(v, 46.0, tol, Some(100.0)), None);
    assert!(g.observe_slot(v, 46.0, tol, Some(270.0)).is_some());
    // Driving the exit forgets its refutations.
    g.refute(v, 46.0, tol, Some(270.0));
    g.unrefute(v, 40.0, tol);
    assert!(g[v].refuted.is_empty() && g[v].refuted_from.is_empty());
    // A merge keeps the refutations of both vertices.
    g.refute(v, 45.0, tol, Some(152.0));
    let w = g.add_vertex([1.0, 0.0], false);
    g.refute(w, 200.0, tol, Some(10.0));
    g.merge(v, w, None, tol).unwrap();
    let k = g.find(v);
    assert_eq!(g[k].refuted.len(), 2);
    assert_eq!(g[k].refuted_from.len(), 2);
    assert_eq!(g.observe_slot(k, 200.0, tol, Some(20.0)), None);
    // A state written before the ways in were recorded.
    let mut old = serde_json::to_value(&g[k]).unwrap();
    old.as_object_mut().unwrap().remove("refuted_from");
    let mut h = Graph::default();
    h.add_vertex([0.0, 0.0], false);
    let first = VertexId::FIRST;
    h[first] = serde_json::from_value(old).unwrap();
    assert!(h[first].refuted_from.is_empty());
    assert_eq!(h.observe_slot(first, 45.0, tol, Some(95.0)), None);
}

/// A map saved before missed crossings were counted loads with none
/// counted (restart means resume across the upgrade).
#[test]
fn a_map_saved_before_missed_crossings_were_counted_loads() {
    let mut g = Graph::default();
    g.add_vertex([0.0, 0.0], true);
    g.missed_found = 2;
    let mut old = serde_json::to_value(&g).unwrap();
    old.as_object_mut().unwrap().remove("missed_found");
    let h: Graph = serde_json::from_value(old).unwrap();
    assert_eq!(h.missed_found, 0);
    assert_eq!(h.v, g.v);
    let back: Graph = serde_json::from_str(&serde_json::to_string(&g).unwrap()).unwrap();
    assert_eq!(back, g);
}

/// A square loop of 20 m sides driven with dead reckoning's errors
/// (per leg: scale 3%, -2%, 4%, -3%; heading +3, -2, +4, -1 degrees),
/// the positions placed leg after leg as the explorer places them,
/// then closed back at the start: after relaxation the vertex that
/// closes the loop (the worst, by dead reckoning) and the mean error
/// against the true square are smaller, and the closing gap is gone
/// from the last edge (spread over the loop).
#[test]
fn relaxation_spreads_the_drift_a_loop_closure_reveals() {
    let truth = [[0.0, 0.0], [20.0, 0.0], [20.0, 20.0], [0.0, 20.0]];
    let scale = [1.03, 0.98, 1.04, 0.97];
    let turn = [3.0f64, -2.0, 4.0, -1.0];
    let mut g = Graph::default();
    let mut pos = [0.0, 0.0];
    let mut measured = Vec::new();
    for i in 0..4 {
        let (a, b) = (truth[i], truth[(i + 1) % 4]);
        let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
        let t = turn[i].to_radians();
        let d = [
            scale[i] * (dx * t.cos() - dy * t.sin()),
            scale[i] * (dx * t.sin() + dy * t.cos()),
        ];
        measured.push(d);
        g.add_vertex(pos, i == 0);
        pos = [pos[0] + d[0], pos[1] + d[1]];
    }
    let id = VertexId::from;
    for (i, &d) in measured.iter().enumerate() {
        let (i, j) = (id(i), id((i + 1) % 4));
        let mut s = Slot::new(0.0);
        s.to = Some(j);
        s.length_m = Some(20.0);
        s.measure(d);
        g[i].slots.push(s);
        let mut back = Slot::new(180.0);
        back.to = Some(i);
        back.length_m = Some(20.0);
        back.measure([-d[0], -d[1]]);
        g[j].slots.push(back);
    }
    let err = |g: &Graph, i: usize| {
        let p = g[id(i)].pos;
        (p[0] - truth[i][0]).hypot(p[1] - truth[i][1])
    };
    let gap = |g: &Graph| {
        let (p, q) = (g[id(3)].pos, g[id(0)].pos);
        (q[0] - p[0] - measured[3][0]).hypot(q[1] - p[1] - measured[3][1])
    };
    let before: Vec<f64> = (0..4).map(|i| err(&g, i)).collect();
    let gap_before = gap(&g);
    g.relax(id(0));
    let after: Vec<f64> = (0..4).map(|i| err(&g, i)).collect();
    assert!(
        g[id(0)].pos[0].hypot(g[id(0)].pos[1]) < 1e-3,
        "the anchor stays"
    );
    assert!(
        after[3] < before[3],
        "closing vertex {:.2} m off after, {:.2} m before",
        after[3],
        before[3]
    );
    let mean = |e: &[f64]| e.iter().sum::<f64>() / e.len() as f64;
    assert!(mean(&after) < mean(&before), "{after:?} vs {before:?}");
    assert!(
        gap(&g) < 0.3 * gap_before,
        "gap {:.2} vs {gap_before:.2}",
        gap(&g)
    );
}

/// A vertex no measured edge reaches stays where it is.
#[test]
fn relaxation_leaves_unconnected_vertices_in_place() {
    let mut g = Graph::default();
    let a = g.add_vertex([0.0, 0.0], true);
    let b = g.add_vertex([10.0, 0.0], false);
    let c = g.add_vertex([50.0, 50.0], false);
    let mut s = Slot::new(90.0);
    s.to = Some(b);
    s.measure([12.0, 0.0]);
    g[a].slots.push(s);
    g.relax(a);
    assert!((g[b].pos[0] - 12.0).abs() < 1e-3, "{:?}", g[b].pos);
    assert!(g[a].pos[0].abs() < 1e-3, "{:?}", g[a].pos);
    assert!((g[c].pos[0] - 50.0).abs() < 1e-9 && (g[c].pos[1] - 50.0).abs() < 1e-9);
}

/// The ids are saved as the bare numbers they stand for: a state file
/// written before they had types reads the same, and is written the same.
#[test]
fn ids_are_saved_as_bare_numbers() {
    let mut g = Graph::default();
    let a = g.add_vertex([0.0, 0.0], true);
    let b = g.add_vertex([10.0, 0.0], false);
    let mut s = Slot::new(90.0);
    s.to = Some(b);
    g[a].slots.push(s);
    let text = serde_json::to_string(&g).unwrap();
    for part in [r#""to":1,"#, r#""base":0,"#, r#""fwd":[0,1]"#] {
        assert!(text.contains(part), "{part} in {text}");
    }
    let back: Graph = serde_json::from_str(&text).unwrap();
    assert_eq!(back, g);
    assert_eq!(serde_json::to_string(&back).unwrap(), text);
}

/// Links `a` and `b` both ways with the displacement `d` measured.
fn link_measured(g: &mut Graph, a: VertexId, b: VertexId, d: [f64; 2]) {
    let mut s = Slot::new(0.0);
    s.to = Some(b);
    s.measure(d);
    g[a].slots.push(s);
    let mut back = Slot::new(180.0);
    back.to = Some(a);
    back.measure([-d[0], -d[1]]);
    g[b].slots.push(back);
}

/// The pose graph holds two vertices as loosely as the measured legs
/// between them: legs in series add up, a closed loop holds its far side
/// as two parallel ways (the effective resistance, checked against the
/// circuit formulas), and a vertex no measured leg reaches is not held.
#[test]
fn resistance_adds_legs_in_series_and_a_loop_halves_them() {
    let mut g = Graph::default();
    let v: Vec<VertexId> = (0..5).map(|_| g.add_vertex([0.0, 0.0], false)).collect();
    link_measured(&mut g, v[0], v[1], [10.0, 0.0]);
    link_measured(&mut g, v[1], v[2], [0.0, 20.0]);
    let r = g.resistance_from(v[0]);
    assert!((r[v[1]] - 10.0).abs() < 1e-6, "{}", r[v[1]]);
    assert!((r[v[2]] - 30.0).abs() < 1e-6, "{}", r[v[2]]);
    assert_eq!(r[v[0]], 0.0);
    assert!(r[v[4]].is_infinite(), "not connected");
    // Close a square of 20 m sides: 0-1-2 is 30 m one way, 2-3-0 is 40 m
    // the other; in parallel 30 * 40 / 70.
    link_measured(&mut g, v[2], v[3], [-20.0, 0.0]);
    link_measured(&mut g, v[3], v[0], [0.0, -20.0]);
    let r = g.resistance_from(v[0]);
    assert!((r[v[2]] - 1200.0 / 70.0).abs() < 1e-6, "{}", r[v[2]]);
    // Measured from the other end too, the same.
    assert!((g.resistance_from(v[2])[v[0]] - r[v[2]]).abs() < 1e-6);
}

/// A vertex taken out of the map (a crossing vision made up) leaves no
/// exit leading to it: on a generated lattice (world seed 3105, a tuning
/// world) a vertex spliced out as straight through was still the end of a
/// third vertex's exit, a later arrival was placed at the dead vertex and
/// the map written at the end named a vertex that was not in it.
#[test]
fn a_removed_vertex_leaves_no_exit_leading_to_it() {
    let mut g = Graph::default();
    let a = g.test_vertex([0.0, 0.0], &[(90.0, None)], 1);
    let c = g.test_vertex([0.0, 20.0], &[(135.0, None), (0.0, None)], 1);
    let x = g.test_vertex([10.0, 0.0], &[(270.0, Some(a)), (315.0, Some(c))], 1);
    g[a].slots[SlotId::from(0)].to = Some(x);
    g[c].slots[SlotId::from(0)].to = Some(x);
    g.remove(x);
    assert!(!g[x].alive && g[x].slots.is_empty());
    for v in [a, c] {
        assert_eq!(g[v].slots[SlotId::from(0)].to, None, "vertex {v:?}");
    }
    let map = g.to_map(false, &[]);
    map.validate()
        .expect("every edge leads to a vertex of the map");
    assert_eq!(map.vertices.len(), 2);
}
