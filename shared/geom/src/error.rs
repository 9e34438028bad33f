//! The error type of the world and geometry crates (loading a world, a
//! camera calibration): what failed, where, and what to do.

use std::fmt;
use std::path::{Path, PathBuf};

/// What kind of failure a [`WorldError`] is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WorldErrorKind {
    /// The file could not be read or written.
    Io,
    /// The TOML or JSON text does not parse, or has unknown or missing keys.
    Syntax,
    /// The document parses but breaks a rule of its format.
    Invalid,
}

/// An error with the file, line and item it concerns.
#[derive(Debug, Clone, PartialEq)]
pub struct WorldError {
    pub kind: WorldErrorKind,
    pub message: String,
    pub file: Option<PathBuf>,
    pub line: Option<usize>,
    /// The item concerned, e.g. `crossing "B"` or `path 3 (A-B)`.
    pub item: Option<String>,
}

impl WorldError {
    pub fn new(kind: WorldErrorKind, message: impl Into<String>) -> Self {
        WorldError {
            kind,
            message: message.into(),
            file: None,
            line: None,
            item: None,
        }
    }

    pub fn in_file(mut self, file: &Path) -> Self {
        self.file = Some(file.to_path_buf());
        self
    }

    pub fn at_line(mut self, line: usize) -> Self {
        self.line = Some(line);
        self
    }

    pub fn for_item(mut self, item: impl Into<String>) -> Self {
        self.item = Some(item.into());
        self
    }
}

impl fmt::Display for WorldError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match (&self.file, self.line) {
            (Some(p), Some(l)) => write!(f, "{}:{}: ", p.display(), l)?,
            (Some(p), None) => write!(f, "{}: ", p.display())?,
            (None, Some(l)) => write!(f, "line {l}: ")?,
            (None, None) => {}
        }
        if let Some(item) = &self.item {
            write!(f, "{item}: ")?;
        }
        f.write_str(&self.message)
    }
}

impl std::error::Error for WorldError {}
