//! [`Intake`]: the input and output policy of a vision process around
//! [`Genav`], pure, with time injected (launch-clock ns in, decisions out),
//! run by `vtm-vision`'s `main.rs` and by the stepped pipeline alike:
//!
//! - the latest compass reading (valid ones only) and odometry, and the
//!   step input of a frame: the compass only when its reading is no
//!   further than `supervision.compass_timeout_s` from the frame's capture
//!   time (older or newer), so a silent compass stops the robot;
//! - frames gone stale: none yet, or none for `frame_timeout_ns`, means a
//!   stop is due;
//! - the explorer's decisions: of this vision session and a known kind,
//!   taken by the behaviour, and then the crossing carried out until the
//!   next report;
//! - the `vision/steering` messages: numbered from 1, stamped with the
//!   frame they answer and the decision they carry out;
//! - [`RateLimit`]: one warning per period for a recurring condition, with
//!   the count of those suppressed.
//!
//! Its rules are tested in `tests/intake.rs`.

use vtm_shared::payloads::{compass_flags, CompassHeading, ExitDecision, Odometry, Steering};

use crate::config::VisionConfig;
use crate::crossing::OdomPose;
use crate::genav::{Decision, Genav, SteeringCmd, StepInput};
use crate::service::{decision, odom_pose};

/// One warning per period for a recurring condition.
#[derive(Debug, Clone, PartialEq)]
pub struct RateLimit {
    every_ns: u64,
    last_ns: Option<u64>,
    suppressed: u64,
}

impl RateLimit {
    /// At most one warning every `every_ns`.
    pub fn new(every_ns: u64) -> Self {
        RateLimit {
            every_ns,
            last_ns: None,
            suppressed: 0,
        }
    }

    /// The condition happened at `now_ns`: `Some(n)` to warn now, `n`
    /// occurrences having been suppressed since the last warning; `None`
    /// to suppress this one (counted).
    pub fn admit(&mut self, now_ns: u64) -> Option<u64> {
        if self
            .last_ns
            .is_none_or(|t| now_ns.saturating_sub(t) >= self.every_ns)
        {
            self.last_ns = Some(now_ns);
            Some(std::mem::take(&mut self.suppressed))
        } else {
            self.suppressed += 1;
            None
        }
    }
}

/// The frame a steering message answers: its seq, capture and receipt times.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Answers {
    pub frame_seq: u64,
    pub capture_ns: u64,
    pub received_ns: u64,
}

/// What became of an `explorer/decision` message.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Taken {
    /// For another vision session: ignored.
    OtherSession,
    /// Of a kind this vision does not know: ignored.
    UnknownKind(u32),
    /// Not for the pending report (a duplicate, a stale re-send): ignored.
    NotPending(Decision),
    /// Taken: now carried out.
    CarriedOut(Decision),
}

/// See the module documentation.
#[derive(Debug, Clone, PartialEq)]
pub struct Intake {
    compass_timeout_ns: u64,
    frame_timeout_ns: u64,
    /// The last valid compass azimuth and its time.
    compass: Option<(f64, u64)>,
    odom: Option<OdomPose>,
    last_frame_ns: Option<u64>,
    steer_seq: u64,
    /// The crossing seq of the decision being carried out (0: none).
    carrying_out: u64,
}

impl Intake {
    /// The policy of `cfg` (its compass timeout), stopping when no frame
    /// came for `frame_timeout_ns`.
    pub fn new(cfg: &VisionConfig, frame_timeout_ns: u64) -> Self {
        Intake {
            compass_timeout_ns: (cfg.supervision.compass_timeout_s * 1e9) as u64,
            frame_timeout_ns,
            compass: None,
            odom: None,
            last_frame_ns: None,
            steer_seq: 0,
            carrying_out: 0,
        }
    }

    /// A `base/compass` message: kept when valid, with its own time.
    pub fn compass(&mut self, c: &CompassHeading) {
        if c.flags & compass_flags::VALID != 0 && c.azimuth_deg.is_finite() {
            self.compass = Some((c.azimuth_deg, c.time_ns));
        }
    }

    /// A `base/odometry` message.
    pub fn odometry(&mut self, o: &Odometry) {
        self.odom = Some(odom_pose(o));
    }

    /// A frame arrived at launch time `now_ns` (usable or not).
    pub fn frame_arrived(&mut self, now_ns: u64) {
        self.last_frame_ns = Some(now_ns);
    }

    /// The step input of a frame captured at `capture_ns`: the latest
    /// odometry, and the compass unless its reading is further than the
    /// timeout from the capture.
    pub fn step_input(&self, capture_ns: u64) -> StepInput {
        StepInput {
            now_ns: capture_ns,
            compass_deg: self
                .compass
                .filter(|(_, t)| capture_ns.abs_diff(*t) <= self.compass_timeout_ns)
                .map(|(a, _)| a),
            odom: self.odom,
        }
    }

    /// Whether frames have gone stale at `now_ns` (none yet, or the last
    /// more than the timeout ago): a stop is due.
    pub fn frames_stale(&self, now_ns: u64) -> bool {
        self.last_frame_ns
            .is_none_or(|t| now_ns.saturating_sub(t) > self.frame_timeout_ns)
    }

    /// An `explorer/decision` message for a vision reporting as `session`:
    /// given to `genav` when it is of that session and of a known kind.
    pub fn decision(&mut self, genav: &mut Genav, d: &ExitDecision, session: u64) -> Taken {
        if d.vision_session != session {
            return Taken::OtherSession;
        }
        match decision(d) {
            Ok(dec) => self.take_decision(genav, &dec),
            Err(k) => Taken::UnknownKind(k),
        }
    }

    /// Gives `d` to `genav`; when it answers the pending report, that
    /// crossing is now carried out.
    pub fn take_decision(&mut self, genav: &mut Genav, d: &Decision) -> Taken {
        let before = genav.pending_report().is_some();
        genav.on_decision(d);
        if before && genav.pending_report().is_none() {
            self.carrying_out = d.seq();
            Taken::CarriedOut(*d)
        } else {
            Taken::NotPending(*d)
        }
    }

    /// A new crossing report was sent: no decision is carried out until
    /// its own.
    pub fn reported(&mut self) {
        self.carrying_out = 0;
    }

    /// The crossing whose decision is carried out (0: none).
    pub fn carrying_out(&self) -> u64 {
        self.carrying_out
    }

    /// The next steering message: `cmd` for time `time_ns` (a frame's
    /// capture time, or the launch time of a stop that answers no frame),
    /// answering `answers`, vision done with it at `done_ns`.
    pub fn steering(
        &mut self,
        cmd: &SteeringCmd,
        time_ns: u64,
        answers: Option<Answers>,
        done_ns: u64,
    ) -> Steering {
        self.steer_seq += 1;
        let a = answers.unwrap_or_default();
        Steering {
            seq: self.steer_seq,
            time_ns,
            frame_seq: a.frame_seq,
            frame_capture_ns: a.capture_ns,
            frame_received_ns: a.received_ns,
            crossing_seq: self.carrying_out,
            forward_mps: cmd.forward_mps,
            turn_rate_radps: cmd.turn_rate_radps,
            mode: cmd.mode,
            _reserved: 0,
            vision_done_ns: done_ns,
        }
    }
}
