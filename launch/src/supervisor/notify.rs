//! The sd_notify side: one unix datagram socket per service
//! (`NOTIFY_SOCKET`), its datagrams parsed into [`Notification`]s and fed to
//! the core as heartbeats.

use crate::error::SystemError;
use std::os::unix::net::UnixDatagram;
use std::path::{Path, PathBuf};

use super::Supervisor;

/// Longest unix socket path (`sun_path` less its terminating NUL).
const MAX_SOCKET_PATH: usize = 107;

/// Binds service `name`'s notify socket in `run_dir` (replacing a stale one).
pub(super) fn bind_notify(
    run_dir: &Path,
    name: &str,
) -> Result<(UnixDatagram, PathBuf), SystemError> {
    let path = run_dir.join(format!("{name}.notify"));
    if path.as_os_str().len() > MAX_SOCKET_PATH {
        let why = format!("longer than {MAX_SOCKET_PATH} bytes");
        return Err(SystemError::new("the notify socket path", &path, why));
    }
    match std::fs::remove_file(&path) {
        Ok(()) => {}
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
        Err(e) => return Err(SystemError::new("cannot remove the old socket", &path, e)),
    }
    let sock = UnixDatagram::bind(&path)
        .map_err(|e| SystemError::new("cannot bind the notify socket", &path, e))?;
    sock.set_nonblocking(true)
        .map_err(|e| SystemError::new("cannot make non-blocking the notify socket", &path, e))?;
    Ok((sock, path))
}

/// What one sd_notify datagram says (newline-separated `KEY=VALUE`).
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Notification {
    /// `READY=1` or `WATCHDOG=1`.
    pub alive: bool,
    /// `WATCHDOG=trigger`.
    pub trigger: bool,
    pub status: Option<String>,
}

/// Parses one sd_notify datagram; unknown keys are ignored.
pub fn parse_notification(msg: &[u8]) -> Notification {
    let mut n = Notification::default();
    for line in String::from_utf8_lossy(msg).lines() {
        match line.split_once('=') {
            Some(("READY", "1")) | Some(("WATCHDOG", "1")) => n.alive = true,
            Some(("WATCHDOG", "trigger")) => n.trigger = true,
            Some(("STATUS", s)) => n.status = Some(s.chars().take(200).collect()),
            _ => {}
        }
    }
    n
}

impl Supervisor {
    /// Reads every notify socket: heartbeats to the core, statuses kept.
    pub(super) fn read_notifications(&mut self) {
        let mut buf = [0u8; 4096];
        for i in 0..self.notify.len() {
            while let Ok(n) = self.notify[i].0.recv(&mut buf) {
                let note = parse_notification(&buf[..n]);
                let now = self.now();
                if note.alive {
                    self.core.heartbeat(i, now);
                }
                if note.trigger {
                    self.core.watchdog_trigger(i, now);
                }
                if let Some(st) = note.status {
                    self.statuses[i] = st;
                }
            }
        }
    }
}
