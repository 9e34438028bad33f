//! [`AdaptiveFilter2`]: the paper's "second order linear adaptive filter" for
//! the path middle and width. A constant-velocity Kalman filter (level and
//! slope per frame) whose measurement noise is re-estimated online from the
//! innovations, so its gain follows the actual noise of the scene; measurements
//! outside the innovation gate are reported as departures and not absorbed.

/// A two-state (level, slope) Kalman filter with adaptive measurement noise.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct AdaptiveFilter2 {
    x: [f64; 2],
    p: [[f64; 2]; 2],
    q: f64,
    r: f64,
    r_min: f64,
    adapt: f64,
    updates: u32,
}

/// What one measurement did to the filter.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FilterStep {
    /// The prediction before the measurement.
    pub predicted: f64,
    /// Standard deviation of the innovation.
    pub innovation_sd: f64,
    /// Whether the measurement was absorbed.
    pub accepted: bool,
}

impl AdaptiveFilter2 {
    /// `process_noise`: variance of the slope change per frame; `initial_r`:
    /// first guess of the measurement variance (also its floor / 100);
    /// `adapt`: forgetting factor of the noise estimate in `(0, 1]`.
    pub fn new(process_noise: f64, initial_r: f64, adapt: f64) -> Self {
        AdaptiveFilter2 {
            x: [0.0, 0.0],
            p: [[1e6, 0.0], [0.0, 1e6]],
            q: process_noise.max(1e-12),
            r: initial_r.max(1e-12),
            r_min: (initial_r / 100.0).max(1e-12),
            adapt: adapt.clamp(1e-4, 1.0),
            updates: 0,
        }
    }

    /// Forgets the state (keeps the noise estimate).
    pub fn reset(&mut self) {
        self.x = [0.0, 0.0];
        self.p = [[1e6, 0.0], [0.0, 1e6]];
        self.updates = 0;
    }

    /// Measurements absorbed since the last reset.
    pub fn updates(&self) -> u32 {
        self.updates
    }

    /// The filtered level (0 before the first update).
    pub fn value(&self) -> f64 {
        self.x[0]
    }

    /// The predicted level one frame ahead.
    pub fn predict_value(&self) -> f64 {
        if self.updates < 2 {
            self.x[0]
        } else {
            self.x[0] + self.x[1]
        }
    }

    /// Runs one frame: predict, then absorb `z` unless it is farther than
    /// `gate_abs` from the prediction. A rejected frame still advances the prediction.
    pub fn step(&mut self, z: f64, gate_abs: Option<f64>) -> FilterStep {
        if !z.is_finite() {
            return FilterStep {
                predicted: self.predict_value(),
                innovation_sd: f64::INFINITY,
                accepted: false,
            };
        }
        if self.updates == 0 {
            self.x = [z, 0.0];
            self.p = [[self.r, 0.0], [0.0, self.r]];
            self.updates = 1;
            return FilterStep {
                predicted: z,
                innovation_sd: self.r.sqrt(),
                accepted: true,
            };
        }
        // Predict (F = [[1,1],[0,1]], Q = q * [[1/4,1/2],[1/2,1]]).
        let x0 = self.x[0] + self.x[1];
        let x1 = self.x[1];
        let p = self.p;
        let q = self.q;
        let p00 = p[0][0] + p[0][1] + p[1][0] + p[1][1] + q * 0.25;
        let p01 = p[0][1] + p[1][1] + q * 0.5;
        let p10 = p[1][0] + p[1][1] + q * 0.5;
        let p11 = p[1][1] + q;
        let innov = z - x0;
        let s = p00 + self.r;
        let sd = s.sqrt();
        let accepted = gate_abs.is_none_or(|g| innov.abs() <= g);
        if accepted {
            let k0 = p00 / s;
            let k1 = p10 / s;
            self.x = [x0 + k0 * innov, x1 + k1 * innov];
            self.p = [
                [(1.0 - k0) * p00, (1.0 - k0) * p01],
                [p10 - k1 * p00, p11 - k1 * p01],
            ];
            // Adapt the measurement noise from the innovation (Sage-Husa style).
            let r_new = (innov * innov - p00).max(self.r_min);
            self.r = ((1.0 - self.adapt) * self.r + self.adapt * r_new).max(self.r_min);
            self.updates = self.updates.saturating_add(1);
        } else {
            self.x = [x0, x1];
            self.p = [[p00, p01], [p10, p11]];
        }
        FilterStep {
            predicted: x0,
            innovation_sd: sd,
            accepted,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn follows_a_ramp_and_smooths_noise() {
        let mut f = AdaptiveFilter2::new(1e-4, 1.0, 0.05);
        let mut seed = 7u64;
        let mut err_raw = 0.0;
        let mut err_filt = 0.0;
        for k in 0..400 {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1);
            let noise = ((seed >> 33) as f64 / (1u64 << 31) as f64 - 0.5) * 2.0;
            let truth = 10.0 + 0.05 * k as f64;
            let st = f.step(truth + noise, None);
            assert!(st.accepted);
            if k > 100 {
                err_raw += noise * noise;
                err_filt += (f.value() - truth).powi(2);
            }
        }
        assert!(
            err_filt < err_raw * 0.3,
            "filtered {err_filt} raw {err_raw}"
        );
    }

    #[test]
    fn rejects_a_jump_outside_the_gate() {
        let mut f = AdaptiveFilter2::new(1e-4, 0.01, 0.05);
        for _ in 0..50 {
            f.step(1.5, None);
        }
        let st = f.step(3.0, Some(0.3));
        assert!(!st.accepted);
        assert!((st.predicted - 1.5).abs() < 0.05);
        assert!((f.value() - 1.5).abs() < 0.05);
        assert!(!f.step(f64::NAN, None).accepted);
    }
}
