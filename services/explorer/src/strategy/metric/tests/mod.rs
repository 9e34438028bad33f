//! The metric strategy's unit tests, most built from recorded real-vision
//! reports.

mod association;
mod linking;
mod order_and_verify;

use super::*;

fn vertex(g: &mut Graph, pos: [f64; 2], slots: &[(f64, Option<usize>)]) -> usize {
    g.test_vertex(pos, slots, 1)
}

fn leg(from: usize, azimuth_deg: f64, odom_m: [f64; 2]) -> Leg {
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
    }
}
