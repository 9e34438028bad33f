//! `vision/steering` messages of every recorded version, as today's
//! [`Steering`].
//!
//! - `vtm.Steering.v2` (written since the frame stamps were added) decodes
//!   as is.
//! - `vtm.Steering.v1` (older recordings) is converted: seq, time, speeds and
//!   mode are kept, and the stamps v1 did not carry are 0, the payload's
//!   "none" (no frame, no decision). Its latency cannot be measured.
//! - Any other schema name is refused by name (a newer recorder than this
//!   reader): the message is skipped with a message saying so.

use serde::Deserialize;
use vtm_shared::payloads::Steering;
use vtm_shared::topics::STEERING;

/// The schema name of the first steering payload.
pub const STEERING_V1: &str = "vtm.Steering.v1";

/// `vtm.Steering.v1` as it was recorded (JSON).
#[derive(Debug, Deserialize)]
struct SteeringV1 {
    seq: u64,
    time_ns: u64,
    forward_mps: f64,
    turn_rate_radps: f64,
    mode: u32,
}

impl From<SteeringV1> for Steering {
    fn from(v: SteeringV1) -> Steering {
        Steering {
            seq: v.seq,
            time_ns: v.time_ns,
            forward_mps: v.forward_mps,
            turn_rate_radps: v.turn_rate_radps,
            mode: v.mode,
            ..Steering::default()
        }
    }
}

/// Decodes a recorded steering message of schema `schema` (JSON `data`).
pub fn decode_steering(schema: &str, data: &[u8]) -> Result<Steering, String> {
    let current = STEERING.spec.type_name;
    let json = |e: serde_json::Error| format!("not a {schema} JSON message: {e}");
    if schema == current {
        serde_json::from_slice(data).map_err(json)
    } else if schema == STEERING_V1 {
        Ok(serde_json::from_slice::<SteeringV1>(data)
            .map_err(json)?
            .into())
    } else {
        Err(format!(
            "steering of schema {schema:?}, which this reader does not know (it reads \
             {current} and converts {STEERING_V1}); replay it with the vtm that recorded it"
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::channels::steering_record;
    use vtm_shared::payloads::behaviour;

    #[test]
    fn v2_round_trips_through_the_recorded_json() {
        let s = Steering {
            seq: 9,
            time_ns: 1_000,
            frame_seq: 41,
            frame_capture_ns: 1_000,
            frame_received_ns: 1_200,
            vision_done_ns: 3_400,
            crossing_seq: 5,
            forward_mps: 0.25,
            turn_rate_radps: -0.5,
            mode: behaviour::DEPART,
            _reserved: 0,
        };
        let rec = steering_record(&s, 77);
        assert_eq!(decode_steering("vtm.Steering.v2", &rec.data), Ok(s));
    }

    #[test]
    fn v1_is_converted_with_no_stamps() {
        // A v1 message as the v1 recorder wrote it.
        let v1 = br#"{"seq":3,"time_ns":500,"forward_mps":0.4,"turn_rate_radps":0.1,"mode":1,"_reserved":0}"#;
        let s = decode_steering(STEERING_V1, v1).unwrap();
        assert_eq!((s.seq, s.time_ns, s.mode), (3, 500, behaviour::TRAVERSE));
        assert_eq!((s.forward_mps, s.turn_rate_radps), (0.4, 0.1));
        assert_eq!((s.frame_seq, s.frame_capture_ns, s.crossing_seq), (0, 0, 0));
        // v1 bytes under the v2 name are not taken for v2.
        assert!(decode_steering("vtm.Steering.v2", v1)
            .unwrap_err()
            .contains("frame_seq"));
    }

    #[test]
    fn an_unknown_version_is_refused_by_name() {
        let e = decode_steering("vtm.Steering.v9", b"{}").unwrap_err();
        assert!(
            e.contains("vtm.Steering.v9") && e.contains("does not know"),
            "{e}"
        );
    }
}
