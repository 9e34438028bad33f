//! Drift of one measured series over a soak (pure): the Theil-Sen slope per hour (the
//! median of the slopes between every two points, which a few samples taken while a
//! service restarts do not move),
//! relative to the series' mean, the change that slope makes over the series, and how far
//! single points stray from the mean.

use serde::Serialize;

/// The drift of a series of `(hours, value)` points.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Drift {
    pub points: usize,
    pub first: f64,
    pub last: f64,
    pub mean: f64,
    pub min: f64,
    pub max: f64,
    /// Theil-Sen slope, units per hour (0 with fewer than two distinct times).
    pub per_hour: f64,
    /// `per_hour` as a percentage of the mean (0 when the mean is 0).
    pub pct_per_hour: f64,
    /// Hours from the first point to the last.
    pub span_h: f64,
    /// The fitted line's change from the first point's time to the last's, percent of
    /// the mean (its magnitude; 0 when the mean is 0).
    pub trend_pct: f64,
    /// The largest distance of a point from the mean, percent of the mean (0 when the mean
    /// is 0 and every point is 0; infinite when the mean is 0 and a point is not).
    pub max_dev_pct: f64,
}

impl Drift {
    /// Flat within `pct`: the fitted line changes by at most `pct` percent of the mean
    /// over the series. Single points may stray further (a sample taken while a service
    /// restarts after a fault): they are transients, not a trend; `max_dev_pct` shows them.
    pub fn flat_within(&self, pct: f64) -> bool {
        self.trend_pct <= pct
    }
}

/// The drift of `points` (`(hours, value)`), `None` when there is none.
pub fn drift(points: &[(f64, f64)]) -> Option<Drift> {
    let (&(_, first), &(_, last)) = (points.first()?, points.last()?);
    let n = points.len() as f64;
    let mean = points.iter().map(|p| p.1).sum::<f64>() / n;
    let mut slopes: Vec<f64> = Vec::new();
    for (i, a) in points.iter().enumerate() {
        for b in &points[i + 1..] {
            if b.0 != a.0 {
                slopes.push((b.1 - a.1) / (b.0 - a.0));
            }
        }
    }
    slopes.sort_by(f64::total_cmp);
    let per_hour = match slopes.len() {
        0 => 0.0,
        k if k % 2 == 1 => slopes[k / 2],
        k => 0.5 * (slopes[k / 2 - 1] + slopes[k / 2]),
    };
    let min = points.iter().map(|p| p.1).fold(f64::INFINITY, f64::min);
    let max = points.iter().map(|p| p.1).fold(f64::NEG_INFINITY, f64::max);
    let dev = (max - mean).max(mean - min);
    let pct = |x: f64| {
        if mean != 0.0 {
            100.0 * x / mean.abs()
        } else if x == 0.0 {
            0.0
        } else {
            f64::INFINITY
        }
    };
    let span_h = points.last()?.0 - points.first()?.0;
    let pct_per_hour = if mean != 0.0 { pct(per_hour) } else { 0.0 };
    Some(Drift {
        points: points.len(),
        first,
        last,
        mean,
        min,
        max,
        per_hour,
        pct_per_hour,
        span_h,
        trend_pct: (pct_per_hour * span_h).abs(),
        max_dev_pct: pct(dev),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() < 1e-9
    }

    #[test]
    fn a_straight_line_has_its_slope_as_drift() {
        // 100 at 0 h rising 2 per hour: mean 103 over 0..3 h.
        let pts: Vec<(f64, f64)> = (0..=6)
            .map(|i| (i as f64 * 0.5, 100.0 + i as f64))
            .collect();
        let d = drift(&pts).unwrap();
        assert!(close(d.per_hour, 2.0), "{d:?}");
        assert!(close(d.mean, 103.0));
        assert!(close(d.pct_per_hour, 200.0 / 103.0));
        assert!(close(d.max_dev_pct, 300.0 / 103.0));
        assert_eq!(
            (d.first, d.last, d.min, d.max),
            (100.0, 106.0, 100.0, 106.0)
        );
        // The fit rises 6 over 3 h: 5.8% of the mean.
        assert!(close(d.trend_pct, 600.0 / 103.0), "{d:?}");
        assert!(d.flat_within(6.0) && !d.flat_within(5.0));
    }

    /// A service caught restarting (one sample at a third of its size) is a transient: the
    /// series stays flat. A leak of 6% over the soak is not flat.
    #[test]
    fn a_restart_sample_is_a_transient_a_slow_leak_a_trend() {
        let mut pts: Vec<(f64, f64)> = (0..=40).map(|i| (i as f64 * 0.1, 60.0)).collect();
        pts[17].1 = 20.0;
        let d = drift(&pts).unwrap();
        assert!(d.max_dev_pct > 50.0 && d.flat_within(5.0), "{d:?}");
        let leak: Vec<(f64, f64)> = (0..=40)
            .map(|i| (i as f64 * 0.1, 60.0 + i as f64 * 0.09))
            .collect();
        let d = drift(&leak).unwrap();
        assert!(!d.flat_within(5.0), "{d:?}");
    }

    #[test]
    fn a_constant_series_has_no_drift_and_a_sawtooth_none_on_average() {
        let flat = drift(&[(0.0, 7.0), (1.0, 7.0), (2.0, 7.0)]).unwrap();
        assert_eq!((flat.per_hour, flat.max_dev_pct), (0.0, 0.0));
        // Up and down around 50 by 5: no slope, 10% from the mean at most.
        let saw = drift(&[
            (0.0, 55.0),
            (1.0, 45.0),
            (2.0, 50.0),
            (3.0, 45.0),
            (4.0, 55.0),
        ]);
        let saw = saw.unwrap();
        assert!(
            close(saw.per_hour, 0.0) && close(saw.max_dev_pct, 10.0),
            "{saw:?}"
        );
    }

    #[test]
    fn degenerate_series() {
        assert_eq!(drift(&[]), None);
        let one = drift(&[(1.0, 3.0)]).unwrap();
        assert_eq!((one.per_hour, one.max_dev_pct, one.points), (0.0, 0.0, 1));
        let zeros = drift(&[(0.0, 0.0), (1.0, 0.0)]).unwrap();
        assert_eq!((zeros.pct_per_hour, zeros.max_dev_pct), (0.0, 0.0));
        let from_zero = drift(&[(0.0, -1.0), (1.0, 1.0)]).unwrap();
        assert!(from_zero.max_dev_pct.is_infinite());
    }
}
