//! What a world has, read off the loaded world (not off the generator's
//! bookkeeping): parallel paths, two-path crossings by the map contract's
//! class, widths, curved paths. A garden-variety world carries it in its
//! `description`; the binary prints it and tallies a set against the quotas.

use std::collections::HashMap;
use std::fmt;

use vtm_geom::contract::{classify_two_path, two_path_turn_deg, TwoPathKind};
use vtm_world::World;

/// Two-path crossings turning by less than this (degrees) are listed in a
/// world's note.
pub const NOTE_TURN_DEG: f64 = 60.0;

/// What one world has.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Summary {
    /// Pairs of crossings joined by two or more paths.
    pub parallel_pairs: usize,
    /// Of those, pairs joined by three or more.
    pub triple_pairs: usize,
    /// Of those, pairs whose longest path is at least 1.5 times the shortest.
    pub long_short_pairs: usize,
    /// Turns (degrees) of the two-path crossings other than the base, ascending.
    pub two_path_turns_deg: Vec<f64>,
    /// What the contract makes of each of them (in no order).
    pub two_path_kinds: Vec<TwoPathKind>,
    /// Paths with via points.
    pub curved_paths: usize,
    /// Narrowest and widest path, metres.
    pub width_range_m: (f64, f64),
}

impl Summary {
    /// Reads what `world` has.
    pub fn of(world: &World) -> Summary {
        let mut pairs: HashMap<(usize, usize), Vec<f64>> = HashMap::new();
        for p in &world.paths {
            let key = (p.a.min(p.b), p.a.max(p.b));
            pairs.entry(key).or_default().push(p.length_m);
        }
        let mut s = Summary {
            width_range_m: (f64::INFINITY, 0.0),
            ..Summary::default()
        };
        for lengths in pairs.values().filter(|l| l.len() >= 2) {
            s.parallel_pairs += 1;
            s.triple_pairs += usize::from(lengths.len() >= 3);
            let lo = lengths.iter().copied().fold(f64::INFINITY, f64::min);
            let hi = lengths.iter().copied().fold(0.0, f64::max);
            s.long_short_pairs += usize::from(hi >= 1.5 * lo);
        }
        for c in (0..world.crossings.len()).filter(|&c| c != world.base.crossing) {
            let ex = world.exits(c);
            if ex.len() != 2 {
                continue;
            }
            let turn = two_path_turn_deg(ex[0].azimuth_deg, ex[1].azimuth_deg);
            s.two_path_turns_deg.push(turn);
            s.two_path_kinds
                .push(classify_two_path(turn, world.widest_path_m(c)));
        }
        s.two_path_turns_deg.sort_by(f64::total_cmp);
        for p in &world.paths {
            s.curved_paths += usize::from(p.points.len() > 2);
            s.width_range_m.0 = s.width_range_m.0.min(p.width_m);
            s.width_range_m.1 = s.width_range_m.1.max(p.width_m);
        }
        s
    }

    /// Two-path crossings (not the base) the contract puts in class `kind`.
    pub fn two_path(&self, kind: TwoPathKind) -> usize {
        self.two_path_kinds.iter().filter(|&&k| k == kind).count()
    }

    /// Whether the world has two-path crossings turning by less than the
    /// contract's vertex threshold (bends or in the grey band).
    pub fn has_near_straight(&self) -> bool {
        self.two_path(TwoPathKind::Bend) + self.two_path(TwoPathKind::Either) > 0
    }

    /// The note a generated world's description carries: what it has, with
    /// the turns themselves rather than their class (the contract's
    /// thresholds may move; the world does not).
    pub fn note(&self) -> String {
        let turns: Vec<String> = (self.two_path_turns_deg.iter())
            .filter(|&&t| t < NOTE_TURN_DEG)
            .map(|t| format!("{t:.0}"))
            .collect();
        format!(
            "{} parallel pairs ({} of three paths, {} long and short); \
             two-path crossings turning under {NOTE_TURN_DEG:.0} degrees: {}; \
             widths {:.1}-{:.1} m; {} curved paths",
            self.parallel_pairs,
            self.triple_pairs,
            self.long_short_pairs,
            if turns.is_empty() {
                "none".to_string()
            } else {
                turns.join(", ")
            },
            self.width_range_m.0,
            self.width_range_m.1,
            self.curved_paths
        )
    }

    pub fn has_parallel(&self) -> bool {
        self.parallel_pairs > 0
    }
}

impl fmt::Display for Summary {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{} parallel pairs ({} of three paths, {} long and short); \
             two-path crossings by the contract: {} bends, {} grey, {} vertices; \
             widths {:.1}-{:.1} m; {} curved paths",
            self.parallel_pairs,
            self.triple_pairs,
            self.long_short_pairs,
            self.two_path(TwoPathKind::Bend),
            self.two_path(TwoPathKind::Either),
            self.two_path(TwoPathKind::Vertex),
            self.width_range_m.0,
            self.width_range_m.1,
            self.curved_paths
        )
    }
}
