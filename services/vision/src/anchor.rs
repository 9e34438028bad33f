//! [`OdomAnchor`]: one continuous odometry frame across odometry restarts.
//!
//! The base driver's odometry starts again at zero on every (re)connection
//! (`session` goes up) and, with a restarted driver, possibly under the same
//! session number. Everything GeNav keeps in the odometry frame (the trail,
//! the crossing centre being approached, the centre being left) would then be
//! read against a pose from another frame: a far-away centre looks passed
//! ("arrived"), a jump looks like motion. The anchor maps every raw pose into
//! one continuous frame: while the raw odometry runs on, the map is fixed; when
//! it restarts (new session, or a jump no robot can make in the time elapsed)
//! the map is re-anchored so the new raw pose continues from the last
//! continuous pose. The displacement across the gap is taken as zero, never
//! computed from two different sessions; the robot is stopped meanwhile (no
//! compass and no odometry without the driver) so the error is what it coasted.

use serde::{Deserialize, Serialize};

use crate::crossing::OdomPose;

/// A raw pose farther than this from the last one (plus what the robot can
/// drive in the time between) is an odometry restart, m.
const JUMP_M: f64 = 0.6;
/// The fastest the robot drives, m/s (the P3AT's top speed is 0.7 m/s).
const MAX_SPEED_MPS: f64 = 1.0;
/// A heading change beyond this (plus what the robot can turn meanwhile) is a restart, rad.
const JUMP_RAD: f64 = 0.6;
/// The fastest the robot turns, rad/s.
const MAX_TURN_RADPS: f64 = 2.0;

/// Raw odometry to a continuous frame. Pure; serialisable (part of the vision state).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct OdomAnchor {
    /// The last raw pose and its launch time, ns.
    last_raw: Option<(OdomPose, u64)>,
    /// Continuous = rotate raw by `rot_rad`, then add `shift_m`.
    rot_rad: f64,
    shift_m: [f64; 2],
    /// How many times the odometry restarted under this anchor.
    restarts: u64,
}

/// Why the anchor re-anchored.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum OdomRestart {
    /// The odometry session changed.
    Session { from: u32, to: u32 },
    /// Same session, but the pose jumped further than the robot can move.
    Jump { distance_m: f64, turn_rad: f64 },
}

impl OdomAnchor {
    pub fn new() -> Self {
        OdomAnchor::default()
    }

    /// How many odometry restarts were bridged.
    pub fn restarts(&self) -> u64 {
        self.restarts
    }

    fn map(&self, raw: &OdomPose) -> OdomPose {
        let (s, c) = self.rot_rad.sin_cos();
        OdomPose {
            x_m: c * raw.x_m - s * raw.y_m + self.shift_m[0],
            y_m: s * raw.x_m + c * raw.y_m + self.shift_m[1],
            heading_rad: vtm_geom::geometry::wrap_pi(raw.heading_rad + self.rot_rad),
            session: raw.session,
        }
    }

    /// The continuous pose of `raw`, taken at launch time `now_ns`, and the
    /// restart detected with it (the map was re-anchored then).
    pub fn apply(&mut self, raw: &OdomPose, now_ns: u64) -> (OdomPose, Option<OdomRestart>) {
        let mut restart = None;
        if let Some((last, t)) = self.last_raw {
            let dt = now_ns.saturating_sub(t) as f64 * 1e-9;
            let dist = (raw.position() - last.position()).norm();
            let turn = vtm_geom::geometry::wrap_pi(raw.heading_rad - last.heading_rad).abs();
            if raw.session != last.session {
                restart = Some(OdomRestart::Session {
                    from: last.session,
                    to: raw.session,
                });
            } else if dist > JUMP_M + MAX_SPEED_MPS * dt || turn > JUMP_RAD + MAX_TURN_RADPS * dt {
                restart = Some(OdomRestart::Jump {
                    distance_m: dist,
                    turn_rad: turn,
                });
            }
            if restart.is_some() {
                // The new raw pose continues from the last continuous one.
                let prev = self.map(&last);
                self.rot_rad = vtm_geom::geometry::wrap_pi(prev.heading_rad - raw.heading_rad);
                let (s, c) = self.rot_rad.sin_cos();
                self.shift_m = [
                    prev.x_m - (c * raw.x_m - s * raw.y_m),
                    prev.y_m - (s * raw.x_m + c * raw.y_m),
                ];
                self.restarts += 1;
            }
        }
        self.last_raw = Some((*raw, now_ns));
        (self.map(raw), restart)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pose(x: f64, y: f64, h: f64, session: u32) -> OdomPose {
        OdomPose {
            x_m: x,
            y_m: y,
            heading_rad: h,
            session,
        }
    }

    #[test]
    fn runs_through_while_the_odometry_runs_on() {
        let mut a = OdomAnchor::new();
        for k in 0..50 {
            let p = pose(0.03 * k as f64, 0.01 * k as f64, 0.02 * k as f64, 1);
            let (c, r) = a.apply(&p, k * 66_000_000);
            assert_eq!(r, None);
            assert!((c.x_m - p.x_m).abs() < 1e-12 && (c.heading_rad - p.heading_rad).abs() < 1e-12);
        }
        assert_eq!(a.restarts(), 0);
    }

    /// The robot drives east along y = 2 in a true frame; the odometry
    /// restarts at zero (facing the same way) halfway, once with a new
    /// session and once under the same one: the continuous poses carry on
    /// from where the robot was, and later motion is added on top.
    #[test]
    fn a_restart_at_zero_continues_from_the_last_pose() {
        for new_session in [2, 1] {
            let mut a = OdomAnchor::new();
            let (c, _) = a.apply(&pose(10.0, 2.0, 0.5, 1), 0);
            assert!((c.x_m - 10.0).abs() < 1e-12);
            let (c, r) = a.apply(&pose(0.0, 0.0, 0.0, new_session), 500_000_000);
            assert!(r.is_some(), "restart seen");
            assert!((c.x_m - 10.0).abs() < 1e-9 && (c.y_m - 2.0).abs() < 1e-9);
            assert!((c.heading_rad - 0.5).abs() < 1e-9);
            // One metre forward in the new raw frame is one metre along heading 0.5.
            let (c, r) = a.apply(&pose(1.0, 0.0, 0.0, new_session), 2_500_000_000);
            assert_eq!(r, None);
            assert!((c.x_m - (10.0 + 0.5f64.cos())).abs() < 1e-9);
            assert!((c.y_m - (2.0 + 0.5f64.sin())).abs() < 1e-9);
            assert_eq!(a.restarts(), 1);
        }
    }

    #[test]
    fn a_long_gap_allows_a_longer_move_without_a_restart() {
        let mut a = OdomAnchor::new();
        a.apply(&pose(0.0, 0.0, 0.0, 3), 0);
        // 2 m in 3 s of a vision restart is driving, not a restart.
        let (c, r) = a.apply(&pose(2.0, 0.0, 0.0, 3), 3_000_000_000);
        assert_eq!(r, None);
        assert!((c.x_m - 2.0).abs() < 1e-12);
    }
}
