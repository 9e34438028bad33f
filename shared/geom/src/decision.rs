//! The explorer's answer to a crossing report: the one decision type of
//! vision and the explorer. On the wire it is `vtm.ExitDecision.v1`
//! (`vtm-shared`'s payload: a kind, a crossing `seq`, an azimuth); each
//! service converts at its shell.

use serde::{Deserialize, Serialize};

/// What the robot does at the crossing reported as `seq`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum Decision {
    /// Leave the crossing reported as `seq` by `azimuth_deg` (degrees
    /// clockwise from north).
    Exit { seq: u64, azimuth_deg: f64 },
    /// Exploration is complete: stop.
    Complete { seq: u64 },
}

impl Decision {
    /// The crossing report this answers.
    pub fn seq(&self) -> u64 {
        match *self {
            Decision::Exit { seq, .. } | Decision::Complete { seq } => seq,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The serde form is the one explorer state files have always held.
    #[test]
    fn serde_form_is_stable() {
        let d = Decision::Exit {
            seq: 7,
            azimuth_deg: 90.0,
        };
        let j = serde_json::to_string(&d).unwrap();
        assert_eq!(j, r#"{"Exit":{"seq":7,"azimuth_deg":90.0}}"#);
        assert_eq!(serde_json::from_str::<Decision>(&j).unwrap(), d);
        let c: Decision = serde_json::from_str(r#"{"Complete":{"seq":3}}"#).unwrap();
        assert_eq!(c.seq(), 3);
    }
}
