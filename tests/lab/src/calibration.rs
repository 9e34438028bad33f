//! How far a map's own word can be trusted: its confidence against the
//! share of correct maps, and its flags against the scorer's verdict.
//!
//! Main entry points: [`calibrate`] (runs → [`Calibration`], kept in
//! `results.json`) and [`calibration_markdown`] (the tables of
//! `results.md`). A map is *flagged* when the explorer said it is unsure:
//! a vertex with a doubt, or the exploration not complete (given up or out
//! of time). Flagged wrong maps are the flags doing their work; an
//! unflagged wrong map is *asserted wrong* (what must never happen); a
//! flagged correct map is the flags' cost.

use std::fmt::Write as _;

use serde::{Deserialize, Serialize};

use crate::experiment::RunResult;

/// The confidence bins: `[lower, upper)`, the last one closed at 1.
pub const BINS: [(f64, f64); 6] = [
    (0.0, 0.5),
    (0.5, 0.7),
    (0.7, 0.8),
    (0.8, 0.9),
    (0.9, 0.95),
    (0.95, 1.0),
];

/// Maps and how many of them the scorer found correct.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Tally {
    pub maps: usize,
    pub correct: usize,
}

impl Tally {
    fn add(&mut self, correct: bool) {
        self.maps += 1;
        self.correct += usize::from(correct);
    }

    /// Maps the scorer found wrong.
    pub fn wrong(&self) -> usize {
        self.maps - self.correct
    }

    /// The share correct, `None` for no maps.
    pub fn share_correct(&self) -> Option<f64> {
        (self.maps > 0).then(|| self.correct as f64 / self.maps as f64)
    }
}

/// One confidence bin.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Bin {
    pub lower: f64,
    pub upper: f64,
    #[serde(flatten)]
    pub tally: Tally,
    /// Mean confidence of the maps in the bin (`None` when empty).
    pub mean_confidence: Option<f64>,
}

/// The calibration of a results file (`results.json`'s `calibration`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Calibration {
    /// Maps with a confidence, by bin ([`BINS`]).
    pub bins: Vec<Bin>,
    /// Maps without a confidence (a strategy without a model).
    pub no_confidence: Tally,
    /// Complete maps without a doubted vertex.
    pub unflagged: Tally,
    /// Complete maps with at least one doubted vertex.
    pub doubted: Tally,
    /// Maps of explorations that did not complete (doubted or not).
    pub incomplete: Tally,
}

impl Calibration {
    /// Unflagged maps the scorer finds wrong.
    pub fn asserted_wrong(&self) -> usize {
        self.unflagged.wrong()
    }

    /// Doubted or incomplete.
    pub fn flagged(&self) -> Tally {
        Tally {
            maps: self.doubted.maps + self.incomplete.maps,
            correct: self.doubted.correct + self.incomplete.correct,
        }
    }

    /// Every map.
    pub fn all(&self) -> Tally {
        let f = self.flagged();
        Tally {
            maps: self.unflagged.maps + f.maps,
            correct: self.unflagged.correct + f.correct,
        }
    }
}

/// The bin of confidence `c` (clamped into 0-1).
fn bin_of(c: f64) -> usize {
    let c = c.clamp(0.0, 1.0);
    BINS.iter()
        .position(|&(_, hi)| c < hi)
        .unwrap_or(BINS.len() - 1)
}

/// The calibration of `runs`: correct is the scorer's verdict on the map.
pub fn calibrate(runs: &[RunResult]) -> Calibration {
    let mut bins: Vec<(Tally, f64)> = vec![(Tally::default(), 0.0); BINS.len()];
    let mut c = Calibration {
        bins: Vec::new(),
        no_confidence: Tally::default(),
        unflagged: Tally::default(),
        doubted: Tally::default(),
        incomplete: Tally::default(),
    };
    for r in runs {
        match r.confidence {
            Some(conf) => {
                let b = &mut bins[bin_of(conf)];
                b.0.add(r.map_correct);
                b.1 += conf;
            }
            None => c.no_confidence.add(r.map_correct),
        }
        let flag = if !r.complete {
            &mut c.incomplete
        } else if r.doubted_vertices > 0 {
            &mut c.doubted
        } else {
            &mut c.unflagged
        };
        flag.add(r.map_correct);
    }
    c.bins = BINS
        .iter()
        .zip(bins)
        .map(|(&(lower, upper), (tally, sum))| Bin {
            lower,
            upper,
            tally,
            mean_confidence: (tally.maps > 0).then(|| sum / tally.maps as f64),
        })
        .collect();
    c
}

fn pct(n: usize, of: usize) -> String {
    if of == 0 {
        "-".into()
    } else {
        format!("{:.1}%", 100.0 * n as f64 / of as f64)
    }
}

/// The calibration section of `results.md`.
pub fn calibration_markdown(c: &Calibration) -> String {
    let mut s = String::from("\n## Calibration\n\n");
    s.push_str("| confidence | maps | correct | share correct | mean confidence |\n|---|---|---|---|---|\n");
    for b in &c.bins {
        let range = if b.upper >= 1.0 {
            format!(">= {}", b.lower)
        } else if b.lower <= 0.0 {
            format!("< {}", b.upper)
        } else {
            format!("{}-{}", b.lower, b.upper)
        };
        let _ = writeln!(
            s,
            "| {range} | {} | {} | {} | {} |",
            b.tally.maps,
            b.tally.correct,
            pct(b.tally.correct, b.tally.maps),
            b.mean_confidence.map_or("-".into(), |m| format!("{m:.3}"))
        );
    }
    if c.no_confidence.maps > 0 {
        let t = c.no_confidence;
        let _ = writeln!(
            s,
            "| none | {} | {} | {} | - |",
            t.maps,
            t.correct,
            pct(t.correct, t.maps)
        );
    }
    s.push_str("\n| the map says | maps | correct | wrong |\n|---|---|---|---|\n");
    for (name, t) in [
        ("nothing (complete, no doubt)", c.unflagged),
        ("a doubt on a vertex (complete)", c.doubted),
        ("incomplete", c.incomplete),
    ] {
        let _ = writeln!(s, "| {name} | {} | {} | {} |", t.maps, t.correct, t.wrong());
    }
    let (all, f) = (c.all(), c.flagged());
    let _ = writeln!(
        s,
        "\nAsserted wrong maps (wrong, complete, no doubt): **{} of {}**. Flagged maps \
         (a doubt or incomplete): {} of {} ({}). The flags' cost, correct maps flagged: \
         {} of {} correct ({}). Correct is the scorer's verdict on the map; the \
         confidence is the map's own (`TopoMap::confidence`).",
        c.asserted_wrong(),
        all.maps,
        f.maps,
        all.maps,
        pct(f.maps, all.maps),
        f.correct,
        all.correct,
        pct(f.correct, all.correct),
    );
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A hand-made run: its confidence, verdict, completion and doubts.
    fn run(conf: Option<f64>, correct: bool, complete: bool, doubted: usize) -> RunResult {
        let mut r = crate::experiment::tests::result("w", 4, "default", 1, correct);
        r.complete = complete;
        r.doubted_vertices = doubted;
        r.confidence = conf;
        r
    }

    #[test]
    fn confidences_fall_into_their_bins_with_the_share_correct() {
        let runs = [
            run(Some(0.2), false, true, 0),
            run(Some(0.5), true, true, 0),   // the lower edge is in
            run(Some(0.69), false, true, 0), // 0.5-0.7
            run(Some(0.85), true, true, 0),
            run(Some(0.85), true, true, 0),
            run(Some(0.85), false, true, 0),
            run(Some(0.95), true, true, 0), // >= 0.95
            run(Some(1.0), true, true, 0),
            run(None, true, true, 0),
        ];
        let c = calibrate(&runs);
        let t: Vec<(usize, usize)> = c
            .bins
            .iter()
            .map(|b| (b.tally.maps, b.tally.correct))
            .collect();
        assert_eq!(t, [(1, 0), (2, 1), (0, 0), (3, 2), (0, 0), (2, 2)]);
        assert_eq!(c.bins[3].tally.share_correct(), Some(2.0 / 3.0));
        assert!((c.bins[1].mean_confidence.unwrap() - 0.595).abs() < 1e-12);
        assert_eq!(c.bins[2].mean_confidence, None);
        assert_eq!(
            c.no_confidence,
            Tally {
                maps: 1,
                correct: 1
            }
        );
        let md = calibration_markdown(&c);
        assert!(md.contains("| 0.8-0.9 | 3 | 2 | 66.7% | 0.850 |"), "{md}");
        assert!(md.contains("| < 0.5 | 1 | 0 | 0.0% | 0.200 |"), "{md}");
        assert!(md.contains("| >= 0.95 | 2 | 2 | 100.0% | 0.975 |"), "{md}");
        assert!(md.contains("| none | 1 | 1 | 100.0% | - |"), "{md}");
    }

    #[test]
    fn flags_split_wrong_maps_into_asserted_and_said_and_count_their_cost() {
        let runs = [
            run(Some(0.9), true, true, 0),  // correct, unflagged
            run(Some(0.9), true, true, 0),  // correct, unflagged
            run(Some(0.9), false, true, 0), // asserted wrong
            run(Some(0.6), false, true, 2), // wrong, doubted: said so
            run(Some(0.6), true, true, 1),  // correct but doubted: a cost
            run(None, false, false, 0),     // incomplete and wrong
            run(None, true, false, 3),      // incomplete (doubts too), correct
        ];
        let c = calibrate(&runs);
        assert_eq!(
            c.unflagged,
            Tally {
                maps: 3,
                correct: 2
            }
        );
        assert_eq!(
            c.doubted,
            Tally {
                maps: 2,
                correct: 1
            }
        );
        assert_eq!(
            c.incomplete,
            Tally {
                maps: 2,
                correct: 1
            }
        );
        assert_eq!(c.asserted_wrong(), 1);
        assert_eq!(
            c.flagged(),
            Tally {
                maps: 4,
                correct: 2
            }
        );
        assert_eq!(
            c.all(),
            Tally {
                maps: 7,
                correct: 4
            }
        );
        let md = calibration_markdown(&c);
        assert!(
            md.contains("| nothing (complete, no doubt) | 3 | 2 | 1 |"),
            "{md}"
        );
        assert!(md.contains("| incomplete | 2 | 1 | 1 |"), "{md}");
        assert!(md.contains("**1 of 7**"), "{md}");
        assert!(
            md.contains("Flagged maps (a doubt or incomplete): 4 of 7 (57.1%)"),
            "{md}"
        );
        assert!(md.contains("2 of 4 correct (50.0%)"), "{md}");
        // It survives results.json.
        let back: Calibration = serde_json::from_str(&serde_json::to_string(&c).unwrap()).unwrap();
        assert_eq!(back, c);
    }
}
