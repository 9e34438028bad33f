//! The driver's error type.

use thiserror::Error;

/// What failed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BaseErrorKind {
    /// The robot or compass link (device, pty, TCP) could not be opened.
    Open,
    /// Reading or writing the link failed.
    Io,
    /// A link specification (`--robot`, `--compass`) could not be understood.
    BadLinkSpec,
    /// iceoryx2 ports.
    Ipc,
}

/// A driver error: the kind, what was being done and where, and what to do about it.
#[derive(Debug, Error)]
#[error("{kind:?} on {target}: {detail}")]
pub struct BaseError {
    pub kind: BaseErrorKind,
    pub target: String,
    pub detail: String,
}

impl BaseError {
    pub fn new(kind: BaseErrorKind, target: impl Into<String>, detail: impl Into<String>) -> Self {
        BaseError {
            kind,
            target: target.into(),
            detail: detail.into(),
        }
    }
}
