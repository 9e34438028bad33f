//! The seeded vision error model, one for both simulators: the graph
//! simulator ([`crate::graphsim`]) draws its reports from it, and the
//! injector ([`crate::inject`]) alters real vision's reports with it in the
//! stepped pipeline. [`VisionErrors`] gives each shape of error its own
//! probability; the functions here draw the shapes, so that both
//! simulators make the same ones:
//! - a **missed** crossing (driven through unreported, straight on);
//! - a **spurious** report mid-path, of three shapes ([`MidPath`]): a
//!   two-way straight-on report (the one shape vision and the explorer
//!   drop by rule), a three- or four-way crossing (the way on, the way
//!   back and one or two side exits at plausible azimuths), or a dead end
//!   (only the way back);
//! - a **wrong exit count** (one exit dropped, or a non-existent one added);
//! - an exit at a **wrong angle** (one exit turned by 20-60 degrees);
//! - a crossing **reported twice** (its report again after the robot moved
//!   on 0.5-2 m, with a new sequence number);
//! - **azimuth noise** on every reported azimuth.
//!
//! A shape with probability 0 draws nothing from the generator, so a
//! profile without the newer shapes gives the runs it gave before they
//! existed.

use rand::Rng;
use serde::{Deserialize, Serialize};
use vtm_world::geometry::{azimuth_diff_deg, wrap_deg};
use vtm_world::robot::gaussian;

/// Smallest angle between an invented exit (added, or a spurious
/// crossing's side exit) and any other exit of the report.
pub const FAKE_EXIT_CLEARANCE_DEG: f64 = 40.0;
/// A spurious crossing's side exits leave this far from straight on.
pub const SIDE_EXIT_DEG: std::ops::Range<f64> = 50.0..130.0;
/// An exit at a wrong angle is off by this much, either way.
pub const WRONG_ANGLE_DEG: std::ops::Range<f64> = 20.0..60.0;
/// A crossing reported twice is reported again this far on.
pub const REPEAT_AFTER_M: std::ops::Range<f64> = 0.5..2.0;

/// Seeded vision error model: one probability per shape of error.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct VisionErrors {
    /// Gaussian noise on every reported azimuth (degrees).
    pub azimuth_sigma_deg: f64,
    /// Probability that a crossing is driven through unreported (straight on).
    pub miss_p: f64,
    /// Probability per path traversal of a spurious degree-2 report mid-path.
    pub spurious_p: f64,
    /// Probability that a report drops one exit or adds a non-existent one.
    pub wrong_count_p: f64,
    /// Probability per path traversal of a spurious three- or four-way
    /// crossing mid-path (absent in results written before it existed).
    #[serde(default)]
    pub spurious_branch_p: f64,
    /// Probability per path traversal of a spurious dead end mid-path.
    #[serde(default)]
    pub spurious_end_p: f64,
    /// Probability that a report has one exit off by 20-60 degrees.
    #[serde(default)]
    pub wrong_angle_p: f64,
    /// Probability per departure that the crossing left is reported again
    /// 0.5-2 m on.
    #[serde(default)]
    pub repeat_p: f64,
    /// Probability that a report at a crossing of two or more paths is a
    /// dead end (every exit but the way in dropped: real vision turning
    /// back at a crossing whose exits it did not see, issue 30's garden
    /// corridor). Graph simulator only; in no profile but `false-end`.
    #[serde(default)]
    pub false_end_p: f64,
}

impl VisionErrors {
    pub const NONE: VisionErrors = VisionErrors {
        azimuth_sigma_deg: 0.0,
        miss_p: 0.0,
        spurious_p: 0.0,
        wrong_count_p: 0.0,
        spurious_branch_p: 0.0,
        spurious_end_p: 0.0,
        wrong_angle_p: 0.0,
        repeat_p: 0.0,
        false_end_p: 0.0,
    };
    /// The error condition of the experiment (GeNav's ~98% recognition rate).
    pub const TYPICAL: VisionErrors = VisionErrors {
        azimuth_sigma_deg: 4.0,
        miss_p: 0.02,
        spurious_p: 0.02,
        wrong_count_p: 0.03,
        ..VisionErrors::NONE
    };
    /// Every shape of error, each in about 2% of the reports (per report,
    /// per path or per departure, all about one per report), with the
    /// typical azimuth noise.
    pub const EVERY: VisionErrors = VisionErrors {
        azimuth_sigma_deg: 4.0,
        miss_p: 0.02,
        spurious_p: 0.02,
        wrong_count_p: 0.02,
        spurious_branch_p: 0.02,
        spurious_end_p: 0.02,
        wrong_angle_p: 0.02,
        repeat_p: 0.02,
        false_end_p: 0.0,
    };
    /// Every shape of error, 2% of the reports in all (issue 30's "2%
    /// errors of every shape"): each of the seven shapes at 2/7 %, with
    /// the typical azimuth noise.
    pub const EVERY_2: VisionErrors = VisionErrors {
        azimuth_sigma_deg: 4.0,
        miss_p: 0.02 / 7.0,
        spurious_p: 0.02 / 7.0,
        wrong_count_p: 0.02 / 7.0,
        spurious_branch_p: 0.02 / 7.0,
        spurious_end_p: 0.02 / 7.0,
        wrong_angle_p: 0.02 / 7.0,
        repeat_p: 0.02 / 7.0,
        false_end_p: 0.0,
    };

    /// The error conditions of the examples by name: `none`, `typical`,
    /// `every` (each shape at about 2%, [`VisionErrors::EVERY`]; also
    /// `all-shapes`), `every-2` (2% in all, [`VisionErrors::EVERY_2`]),
    /// one error alone at three times its typical rate
    /// (`miss`, `count`, `spurious`, `noise`, and of `every`'s shapes
    /// `branch`, `dead-end`, `angle`, `twice`), `false-end` (a crossing
    /// reported as a dead end in 6% of its reports), or `heavy`; `None` for
    /// another name.
    pub fn by_name(name: &str) -> Option<VisionErrors> {
        let t = VisionErrors::TYPICAL;
        let every = VisionErrors::EVERY;
        let alone = VisionErrors::NONE;
        Some(match name {
            "none" => alone,
            "typical" => t,
            "every" | "all-shapes" => every,
            "every-2" => VisionErrors::EVERY_2,
            "miss" => VisionErrors {
                miss_p: 3.0 * t.miss_p,
                ..alone
            },
            "count" => VisionErrors {
                wrong_count_p: 3.0 * t.wrong_count_p,
                ..alone
            },
            "spurious" => VisionErrors {
                spurious_p: 3.0 * t.spurious_p,
                ..alone
            },
            "noise" => VisionErrors {
                azimuth_sigma_deg: 3.0 * t.azimuth_sigma_deg,
                ..alone
            },
            "branch" => VisionErrors {
                spurious_branch_p: 3.0 * every.spurious_branch_p,
                ..alone
            },
            "false-end" => VisionErrors {
                false_end_p: 0.06,
                ..alone
            },
            "dead-end" => VisionErrors {
                spurious_end_p: 3.0 * every.spurious_end_p,
                ..alone
            },
            "angle" => VisionErrors {
                wrong_angle_p: 3.0 * every.wrong_angle_p,
                ..alone
            },
            "twice" => VisionErrors {
                repeat_p: 3.0 * every.repeat_p,
                ..alone
            },
            "heavy" => VisionErrors {
                azimuth_sigma_deg: 6.0,
                miss_p: 0.05,
                spurious_p: 0.05,
                wrong_count_p: 0.08,
                ..alone
            },
            _ => return None,
        })
    }

    /// The shape of spurious report, if any, a path set off on gets
    /// mid-path. `two_way` is the draw for the two-way shape, made by the
    /// caller (the simulators draw it as they did before the other shapes).
    pub fn mid_path<R: Rng + ?Sized>(&self, two_way: bool, rng: &mut R) -> Option<MidPath> {
        if two_way {
            Some(MidPath::TwoWay)
        } else if chance(rng, self.spurious_branch_p) {
            Some(MidPath::Branch)
        } else if chance(rng, self.spurious_end_p) {
            Some(MidPath::DeadEnd)
        } else {
            None
        }
    }
}

/// `true` with probability `p`; nothing is drawn when `p` is 0.
pub fn chance<R: Rng + ?Sized>(rng: &mut R, p: f64) -> bool {
    p > 0.0 && rng.gen::<f64>() < p
}

/// The shape of a spurious report made while the robot follows a path.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum MidPath {
    /// The way on and the way back, straight: vision does not stop, the
    /// explorer drives on.
    TwoWay,
    /// The way on, the way back and one or two side exits that do not
    /// exist: vision stops, and finds only the ways on and back.
    Branch,
    /// Only the way back: vision stops and turns back.
    DeadEnd,
}

/// The exits and the way back of a spurious report of `shape` made with
/// the robot heading `ahead_deg`, azimuth noise `sigma_deg` on each. A
/// branch's side exits leave 50-130 degrees from straight on: one side
/// (a three-way crossing) or both (four-way), at random.
pub fn spurious_exits<R: Rng + ?Sized>(
    shape: MidPath,
    ahead_deg: f64,
    sigma_deg: f64,
    rng: &mut R,
) -> (Vec<f64>, f64) {
    let mut exits = Vec::new();
    if shape != MidPath::DeadEnd {
        exits.push(wrap_deg(ahead_deg + gaussian(rng, sigma_deg)));
    }
    let back = wrap_deg(ahead_deg + 180.0 + gaussian(rng, sigma_deg));
    if shape == MidPath::Branch {
        let sides: &[f64] = match rng.gen_range(0..3) {
            0 => &[1.0],
            1 => &[-1.0],
            _ => &[1.0, -1.0],
        };
        for s in sides {
            let off = rng.gen_range(SIDE_EXIT_DEG);
            exits.push(wrap_deg(ahead_deg + s * off + gaussian(rng, sigma_deg)));
        }
    }
    (exits, back)
}

/// Turns one of `exits` (chosen at random) by 20-60 degrees either way;
/// `false` when there is none.
pub fn turn_one_exit<R: Rng + ?Sized>(exits: &mut [f64], rng: &mut R) -> bool {
    if exits.is_empty() {
        return false;
    }
    let k = rng.gen_range(0..exits.len());
    let off = rng.gen_range(WRONG_ANGLE_DEG);
    let sign = if rng.gen::<bool>() { 1.0 } else { -1.0 };
    exits[k] = wrap_deg(exits[k] + sign * off);
    true
}

/// An azimuth at least `clearance_deg` from every one of `taken`, drawn
/// uniformly (20 tries; `None` when none was clear).
pub fn clear_azimuth<R: Rng + ?Sized>(
    taken: &[f64],
    clearance_deg: f64,
    rng: &mut R,
) -> Option<f64> {
    (0..20).map(|_| rng.gen_range(0.0..360.0)).find(|az| {
        taken
            .iter()
            .all(|t| azimuth_diff_deg(*az, *t).abs() >= clearance_deg)
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn every_profile_has_every_shape_at_about_two_percent() {
        let e = VisionErrors::by_name("every").unwrap();
        assert_eq!(Some(e), VisionErrors::by_name("all-shapes"));
        for p in [
            e.miss_p,
            e.spurious_p,
            e.wrong_count_p,
            e.spurious_branch_p,
            e.spurious_end_p,
            e.wrong_angle_p,
            e.repeat_p,
        ] {
            assert!((0.015..=0.025).contains(&p), "{e:?}");
        }
        for name in ["branch", "dead-end", "angle", "twice"] {
            let one = VisionErrors::by_name(name).unwrap();
            assert_ne!(one, VisionErrors::NONE, "{name}");
        }
    }

    #[test]
    fn every_2_has_every_shape_and_two_percent_in_all() {
        let e = VisionErrors::by_name("every-2").unwrap();
        let ps = [
            e.miss_p,
            e.spurious_p,
            e.wrong_count_p,
            e.spurious_branch_p,
            e.spurious_end_p,
            e.wrong_angle_p,
            e.repeat_p,
        ];
        assert!(
            ps.iter().all(|p| *p > 0.0 && (*p - ps[0]).abs() < 1e-12),
            "{e:?}"
        );
        assert!((ps.iter().sum::<f64>() - 0.02).abs() < 1e-9, "{e:?}");
    }

    #[test]
    fn results_written_before_the_new_shapes_load_without_them() {
        let old =
            r#"{"azimuth_sigma_deg":4.0,"miss_p":0.02,"spurious_p":0.02,"wrong_count_p":0.03}"#;
        let e: VisionErrors = serde_json::from_str(old).unwrap();
        assert_eq!(e, VisionErrors::TYPICAL);
    }

    #[test]
    fn a_shape_of_probability_zero_draws_nothing() {
        let mut a = ChaCha8Rng::seed_from_u64(1);
        let b = a.clone();
        assert_eq!(VisionErrors::TYPICAL.mid_path(false, &mut a), None);
        assert!(!chance(&mut a, 0.0));
        assert_eq!(a, b);
    }

    #[test]
    fn spurious_branches_have_side_exits_clear_of_the_ways_on_and_back() {
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        let (mut three, mut four) = (0, 0);
        for _ in 0..200 {
            let (exits, back) = spurious_exits(MidPath::Branch, 30.0, 0.0, &mut rng);
            assert_eq!(exits[0], 30.0);
            assert_eq!(back, 210.0);
            match exits.len() {
                2 => three += 1,
                3 => four += 1,
                n => panic!("{n} exits"),
            }
            for side in &exits[1..] {
                let off = azimuth_diff_deg(*side, 30.0).abs();
                assert!(SIDE_EXIT_DEG.contains(&off), "{exits:?}");
            }
            if let [_, l, r] = exits[..] {
                assert!(azimuth_diff_deg(l, r).abs() >= 2.0 * SIDE_EXIT_DEG.start - 1e-9);
            }
        }
        assert!(
            three > 50 && four > 30,
            "{three} three-way, {four} four-way"
        );
        let (end, back) = spurious_exits(MidPath::DeadEnd, 30.0, 0.0, &mut rng);
        assert!(end.is_empty());
        assert_eq!(back, 210.0);
    }

    #[test]
    fn a_turned_exit_is_off_by_twenty_to_sixty_degrees() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        for _ in 0..100 {
            let mut exits = [10.0, 100.0, 190.0];
            assert!(turn_one_exit(&mut exits, &mut rng));
            let off: Vec<f64> = exits
                .iter()
                .zip([10.0, 100.0, 190.0])
                .map(|(a, b)| azimuth_diff_deg(*a, b).abs())
                .filter(|d| *d > 1e-9)
                .collect();
            assert_eq!(off.len(), 1, "{exits:?}");
            assert!(WRONG_ANGLE_DEG.contains(&off[0]), "{exits:?}");
        }
        assert!(!turn_one_exit(&mut [], &mut rng));
    }
}
