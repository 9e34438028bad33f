//! The `paper` strategy: Košnar, Krajník, Přeučil, "Visual Topological
//! Mapping", section 2, as published.
//!
//! - A new vertex at every crossing reached by an unexplored exit, with the
//!   complementary edge from the entry azimuth; an explored exit leads to
//!   the vertex it led to before.
//! - Greedy: a uniform random choice among the unexplored exits of the
//!   current vertex; with none, the first exit of the way to the nearest
//!   vertex with an unexplored exit.
//! - The metric heuristic: after `heuristic_after_s` without seeing the
//!   base, the unexplored exit is drawn by a roulette wheel weighted by its
//!   deviation from the odometric direction to the base.
//! - The merging phase on a base sighting (Algorithms 2 and 3,
//!   [`Graph::merge`]) and the terminal condition (no vertex has an
//!   unexplored exit).
//!
//! Where the explorer running it still differs from the paper (the walk
//! all strategies share, `crate::explorer`):
//! - "nearest" counts hops, with metres only to break ties
//!   ([`Graph::route_to`]); the paper measures distance;
//! - it refutes exits that vision reports unavailable (removes them from
//!   the map and decides again), which the paper does not describe;
//! - when unexplored exits remain but none is reachable from the current
//!   vertex, it repeats the last exit instead of completing.

use super::{uniform, vec2, ExplorerConfig, Leg, Placed, Report, Strategy};
use crate::model::{Graph, Slot, SlotId, VertexId};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use vtm_geom::geometry::{azimuth_diff_deg, bearing_deg, wrap_deg};

/// Tunables of the [`Paper`] strategy.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PaperConfig {
    /// Azimuth precision: two exits are of the same type within it (degrees).
    pub precision_deg: f64,
    /// Metric heuristic: after this long without seeing the base, unexplored
    /// exits are chosen by a roulette wheel favouring the base direction.
    pub heuristic_after_s: f64,
    /// Roulette weight of an exit: `180 - deviation + heuristic_floor`.
    pub heuristic_floor: f64,
}

impl Default for PaperConfig {
    fn default() -> Self {
        PaperConfig {
            precision_deg: 20.0,
            heuristic_after_s: 300.0,
            heuristic_floor: 20.0,
        }
    }
}

/// The published strategy (see the module documentation).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Paper {
    cfg: PaperConfig,
}

impl Paper {
    pub fn new(cfg: PaperConfig) -> Self {
        Paper { cfg }
    }
}

/// Adds an unexplored slot at `az` to `v`; returns its index.
fn push_slot(g: &mut Graph, v: VertexId, az: f64) -> SlotId {
    g[v].slots.push(Slot::new(az))
}

impl Strategy for Paper {
    fn config(&self) -> ExplorerConfig {
        ExplorerConfig::Paper(self.cfg)
    }

    fn precision_deg(&self) -> f64 {
        self.cfg.precision_deg
    }

    /// An explored exit leads where it led; an unexplored one to a new
    /// vertex with the complementary edge. Seeing the base merges the
    /// current vertex into it (the merging phase).
    fn arrive(&mut self, g: &mut Graph, leg: Leg, r: &Report, travelled_m: f64) -> Placed {
        let tol = self.cfg.precision_deg;
        let u = g.find(leg.from);
        let odom = r.odom_m;
        let disp = [odom[0] - leg.odom_m[0], odom[1] - leg.odom_m[1]];
        let est = [g[u].pos[0] + disp[0], g[u].pos[1] + disp[1]];
        let slot = g.slot_near(u, leg.azimuth_deg, tol);
        let known = slot.and_then(|k| g[u].slots[k].to.map(|t| g.find(t)));
        let v = match known {
            Some(t) => t,
            None => {
                // An unexplored exit: a new vertex, with the complementary edge.
                let v = g.add_vertex(est, r.base_seen && g.base.is_none());
                let k = slot.unwrap_or_else(|| push_slot(g, u, wrap_deg(leg.azimuth_deg)));
                g[u].slots[k].to = Some(v);
                g[u].slots[k].length_m = Some(travelled_m);
                for &a in r.exits {
                    g.observe_slot(v, a, tol, None);
                }
                if let Some(en) = r.entry {
                    let back = g
                        .slot_near(v, en, tol)
                        .unwrap_or_else(|| push_slot(g, v, en));
                    g[v].slots[back].to = Some(u);
                    g[v].slots[back].length_m = Some(travelled_m);
                }
                g.find(v)
            }
        };
        let mut v = g.find(v);
        let mut base_merge = false;
        if r.base_seen {
            match g.base {
                None => {
                    g[v].base = true;
                    g.base = Some(v);
                }
                Some(b) if g.find(b) != v => {
                    // Merging phase: the current vertex is the base.
                    let b = g.find(b);
                    let _ = g.merge(b, v, None, tol);
                    base_merge = true;
                    v = g.find(b);
                }
                _ => {}
            }
        }
        Placed {
            vertex: v,
            base_merge,
            short_of_m: None,
        }
    }

    /// Uniform among `open`, or by the metric heuristic's roulette wheel
    /// once the base has not been seen for `heuristic_after_s`.
    fn choose(
        &self,
        g: &Graph,
        rng: &mut ChaCha8Rng,
        at: VertexId,
        open: &[SlotId],
        _entry_deg: Option<f64>,
        since_base_s: f64,
    ) -> SlotId {
        if let Some(b) = g.base.map(|b| g.find(b)) {
            if b != at && since_base_s > self.cfg.heuristic_after_s && open.len() > 1 {
                // Metric heuristic: roulette wheel by deviation from the base direction.
                let toward = bearing_deg(vec2(g[at].pos), vec2(g[b].pos));
                let w: Vec<f64> = open
                    .iter()
                    .map(|&k| {
                        180.0 - azimuth_diff_deg(g[at].slots[k].azimuth_deg, toward).abs()
                            + self.cfg.heuristic_floor
                    })
                    .collect();
                let total: f64 = w.iter().sum();
                let mut r = rng.gen::<f64>() * total;
                for (i, wi) in w.iter().enumerate() {
                    if r < *wi {
                        return open[i];
                    }
                    r -= wi;
                }
                return open[open.len() - 1];
            }
        }
        uniform(rng, open)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_partial_config_keeps_the_other_defaults_and_refuses_unknown_fields() {
        let c: PaperConfig = serde_json::from_str(r#"{"heuristic_after_s": 60.0}"#).unwrap();
        assert_eq!(c.heuristic_after_s, 60.0);
        assert_eq!(c.precision_deg, PaperConfig::default().precision_deg);
        assert!(serde_json::from_str::<PaperConfig>(r#"{"r_min_m": 1.0}"#).is_err());
    }
}
