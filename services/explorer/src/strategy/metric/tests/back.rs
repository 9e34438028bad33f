//! A link made against the map geometry, driven back from its other end.

use super::linking::{curved_leg, curved_pair, report_at_d};
use super::*;

/// C and D of [`curved_pair`] with the curved exit out of C linked after
/// two legs as long as the corner (a crossing driven through unreported,
/// by their duration), in doubt.
fn linked_in_doubt() -> (Graph, Metric, VertexId, VertexId) {
    let (mut g, c, d) = curved_pair();
    let mut m = Metric::new(MetricConfig::default());
    for _ in 0..2 {
        let r = report_at_d(&[180.0, 270.0], 108.4, 63.2);
        assert_eq!(m.arrive(&mut g, curved_leg(c), &r, 63.2).vertex, d);
    }
    let kc = g.slot_near(c, 71.6, 5.0).unwrap();
    assert_eq!((g[c].slots[kc].to, g[c].slots[kc].suspect), (Some(d), 2));
    assert_eq!(m.doubts(&g).len(), 1, "{:?}", m.doubts(&g));
    (g, m, c, d)
}

/// A leg out of D back along the link, arriving after `metres`, the
/// crossing reported with `exits` and the way in `entry`, at `odom_m`.
fn drive_back(
    g: &mut Graph,
    m: &mut Metric,
    d: VertexId,
    (exits, entry, odom_m): (&[f64], f64, [f64; 2]),
) -> VertexId {
    let out = Leg {
        time_ns: 100_000_000_000,
        ..leg(d, 108.4, [40.0, 20.0])
    };
    let r = Report {
        time_ns: 100_000_000_000 + 63_000_000_000 * 2,
        ..report(9, exits, Some(entry), odom_m)
    };
    m.arrive(g, out, &r, 63.2).vertex
}

/// Before completing the robot drives the link back from D; arriving at C
/// by the link's exit, C showing its other exits, clears the doubt.
#[test]
fn a_link_driven_back_into_its_own_exit_is_confirmed() {
    let (mut g, mut m, c, d) = linked_in_doubt();
    let kd = g.slot_near(d, 108.4, 5.0).unwrap();
    assert_eq!(m.verify_route(&g, d), Some((kd, c)));
    assert_eq!(m.verify_route(&g, c).map(|r| r.1), Some(d), "routed to D");
    let v = drive_back(&mut g, &mut m, d, (&[0.0, 270.0], 73.0, [40.0, 0.0]));
    assert_eq!(v, c);
    assert!(m.doubts(&g).is_empty(), "{:?}", m.doubts(&g));
    assert_eq!(m.verify_route(&g, c), None);
}

/// Driven back, the leg arrives where the map puts C but by a way in 40
/// degrees off the link's exit (the link took the wrong exit, or another
/// crossing): the doubt stays, and the link is not driven again.
#[test]
fn a_link_driven_back_into_another_way_stays_in_doubt() {
    let (mut g, mut m, c, d) = linked_in_doubt();
    drive_back(&mut g, &mut m, d, (&[0.0, 270.0], 112.0, [40.0, 0.0]));
    let doubts = m.doubts(&g);
    assert_eq!(doubts.len(), 1, "{doubts:?}");
    assert!(
        doubts[0].1.ends_with("not confirmed driven back"),
        "{doubts:?}"
    );
    assert_eq!(m.verify_route(&g, d), None);
    assert_eq!(m.verify_route(&g, c), None);
}

/// Driven back, the leg finds a crossing vision missed on the way there,
/// 30 m out of D: the doubt stays on the link (now split there or not).
#[test]
fn a_link_driven_back_that_ends_elsewhere_stays_in_doubt() {
    let (mut g, mut m, c, d) = linked_in_doubt();
    let v = drive_back(&mut g, &mut m, d, (&[180.0, 0.0], 90.0, [70.0, 20.0]));
    assert_ne!(v, c);
    assert!(!m.doubts(&g).is_empty());
    assert_eq!(m.verify_route(&g, d), None);
}

/// Two paths between C and D, the curved one linked in doubt and a
/// straight one: driven out of D along the straight one, the leg arrives
/// by C's straight exit and says nothing for the curved link (before: it
/// was refuted, a correct map flagged). The link is then driven back by
/// D's curved exit, the one off the straight bearing, and confirmed.
#[test]
fn a_leg_along_the_other_of_two_paths_checks_nothing() {
    let (mut g, mut m, c, d) = linked_in_doubt();
    let kc = g.slot_near(c, 0.0, 5.0).unwrap();
    let kd = g.slot_near(d, 180.0, 5.0).unwrap();
    g[c].slots[kc].to = Some(d);
    g[d].slots[kd].to = Some(c);
    let out = Leg {
        time_ns: 100_000_000_000,
        ..leg(d, 180.0, [40.0, 20.0])
    };
    let r = Report {
        time_ns: 140_000_000_000,
        ..report(9, &[71.6, 270.0], Some(1.0), [40.0, 0.0])
    };
    assert_eq!(m.arrive(&mut g, out, &r, 20.0).vertex, c);
    let doubts = m.doubts(&g);
    assert_eq!(doubts.len(), 1, "{doubts:?}");
    assert!(!doubts[0].1.contains("driven back"), "{doubts:?}");
    let curved = g.slot_near(d, 108.4, 5.0).unwrap();
    assert_eq!(m.verify_route(&g, d), Some((curved, c)));
    let v = drive_back(&mut g, &mut m, d, (&[0.0, 270.0], 73.0, [40.0, 0.0]));
    assert_eq!(v, c);
    assert!(m.doubts(&g).is_empty(), "{:?}", m.doubts(&g));
    assert_eq!(m.verify_route(&g, d), None);
}
