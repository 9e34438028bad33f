//! The metric strategy's unit tests, most built from recorded real-vision
//! reports.

mod association;
mod back;
mod copy;
mod linking;
mod order_and_verify;

use super::*;

fn vertex(g: &mut Graph, pos: [f64; 2], slots: &[(f64, Option<VertexId>)]) -> VertexId {
    g.test_vertex(pos, slots, 1)
}

/// Vertex `i` of a test's map (one added later, or in a loop).
fn id(i: usize) -> VertexId {
    VertexId::from(i)
}

/// Slot `i` of a vertex of a test's map.
fn slot(i: usize) -> SlotId {
    SlotId::from(i)
}

fn leg(from: VertexId, azimuth_deg: f64, odom_m: [f64; 2]) -> Leg {
    Leg {
        from,
        azimuth_deg,
        odom_m,
        length_m: 0.0,
        time_ns: 0,
    }
}

fn report<'a>(seq: u64, exits: &'a [f64], entry: Option<f64>, odom_m: [f64; 2]) -> Report<'a> {
    Report {
        seq,
        exits,
        entry,
        odom_m,
        base_seen: false,
        time_ns: 0,
        uncertain: false,
    }
}
