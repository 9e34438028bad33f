//! [`Detection`]: crossing detection while traversing (paper, section 3.2):
//! the path widens beyond its filtered typical width for some frames, or the
//! path ends inside the view for some frames.

use crate::config::VisionConfig;
use crate::filter::AdaptiveFilter2;
use crate::genav::core::Tick;
use crate::traverse::{PathFeatures, ViewGeometry};

/// The typical path width (filtered) and the counts of consecutive frames
/// that saw the path widen or end.
/// Persisted with the rest of [`crate::genav::GenavState`], its fields
/// inline.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub(crate) struct Detection {
    pub width_f: AdaptiveFilter2,
    pub departures: u32,
    pub ends: u32,
    /// Consecutive frames whose typical width fell short of the predicted
    /// one by more than the gate (absent in a state written before it was
    /// kept).
    #[serde(default)]
    pub narrowings: u32,
}

impl Detection {
    pub fn new(cfg: &VisionConfig) -> Detection {
        Detection {
            width_f: AdaptiveFilter2::new(
                cfg.traverse.width_process_noise,
                0.01,
                cfg.traverse.filter_adapt_rate,
            ),
            departures: 0,
            ends: 0,
            narrowings: 0,
        }
    }

    pub fn reset(&mut self) {
        self.width_f.reset();
        self.departures = 0;
        self.ends = 0;
        self.narrowings = 0;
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
        let armed = allowed && self.width_f.updates() >= cfg.crossing.arm_frames;
        // The widest row against the predicted (filtered typical) width.
        let z = feats.width_m;
        let pred = self.width_f.predict_value();
        let gate =
            (cfg.crossing.width_departure_ratio * pred).max(cfg.crossing.width_departure_min_m);
        let departs = armed && z.is_finite() && z - pred > gate;
        if departs {
            self.departures += 1;
        } else {
            self.departures = 0;
            // Frames whose path looks much narrower than the typical width,
            // or ends short inside the view (a row run broken by a shadow
            // or noise), are outliers once the width has settled, unless a
            // narrowing persists: they would pull the typical width down
            // and make the next normal frames look like a widening.
            let m = feats.median_width_m;
            let settled = self.width_f.updates() >= cfg.crossing.arm_frames;
            let short = feats.ends_inside && feats.reach_m < geo.far_m - cfg.crossing.end_margin_m;
            let narrow = settled && m.is_finite() && pred - m > gate;
            self.narrowings = if narrow { self.narrowings + 1 } else { 0 };
            let outlier =
                settled && (short || (narrow && self.narrowings < cfg.crossing.departure_frames));
            if m.is_finite() && !outlier {
                self.width_f.step(m, None);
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
        let ends =
            armed && feats.ends_inside && feats.reach_m < geo.far_m - cfg.crossing.end_margin_m;
        self.ends = if ends { self.ends + 1 } else { 0 };
        self.departures >= cfg.crossing.departure_frames || self.ends >= cfg.crossing.end_frames
    }

    /// Whether the last detection was the path ending (not widening).
    pub fn by_end(&self, cfg: &VisionConfig) -> bool {
        self.ends >= cfg.crossing.end_frames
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::crossing::OdomPose;
    use vtm_geom::CameraModel;

    /// Feeds a frame of path width `width_m` (widest row) and `median_m`
    /// (typical), reaching the far edge of the view or, `broken`, ending
    /// 1.6 m ahead; true when a crossing is detected.
    fn frame_of(
        d: &mut Detection,
        cfg: &VisionConfig,
        geo: &ViewGeometry,
        k: u64,
        (width_m, median_m): (f64, f64),
        broken: bool,
    ) -> bool {
        let t = Tick {
            frame: &[],
            now: k * 66_666_667,
            compass: 0.0,
            odom: OdomPose {
                x_m: k as f64 * 0.03,
                ..OdomPose::default()
            },
            feats: PathFeatures {
                width_m,
                median_width_m: median_m,
                reach_m: if broken { 1.6 } else { geo.far_m },
                ends_inside: broken,
                line_ok: true,
                ..PathFeatures::default()
            },
        };
        d.observe(cfg, geo, &t, true, 40)
    }

    /// [`frame_of`] a whole frame.
    fn frame(
        d: &mut Detection,
        cfg: &VisionConfig,
        geo: &ViewGeometry,
        k: u64,
        width_m: f64,
        median_m: f64,
    ) -> bool {
        frame_of(d, cfg, geo, k, (width_m, median_m), false)
    }

    /// Frames whose path run broke in a shadow (seen on generated worlds
    /// of world seed 4, grid-50 and random-40: a path 1.3-1.8 m wide, then
    /// every second or so, and more often deeper in the shadow, a frame
    /// whose path ends 1.5-2.6 m ahead, 0.2-0.8 m wide) are outliers: they
    /// do not pull the typical width down, so the normal frames after them
    /// are no widening. Before, such frames made a crossing 3.5 m after
    /// the last one, in the middle of a path.
    #[test]
    fn frames_broken_by_a_shadow_are_no_crossing() {
        let cfg = VisionConfig::default();
        let geo = ViewGeometry::new(&CameraModel::default(), cfg.traverse.max_range_m);
        let mut d = Detection::new(&cfg);
        for k in 0..600 {
            let broken = k > 30 && (k % 14 == 0 || (k > 300 && k % 5 < 2));
            let w = if broken { (0.55, 0.55) } else { (1.9, 1.78) };
            assert!(
                !frame_of(&mut d, &cfg, &geo, k, w, broken),
                "detected at frame {k}"
            );
        }
        assert!(
            (d.width_f.value() - 1.78).abs() < 0.1,
            "{}",
            d.width_f.value()
        );
        // Whole frames of a narrower look, one at a time, are outliers too.
        for k in 600..800 {
            let w = if k % 7 == 0 { (0.7, 0.6) } else { (1.9, 1.78) };
            assert!(
                !frame(&mut d, &cfg, &geo, k, w.0, w.1),
                "detected at frame {k}"
            );
        }
    }

    /// A path that really narrows is followed, and widening again after it
    /// is detected. (The step itself can look like a widening once the
    /// two-state filter overshoots, with or without the outlier rule.)
    #[test]
    fn a_lasting_narrowing_is_followed() {
        let cfg = VisionConfig::default();
        let geo = ViewGeometry::new(&CameraModel::default(), cfg.traverse.max_range_m);
        let mut d = Detection::new(&cfg);
        for k in 0..60 {
            assert!(!frame(&mut d, &cfg, &geo, k, 1.8, 1.8));
        }
        for k in 60..200 {
            frame(&mut d, &cfg, &geo, k, 1.0, 1.0);
        }
        assert!(
            (d.width_f.value() - 1.0).abs() < 0.2,
            "{}",
            d.width_f.value()
        );
        let detected = (200..210).any(|k| frame(&mut d, &cfg, &geo, k, 1.8, 1.8));
        assert!(detected, "a widening from 1.0 to 1.8 m");
    }
}
