//! Which steering message the client's bytes carry out (sans-io).
//!
//! [`SteerTracker`] stands between the steering topic and the
//! [`ArcosClient`]: it hands each message's speeds to the client and keeps
//! its stamps; [`SteerTracker::tick`] returns the client's bytes with the
//! steering they carry out. Every steering message that answers a frame is
//! resolved exactly once:
//! - **written**: the first tick after it produced VEL/RVEL (the command
//!   changed, or its re-send was due); the I/O layer notes the write time
//!   after `write` returns;
//! - **unchanged**: that tick sent nothing, the robot already has this
//!   command (or the link is down): no bytes carry it;
//! - **superseded**: a newer message came before any tick.

use crate::client::ArcosClient;
use vtm_shared::payloads::Steering;

/// The stamps of one steering message, as the base received it (launch
/// clock, nanoseconds; see [`Steering`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct SteerStamps {
    pub steering_seq: u64,
    pub frame_seq: u64,
    pub capture_ns: u64,
    pub vision_received_ns: u64,
    pub vision_done_ns: u64,
    pub crossing_seq: u64,
    pub base_received_ns: u64,
}

impl SteerStamps {
    /// The stamps of `s`, received at launch time `received_ns`.
    pub fn of(s: &Steering, received_ns: u64) -> SteerStamps {
        SteerStamps {
            steering_seq: s.seq,
            frame_seq: s.frame_seq,
            capture_ns: s.frame_capture_ns,
            vision_received_ns: s.frame_received_ns,
            vision_done_ns: s.vision_done_ns,
            crossing_seq: s.crossing_seq,
            base_received_ns: received_ns,
        }
    }
}

/// How a steering message was resolved.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Outcome {
    /// The bytes of this tick carry it out.
    Written,
    /// This tick sent nothing for it: the robot already had the command.
    Unchanged,
    /// A newer message replaced it before any tick.
    Superseded,
}

/// A resolved steering message.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Resolved {
    pub stamps: SteerStamps,
    pub outcome: Outcome,
}

/// What one tick produced: the bytes to write and the steering resolved.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct Tick {
    pub bytes: Vec<u8>,
    /// `Outcome::Written` when `bytes` carry it out, else `Outcome::Unchanged`.
    pub resolved: Option<Resolved>,
}

impl Tick {
    /// The steering these bytes carry out, if any.
    pub fn carries(&self) -> Option<SteerStamps> {
        self.resolved
            .filter(|r| r.outcome == Outcome::Written)
            .map(|r| r.stamps)
    }
}

/// The steering handed to the client and not yet resolved.
#[derive(Debug, Default)]
pub struct SteerTracker {
    pending: Option<SteerStamps>,
}

impl SteerTracker {
    pub fn new() -> Self {
        Self::default()
    }

    /// Hands `s` (received at `now_ns`) to `client`; returns the message it
    /// supersedes, if one was still pending.
    pub fn steer(
        &mut self,
        client: &mut ArcosClient,
        s: &Steering,
        now_ns: u64,
    ) -> Option<Resolved> {
        client.set_steering(s.forward_mps, s.turn_rate_radps, now_ns);
        let old = self.pending.replace(SteerStamps::of(s, now_ns));
        old.map(|stamps| Resolved {
            stamps,
            outcome: Outcome::Superseded,
        })
    }

    /// Ticks `client` at `now_ns`: its bytes, and the pending steering
    /// resolved (written if the bytes hold a new VEL/RVEL pair).
    pub fn tick(&mut self, client: &mut ArcosClient, now_ns: u64) -> Tick {
        let before = client.stats().motion_commands;
        let bytes = client.tick(now_ns);
        let sent = client.stats().motion_commands > before;
        let resolved = self.pending.take().map(|stamps| Resolved {
            stamps,
            outcome: if sent {
                Outcome::Written
            } else {
                Outcome::Unchanged
            },
        });
        Tick { bytes, resolved }
    }
}
