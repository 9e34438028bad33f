//! The launch clock: real time, or simulation time running `scale` times
//! faster, common to every process of one launch.
//!
//! All processes read `CLOCK_MONOTONIC` (system-wide) and the same two
//! environment variables set by the launcher, so they agree on "now" without
//! talking to each other:
//! - `VTM_TIME_SCALE`: simulated seconds per real second (default 1);
//! - `VTM_CLOCK_EPOCH_NS`: the `CLOCK_MONOTONIC` reading at which launch time 0
//!   began (default 0, i.e. boot).
//!
//! Libraries never read a clock: they take `now_ns` arguments. Only `main.rs`
//! files hold a [`LaunchClock`].

use std::time::Duration;

/// A launch clock that cannot be set up.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ClockError {
    #[error("time scale {0} is out of range: it must be in (0, 1000]")]
    ScaleOutOfRange(f64),
    #[error(
        "{var}={value:?} is not {expected}: {reason}; set it as the launcher does or unset it"
    )]
    BadVariable {
        var: &'static str,
        value: String,
        expected: &'static str,
        reason: String,
    },
}

/// `CLOCK_MONOTONIC` in nanoseconds.
pub fn monotonic_ns() -> u64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: clock_gettime writes into the timespec we own.
    unsafe { libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut ts) };
    ts.tv_sec as u64 * 1_000_000_000 + ts.tv_nsec as u64
}

/// `var` parsed, or `None` when it is unset.
fn env_var<T: std::str::FromStr>(
    var: &'static str,
    expected: &'static str,
) -> Result<Option<T>, ClockError>
where
    T::Err: std::fmt::Display,
{
    let Ok(value) = std::env::var(var) else {
        return Ok(None);
    };
    match value.trim().parse::<T>() {
        Ok(v) => Ok(Some(v)),
        Err(e) => Err(ClockError::BadVariable {
            var,
            value,
            expected,
            reason: e.to_string(),
        }),
    }
}

/// The clock shared by the processes of one launch.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LaunchClock {
    scale: f64,
    epoch_ns: u64,
}

impl LaunchClock {
    /// A clock running at `scale` (> 0) from `epoch_ns` (a `CLOCK_MONOTONIC` reading).
    pub fn new(scale: f64, epoch_ns: u64) -> Result<Self, ClockError> {
        if !(scale.is_finite() && scale > 0.0 && scale <= 1000.0) {
            return Err(ClockError::ScaleOutOfRange(scale));
        }
        Ok(LaunchClock { scale, epoch_ns })
    }

    /// Real time from boot.
    pub fn real() -> Self {
        LaunchClock {
            scale: 1.0,
            epoch_ns: 0,
        }
    }

    /// The clock from `VTM_TIME_SCALE` and `VTM_CLOCK_EPOCH_NS`.
    pub fn from_env() -> Result<Self, ClockError> {
        let scale = env_var("VTM_TIME_SCALE", "a number")?.unwrap_or(1.0);
        let epoch_ns = env_var("VTM_CLOCK_EPOCH_NS", "a whole number")?.unwrap_or(0);
        Self::new(scale, epoch_ns)
    }

    pub fn scale(&self) -> f64 {
        self.scale
    }

    pub fn epoch_ns(&self) -> u64 {
        self.epoch_ns
    }

    /// Launch time now, nanoseconds.
    pub fn now_ns(&self) -> u64 {
        self.at(monotonic_ns())
    }

    /// Launch time at a given `CLOCK_MONOTONIC` reading.
    pub fn at(&self, monotonic_ns: u64) -> u64 {
        (monotonic_ns.saturating_sub(self.epoch_ns) as f64 * self.scale) as u64
    }

    /// The real duration that lasts `d` of launch time.
    pub fn real_duration(&self, d: Duration) -> Duration {
        Duration::from_secs_f64(d.as_secs_f64() / self.scale)
    }

    /// Sleeps for `d` of launch time.
    pub fn sleep(&self, d: Duration) {
        std::thread::sleep(self.real_duration(d));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scaled_time() {
        let c = LaunchClock::new(10.0, 1_000).unwrap();
        assert_eq!(c.at(1_000), 0);
        assert_eq!(c.at(2_000), 10_000);
        assert_eq!(c.at(500), 0);
        assert_eq!(
            c.real_duration(Duration::from_secs(10)),
            Duration::from_secs(1)
        );
        assert!(LaunchClock::new(0.0, 0).is_err());
        assert!(LaunchClock::new(f64::NAN, 0).is_err());
    }

    #[test]
    fn monotonic_moves_forward() {
        let a = monotonic_ns();
        let b = monotonic_ns();
        assert!(b >= a && a > 0);
    }
}
