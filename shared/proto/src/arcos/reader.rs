//! A little-endian cursor over a packet payload, shared by the packet parsers.

use crate::error::{ProtoError, ProtoErrorKind};

pub(super) struct Reader<'a> {
    pub(super) b: &'a [u8],
    pub(super) i: usize,
}

impl Reader<'_> {
    pub(super) fn u8(&mut self) -> Option<u8> {
        let v = *self.b.get(self.i)?;
        self.i += 1;
        Some(v)
    }
    pub(super) fn u16(&mut self) -> Option<u16> {
        let lo = *self.b.get(self.i)?;
        let hi = *self.b.get(self.i + 1)?;
        self.i += 2;
        Some(u16::from_le_bytes([lo, hi]))
    }
    pub(super) fn i16(&mut self) -> Option<i16> {
        self.u16().map(|v| v as i16)
    }
}

pub(super) fn need<T>(v: Option<T>, what: &str) -> Result<T, ProtoError> {
    v.ok_or_else(|| {
        ProtoError::new(
            ProtoErrorKind::Truncated,
            format!("packet ends before field {what}"),
        )
    })
}
