//! The status file `$VTM_RUN_DIR/launch-status.json`, rewritten atomically
//! (write a temporary file, then rename) on every change, for operators and tests.

use crate::error::SystemError;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

/// The status file's format tag.
pub const STATUS_FORMAT: &str = "vtm-launch-status/1";
/// The status file's name inside the run directory.
pub const STATUS_FILE: &str = "launch-status.json";

/// The whole launch, as the status file shows it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LaunchStatus {
    pub format: String,
    pub namespace: String,
    pub launch_file: String,
    pub launcher_pid: u32,
    /// `running`, `stopping` or `done`.
    pub state: String,
    /// Once stopping: `complete`, `time limit`, ... (see `Outcome`).
    pub outcome: Option<String>,
    pub exit_code: Option<i32>,
    pub services: Vec<ServiceStatus>,
}

/// One service in the status file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ServiceStatus {
    pub name: String,
    pub binary: String,
    /// The running process (also its process group), if any.
    pub pid: Option<u32>,
    /// Restarts so far.
    pub restarts: u32,
    /// `pending`, `starting`, `running`, `backoff`, `finished`.
    pub state: String,
    pub last_exit: Option<String>,
}

/// The status file path for a run directory.
pub fn status_path(run_dir: &Path) -> PathBuf {
    run_dir.join(STATUS_FILE)
}

/// Writes `status` to `path` atomically.
pub fn write_status(path: &Path, status: &LaunchStatus) -> std::io::Result<()> {
    let text = serde_json::to_string_pretty(status).map_err(std::io::Error::other)?;
    vtm_runtime::files::write_atomic(path, (text + "\n").as_bytes()).map_err(std::io::Error::other)
}

/// Reads a status file.
pub fn read_status(path: &Path) -> Result<LaunchStatus, SystemError> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| SystemError::new("cannot read the launch status", path, e))?;
    serde_json::from_str(&text)
        .map_err(|e| SystemError::new("cannot parse the launch status", path, e))
}
