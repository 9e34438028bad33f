//! The feeder's policy: what `--replace` publishes, when (`--rate K`), and
//! the `--step` handshake. Pure: times are arguments.
//!
//! Times. With `--replace camera,base` everything vision reads comes from the
//! recording, so the feeder keeps the recorded times (frames' capture time,
//! odometry and compass `time_ns`): vision, which times itself by them,
//! does the same at any rate. With `--replace camera` alone the live base's
//! odometry and compass carry the live clock, so the frames are stamped
//! with the live clock at publication instead.
//!
//! Step. Vision publishes one steering command per processed frame, stamped
//! with the frame's capture time, after any crossing that frame produced.
//! [`StepGate`] lets the next frame go only once that steering arrived and,
//! when vision reported a crossing, once the explorer's decision for it is
//! out: the frames, and so vision's reports, do not depend on how fast any
//! process runs.

use std::collections::BTreeSet;

use crate::reader::Replayed;

/// The processes the feeder stands in for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Replace {
    pub camera: bool,
    pub base: bool,
}

/// A command-line value the feeder cannot take; the message names the
/// option, the value and what it accepts.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ArgError {
    #[error("--replace {arg}: {part:?} is not a replaceable process (camera, base)")]
    Replace { arg: String, part: String },
    #[error("pace {0:?}: \"step\" or a positive rate K")]
    Pace(String),
    #[error("--rate {0}: must be a positive number")]
    Rate(f64),
}

impl std::str::FromStr for Replace {
    type Err = ArgError;
    fn from_str(s: &str) -> Result<Self, ArgError> {
        let mut r = Replace {
            camera: false,
            base: false,
        };
        for part in s.split(',').map(str::trim) {
            match part {
                "camera" => r.camera = true,
                "base" => r.base = true,
                other => {
                    return Err(ArgError::Replace {
                        arg: s.into(),
                        part: other.into(),
                    })
                }
            }
        }
        Ok(r)
    }
}

impl Replace {
    /// Whether the feeder publishes this message.
    pub fn publishes(&self, m: &Replayed) -> bool {
        match m {
            Replayed::Frame(..) => self.camera,
            Replayed::Odometry(_) | Replayed::Compass(_) => self.base,
            _ => false,
        }
    }

    /// Whether recorded times are kept (see the module doc).
    pub fn keeps_recorded_times(&self) -> bool {
        self.base || !self.camera
    }
}

/// How fast the recording is played.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Pace {
    /// K times the recorded rate (1: as recorded), on the launch clock.
    Rate(f64),
    /// The next frame once vision is done with the previous one.
    Step,
}

impl std::str::FromStr for Pace {
    type Err = ArgError;
    fn from_str(s: &str) -> Result<Self, ArgError> {
        if s == "step" {
            return Ok(Pace::Step);
        }
        match s.parse::<f64>() {
            Ok(k) if k.is_finite() && k > 0.0 => Ok(Pace::Rate(k)),
            _ => Err(ArgError::Pace(s.into())),
        }
    }
}

/// When each message is due under [`Pace::Rate`]: its log time's offset from
/// the first one, divided by K, after the feeder's start.
#[derive(Debug, Clone, Copy)]
pub struct Schedule {
    rate: f64,
    first_log_ns: Option<u64>,
}

impl Schedule {
    pub fn new(rate: f64) -> Result<Self, ArgError> {
        if !(rate.is_finite() && rate > 0.0) {
            return Err(ArgError::Rate(rate));
        }
        Ok(Schedule {
            rate,
            first_log_ns: None,
        })
    }

    /// Launch-clock nanoseconds after the start at which a message logged
    /// at `log_ns` is due. Messages logged before the first (a recording is
    /// nearly but not strictly in log order) are due at once.
    pub fn due_ns(&mut self, log_ns: u64) -> u64 {
        let first = *self.first_log_ns.get_or_insert(log_ns);
        (log_ns.saturating_sub(first) as f64 / self.rate) as u64
    }
}

/// What the step handshake waits for.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Waiting {
    /// Nothing: the next frame may go.
    Nothing,
    /// Any sign of vision (its steering): before the first frame.
    Vision,
    /// Vision's steering for the frame captured at this time.
    Steering(u64),
    /// The explorer's decision for crossing `seq` of vision session `session`.
    Decision { session: u64, seq: u64 },
}

/// The `--step` handshake (see the module doc).
#[derive(Debug, Default)]
pub struct StepGate {
    vision_seen: bool,
    frame: Option<u64>,
    acked: bool,
    /// Crossings reported and not yet decided, `(session, seq)`.
    open: BTreeSet<(u64, u64)>,
    decided: BTreeSet<(u64, u64)>,
}

impl StepGate {
    pub fn new() -> Self {
        Self::default()
    }

    /// A frame captured at `capture_ns` was published.
    pub fn published(&mut self, capture_ns: u64) {
        self.frame = Some(capture_ns);
        self.acked = false;
    }

    /// Vision steered at `time_ns`: the frame captured then is processed.
    pub fn on_steering(&mut self, time_ns: u64) {
        self.vision_seen = true;
        if self.frame == Some(time_ns) {
            self.acked = true;
        }
    }

    /// Vision reported (or re-sent) a crossing.
    pub fn on_crossing(&mut self, session: u64, seq: u64) {
        if !self.decided.contains(&(session, seq)) {
            self.open.insert((session, seq));
        }
    }

    /// The explorer decided a crossing.
    pub fn on_decision(&mut self, session: u64, crossing_seq: u64) {
        self.open.remove(&(session, crossing_seq));
        self.decided.insert((session, crossing_seq));
    }

    /// What the next frame still waits for.
    pub fn waiting(&self) -> Waiting {
        if !self.vision_seen {
            return Waiting::Vision;
        }
        match self.frame {
            Some(t) if !self.acked => Waiting::Steering(t),
            _ => match self.open.iter().next() {
                Some(&(session, seq)) => Waiting::Decision { session, seq },
                None => Waiting::Nothing,
            },
        }
    }

    /// Gives up on what it waits for (its bound passed): the feeder goes on.
    pub fn give_up(&mut self) {
        self.vision_seen = true;
        self.acked = true;
        let open = std::mem::take(&mut self.open);
        self.decided.extend(open);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use vtm_shared::payloads::{CompassHeading, FrameHeader, GroundTruthPose, Odometry};

    #[test]
    fn replace_parses_and_picks_topics() {
        let cb: Replace = "camera,base".parse().unwrap();
        let c: Replace = "camera".parse().unwrap();
        assert!("camera,sim"
            .parse::<Replace>()
            .unwrap_err()
            .to_string()
            .contains("\"sim\""));
        let frame = Replayed::Frame(FrameHeader::default(), vec![]);
        let odo = Replayed::Odometry(Odometry::default());
        let compass = Replayed::Compass(CompassHeading::default());
        let truth = Replayed::GroundTruth(GroundTruthPose::default());
        assert!(cb.publishes(&frame) && cb.publishes(&odo) && cb.publishes(&compass));
        assert!(c.publishes(&frame) && !c.publishes(&odo) && !c.publishes(&compass));
        assert!(!cb.publishes(&truth));
        assert!(cb.keeps_recorded_times() && !c.keeps_recorded_times());
    }

    #[test]
    fn pace_is_step_or_a_rate() {
        assert_eq!("step".parse::<Pace>(), Ok(Pace::Step));
        assert_eq!("2.5".parse::<Pace>(), Ok(Pace::Rate(2.5)));
        assert!("0"
            .parse::<Pace>()
            .unwrap_err()
            .to_string()
            .contains("positive"));
        assert!("fast".parse::<Pace>().is_err());
    }

    #[test]
    fn rate_divides_the_recorded_intervals() {
        let mut s = Schedule::new(4.0).unwrap();
        assert_eq!(s.due_ns(10_000), 0);
        assert_eq!(s.due_ns(4_010_000), 1_000_000);
        assert_eq!(s.due_ns(5_000), 0);
        let mut one = Schedule::new(1.0).unwrap();
        one.due_ns(0);
        assert_eq!(one.due_ns(66_000_000), 66_000_000);
        assert!(Schedule::new(0.0).is_err() && Schedule::new(f64::NAN).is_err());
    }

    #[test]
    fn step_waits_for_the_steering_then_the_decision() {
        let mut g = StepGate::new();
        assert_eq!(g.waiting(), Waiting::Vision);
        g.on_steering(5); // vision is up (stopped, no frames yet)
        assert_eq!(g.waiting(), Waiting::Nothing);
        g.published(100);
        assert_eq!(g.waiting(), Waiting::Steering(100));
        g.on_steering(99); // a stop of the stale-frame timer, not this frame
        assert_eq!(g.waiting(), Waiting::Steering(100));
        // The frame made vision report crossing 3; its steering follows.
        g.on_crossing(7, 3);
        g.on_steering(100);
        assert_eq!(g.waiting(), Waiting::Decision { session: 7, seq: 3 });
        g.on_decision(7, 3);
        assert_eq!(g.waiting(), Waiting::Nothing);
        // A re-send of a decided crossing does not block again.
        g.on_crossing(7, 3);
        assert_eq!(g.waiting(), Waiting::Nothing);
        g.published(166);
        g.give_up();
        assert_eq!(g.waiting(), Waiting::Nothing);
    }
}
