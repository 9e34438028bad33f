//! The phases of GeNav's behaviour, one module and one type each:
//! [`Traverse`] (path traversing, with crossing [`detect`]ion),
//! [`Approach`] (to the crossing centre, measuring it), [`Scan`] (looking
//! round at the centre of a wide crossing), [`Wait`] (for the
//! explorer's decision), [`Turn`] (to the chosen exit), [`Depart`] (along
//! it), [`Search`] (for a lost path) and [`Return`] (to the centre, when the
//! chosen exit was not found). [`Phase`] is the state between frames: an
//! explicit, serialisable value (part of [`super::GenavState`]); a
//! [`super::Genav`] can be started in any phase ([`super::Genav::set_phase`]).
//!
//! Each phase type has a `step` that takes one frame ([`Tick`]) with the
//! shared [`Core`] and returns the next phase and the step's output.
//! Positions are in the continuous odometry frame of
//! [`crate::anchor::OdomAnchor`]; times are launch-clock ns.

mod approach;
mod depart;
pub(crate) mod detect;
mod return_to_centre;
mod scan;
mod search;
mod traverse;
mod turn;
mod wait;

use nalgebra::Vector2;
use serde::{Deserialize, Serialize};
use vtm_shared::payloads::behaviour;

use super::core::{Core, Tick};
use super::io::{SteeringCmd, StepOutput};

pub use approach::Approach;
pub use depart::Depart;
pub(crate) use detect::Detection;
pub use return_to_centre::Return;
pub use scan::Scan;
pub use search::{Leaving, Search};
pub use traverse::Traverse;
pub use turn::Turn;
pub use wait::Wait;

/// The phase of the behaviour with what it carries. The serialised form (an
/// externally tagged enum: `{"Traverse": {...}}`, `"Complete"`) is that of
/// the vision state file; the variant name is the phase's name.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Phase {
    Traverse(Traverse),
    Approach(Approach),
    /// At the centre of a wide crossing: looking round before reporting.
    Scan(Scan),
    Wait(Wait),
    Turn(Turn),
    Depart(Depart),
    /// The path was lost: rotate on the spot to find it again.
    Search(Box<Search>),
    /// The chosen exit was not found after leaving the centre: drive back to
    /// the centre, then report it unavailable.
    Return(Return),
    /// Exploration is complete: stopped for good.
    Complete,
}

impl Default for Phase {
    fn default() -> Self {
        Phase::Traverse(Traverse::default())
    }
}

impl Phase {
    /// The behaviour mode of this phase (one of `behaviour`).
    pub fn mode(&self) -> u32 {
        match self {
            Phase::Traverse(_) => behaviour::TRAVERSE,
            Phase::Approach(_) => behaviour::APPROACH,
            Phase::Scan(_) => behaviour::TURN,
            Phase::Wait(_) => behaviour::WAIT_DECISION,
            Phase::Turn(_) => behaviour::TURN,
            Phase::Depart(_) => behaviour::DEPART,
            Phase::Search(_) => behaviour::TURN,
            Phase::Return(_) => behaviour::APPROACH,
            Phase::Complete => behaviour::COMPLETE,
        }
    }

    /// The mode of the stop sent for an unusable input in this phase.
    pub(crate) fn fault_mode(&self) -> u32 {
        match self {
            Phase::Wait(_) => behaviour::WAIT_DECISION,
            Phase::Complete => behaviour::COMPLETE,
            _ => behaviour::FAULT,
        }
    }

    /// One frame in this phase: the next phase and the output.
    pub(crate) fn step(self, core: &mut Core, t: &Tick) -> (Phase, StepOutput) {
        match self {
            Phase::Traverse(p) => p.step(core, t),
            Phase::Approach(p) => p.step(core, t),
            Phase::Scan(p) => p.step(core, t),
            Phase::Wait(p) => p.step(),
            Phase::Turn(p) => p.step(core, t),
            Phase::Depart(p) => p.step(core, t),
            Phase::Search(p) => p.step(core, t),
            Phase::Return(p) => p.step(core, t),
            Phase::Complete => (Phase::Complete, stop(behaviour::COMPLETE)),
        }
    }
}

/// A step output that stops the robot in `mode`.
fn stop(mode: u32) -> StepOutput {
    StepOutput {
        steering: SteeringCmd::stop(mode),
        ..Default::default()
    }
}

/// A step output that drives.
fn drive(forward_mps: f64, turn_rate_radps: f64, mode: u32) -> StepOutput {
    StepOutput {
        steering: SteeringCmd {
            forward_mps,
            turn_rate_radps,
            mode,
        },
        ..Default::default()
    }
}

/// Where driving to a point on the ground stands ([`drive_toward`]).
enum Toward {
    /// There: within twice `passage.centre_tolerance_m` of it, just past it,
    /// or `max_m` driven from the start without reaching it.
    There,
    /// On the way: this frame's steering (turning toward the point on the
    /// spot first, then driving to it).
    Driving(StepOutput),
}

/// One frame of driving to `goal` (odometry frame) from `from`, for the
/// phases that drive to a spot without following a path ([`Scan`] to the
/// fitted centre, [`Return`] back to the reported centre).
fn drive_toward(
    core: &Core,
    t: &Tick,
    goal: Vector2<f64>,
    from: Vector2<f64>,
    max_m: f64,
) -> Toward {
    let p = &core.setup.cfg.passage;
    let r = t.odom.to_robot(goal);
    let dist = r.norm();
    if dist <= 2.0 * p.centre_tolerance_m
        || (r.x <= 0.0 && dist <= 0.4)
        || (t.pos() - from).norm() > max_m
    {
        return Toward::There;
    }
    let ang = r.y.atan2(r.x);
    let v = if ang.abs() < 0.5 {
        p.approach_mps.min(0.8 * dist + 0.03) * ang.cos()
    } else {
        0.0
    };
    let turn = (1.5 * ang).clamp(-p.turn_max_radps, p.turn_max_radps);
    Toward::Driving(drive(v, turn, behaviour::APPROACH))
}
