//! [`VisionError`]: what failed, where, and what to do.

use std::path::{Path, PathBuf};

/// The kind of a [`VisionError`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum VisionErrorKind {
    /// A configuration file or value is wrong: fix the named field.
    Config,
    /// The camera calibration cannot be used.
    Camera,
    /// A world file for the harness cannot be used.
    World,
    /// Writing a debug image failed.
    Output,
}

/// An error of the vision service.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{}{kind:?} error: {message}", file.as_ref().map(|f| format!("{}: ", f.display())).unwrap_or_default())]
pub struct VisionError {
    pub kind: VisionErrorKind,
    pub message: String,
    pub file: Option<PathBuf>,
}

impl VisionError {
    pub fn new(kind: VisionErrorKind, message: impl Into<String>) -> Self {
        VisionError {
            kind,
            message: message.into(),
            file: None,
        }
    }

    /// Names the file the error is about.
    pub fn in_file(mut self, path: &Path) -> Self {
        self.file = Some(path.to_path_buf());
        self
    }
}
