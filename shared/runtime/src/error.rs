//! Typed errors of the contract and plumbing layer.

use std::fmt::{self, Debug};

/// What kind of failure an [`IpcError`] is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum IpcErrorKind {
    /// Creating the node failed.
    Node,
    /// Opening or creating a service failed: usually a QoS or payload type
    /// mismatch with the process that created it (an older build still
    /// running) or too many ports (dead nodes not yet cleaned up).
    Open,
    /// Creating a port on an open service failed.
    Port,
    /// Sending, loaning, receiving or waiting failed.
    Io,
    /// A WaitSet could not be built or waited on.
    Wait,
}

/// An iceoryx2 failure with the service it concerns and a hint.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct IpcError {
    pub kind: IpcErrorKind,
    /// The service (or node) name.
    pub service: String,
    pub detail: String,
}

impl IpcError {
    pub fn new(kind: IpcErrorKind, service: &str, detail: impl Into<String>) -> Self {
        IpcError {
            kind,
            service: service.to_string(),
            detail: detail.into(),
        }
    }

    pub(crate) fn open(service: &str, e: impl Debug) -> Self {
        Self::new(IpcErrorKind::Open, service, format!("{e:?}"))
    }

    pub(crate) fn port(service: &str, port: &str, e: impl Debug) -> Self {
        Self::new(IpcErrorKind::Port, service, format!("{port}: {e:?}"))
    }

    pub(crate) fn io(service: &str, op: &str, e: impl Debug) -> Self {
        Self::new(IpcErrorKind::Io, service, format!("{op}: {e:?}"))
    }

    fn hint(&self) -> &'static str {
        match self.kind {
            IpcErrorKind::Node => "check that /dev/shm and /tmp/iceoryx2 are writable",
            IpcErrorKind::Open => {
                "a process built with other contracts may still run (stop it), or stale \
                 resources remain (run `vtm-launch --cleanup`)"
            }
            IpcErrorKind::Port => {
                "too many ports on the service: dead nodes may hold them; they are cleaned \
                 up at the next start, or run `vtm-launch --cleanup`"
            }
            IpcErrorKind::Io | IpcErrorKind::Wait => "the peer may have died; it is retried",
        }
    }
}

impl fmt::Display for IpcError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "iceoryx2 {:?} failure on '{}': {} (hint: {})",
            self.kind,
            self.service,
            self.detail,
            self.hint()
        )
    }
}

impl std::error::Error for IpcError {}
