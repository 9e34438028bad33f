//! Vision errors injected on top of the real vision in the stepped pipeline,
//! between GeNav and the explorer, with the same error model as the graph
//! simulator ([`VisionErrors`], whose shapes [`crate::vision_errors`]
//! draws for both) so the two can be compared:
//! - **missed crossing**: the report never reaches the explorer; vision is
//!   sent on along the exit nearest straight ahead, as a robot that drove
//!   through the crossing unaware;
//! - **spurious two-way crossing**: once per path with probability
//!   `spurious_p`, a degree-2 report (the way ahead and the way back, along
//!   the compass) is handed to the explorer while vision traverses, 2-5 m of
//!   dead reckoning after it set off; vision does not stop and the
//!   explorer's answer is dropped (the robot was never at a crossing);
//! - **spurious three- or four-way crossing** and **spurious dead end**
//!   (`spurious_branch_p`, `spurious_end_p`, per path, 2-5 m on): vision
//!   stops for them as for a report of its own (it is put in
//!   [`Phase::Wait`] with the report, [`Made::Stop`]) and carries out the
//!   explorer's answer: along the way on or back it finds the path, at a
//!   side exit that does not exist it finds none and reports it
//!   unavailable, as for an added exit; after a dead end it turns back;
//! - **wrong exit count**: one exit dropped or a non-existent one added (an
//!   exit the explorer may then send vision to, and vision reports back
//!   unavailable);
//! - **wrong angle**: one exit turned by 20-60 degrees (vision, sent there,
//!   may or may not find the path);
//! - **crossing reported twice** (`repeat_p`, per departure): the report the
//!   explorer got is made again with a new number once vision has moved on
//!   0.5-2 m from the crossing (departing or traversing), and vision stops
//!   for it as for a spurious crossing;
//! - **azimuth noise**: Gaussian noise on every exit and entry azimuth.
//!
//! The explorer sees a report sequence numbered by the injector (spurious
//! reports take numbers of their own); decisions are mapped back to vision's
//! numbers. All randomness is seeded.

use std::collections::HashMap;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use vtm_vision::genav::Phase;
use vtm_vision::{CrossingReport, Decision, OdomPose};
use vtm_world::geometry::{azimuth_diff_deg, wrap_deg};
use vtm_world::robot::gaussian;

use crate::graphsim::VisionErrors;
use crate::vision_errors::{
    chance, clear_azimuth, spurious_exits, turn_one_exit, MidPath, FAKE_EXIT_CLEARANCE_DEG,
    REPEAT_AFTER_M,
};

/// Vision's numbers for the reports it stops for that the injector made
/// start here, far above any of its own.
const MADE_SEQ_BASE: u64 = 1 << 48;

/// How many errors were injected in one run, by shape.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct InjectedCounts {
    pub missed: u32,
    /// Spurious two-way straight-on reports.
    pub spurious: u32,
    pub dropped_exits: u32,
    pub added_exits: u32,
    /// Spurious three- and four-way crossings (absent in results written
    /// before they were injected).
    #[serde(default)]
    pub spurious_branches: u32,
    #[serde(default)]
    pub spurious_ends: u32,
    /// Reports with one exit off by 20-60 degrees.
    #[serde(default)]
    pub wrong_angles: u32,
    /// Crossings reported twice.
    #[serde(default)]
    pub repeated: u32,
}

/// Where a report of vision goes.
#[derive(Debug, Clone, PartialEq)]
pub enum Route {
    /// To the explorer, as altered by the error model.
    Explorer(CrossingReport),
    /// Missed: straight back to vision as this decision.
    Vision(Decision),
}

/// A report the injector made, due now.
#[derive(Debug, Clone, PartialEq)]
pub enum Made {
    /// For the explorer while vision drives on; the answer is dropped.
    DriveOn(CrossingReport),
    /// Vision stops for it: put it in [`Phase::Wait`] with `vision` (the
    /// report in vision's numbering), give `explorer` to the explorer and
    /// its decision to vision through [`Injector::to_vision`]. Should no
    /// decision come, vision carries on in the phase it was in.
    Stop {
        vision: CrossingReport,
        explorer: CrossingReport,
    },
}

/// What is due once the robot is under way.
#[derive(Debug, Clone)]
enum Due {
    MidPath(MidPath),
    /// This report (as the explorer got it) again.
    Repeat(CrossingReport),
}

/// A report waiting for the robot to be under way.
#[derive(Debug, Clone)]
struct Armed {
    /// Dead-reckoned position it counts from (for a mid-path report: where
    /// vision was first seen traversing).
    from_m: Option<[f64; 2]>,
    after_m: f64,
    due: Due,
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
    /// The explorer's number → vision's (`None`: a report vision never
    /// stopped for).
    to_vision: HashMap<u64, Option<u64>>,
    armed: Option<Armed>,
    /// The last report of a crossing of vision's own the explorer got.
    last_plain: Option<CrossingReport>,
    /// Reports made that vision stopped for.
    made: u64,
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
            last_plain: None,
            made: 0,
            counts: InjectedCounts::default(),
        }
    }

    /// A report of vision: to the explorer (possibly altered) or missed.
    pub fn on_report(&mut self, rep: &CrossingReport) -> Route {
        self.armed = None;
        let e = self.errors;
        let plain = rep.unavailable_azimuth_deg.is_none();
        if plain && self.rng.gen::<f64>() < e.miss_p {
            if let Some(az) = straight_on(rep) {
                self.counts.missed += 1;
                self.arm(None);
                return Route::Vision(Decision::Exit {
                    seq: rep.seq,
                    azimuth_deg: az,
                });
            }
        }
        let mut out = rep.clone();
        if plain && self.rng.gen::<f64>() < e.wrong_count_p {
            self.wrong_count(&mut out);
        }
        if plain
            && chance(&mut self.rng, e.wrong_angle_p)
            && turn_one_exit(&mut out.exits_azimuth_deg, &mut self.rng)
        {
            self.counts.wrong_angles += 1;
        }
        let sigma = e.azimuth_sigma_deg;
        for a in out.exits_azimuth_deg.iter_mut() {
            *a = wrap_deg(*a + gaussian(&mut self.rng, sigma));
        }
        if let Some(a) = out.entry_azimuth_deg.as_mut() {
            *a = wrap_deg(*a + gaussian(&mut self.rng, sigma));
        }
        out.seq = self.number(Some(rep.seq));
        if plain {
            self.last_plain = Some(out.clone());
        }
        Route::Explorer(out)
    }

    /// The explorer's decision in vision's numbering; `None` for the answer
    /// to a report vision never stopped for.
    pub fn to_vision(&mut self, d: Decision) -> Option<Decision> {
        let map = |s: u64| self.to_vision.get(&s).copied().flatten();
        let out = match d {
            Decision::Exit { seq, azimuth_deg } => Decision::Exit {
                seq: map(seq)?,
                azimuth_deg,
            },
            Decision::Complete { seq } => Decision::Complete { seq: map(seq)? },
        };
        if let Decision::Exit { seq, .. } = d {
            let left = self.last_plain.as_ref().filter(|r| r.seq == seq).cloned();
            self.arm(left);
        }
        Some(out)
    }

    /// Called every frame: a report when one is due. `phase` is vision's;
    /// `dr_m` its dead-reckoned position.
    pub fn poll(
        &mut self,
        phase: &Phase,
        dr_m: [f64; 2],
        odom: OdomPose,
        compass_deg: f64,
        now_ns: u64,
    ) -> Option<Made> {
        let armed = self.armed.as_mut()?;
        let under_way = match armed.due {
            Due::MidPath(_) => matches!(phase, Phase::Traverse(_)),
            Due::Repeat(_) => matches!(phase, Phase::Traverse(_) | Phase::Depart(_)),
        };
        if !under_way {
            return None;
        }
        let from = *armed.from_m.get_or_insert(dr_m);
        if (dr_m[0] - from[0]).hypot(dr_m[1] - from[1]) < armed.after_m {
            return None;
        }
        let due = self.armed.take()?.due;
        let here = |mut r: CrossingReport| {
            r.time_ns = now_ns;
            r.odom = odom;
            [r.dr_east_m, r.dr_north_m] = dr_m;
            r.compass_azimuth_deg = compass_deg;
            r
        };
        let shape = match due {
            Due::Repeat(r) => {
                self.counts.repeated += 1;
                return Some(self.stop(here(r)));
            }
            Due::MidPath(shape) => shape,
        };
        let sigma = self.errors.azimuth_sigma_deg;
        let (exits, back) = spurious_exits(shape, compass_deg, sigma, &mut self.rng);
        let rep = here(CrossingReport {
            seq: 0,
            time_ns: 0,
            dead_end: exits.is_empty(),
            exits_azimuth_deg: exits,
            entry_azimuth_deg: Some(back),
            base_seen: false,
            unavailable_azimuth_deg: None,
            odom,
            dr_east_m: 0.0,
            dr_north_m: 0.0,
            compass_azimuth_deg: 0.0,
            uncertain: false,
        });
        Some(match shape {
            MidPath::TwoWay => {
                self.counts.spurious += 1;
                Made::DriveOn(CrossingReport {
                    seq: self.number(None),
                    ..rep
                })
            }
            MidPath::Branch => {
                self.counts.spurious_branches += 1;
                self.stop(rep)
            }
            MidPath::DeadEnd => {
                self.counts.spurious_ends += 1;
                self.stop(rep)
            }
        })
    }

    /// A made report vision stops for, numbered for both sides.
    fn stop(&mut self, rep: CrossingReport) -> Made {
        self.made += 1;
        let vision = CrossingReport {
            seq: MADE_SEQ_BASE + self.made,
            ..rep
        };
        let explorer = CrossingReport {
            seq: self.number(Some(vision.seq)),
            ..vision.clone()
        };
        Made::Stop { vision, explorer }
    }

    /// Draws what the path being set off on gets: the report `left` (of
    /// the crossing left, when it was one of vision's own) again, or a
    /// spurious report mid-path.
    fn arm(&mut self, left: Option<CrossingReport>) {
        let e = self.errors;
        if let Some(r) = left.filter(|_| chance(&mut self.rng, e.repeat_p)) {
            self.armed = Some(Armed {
                from_m: Some([r.dr_east_m, r.dr_north_m]),
                after_m: self.rng.gen_range(REPEAT_AFTER_M),
                due: Due::Repeat(r),
            });
            return;
        }
        let two_way = self.rng.gen::<f64>() < e.spurious_p;
        if let Some(shape) = e.mid_path(two_way, &mut self.rng) {
            self.armed = Some(Armed {
                from_m: None,
                after_m: self.rng.gen_range(2.0..5.0),
                due: Due::MidPath(shape),
            });
        }
    }

    /// The explorer's number for vision's report `vision_seq` (`None`: a
    /// report vision never stopped for, always a new number).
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
        if let Some(az) = clear_azimuth(&taken, FAKE_EXIT_CLEARANCE_DEG, &mut self.rng) {
            exits.push(az);
            self.counts.added_exits += 1;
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
mod tests;
