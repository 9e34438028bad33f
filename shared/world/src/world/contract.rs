//! The map contract applied to a world ([`crate::contract`]): what each
//! crossing is for the map (a vertex, a bend inside one edge, or either), and
//! the one-line notes naming every two-path crossing that turns by less than
//! [`VERTEX_MIN_TURN_DEG`].

use super::World;
use crate::contract::{
    classify_two_path, two_path_turn_deg, TwoPathKind, BEND_MAX_TURN_DEG, BEND_MAX_WIDTH_M,
    VERTEX_MIN_TURN_DEG,
};

/// What the map contract makes of one crossing of a world.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum CrossingKind {
    /// A map vertex: three or more paths, a dead end, the base, a two-path
    /// crossing turning by at least [`VERTEX_MIN_TURN_DEG`], or one whose
    /// two exits are the ends of one loop path.
    Vertex,
    /// A two-path crossing in the grey band (turning by less than
    /// [`VERTEX_MIN_TURN_DEG`], and by at least [`BEND_MAX_TURN_DEG`] or
    /// with a path wider than [`BEND_MAX_WIDTH_M`]): a map may have it or
    /// not.
    Either { turn_deg: f64 },
    /// A two-path crossing turning by less than [`BEND_MAX_TURN_DEG`], of
    /// paths at most [`BEND_MAX_WIDTH_M`] wide: a bend inside one edge,
    /// which a map must not have as a vertex.
    Bend { turn_deg: f64 },
}

impl World {
    /// The turn (degrees) of the path through a crossing of exactly two
    /// exits of two different paths (`None` for any other crossing).
    pub fn two_path_turn_deg(&self, crossing: usize) -> Option<f64> {
        match self.exits(crossing)[..] {
            [a, b] if a.path != b.path => Some(two_path_turn_deg(a.azimuth_deg, b.azimuth_deg)),
            _ => None,
        }
    }

    /// What the map contract makes of a crossing. The base is always a
    /// vertex.
    pub fn crossing_kind(&self, crossing: usize) -> CrossingKind {
        if crossing == self.base.crossing {
            return CrossingKind::Vertex;
        }
        match self.two_path_turn_deg(crossing) {
            None => CrossingKind::Vertex,
            Some(turn_deg) => match classify_two_path(turn_deg, self.widest_path_m(crossing)) {
                TwoPathKind::Vertex => CrossingKind::Vertex,
                TwoPathKind::Either => CrossingKind::Either { turn_deg },
                TwoPathKind::Bend => CrossingKind::Bend { turn_deg },
            },
        }
    }

    /// One line per two-path crossing that turns by less than
    /// [`VERTEX_MIN_TURN_DEG`], naming it and what the map makes of it, in
    /// file order, then one per via point sharper than
    /// [`crate::contract::VIA_MAX_TURN_DEG`] (the via points' grey band,
    /// [`World::grey_vias`]: a map may have a vertex there or not). A
    /// caller prefixes the file name.
    pub fn notes(&self) -> Vec<String> {
        let mut notes = self.crossing_notes();
        notes.extend(self.via_notes());
        notes
    }

    fn crossing_notes(&self) -> Vec<String> {
        (0..self.crossings.len())
            .filter_map(|c| {
                let id = &self.crossings[c].id;
                match self.crossing_kind(c) {
                    CrossingKind::Vertex => None,
                    CrossingKind::Bend { turn_deg } => Some(format!(
                        "crossing {id} turns {turn_deg:.0} deg: a bend inside one edge, \
                         not a map vertex (vertices turn >= {VERTEX_MIN_TURN_DEG:.0} deg)"
                    )),
                    CrossingKind::Either { turn_deg } if turn_deg < BEND_MAX_TURN_DEG => {
                        Some(format!(
                            "crossing {id} turns {turn_deg:.0} deg with a path wider than \
                             {BEND_MAX_WIDTH_M} m: in the grey band (a bend of paths up to \
                             {BEND_MAX_WIDTH_M} m wide, but vision may report a wider one), a map \
                             may have it as a vertex or not"
                        ))
                    }
                    CrossingKind::Either { turn_deg } => Some(format!(
                        "crossing {id} turns {turn_deg:.0} deg: in the grey band \
                         ({BEND_MAX_TURN_DEG:.0}-{VERTEX_MIN_TURN_DEG:.0} deg), a map may have it \
                         as a vertex or not"
                    )),
                }
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::score::{exact_map, score, GroundTruth};

    /// Dead end A (north of X), X, and a fork C to the dead ends D and E:
    /// the path turns at X by `turn` degrees. `base` and `start` name the
    /// base crossing and the start's `from`-`toward`.
    fn world(turn: f64, base: &str, start: (&str, &str)) -> Result<World, crate::WorldError> {
        world_of_width(turn, base, start, 1.5)
    }

    /// As [`world`], the paths through X `width_m` wide.
    fn world_of_width(
        turn: f64,
        base: &str,
        start: (&str, &str),
        width_m: f64,
    ) -> Result<World, crate::WorldError> {
        let a = turn.to_radians();
        let c = [12.0 * a.sin(), -12.0 * a.cos()];
        // D and E 50 degrees either side of the way on (azimuth 180 - turn).
        let (l, r) = ((130.0 - turn).to_radians(), (230.0 - turn).to_radians());
        World::from_toml_str(&format!(
            r#"format = "vtm-world/1"
name = "bend"
[[crossing]]
id = "A"
at = [0.0, 12.0]
[[crossing]]
id = "X"
at = [0.0, 0.0]
[[crossing]]
id = "C"
at = [{cx}, {cy}]
[[crossing]]
id = "D"
at = [{dx}, {dy}]
[[crossing]]
id = "E"
at = [{ex}, {ey}]
[[path]]
between = ["A", "X"]
width_m = {width_m}
[[path]]
between = ["X", "C"]
width_m = {width_m}
[[path]]
between = ["C", "D"]
[[path]]
between = ["C", "E"]
[base]
crossing = "{base}"
[start]
from = "{}"
toward = "{}"
"#,
            start.0,
            start.1,
            cx = c[0],
            cy = c[1],
            dx = c[0] + 10.0 * l.sin(),
            dy = c[1] + 10.0 * l.cos(),
            ex = c[0] + 10.0 * r.sin(),
            ey = c[1] + 10.0 * r.cos(),
        ))
    }

    #[test]
    fn a_near_straight_crossing_is_noted_and_contracted() {
        let w = world(12.0, "A", ("C", "D")).unwrap();
        let x = w.crossing_index("X").unwrap();
        assert!((w.two_path_turn_deg(x).unwrap() - 12.0).abs() < 1e-6);
        assert!(matches!(w.crossing_kind(x), CrossingKind::Bend { .. }));
        assert_eq!(
            w.notes(),
            vec![format!(
                "crossing X turns 12 deg: a bend inside one edge, not a map vertex \
                 (vertices turn >= {VERTEX_MIN_TURN_DEG:.0} deg)"
            )]
        );
        let t = GroundTruth::from_world(&w);
        assert_eq!(t.exits.len(), 4);
        assert_eq!(t.vertex_of(x), None);
        // The exact map is correct; a map with X as a vertex is not.
        assert!(score(&exact_map(&w), &w).correct);
        let with_x = GroundTruth::every_crossing(&w).exact_map();
        assert!(!score(&with_x, &w).correct);
    }

    /// Issue 30's must-show turns, scored by the contract: at 5 and 15
    /// degrees X is a bend (a map without it correct, with it wrong), at 25
    /// in the grey band (correct either way); a map missing the fork C is
    /// wrong at every turn.
    #[test]
    fn crossings_turning_5_15_and_25_degrees_are_scored_by_the_contract() {
        const { assert!(15.0 < BEND_MAX_TURN_DEG && BEND_MAX_TURN_DEG <= 25.0) };
        for turn in [5.0, 15.0, 25.0] {
            let w = world(turn, "A", ("C", "D")).unwrap();
            let x = w.crossing_index("X").unwrap();
            let every = GroundTruth::every_crossing(&w);
            let with_x = every.exact_map();
            let without_x = every.contract(&[x]).exact_map();
            let grey = turn >= BEND_MAX_TURN_DEG;
            assert_eq!(
                w.crossing_kind(x),
                if grey {
                    CrossingKind::Either {
                        turn_deg: w.two_path_turn_deg(x).unwrap(),
                    }
                } else {
                    CrossingKind::Bend {
                        turn_deg: w.two_path_turn_deg(x).unwrap(),
                    }
                },
                "{turn}"
            );
            let s = score(&without_x, &w);
            assert!(s.correct, "{turn} deg without X: {:?}", s.reasons);
            let s = score(&with_x, &w);
            assert_eq!(s.correct, grey, "{turn} deg with X: {:?}", s.reasons);
            // C (three paths) contracted away: wrong, whatever X is.
            let c = w.crossing_index("C").unwrap();
            let mut no_c = every.contract(&[x]).exact_map();
            let cv = every.contract(&[x]).vertex_of(c).unwrap() as u32;
            no_c.vertices.retain(|v| v.id != cv);
            no_c.edges.retain(|e| e.from != cv && e.to != Some(cv));
            assert!(!score(&no_c, &w).correct, "{turn} deg without C");
        }
    }

    /// The tuning world `tests/worlds/lollipop-bend.toml` (a lollipop in
    /// the map's terms): its loop, drawn as two paths B-C through the bend
    /// C, is one path of the ground truth leaving B and coming back into
    /// it, and its exact map is correct.
    #[test]
    fn a_loop_drawn_through_a_bend_is_one_loop_path_of_the_map() {
        let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../tests/worlds/lollipop-bend.toml");
        let w = World::load(&p).unwrap_or_else(|e| panic!("{e}"));
        let (b, c) = (
            w.crossing_index("B").unwrap(),
            w.crossing_index("C").unwrap(),
        );
        assert!(matches!(w.crossing_kind(c), CrossingKind::Bend { .. }));
        let t = GroundTruth::from_world(&w);
        assert_eq!(t.vertex_of(c), None);
        let b = t.vertex_of(b).unwrap();
        let ends: Vec<_> = t.exits[b].iter().filter(|x| x.to == b).collect();
        assert_eq!(ends.len(), 2, "{:?}", t.exits[b]);
        assert_eq!(ends[0].path, ends[1].path);
        assert_eq!((t.exits.len(), t.paths()), (3, 3));
        assert!(score(&t.exact_map(), &w).correct);
    }

    #[test]
    fn a_corner_is_a_vertex_and_not_noted() {
        let w = world(90.0, "A", ("C", "D")).unwrap();
        let x = w.crossing_index("X").unwrap();
        assert_eq!(w.crossing_kind(x), CrossingKind::Vertex);
        assert!(w.notes().is_empty());
        assert_eq!(GroundTruth::from_world(&w).exits.len(), 5);
    }

    #[test]
    fn a_grey_band_crossing_is_noted_and_may_be_mapped_either_way() {
        let mid = 0.5 * (BEND_MAX_TURN_DEG + VERTEX_MIN_TURN_DEG);
        let w = world(mid, "A", ("C", "D")).unwrap();
        let x = w.crossing_index("X").unwrap();
        assert!(matches!(w.crossing_kind(x), CrossingKind::Either { .. }));
        let notes = w.notes();
        assert_eq!(notes.len(), 1);
        assert!(notes[0].starts_with("crossing X turns"), "{notes:?}");
        assert!(notes[0].contains("grey band"), "{notes:?}");
        let t = GroundTruth::from_world(&w);
        assert_eq!(t.optional, vec![t.vertex_of(x).unwrap()]);
        assert!(score(&t.exact_map(), &w).correct);
        assert!(score(&t.contract(&t.optional).exact_map(), &w).correct);
    }

    #[test]
    fn a_near_straight_crossing_of_a_wide_path_is_in_the_grey_band() {
        let w = world_of_width(5.0, "A", ("C", "D"), BEND_MAX_WIDTH_M + 0.5).unwrap();
        let x = w.crossing_index("X").unwrap();
        assert!(matches!(w.crossing_kind(x), CrossingKind::Either { .. }));
        let notes = w.notes();
        assert!(notes[0].contains("with a path wider than"), "{notes:?}");
        let t = GroundTruth::from_world(&w);
        assert!(score(&t.exact_map(), &w).correct);
        assert!(score(&t.contract(&t.optional).exact_map(), &w).correct);
        // As narrow as a bend may be, it is one.
        let w = world_of_width(5.0, "A", ("C", "D"), BEND_MAX_WIDTH_M).unwrap();
        assert!(matches!(w.crossing_kind(x), CrossingKind::Bend { .. }));
    }

    #[test]
    fn a_base_or_start_at_a_bend_is_refused_with_a_plain_message() {
        for (base, start) in [("X", ("C", "D")), ("A", ("A", "X")), ("A", ("X", "C"))] {
            let e = world(10.0, base, start).unwrap_err().to_string();
            assert!(e.contains("crossing \"X\""), "{e}");
            assert!(e.contains("a bend inside one edge"), "{e}");
        }
        // A corner may carry both.
        assert!(world(90.0, "X", ("X", "C")).is_ok());
    }
}
