//! The policies of the `vtm-vision` process, pure (no I/O; time is an
//! argument): the state file and when to resume it, the session identity,
//! the conversions between [`crate::Genav`]'s values and the topic payloads,
//! the re-send schedule of a pending crossing and the save schedule of the
//! state. `main.rs` wires them to the ports, the files and the clocks.

use serde::{Deserialize, Serialize};
use std::time::{Duration, Instant};

use vtm_shared::payloads::{
    crossing_flags, decision_kind, CrossingDescription, ExitDecision, Odometry, MAX_EXITS,
};

use crate::crossing::OdomPose;
use crate::genav::{CrossingReport, Decision, Genav, GenavState};

/// The `format` of the vision state file.
pub const STATE_FORMAT: &str = "vtm-vision-state/1";
/// Re-sends of one report at the base rate before backing off to 1 s
/// ([`vtm_shared::resend::Resend`]).
pub const RESEND_FAST: u64 = 50;
/// The back-off rate of a report's re-sends, ns.
pub const RESEND_SLOW_NS: u64 = 1_000_000_000;

/// What `vtm-vision` persists: the behaviour's state and the identity it reports under.
#[derive(Debug, Serialize, Deserialize)]
pub struct StateFile {
    pub format: String,
    pub run: String,
    pub vision_session: u64,
    pub genav: GenavState,
}

/// What a state file's bytes are to a vision of run `run`.
#[derive(Debug)]
pub enum SavedState {
    /// Ours: resume it.
    Resume(Box<StateFile>),
    /// Of another run or format: not resumed.
    Foreign { format: String, run: String },
    /// Not a state file.
    Unreadable(String),
}

/// Reads a state file's bytes for run `run`.
pub fn parse_state(bytes: &[u8], run: &str) -> SavedState {
    match serde_json::from_slice::<StateFile>(bytes) {
        Ok(st) if st.format == STATE_FORMAT && st.run == run => SavedState::Resume(Box::new(st)),
        Ok(st) => SavedState::Foreign {
            format: st.format,
            run: st.run,
        },
        Err(e) => SavedState::Unreadable(e.to_string()),
    }
}

/// The state file of `genav` for run `run` under `session`.
pub fn state_file(genav: &Genav, run: &str, session: u64) -> StateFile {
    StateFile {
        format: STATE_FORMAT.to_string(),
        run: run.to_string(),
        vision_session: session,
        genav: genav.snapshot(),
    }
}

/// A fresh `vision_session` from a seed (time and pid mixed by the caller):
/// well spread, never 0.
pub fn session_id(seed: u64) -> u64 {
    let mut z = seed ^ 0x9E37_79B9_7F4A_7C15;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    (z ^ (z >> 31)).max(1)
}

/// The `vision/crossing` payload of report `r`.
pub fn description(r: &CrossingReport, session: u64) -> CrossingDescription {
    let mut d = CrossingDescription {
        seq: r.seq,
        time_ns: r.time_ns,
        vision_session: session,
        exit_count: r.exits_azimuth_deg.len().min(MAX_EXITS) as u32,
        entry_azimuth_deg: r.entry_azimuth_deg.unwrap_or(0.0),
        unavailable_azimuth_deg: r.unavailable_azimuth_deg.unwrap_or(0.0),
        dr_east_m: r.dr_east_m,
        dr_north_m: r.dr_north_m,
        compass_azimuth_deg: r.compass_azimuth_deg,
        odom_session: r.odom.session,
        ..Default::default()
    };
    for (slot, a) in d.exits_azimuth_deg.iter_mut().zip(&r.exits_azimuth_deg) {
        *slot = *a;
    }
    if r.base_seen {
        d.flags |= crossing_flags::BASE_SEEN;
    }
    if r.dead_end {
        d.flags |= crossing_flags::DEAD_END;
    }
    if r.unavailable_azimuth_deg.is_some() {
        d.flags |= crossing_flags::EXIT_UNAVAILABLE;
    }
    if r.entry_azimuth_deg.is_some() {
        d.flags |= crossing_flags::HAS_ENTRY;
    }
    if r.uncertain {
        d.flags |= crossing_flags::UNCERTAIN;
    }
    d
}

/// The decision of an `explorer/decision` payload; `Err(kind)` for a kind
/// this vision does not know.
pub fn decision(d: &ExitDecision) -> Result<Decision, u32> {
    match d.kind {
        decision_kind::EXIT => Ok(Decision::Exit {
            seq: d.crossing_seq,
            azimuth_deg: d.azimuth_deg,
        }),
        decision_kind::COMPLETE => Ok(Decision::Complete {
            seq: d.crossing_seq,
        }),
        k => Err(k),
    }
}

/// The odometry pose of a `base/odometry` payload.
pub fn odom_pose(o: &Odometry) -> OdomPose {
    OdomPose {
        x_m: o.x_m,
        y_m: o.y_m,
        heading_rad: o.heading_rad,
        session: o.session,
    }
}

/// When to save the state: at once on a phase change (mode, searching,
/// report counter), else at most once a second.
#[derive(Debug, Clone)]
pub struct SaveSchedule {
    key: (u32, bool, u64),
    last: Instant,
}

fn phase_key(g: &Genav) -> (u32, bool, u64) {
    (g.mode(), g.searching(), g.seq())
}

impl SaveSchedule {
    /// Just saved `g` at `now`.
    pub fn new(g: &Genav, now: Instant) -> Self {
        SaveSchedule {
            key: phase_key(g),
            last: now,
        }
    }

    /// Whether to save `g` now (recorded as saved when true).
    pub fn due(&mut self, g: &Genav, now: Instant) -> bool {
        let key = phase_key(g);
        if key != self.key || now.duration_since(self.last) >= Duration::from_secs(1) {
            self.key = key;
            self.last = now;
            return true;
        }
        false
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_a_state_of_this_run_and_format_is_resumed() {
        let cam = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../launch/config/camera.toml");
        let cam = vtm_geom::CameraModel::load(&cam).expect("shipped camera loads");
        let g = Genav::new(crate::VisionConfig::default(), cam);
        let bytes = serde_json::to_vec(&state_file(&g, "launch:1", 7)).unwrap();
        match parse_state(&bytes, "launch:1") {
            SavedState::Resume(st) => assert_eq!(st.vision_session, 7),
            other => panic!("not resumed: {other:?}"),
        }
        assert!(matches!(
            parse_state(&bytes, "launch:2"),
            SavedState::Foreign { .. }
        ));
        assert!(matches!(
            parse_state(b"{}", "launch:1"),
            SavedState::Unreadable(_)
        ));
        assert_ne!(session_id(0), 0);
        assert_ne!(session_id(1), session_id(2));
    }
}
