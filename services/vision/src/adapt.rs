//! [`ColorAdapter`]: adaptive path colour (the paper's future work). It learns
//! the HSV statistics of the path in front of the robot (the middle of the
//! traversed rows) and, every few frames, recompiles the lookup table from the
//! configured boxes plus a learnt box of `mean ± k·sd`, its saturation and value kept inside the configured
//! boxes widened by a margin and its hue half-width capped, so that it cannot
//! drift onto the grass.

use crate::color::{rgb_to_hsv, ColorLut};
use crate::config::{HsvRange, VisionConfig};
use crate::traverse::{Traversal, ViewGeometry};

/// Largest half-width of the learnt hue box, degrees.
pub const MAX_HUE_HALF_DEG: f64 = 45.0;

/// Running colour statistics of the path.
#[derive(Debug, Clone)]
pub struct ColorAdapter {
    rate: f64,
    sigmas: f64,
    every: u32,
    frames: u32,
    n: u64,
    /// Means and mean squares of hue (unit vector), sat, val.
    hc: f64,
    hs: f64,
    s: [f64; 2],
    v: [f64; 2],
    limit: HsvRange,
    base: Vec<HsvRange>,
    spec: Vec<HsvRange>,
    learnt: Option<HsvRange>,
}

impl ColorAdapter {
    pub fn new(cfg: &VisionConfig) -> Self {
        // The hull of the configured boxes' saturation and value, widened:
        // the learnt box stays inside (hue is bounded by MAX_HUE_HALF_DEG).
        let mut lim = cfg.colour.path_hsv[0];
        for r in &cfg.colour.path_hsv[1..] {
            lim.sat_min = lim.sat_min.min(r.sat_min);
            lim.sat_max = lim.sat_max.max(r.sat_max);
            lim.val_min = lim.val_min.min(r.val_min);
            lim.val_max = lim.val_max.max(r.val_max);
        }
        lim.sat_min = (lim.sat_min - 0.05).max(0.0);
        lim.sat_max = (lim.sat_max + 0.1).min(1.0);
        lim.val_min = (lim.val_min - 0.1).max(0.0);
        lim.val_max = (lim.val_max + 0.05).min(1.0);
        ColorAdapter {
            rate: cfg.colour.adapt_rate,
            sigmas: cfg.colour.adapt_sigmas,
            every: cfg.colour.adapt_every_frames.max(1),
            frames: 0,
            n: 0,
            hc: 0.0,
            hs: 0.0,
            s: [0.0; 2],
            v: [0.0; 2],
            limit: lim,
            base: cfg.colour.base_hsv.clone(),
            spec: cfg.colour.path_hsv.clone(),
            learnt: None,
        }
    }

    /// The box learnt so far.
    pub fn learnt(&self) -> Option<HsvRange> {
        self.learnt
    }

    /// Feeds one traversed frame; returns a new table when it is time to rebuild.
    pub fn observe(&mut self, frame: &[u8], t: &Traversal, geo: &ViewGeometry) -> Option<ColorLut> {
        if t.rows.len() < 20 {
            return None;
        }
        let w = geo.width;
        for r in t.rows.iter().step_by(4) {
            let (l, rr) = (r.left as usize, r.right as usize);
            let span = rr - l;
            let (a, b) = (l + span / 5, rr - span / 5);
            for u in (a..=b).step_by(8) {
                let i = (r.v as usize * w + u) * 3;
                let Some(p) = frame.get(i..i + 3) else {
                    continue;
                };
                let (h, s, v) = rgb_to_hsv(p[0] as f64, p[1] as f64, p[2] as f64);
                // Fast start, then slow adaptation.
                let k = if self.n < 2000 {
                    1.0 / (self.n as f64 + 1.0)
                } else {
                    self.rate / 100.0
                };
                let hr = h.to_radians();
                self.hc += k * (hr.cos() - self.hc);
                self.hs += k * (hr.sin() - self.hs);
                self.s[0] += k * (s - self.s[0]);
                self.s[1] += k * (s * s - self.s[1]);
                self.v[0] += k * (v - self.v[0]);
                self.v[1] += k * (v * v - self.v[1]);
                self.n += 1;
            }
        }
        self.frames += 1;
        if self.n < 500 || !self.frames.is_multiple_of(self.every) {
            return None;
        }
        let hm = self.hs.atan2(self.hc).to_degrees().rem_euclid(360.0);
        let rlen = (self.hc * self.hc + self.hs * self.hs)
            .sqrt()
            .clamp(1e-6, 1.0);
        let hsd = (-2.0 * rlen.ln()).sqrt().to_degrees().max(2.0);
        let ssd = (self.s[1] - self.s[0] * self.s[0])
            .max(1e-6)
            .sqrt()
            .max(0.02);
        let vsd = (self.v[1] - self.v[0] * self.v[0])
            .max(1e-6)
            .sqrt()
            .max(0.03);
        let k = self.sigmas;
        let lim = self.limit;
        let r = HsvRange {
            // The hue box may wrap through 0 (min > max); its half-width is capped.
            hue_min_deg: (hm - (k * hsd).min(MAX_HUE_HALF_DEG)).rem_euclid(360.0),
            hue_max_deg: (hm + (k * hsd).min(MAX_HUE_HALF_DEG)).rem_euclid(360.0),
            sat_min: (self.s[0] - k * ssd).clamp(lim.sat_min, lim.sat_max),
            sat_max: (self.s[0] + k * ssd).clamp(lim.sat_min, lim.sat_max),
            val_min: (self.v[0] - k * vsd).clamp(lim.val_min, lim.val_max),
            val_max: (self.v[0] + k * vsd).clamp(lim.val_min, lim.val_max),
        };
        if r.hue_max_deg - r.hue_min_deg < 4.0
            || r.sat_max - r.sat_min < 0.04
            || r.val_max - r.val_min < 0.06
        {
            return None;
        }
        self.learnt = Some(r);
        // The learnt box extends the specification (shadowed gravel, for one,
        // is rarely in front of the robot at start), it does not replace it.
        let mut boxes = self.spec.clone();
        boxes.push(r);
        Some(ColorLut::compile(&boxes, &self.base))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::color::{rgb_to_hsv, PATH};
    use crate::traverse::traverse;
    use vtm_geom::CameraModel;

    #[test]
    fn learns_the_path_colour_in_front_and_keeps_grass_out() {
        let cam = CameraModel::default();
        let mut cfg = VisionConfig::default();
        cfg.colour.adapt_every_frames = 5;
        let geo = ViewGeometry::new(&cam, cfg.traverse.max_range_m);
        let lut0 = ColorLut::compile(&cfg.colour.path_hsv, &cfg.colour.base_hsv);
        // A straight 1.6 m path of one gravel colour with noise, on grass.
        let mut frame = vec![0u8; 640 * 480 * 3];
        let mut seed = 5u32;
        for v in 0..480 {
            for u in 0..640 {
                seed = seed.wrapping_mul(1664525).wrapping_add(1013904223);
                let n = (seed >> 28) as i32 - 8;
                let on = cam
                    .pixel_to_ground(u as f64, v as f64)
                    .is_some_and(|g| g.y.abs() <= 0.8);
                let c = if on { [150, 135, 110] } else { [70, 120, 50] };
                for k in 0..3 {
                    frame[(v * 640 + u) * 3 + k] = (c[k] + n).clamp(0, 255) as u8;
                }
            }
        }
        let mut t = Traversal::default();
        traverse(&frame, &lut0, &geo, 4, 40, 4, 40, &mut t);
        let mut a = ColorAdapter::new(&cfg);
        let mut lut = None;
        for _ in 0..20 {
            if let Some(l) = a.observe(&frame, &t, &geo) {
                lut = Some(l);
            }
        }
        let lut = lut.expect("a table was rebuilt");
        let r = a.learnt().expect("a box was learnt");
        let (h, s, v) = rgb_to_hsv(150.0, 135.0, 110.0);
        assert!(
            r.contains(h, s, v),
            "{r:?} misses the path colour {h} {s} {v}"
        );
        // A tight box, and grass stays out.
        assert!(r.sat_max - r.sat_min < 0.4, "{r:?}");
        assert_eq!(lut.class(150, 135, 110) & PATH, PATH);
        assert_eq!(lut.class(70, 120, 50), 0);
    }
}
