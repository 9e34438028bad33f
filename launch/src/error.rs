//! Typed errors of the launcher: what failed, where (file and line) and what to do.

use std::fmt;
use std::path::{Path, PathBuf};

/// A file, socket or process operation of the launcher failed: what, on
/// which path, and the system's reason.
#[derive(Debug, thiserror::Error)]
#[error("{what} {}: {source}", path.display())]
pub struct SystemError {
    pub what: &'static str,
    pub path: PathBuf,
    #[source]
    pub source: Box<dyn std::error::Error + Send + Sync>,
}

impl SystemError {
    pub fn new(
        what: &'static str,
        path: &Path,
        source: impl Into<Box<dyn std::error::Error + Send + Sync>>,
    ) -> Self {
        SystemError {
            what,
            path: path.to_path_buf(),
            source: source.into(),
        }
    }
}

/// What kind of failure a [`LaunchError`] is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LaunchErrorKind {
    /// The launch file cannot be read.
    Read,
    /// The launch file is not valid TOML or not the `vtm-launch/1` schema.
    Parse,
    /// A `${VAR}` cannot be substituted.
    Substitution,
    /// A value is out of range or malformed.
    Value,
    /// The services do not fit together (topics, binaries, names).
    Check,
    /// A service binary cannot be found or started.
    Start,
    /// The run directory, status file or a signal pipe cannot be set up.
    Io,
}

/// One problem of a launch file or a launch, naming the file and line.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LaunchError {
    pub kind: LaunchErrorKind,
    pub file: PathBuf,
    /// 1-based line, when the problem has one.
    pub line: Option<usize>,
    pub message: String,
    /// What to do about it.
    pub hint: String,
}

impl LaunchError {
    pub fn new(
        kind: LaunchErrorKind,
        file: impl Into<PathBuf>,
        line: Option<usize>,
        message: impl Into<String>,
        hint: impl Into<String>,
    ) -> Self {
        LaunchError {
            kind,
            file: file.into(),
            line,
            message: message.into(),
            hint: hint.into(),
        }
    }
}

impl fmt::Display for LaunchError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.line {
            Some(l) => write!(f, "{}:{}: {}", self.file.display(), l, self.message)?,
            None => write!(f, "{}: {}", self.file.display(), self.message)?,
        }
        if !self.hint.is_empty() {
            write!(f, " ({})", self.hint)?;
        }
        Ok(())
    }
}

impl std::error::Error for LaunchError {}

/// Every problem found in a launch file at once, so one run of
/// `vtm-launch --check` shows them all.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LaunchErrors(pub Vec<LaunchError>);

impl fmt::Display for LaunchErrors {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (i, e) in self.0.iter().enumerate() {
            if i > 0 {
                writeln!(f)?;
            }
            write!(f, "error: {e}")?;
        }
        Ok(())
    }
}

impl std::error::Error for LaunchErrors {}

impl From<LaunchError> for LaunchErrors {
    fn from(e: LaunchError) -> Self {
        LaunchErrors(vec![e])
    }
}
