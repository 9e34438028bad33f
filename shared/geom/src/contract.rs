//! The map contract: which crossings of a world are vertices of its map.
//!
//! One definition shared by the world loader, the renderer's notes, the
//! generator, vision's defaults and the scorer:
//! - every crossing of three or more paths, every dead end (one path) and the
//!   base crossing is a vertex;
//! - a crossing of exactly two paths is a vertex when the path *turns* there
//!   by at least [`VERTEX_MIN_TURN_DEG`] (the turn is 180 degrees less the
//!   smaller angle between its two exits: 0 for a path that runs on straight,
//!   90 for a right-angle corner);
//! - a two-path crossing turning by less than [`BEND_MAX_TURN_DEG`] is a bend
//!   inside one edge, not a vertex: the map must not have it;
//! - between the two ([`TwoPathKind::Either`]) the map may have it or not.
//!
//! The thresholds come from measuring vision's reports of two-path crossings
//! against their turn (`docs/vision/bends.md`).

/// Smallest turn (degrees) at which a two-path crossing must be a vertex.
pub const VERTEX_MIN_TURN_DEG: f64 = 45.0;

/// Largest turn (degrees) below which a two-path crossing is a bend of one
/// edge and must not be a vertex.
pub const BEND_MAX_TURN_DEG: f64 = 25.0;

/// Largest turn (degrees) of a path at a via point: a sharper kink is
/// refused by the loader (vision may take it for a crossing).
pub const VIA_MAX_TURN_DEG: f64 = 20.0;

/// What the contract makes of a crossing of two paths.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TwoPathKind {
    /// Turns by at least [`VERTEX_MIN_TURN_DEG`]: a vertex of the map.
    Vertex,
    /// In the grey band: the map may have it or not.
    Either,
    /// Turns by less than [`BEND_MAX_TURN_DEG`]: a bend inside one edge.
    Bend,
}

/// The turn (degrees, 0-180) of a path through a crossing of two exits at
/// these azimuths (degrees clockwise from north).
pub fn two_path_turn_deg(azimuth_a_deg: f64, azimuth_b_deg: f64) -> f64 {
    let gap = (azimuth_b_deg - azimuth_a_deg).rem_euclid(360.0);
    180.0 - gap.min(360.0 - gap)
}

/// What the contract makes of a two-path crossing turning by `turn_deg`.
pub fn classify_two_path(turn_deg: f64) -> TwoPathKind {
    if turn_deg >= VERTEX_MIN_TURN_DEG {
        TwoPathKind::Vertex
    } else if turn_deg >= BEND_MAX_TURN_DEG {
        TwoPathKind::Either
    } else {
        TwoPathKind::Bend
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn turn_is_zero_straight_on_and_ninety_at_a_right_angle() {
        assert!((two_path_turn_deg(10.0, 190.0)).abs() < 1e-9);
        assert!((two_path_turn_deg(350.0, 80.0) - 90.0).abs() < 1e-9);
        assert!((two_path_turn_deg(0.0, 160.0) - 20.0).abs() < 1e-9);
        assert!((two_path_turn_deg(160.0, 0.0) - 20.0).abs() < 1e-9);
    }

    #[test]
    fn bands_are_ordered() {
        assert_eq!(classify_two_path(90.0), TwoPathKind::Vertex);
        assert_eq!(classify_two_path(VERTEX_MIN_TURN_DEG), TwoPathKind::Vertex);
        assert_eq!(classify_two_path(BEND_MAX_TURN_DEG), TwoPathKind::Either);
        assert_eq!(
            classify_two_path(BEND_MAX_TURN_DEG - 0.1),
            TwoPathKind::Bend
        );
    }
}
