//! The crate's error type.

use thiserror::Error;

/// What went wrong.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ProtoErrorKind {
    /// Input ended before a required field.
    Truncated,
    /// A payload or line longer than the protocol allows.
    TooLong,
    /// An argument byte or value the protocol does not define.
    BadArgument,
    /// A packet of another type than the parser handles.
    WrongType,
    /// A checksum mismatch.
    BadChecksum,
    /// Text that does not follow the expected syntax.
    Malformed,
}

/// A protocol error: the kind plus a message saying what failed and where.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
#[error("{kind:?}: {message}")]
pub struct ProtoError {
    pub kind: ProtoErrorKind,
    pub message: String,
}

impl ProtoError {
    pub fn new(kind: ProtoErrorKind, message: String) -> Self {
        ProtoError { kind, message }
    }
}
