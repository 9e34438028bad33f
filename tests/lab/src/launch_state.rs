//! Reading a running launch from outside, as an operator's script would: the
//! launcher's `launch-status.json` and vision's `vision-state.json` in the
//! run directory. Used by the recovery test and the fault measurements,
//! which choose their moments by vision's phase.

use std::path::Path;

use serde_json::Value;

/// The pid of `service` if the launcher reports it running.
pub fn pid_of(status: &Path, service: &str) -> Option<u32> {
    let v: Value = serde_json::from_str(&std::fs::read_to_string(status).ok()?).ok()?;
    v["services"]
        .as_array()?
        .iter()
        .find(|s| s["name"] == service && s["state"] == "running")?["pid"]
        .as_u64()
        .map(|p| p as u32)
}

/// Vision's phase (the `GenavState` variant name) and its last report's seq,
/// from its state file in `run_dir`.
pub fn vision_phase(run_dir: &Path) -> Option<(String, u64)> {
    let v: Value =
        serde_json::from_str(&std::fs::read_to_string(run_dir.join("vision-state.json")).ok()?)
            .ok()?;
    let st = &v["genav"]["state"];
    let name = match st {
        Value::String(s) => s.clone(),
        Value::Object(m) => m.keys().next()?.clone(),
        _ => return None,
    };
    Some((name, v["genav"]["seq"].as_u64()?))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_pid_and_phase_and_tolerates_missing_files() {
        let dir = std::env::temp_dir().join(format!("vtm-launch-state-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let status = dir.join("launch-status.json");
        assert_eq!(pid_of(&status, "vision"), None);
        assert_eq!(vision_phase(&dir), None);
        std::fs::write(
            &status,
            r#"{"services":[{"name":"vision","state":"restarting","pid":null},{"name":"base","state":"running","pid":42}]}"#,
        )
        .unwrap();
        assert_eq!(pid_of(&status, "vision"), None);
        assert_eq!(pid_of(&status, "base"), Some(42));
        std::fs::write(
            dir.join("vision-state.json"),
            r#"{"genav":{"state":{"Turn":{}},"seq":3}}"#,
        )
        .unwrap();
        assert_eq!(vision_phase(&dir), Some(("Turn".into(), 3)));
        std::fs::write(
            dir.join("vision-state.json"),
            r#"{"genav":{"state":"Traverse","seq":0}}"#,
        )
        .unwrap();
        assert_eq!(vision_phase(&dir), Some(("Traverse".into(), 0)));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
