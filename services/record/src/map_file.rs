//! Shell module (file I/O, used only by the binaries `vtm-record` and
//! `vtm-view`): watches the explorer's `map.json` and hands over its text
//! each time it changed (modification time or length). The explorer writes
//! it atomically (rename), so a changed file is a whole one.

use std::path::PathBuf;
use std::time::SystemTime;

/// The map file and its last seen version.
#[derive(Debug)]
pub struct MapWatch {
    path: PathBuf,
    seen: Option<(SystemTime, u64)>,
    updates: u64,
}

impl MapWatch {
    pub fn new(path: PathBuf) -> Self {
        MapWatch {
            path,
            seen: None,
            updates: 0,
        }
    }

    pub fn path(&self) -> &std::path::Path {
        &self.path
    }

    /// Versions seen so far (the sequence number of the last one).
    pub fn updates(&self) -> u64 {
        self.updates
    }

    /// The map's text when it changed since the last look; `None` when it
    /// did not, or is not there (yet).
    pub fn changed(&mut self) -> Option<Vec<u8>> {
        let m = std::fs::metadata(&self.path).ok()?;
        let stamp = (m.modified().ok()?, m.len());
        if self.seen == Some(stamp) {
            return None;
        }
        let text = std::fs::read(&self.path).ok()?;
        self.seen = Some(stamp);
        self.updates += 1;
        Some(text)
    }
}
