//! [`Detection`]: crossing detection while traversing (paper, section 3.2):
//! the path widens beyond its filtered typical width for some frames, or the
//! path ends inside the view for some frames.

use crate::config::VisionConfig;
use crate::filter::AdaptiveFilter2;
use crate::genav::core::Tick;
use crate::traverse::{PathFeatures, ViewGeometry};

/// The typical path width (filtered) and the counts of consecutive frames
/// that saw the path widen or end.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Detection {
    pub width_f: AdaptiveFilter2,
    pub departures: u32,
    pub ends: u32,
}

impl Detection {
    pub fn new(cfg: &VisionConfig) -> Detection {
        Detection {
            width_f: AdaptiveFilter2::new(cfg.width_process_noise, 0.01, cfg.filter_adapt_rate),
            departures: 0,
            ends: 0,
        }
    }

    pub fn reset(&mut self) {
        self.width_f.reset();
        self.departures = 0;
        self.ends = 0;
    }

    /// Takes one traversed frame (`rows` path rows; detection is `allowed`
    /// outside the inhibition after a crossing); true when a crossing is
    /// detected.
    pub fn observe(
        &mut self,
        cfg: &VisionConfig,
        geo: &ViewGeometry,
        t: &Tick,
        allowed: bool,
        rows: usize,
    ) -> bool {
        let feats = &t.feats;
        let armed = allowed && self.width_f.updates() >= cfg.arm_frames;
        // The widest row against the predicted (filtered typical) width.
        let z = feats.width_m;
        let pred = self.width_f.predict_value();
        let gate = (cfg.width_departure_ratio * pred).max(cfg.width_departure_min_m);
        let departs = armed && z.is_finite() && z - pred > gate;
        if departs {
            self.departures += 1;
        } else {
            self.departures = 0;
            if feats.median_width_m.is_finite() {
                self.width_f.step(feats.median_width_m, None);
            }
        }
        let pos = t.pos();
        tracing::trace!(
            now_s = t.now as f64 * 1e-9,
            x = pos.x,
            y = pos.y,
            z,
            pred,
            gate,
            armed,
            departures = self.departures,
            reach = feats.reach_m,
            ends_inside = feats.ends_inside,
            rows,
            "traverse"
        );
        let ends = armed && feats.ends_inside && feats.reach_m < geo.far_m - cfg.end_margin_m;
        self.ends = if ends { self.ends + 1 } else { 0 };
        self.departures >= cfg.departure_frames || self.ends >= cfg.end_frames
    }

    /// Whether the last detection was the path ending (not widening).
    pub fn by_end(&self, cfg: &VisionConfig) -> bool {
        self.ends >= cfg.end_frames
    }

    /// The path width to assume, m: the filtered one once it has settled.
    pub fn path_width(&self, f: &PathFeatures) -> f64 {
        let w = if self.width_f.updates() >= 3 {
            self.width_f.value()
        } else {
            f.median_width_m
        };
        if w.is_finite() {
            w.clamp(0.8, 3.0)
        } else {
            1.5
        }
    }
}
