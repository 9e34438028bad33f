//! Vision errors injected on top of the real vision in the stepped pipeline,
//! between GeNav and the explorer, with the same error model as the graph
//! simulator ([`VisionErrors`]) so the two can be compared:
//! - **missed crossing**: the report never reaches the explorer; vision is
//!   sent on along the exit nearest straight ahead, as a robot that drove
//!   through the crossing unaware;
//! - **spurious crossing**: once per path with probability `spurious_p`, a
//!   degree-2 report (the way ahead and the way back, along the compass) is
//!   handed to the explorer while vision traverses, 2-5 m of dead reckoning
//!   after it set off; vision does not stop and the explorer's answer is
//!   dropped (the robot was never at a crossing);
//! - **wrong exit count**: one exit dropped or a non-existent one added (an
//!   exit the explorer may then send vision to, and vision reports back
//!   unavailable);
//! - **azimuth noise**: Gaussian noise on every exit and entry azimuth.
//!
//! The explorer sees a report sequence numbered by the injector (spurious
//! reports take numbers of their own); decisions are mapped back to vision's
//! numbers. All randomness is seeded.

use std::collections::HashMap;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use vtm_vision::{CrossingReport, Decision, OdomPose};
use vtm_world::geometry::{azimuth_diff_deg, wrap_deg};
use vtm_world::robot::gaussian;

use crate::graphsim::VisionErrors;

/// Smallest angle between an added non-existent exit and any real one.
const FAKE_EXIT_CLEARANCE_DEG: f64 = 40.0;

/// How many errors were injected in one run.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct InjectedCounts {
    pub missed: u32,
    pub spurious: u32,
    pub dropped_exits: u32,
    pub added_exits: u32,
}

/// Where a report of vision goes.
#[derive(Debug, Clone, PartialEq)]
pub enum Route {
    /// To the explorer, as altered by the error model.
    Explorer(CrossingReport),
    /// Missed: straight back to vision as this decision.
    Vision(Decision),
}

/// A spurious report waiting for the robot to be under way.
#[derive(Debug, Clone, Copy)]
struct Armed {
    /// Dead-reckoned position when vision was first seen traversing.
    from_m: Option<[f64; 2]>,
    after_m: f64,
}

/// The error injector of one run.
#[derive(Debug, Clone)]
pub struct Injector {
    errors: VisionErrors,
    rng: ChaCha8Rng,
    /// Explorer-side number of the last report handed over.
    last_seq: u64,
    /// Vision's report number → the explorer's.
    to_explorer: HashMap<u64, u64>,
    /// The explorer's number → vision's (`None`: a spurious report).
    to_vision: HashMap<u64, Option<u64>>,
    armed: Option<Armed>,
    pub counts: InjectedCounts,
}

impl Injector {
    pub fn new(errors: VisionErrors, seed: u64) -> Injector {
        Injector {
            errors,
            rng: ChaCha8Rng::seed_from_u64(seed ^ 0x1e7ec7),
            last_seq: 0,
            to_explorer: HashMap::new(),
            to_vision: HashMap::new(),
            armed: None,
            counts: InjectedCounts::default(),
        }
    }

    /// A report of vision: to the explorer (possibly altered) or missed.
    pub fn on_report(&mut self, rep: &CrossingReport) -> Route {
        self.armed = None;
        let e = self.errors;
        if rep.unavailable_azimuth_deg.is_none() && self.rng.gen::<f64>() < e.miss_p {
            if let Some(az) = straight_on(rep) {
                self.counts.missed += 1;
                self.arm();
                return Route::Vision(Decision::Exit {
                    seq: rep.seq,
                    azimuth_deg: az,
                });
            }
        }
        let mut out = rep.clone();
        if rep.unavailable_azimuth_deg.is_none() && self.rng.gen::<f64>() < e.wrong_count_p {
            self.wrong_count(&mut out);
        }
        let sigma = e.azimuth_sigma_deg;
        for a in out.exits_azimuth_deg.iter_mut() {
            *a = wrap_deg(*a + gaussian(&mut self.rng, sigma));
        }
        if let Some(a) = out.entry_azimuth_deg.as_mut() {
            *a = wrap_deg(*a + gaussian(&mut self.rng, sigma));
        }
        out.seq = self.number(Some(rep.seq));
        Route::Explorer(out)
    }

    /// The explorer's decision in vision's numbering; `None` for the answer
    /// to a spurious report (vision never stopped for it).
    pub fn to_vision(&mut self, d: Decision) -> Option<Decision> {
        let map = |s: u64| self.to_vision.get(&s).copied().flatten();
        let out = match d {
            Decision::Exit { seq, azimuth_deg } => Decision::Exit {
                seq: map(seq)?,
                azimuth_deg,
            },
            Decision::Complete { seq } => Decision::Complete { seq: map(seq)? },
        };
        if matches!(out, Decision::Exit { .. }) {
            self.arm();
        }
        Some(out)
    }

    /// Called every frame: a spurious report when one is due. `traversing`
    /// is whether vision follows a path; `dr_m` its dead-reckoned position.
    pub fn poll(
        &mut self,
        traversing: bool,
        dr_m: [f64; 2],
        odom: OdomPose,
        compass_deg: f64,
        now_ns: u64,
    ) -> Option<CrossingReport> {
        let armed = self.armed.as_mut()?;
        if !traversing {
            return None;
        }
        let from = *armed.from_m.get_or_insert(dr_m);
        if (dr_m[0] - from[0]).hypot(dr_m[1] - from[1]) < armed.after_m {
            return None;
        }
        self.armed = None;
        self.counts.spurious += 1;
        let sigma = self.errors.azimuth_sigma_deg;
        let ahead = wrap_deg(compass_deg + gaussian(&mut self.rng, sigma));
        let back = wrap_deg(compass_deg + 180.0 + gaussian(&mut self.rng, sigma));
        Some(CrossingReport {
            seq: self.number(None),
            time_ns: now_ns,
            exits_azimuth_deg: vec![ahead],
            entry_azimuth_deg: Some(back),
            base_seen: false,
            dead_end: false,
            unavailable_azimuth_deg: None,
            odom,
            dr_east_m: dr_m[0],
            dr_north_m: dr_m[1],
            compass_azimuth_deg: compass_deg,
        })
    }

    /// Draws whether the path being set off on gets a spurious report.
    fn arm(&mut self) {
        if self.rng.gen::<f64>() < self.errors.spurious_p {
            self.armed = Some(Armed {
                from_m: None,
                after_m: self.rng.gen_range(2.0..5.0),
            });
        }
    }

    /// The explorer's number for vision's report `vision_seq` (`None`: a
    /// spurious report, always a new number).
    fn number(&mut self, vision_seq: Option<u64>) -> u64 {
        if let Some(&s) = vision_seq.and_then(|v| self.to_explorer.get(&v)) {
            return s;
        }
        self.last_seq += 1;
        let s = self.last_seq;
        if let Some(v) = vision_seq {
            self.to_explorer.insert(v, s);
        }
        self.to_vision.insert(s, vision_seq);
        s
    }

    /// Drops one exit, or adds one clear of the others.
    fn wrong_count(&mut self, rep: &mut CrossingReport) {
        let exits = &mut rep.exits_azimuth_deg;
        if exits.len() >= 2 && self.rng.gen::<bool>() {
            let k = self.rng.gen_range(0..exits.len());
            exits.remove(k);
            self.counts.dropped_exits += 1;
            return;
        }
        let taken: Vec<f64> = exits.iter().copied().chain(rep.entry_azimuth_deg).collect();
        for _ in 0..20 {
            let az = self.rng.gen_range(0.0..360.0);
            if taken
                .iter()
                .all(|t| azimuth_diff_deg(az, *t).abs() >= FAKE_EXIT_CLEARANCE_DEG)
            {
                exits.push(az);
                self.counts.added_exits += 1;
                return;
            }
        }
    }
}

/// The exit nearest straight on (opposite the entry), if there is a way on.
fn straight_on(rep: &CrossingReport) -> Option<f64> {
    let ahead = rep.entry_azimuth_deg? + 180.0;
    rep.exits_azimuth_deg.iter().copied().min_by(|a, b| {
        azimuth_diff_deg(*a, ahead)
            .abs()
            .total_cmp(&azimuth_diff_deg(*b, ahead).abs())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn report(seq: u64, exits: &[f64], entry: f64) -> CrossingReport {
        CrossingReport {
            seq,
            time_ns: 0,
            exits_azimuth_deg: exits.to_vec(),
            entry_azimuth_deg: Some(entry),
            base_seen: false,
            dead_end: false,
            unavailable_azimuth_deg: None,
            odom: OdomPose::default(),
            dr_east_m: 0.0,
            dr_north_m: 0.0,
            compass_azimuth_deg: 0.0,
        }
    }

    #[test]
    fn without_errors_reports_pass_unchanged_and_decisions_map_back() {
        let mut inj = Injector::new(VisionErrors::NONE, 1);
        for v in [3u64, 4, 7] {
            let rep = report(v, &[10.0, 100.0], 190.0);
            let Route::Explorer(out) = inj.on_report(&rep) else {
                panic!("a report was missed without errors")
            };
            assert_eq!(out.exits_azimuth_deg, rep.exits_azimuth_deg);
            let d = inj.to_vision(Decision::Exit {
                seq: out.seq,
                azimuth_deg: 100.0,
            });
            assert_eq!(
                d,
                Some(Decision::Exit {
                    seq: v,
                    azimuth_deg: 100.0
                })
            );
        }
        assert_eq!(inj.counts, InjectedCounts::default());
        assert!(inj
            .poll(true, [50.0, 0.0], OdomPose::default(), 0.0, 0)
            .is_none());
    }

    #[test]
    fn a_missed_crossing_goes_straight_on_without_the_explorer() {
        let errors = VisionErrors {
            miss_p: 1.0,
            ..VisionErrors::NONE
        };
        let mut inj = Injector::new(errors, 1);
        // Arrived heading north (entry seen at 180): straight on is ~0.
        let r = inj.on_report(&report(5, &[85.0, 355.0, 270.0], 180.0));
        assert_eq!(
            r,
            Route::Vision(Decision::Exit {
                seq: 5,
                azimuth_deg: 355.0
            })
        );
        assert_eq!(inj.counts.missed, 1);
    }

    #[test]
    fn spurious_reports_come_mid_path_and_their_answers_never_reach_vision() {
        let errors = VisionErrors {
            spurious_p: 1.0,
            ..VisionErrors::NONE
        };
        let mut inj = Injector::new(errors, 2);
        let Route::Explorer(out) = inj.on_report(&report(1, &[90.0], 270.0)) else {
            panic!()
        };
        inj.to_vision(Decision::Exit {
            seq: out.seq,
            azimuth_deg: 90.0,
        })
        .unwrap();
        let odom = OdomPose::default();
        assert!(inj.poll(false, [0.0, 0.0], odom, 90.0, 0).is_none());
        assert!(inj.poll(true, [0.0, 0.0], odom, 90.0, 0).is_none());
        assert!(inj.poll(true, [1.9, 0.0], odom, 90.0, 0).is_none());
        let sp = inj.poll(true, [5.1, 0.0], odom, 90.0, 0).expect("due");
        assert_eq!(sp.exits_azimuth_deg, vec![90.0]);
        assert_eq!(sp.entry_azimuth_deg, Some(270.0));
        assert_eq!(sp.seq, 2);
        assert_eq!(
            inj.to_vision(Decision::Exit {
                seq: 2,
                azimuth_deg: 90.0
            }),
            None
        );
        // Vision's next report is the explorer's number 3.
        let Route::Explorer(next) = inj.on_report(&report(2, &[0.0], 180.0)) else {
            panic!()
        };
        assert_eq!(next.seq, 3);
    }

    #[test]
    fn an_added_exit_is_clear_of_the_real_ones() {
        let errors = VisionErrors {
            wrong_count_p: 1.0,
            ..VisionErrors::NONE
        };
        let mut inj = Injector::new(errors, 3);
        for v in 1..50 {
            let rep = report(v, &[0.0], 180.0);
            let Route::Explorer(out) = inj.on_report(&rep) else {
                panic!()
            };
            assert_eq!(out.exits_azimuth_deg.len(), 2, "{out:?}");
            let added = out.exits_azimuth_deg[1];
            assert!(azimuth_diff_deg(added, 0.0).abs() >= FAKE_EXIT_CLEARANCE_DEG);
            assert!(azimuth_diff_deg(added, 180.0).abs() >= FAKE_EXIT_CLEARANCE_DEG);
        }
    }
}
