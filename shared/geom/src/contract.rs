//! The map contract: which crossings of a world are vertices of its map,
//! and how sharply a path may turn between them.
//!
//! One definition shared by the world loader, the renderer's notes, the
//! generator, vision's defaults and the scorer:
//! - every crossing of three or more paths, every dead end (one path) and the
//!   base crossing is a vertex;
//! - a crossing of exactly two paths is a vertex when the path *turns* there
//!   by at least [`VERTEX_MIN_TURN_DEG`] (the turn is 180 degrees less the
//!   smaller angle between its two exits: 0 for a path that runs on straight,
//!   90 for a right-angle corner);
//! - a two-path crossing turning by less than [`BEND_MAX_TURN_DEG`] whose
//!   paths are at most [`BEND_MAX_WIDTH_M`] wide is a bend inside one edge,
//!   not a vertex: the map must not have it;
//! - any other two-path crossing ([`TwoPathKind::Either`], the grey band)
//!   the map may have or not;
//! - a path turns at a via point by at most [`VIA_MAX_TURN_DEG`], measured
//!   between the points [`VIA_PROBE_M`] back and ahead along the path, so
//!   that every place vision may take for a crossing is a crossing of the
//!   world: a curve is drawn gently enough that no via point turns more. A sharper via point, up to
//!   [`VIA_REFUSE_TURN_DEG`], is in the grey band of via points: the loader
//!   names it in the world's notes and the map may have a vertex there or
//!   not (as at a grey-band crossing); the loader refuses one sharper than
//!   [`VIA_REFUSE_TURN_DEG`].
//!
//! The thresholds are where vision reports crossings and kinks
//! (`cargo run --release -p vtm-lab --example bends`, its figures in
//! `docs/vision/bends.md`): from [`VERTEX_MIN_TURN_DEG`] on it reports a
//! two-path crossing at every width nearly always, below
//! [`BEND_MAX_TURN_DEG`] (paths up to [`BEND_MAX_WIDTH_M`]) nearly never,
//! up to [`VIA_MAX_TURN_DEG`] it nearly never reports a via-point kink, and
//! past [`VIA_REFUSE_TURN_DEG`] it reports one on most widths.

/// Smallest turn (degrees) at which a two-path crossing must be a vertex.
pub const VERTEX_MIN_TURN_DEG: f64 = 80.0;

/// Largest turn (degrees) below which a two-path crossing is a bend of one
/// edge and must not be a vertex.
pub const BEND_MAX_TURN_DEG: f64 = 20.0;

/// Widest path (m) a bend may have: a two-path crossing with a wider path
/// is never a bend (below [`VERTEX_MIN_TURN_DEG`] it is in the grey band at
/// any turn, since vision reports the crossing's disc, wider than such a
/// path, even where the path runs on straight).
pub const BEND_MAX_WIDTH_M: f64 = 2.5;

/// Largest turn (degrees) of a path at a via point, measured between the
/// points [`VIA_PROBE_M`] back and ahead along it, at which vision nearly
/// never takes the kink or arc for a crossing: the generator stays within it, and the loader
/// names every sharper via point in the world's notes. A sharper one, up to
/// [`VIA_REFUSE_TURN_DEG`], a map may have as a vertex or not.
pub const VIA_MAX_TURN_DEG: f64 = 40.0;

/// How far back and ahead along a path its turn at a via point is measured
/// (from the via point to each of the two points), m. A kink turns by the
/// same at any probe; an arc turns by more the farther its ends are seen.
/// At this probe vision's reports of arcs and of kinks follow the same
/// turn, which the crossings' 3 m probe misses for tight arcs (the arc
/// sweep of `bends`, its figures in `docs/vision/arcs.md`).
pub const VIA_PROBE_M: f64 = 5.0;

/// Turn (degrees) at a via point beyond which the loader refuses the world:
/// vision often reports such a kink as a crossing.
pub const VIA_REFUSE_TURN_DEG: f64 = 55.0;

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

/// What the contract makes of a two-path crossing turning by `turn_deg`
/// whose wider path is `widest_m` wide.
pub fn classify_two_path(turn_deg: f64, widest_m: f64) -> TwoPathKind {
    if turn_deg >= VERTEX_MIN_TURN_DEG {
        TwoPathKind::Vertex
    } else if turn_deg >= BEND_MAX_TURN_DEG || widest_m > BEND_MAX_WIDTH_M {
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
        let w = BEND_MAX_WIDTH_M;
        assert_eq!(classify_two_path(90.0, w), TwoPathKind::Vertex);
        assert_eq!(
            classify_two_path(VERTEX_MIN_TURN_DEG, w),
            TwoPathKind::Vertex
        );
        assert_eq!(classify_two_path(BEND_MAX_TURN_DEG, w), TwoPathKind::Either);
        assert_eq!(
            classify_two_path(BEND_MAX_TURN_DEG - 0.1, w),
            TwoPathKind::Bend
        );
    }

    #[test]
    fn a_crossing_of_a_wider_path_is_never_a_bend() {
        let w = BEND_MAX_WIDTH_M + 0.1;
        assert_eq!(classify_two_path(0.0, w), TwoPathKind::Either);
        assert_eq!(
            classify_two_path(VERTEX_MIN_TURN_DEG, w),
            TwoPathKind::Vertex
        );
    }
}
