//! The explorer service's pure core, between the ports and the files: the
//! persisted [`ServiceState`] (format [`SHELL_FORMAT`]), deduplication and
//! validation of vision's crossing reports ([`handle`]), and the policy of
//! the poll loop ([`Service`]: when the owed decision is re-sent, when a
//! completed run ends). Time is an argument (monotonic nanoseconds).

use serde::{Deserialize, Serialize};
use tracing::{info, warn};
use vtm_shared::payloads::{
    crossing_flags, decision_kind, CrossingDescription, ExitDecision, MAX_EXITS,
};
use vtm_shared::resend::Resend;

use crate::{CrossingObs, Decision, Explorer, ExplorerError};

/// Version tag of [`ServiceState`].
pub const SHELL_FORMAT: &str = "vtm-explorer-shell/2";

/// What the service persists: the explorer's state and, beside it, the
/// deduplication key and the decision owed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ServiceState {
    pub format: String,
    /// The run this state belongs to (`--run`): a state of another run is
    /// never resumed.
    pub run: String,
    /// The (vision session, seq) of the last report handled.
    pub last_key: Option<(u64, u64)>,
    /// The library's sequence number of the last real crossing.
    pub lib_seq: u64,
    /// The decision owed for `last_key`, as published.
    pub owed: Option<DecisionRecord>,
    /// [`Explorer::to_state_json`].
    pub explorer: String,
}

impl ServiceState {
    /// A fresh state of run `run` for `explorer`.
    pub fn new(run: &str, explorer: &Explorer) -> Result<Self, ExplorerError> {
        Ok(ServiceState {
            format: SHELL_FORMAT.to_string(),
            run: run.to_string(),
            last_key: None,
            lib_seq: 0,
            owed: None,
            explorer: explorer.to_state_json()?,
        })
    }
}

/// A decision as published on `explorer/decision`, for one report.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct DecisionRecord {
    pub crossing_seq: u64,
    pub vision_session: u64,
    pub kind: u32,
    pub azimuth_deg: f64,
}

impl DecisionRecord {
    /// The payload, stamped `now_ns` (launch clock).
    pub fn to_payload(&self, now_ns: u64) -> ExitDecision {
        ExitDecision {
            crossing_seq: self.crossing_seq,
            vision_session: self.vision_session,
            time_ns: now_ns,
            kind: self.kind,
            _reserved: 0,
            azimuth_deg: self.azimuth_deg,
        }
    }
}

/// Turns one crossing report into a decision, or `None` for a duplicate
/// that is already answered (the owed decision is re-sent on the next
/// tick), an old report, or a malformed one (logged).
pub fn handle(
    explorer: &mut Explorer,
    st: &mut ServiceState,
    d: &CrossingDescription,
) -> Option<DecisionRecord> {
    let key = (d.vision_session, d.seq);
    if st.last_key == Some(key) {
        return None;
    }
    if let Some((session, seq)) = st.last_key {
        if session == d.vision_session && d.seq < seq {
            return None; // an old report, still in a history buffer
        }
    }
    if let Some(what) = malformed(d) {
        warn!(seq = d.seq, "ignoring a malformed crossing report: {what}");
        return None;
    }
    let decision = if d.flags & crossing_flags::EXIT_UNAVAILABLE != 0 {
        explorer.on_exit_unavailable(st.lib_seq, d.unavailable_azimuth_deg)
    } else {
        st.lib_seq += 1;
        explorer.on_crossing(&CrossingObs {
            seq: st.lib_seq,
            exits_deg: d.exits().to_vec(),
            entry_deg: (d.flags & crossing_flags::HAS_ENTRY != 0).then_some(d.entry_azimuth_deg),
            base_seen: d.flags & crossing_flags::BASE_SEEN != 0,
            odom_m: [d.dr_east_m, d.dr_north_m],
            time_ns: d.time_ns,
            uncertain: d.flags & crossing_flags::UNCERTAIN != 0,
        })
    };
    st.last_key = Some(key);
    let (kind, azimuth_deg) = match decision {
        Decision::Exit { azimuth_deg, .. } => (decision_kind::EXIT, azimuth_deg),
        Decision::Complete { .. } => (decision_kind::COMPLETE, 0.0),
    };
    Some(DecisionRecord {
        crossing_seq: d.seq,
        vision_session: d.vision_session,
        kind,
        azimuth_deg,
    })
}

/// What is wrong with a report, if anything.
fn malformed(d: &CrossingDescription) -> Option<&'static str> {
    if d.exit_count as usize > MAX_EXITS {
        return Some("more than 8 exits");
    }
    let finite = d.exits().iter().all(|a| a.is_finite())
        && d.entry_azimuth_deg.is_finite()
        && d.dr_east_m.is_finite()
        && d.dr_north_m.is_finite();
    (!finite).then_some("non-finite numbers")
}

/// The poll loop's timing, in monotonic (real) nanoseconds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Policy {
    /// Re-publish the owed decision this often.
    pub resend_ns: u64,
    /// Keep announcing completion this long before the run ends, so vision hears it.
    pub linger_ns: u64,
    /// End the run once complete (simulation runs); else run until stopped.
    pub exit_on_complete: bool,
}

/// How a run ended (with [`Policy::exit_on_complete`]).
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Ending {
    /// The exploration is complete.
    Complete,
    /// The exploration was given up ([`Explorer::failure`]).
    GivenUp(String),
}

/// The explorer service between its ports: the explorer, its persisted
/// state and the loop's timers. The shell persists [`Service::state`]
/// after every new decision, before publishing it.
#[derive(Debug, Clone)]
pub struct Service {
    pub explorer: Explorer,
    pub state: ServiceState,
    policy: Policy,
    resend: Resend,
    completed_at_ns: Option<u64>,
}

impl Service {
    /// Resumes `state` (its explorer must parse).
    pub fn new(state: ServiceState, policy: Policy) -> Result<Self, ExplorerError> {
        Ok(Service {
            explorer: Explorer::from_state_json(&state.explorer)?,
            state,
            policy,
            resend: Resend::every(policy.resend_ns),
            completed_at_ns: None,
        })
    }

    /// A crossing report: the new decision to persist and publish, if any.
    pub fn on_report(
        &mut self,
        d: &CrossingDescription,
    ) -> Result<Option<DecisionRecord>, ExplorerError> {
        let Some(rec) = handle(&mut self.explorer, &mut self.state, d) else {
            return Ok(None);
        };
        self.state.explorer = self.explorer.to_state_json()?;
        self.state.owed = Some(rec);
        Ok(Some(rec))
    }

    /// A new decision was published at `now_ns`.
    pub fn sent(&mut self, now_ns: u64) {
        self.resend.sent_new(now_ns);
    }

    /// The owed decision when it is due again (counted as re-sent): on
    /// every tick of the loop, and at least every `resend_ns`.
    pub fn resend_due(&mut self, now_ns: u64, tick: bool) -> Option<DecisionRecord> {
        self.state.owed?;
        if tick {
            self.resend.resent(now_ns);
        } else if !self.resend.due(now_ns) {
            return None;
        }
        self.state.owed
    }

    /// Whether the run ends now: complete for `linger_ns`, with `exit_on_complete`.
    pub fn ending(&mut self, now_ns: u64) -> Option<Ending> {
        if !self.explorer.progress().complete {
            return None;
        }
        let t = *self.completed_at_ns.get_or_insert_with(|| {
            info!(progress = %self.explorer.progress(), "exploration complete");
            now_ns
        });
        if !self.policy.exit_on_complete || now_ns.saturating_sub(t) < self.policy.linger_ns {
            return None;
        }
        Some(match self.explorer.failure() {
            Some(why) => Ending::GivenUp(why.to_string()),
            None => Ending::Complete,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{ExplorerConfig, StrategyKind};

    fn report(session: u64, seq: u64, exits: &[f64]) -> CrossingDescription {
        let mut d = CrossingDescription {
            seq,
            vision_session: session,
            flags: crossing_flags::HAS_ENTRY,
            entry_azimuth_deg: 180.0,
            exit_count: exits.len() as u32,
            ..Default::default()
        };
        d.exits_azimuth_deg[..exits.len()].copy_from_slice(exits);
        d
    }

    fn service(exit_on_complete: bool) -> Service {
        let ex = Explorer::new(ExplorerConfig::new(StrategyKind::Default), 1);
        let policy = Policy {
            resend_ns: 100,
            linger_ns: 1000,
            exit_on_complete,
        };
        Service::new(ServiceState::new("robot", &ex).unwrap(), policy).unwrap()
    }

    #[test]
    fn duplicates_old_and_malformed_reports_get_no_new_decision() {
        let mut s = service(false);
        let first = s.on_report(&report(1, 5, &[0.0, 90.0])).unwrap();
        assert!(first.is_some_and(|r| r.crossing_seq == 5 && r.kind == decision_kind::EXIT));
        assert_eq!(s.state.owed, first);
        assert_eq!(s.on_report(&report(1, 5, &[0.0, 90.0])).unwrap(), None);
        assert_eq!(s.on_report(&report(1, 4, &[0.0])).unwrap(), None);
        let mut bad = report(1, 6, &[0.0]);
        bad.dr_east_m = f64::NAN;
        assert_eq!(s.on_report(&bad).unwrap(), None);
        bad.dr_east_m = 0.0;
        bad.exit_count = 9;
        assert_eq!(s.on_report(&bad).unwrap(), None);
        assert_eq!(s.state.lib_seq, 1);
        // A restarted vision (new session) starts its seq afresh.
        assert!(s.on_report(&report(2, 1, &[])).unwrap().is_some());
        assert_eq!(s.state.lib_seq, 2);
        let back = Explorer::from_state_json(&s.state.explorer).unwrap();
        assert_eq!(back.progress(), s.explorer.progress());
    }

    /// A report vision flagged `UNCERTAIN` (made while it could not see
    /// well) places its vertex with a doubt in the map; the vertex of a
    /// report without the flag has none.
    #[test]
    fn a_report_made_when_vision_could_not_see_puts_a_doubt_on_its_vertex() {
        let mut s = service(false);
        let first = s.on_report(&report(1, 1, &[0.0, 90.0])).unwrap();
        let az = first.expect("a decision").azimuth_deg;
        let mut d = report(1, 2, &[0.0, 90.0, 270.0]);
        d.flags |= crossing_flags::UNCERTAIN;
        d.entry_azimuth_deg = (az + 180.0) % 360.0;
        (d.dr_east_m, d.dr_north_m) = (20.0 * az.to_radians().sin(), 20.0 * az.to_radians().cos());
        s.on_report(&d).unwrap().expect("a decision");
        let map = s.explorer.map();
        assert_eq!(map.vertices.len(), 2, "{map:?}");
        let why = |k: usize| map.vertices[k].doubt.clone().unwrap_or_default();
        assert!(!why(0).contains("could not see"), "{map:?}");
        assert!(why(1).contains("could not see well"), "{map:?}");
    }

    #[test]
    fn the_owed_decision_is_resent_on_ticks_and_when_due() {
        let mut s = service(false);
        assert_eq!(s.resend_due(0, true), None, "nothing owed yet");
        let rec = s.on_report(&report(1, 1, &[0.0, 90.0])).unwrap();
        assert_eq!(s.resend_due(0, false), rec, "never sent: due");
        s.sent(1000);
        assert_eq!(s.resend_due(1050, false), None);
        assert_eq!(s.resend_due(1050, true), rec);
        assert_eq!(s.resend_due(1100, false), None, "re-sent at the tick");
        assert_eq!(s.resend_due(1150, false), rec);
    }

    #[test]
    fn a_complete_run_ends_after_the_linger_and_only_with_exit_on_complete() {
        for exit in [false, true] {
            let mut s = service(exit);
            // The base, with no exit and no way in: nothing is unexplored.
            let mut d = report(1, 1, &[]);
            d.flags = crossing_flags::BASE_SEEN;
            s.on_report(&d).unwrap();
            assert!(s.explorer.progress().complete);
            assert_eq!(s.ending(10), None);
            assert_eq!(s.ending(500), None);
            let end = s.ending(1010);
            assert_eq!(end, exit.then_some(Ending::Complete));
        }
    }
}
