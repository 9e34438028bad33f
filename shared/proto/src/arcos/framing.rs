//! ARCOS framing: the checksum, [`frame`], the odometry [`wrap_delta`], [`RawPacket`] and the
//! streaming, resynchronising [`ArcosDecoder`].

use super::{MAX_LEN_BYTE, MAX_PACKET, MAX_PAYLOAD, SYNC_A, SYNC_B};
use crate::error::{ProtoError, ProtoErrorKind};

/// The ARCOS checksum over `payload` (type byte through the last data byte).
pub fn checksum(payload: &[u8]) -> u16 {
    let mut c: u16 = 0;
    let mut chunks = payload.chunks_exact(2);
    for pair in &mut chunks {
        c = c.wrapping_add(u16::from(pair[0]) << 8 | u16::from(pair[1]));
    }
    if let [last] = chunks.remainder() {
        c ^= u16::from(*last);
    }
    c
}

/// Frames `payload` (type byte + data) into `out`: header, length, payload, checksum.
///
/// Fails with [`ProtoErrorKind::TooLong`] if the payload exceeds [`MAX_PAYLOAD`] or is empty.
pub fn frame(payload: &[u8], out: &mut Vec<u8>) -> Result<(), ProtoError> {
    if payload.is_empty() || payload.len() > MAX_PAYLOAD {
        return Err(ProtoError::new(
            ProtoErrorKind::TooLong,
            format!(
                "ARCOS payload of {} bytes cannot be framed (1..={MAX_PAYLOAD} allowed)",
                payload.len()
            ),
        ));
    }
    let ck = checksum(payload);
    out.extend_from_slice(&[SYNC_A, SYNC_B, (payload.len() + 2) as u8]);
    out.extend_from_slice(payload);
    out.extend_from_slice(&ck.to_be_bytes());
    Ok(())
}

/// Signed 15-bit odometry wrap: the change from `last_raw` to `new_raw` (both masked to 15 bits),
/// unwrapped as in the reference and ARIA: above 0x1000 subtract 0x8000, else below -0x1000 add
/// 0x8000 (so steps of up to 0x1000 raw units per SIP are unwrapped correctly).
pub fn wrap_delta(new_raw: u16, last_raw: u16) -> i32 {
    let x = i32::from(new_raw & 0x7FFF);
    let last = i32::from(last_raw & 0x7FFF);
    let mut dx = x - last;
    if dx > 0x1000 {
        dx -= 0x8000;
    } else if dx < -0x1000 {
        dx += 0x8000;
    }
    dx
}

/// One validated packet: the type/command byte and its data (checksum stripped).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RawPacket {
    payload: Vec<u8>,
}

impl RawPacket {
    /// Wraps an already validated payload (type byte + data); must not be empty.
    pub fn from_payload(payload: Vec<u8>) -> Result<Self, ProtoError> {
        if payload.is_empty() || payload.len() > MAX_PAYLOAD {
            return Err(ProtoError::new(
                ProtoErrorKind::TooLong,
                format!("ARCOS payload of {} bytes", payload.len()),
            ));
        }
        Ok(RawPacket { payload })
    }
    /// The type (robot → client) or command number (client → robot).
    pub fn kind(&self) -> u8 {
        self.payload[0]
    }
    /// Type byte and data.
    pub fn payload(&self) -> &[u8] {
        &self.payload
    }
    /// Data after the type byte.
    pub fn data(&self) -> &[u8] {
        &self.payload[1..]
    }
    /// Writes the framed packet.
    pub fn encode(&self, out: &mut Vec<u8>) {
        // Length was checked at construction.
        let _ = frame(&self.payload, out);
    }
}

/// Why bytes were dropped by the decoder.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FaultKind {
    /// Bytes that were not part of any packet (before a header, or a header with an impossible length).
    Garbage,
    /// A complete candidate packet whose checksum did not match.
    BadChecksum,
    /// A packet cut short: the next header appeared inside it and the checksum failed.
    Truncated,
}

/// Something the decoder yields.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum ArcosEvent {
    /// A packet with a valid checksum.
    Packet(RawPacket),
    /// `bytes` bytes were skipped for the reason `kind` while resynchronising on `FA FB`.
    Fault { kind: FaultKind, bytes: usize },
}

/// Counters kept by [`ArcosDecoder`].
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct DecoderStats {
    pub packets: u64,
    pub garbage_bytes: u64,
    pub bad_checksums: u64,
    pub truncated: u64,
}

/// Streaming ARCOS decoder: resynchronises on `FA FB`, keeps at most [`ArcosDecoder::CAPACITY`]
/// bytes, never panics.
#[derive(Debug, Clone, Default)]
pub struct ArcosDecoder {
    buf: Vec<u8>,
    stats: DecoderStats,
    pending_garbage: usize,
}

impl ArcosDecoder {
    /// Upper bound of the internal buffer.
    pub const CAPACITY: usize = 2 * MAX_PACKET;

    pub fn new() -> Self {
        ArcosDecoder {
            buf: Vec::with_capacity(Self::CAPACITY),
            ..Default::default()
        }
    }

    /// Counters so far.
    pub fn stats(&self) -> DecoderStats {
        self.stats
    }

    /// Bytes currently buffered (always `<= CAPACITY`).
    pub fn buffered(&self) -> usize {
        self.buf.len()
    }

    /// Drops any partial packet (e.g. after a reconnect).
    pub fn reset(&mut self) {
        self.buf.clear();
        self.pending_garbage = 0;
    }

    /// Appends as many bytes of `bytes` as fit, returning how many were taken.
    /// Call [`next_event`](Self::next_event) until it yields `None`, then push the rest.
    pub fn push(&mut self, bytes: &[u8]) -> usize {
        let room = Self::CAPACITY - self.buf.len();
        let n = room.min(bytes.len());
        self.buf.extend_from_slice(&bytes[..n]);
        n
    }

    /// Feeds `bytes` and yields every event they complete. The buffer stays bounded however long
    /// `bytes` is.
    pub fn consume<'a>(&'a mut self, bytes: &'a [u8]) -> Consume<'a> {
        Consume {
            dec: self,
            rest: bytes,
        }
    }

    fn take_garbage(&mut self) -> Option<ArcosEvent> {
        if self.pending_garbage > 0 {
            let bytes = std::mem::take(&mut self.pending_garbage);
            self.stats.garbage_bytes += bytes as u64;
            return Some(ArcosEvent::Fault {
                kind: FaultKind::Garbage,
                bytes,
            });
        }
        None
    }

    /// The next event from the buffered bytes, if one is complete.
    pub fn next_event(&mut self) -> Option<ArcosEvent> {
        loop {
            // Find a header.
            let start = self.buf.windows(2).position(|w| w == [SYNC_A, SYNC_B]);
            match start {
                None => {
                    // Keep a trailing FA (it may start a header).
                    let keep = usize::from(self.buf.last() == Some(&SYNC_A));
                    let drop = self.buf.len() - keep;
                    if drop > 0 {
                        self.buf.drain(..drop);
                        self.pending_garbage += drop;
                    }
                    return self.take_garbage();
                }
                Some(s) if s > 0 => {
                    self.buf.drain(..s);
                    self.pending_garbage += s;
                    continue;
                }
                Some(_) => {}
            }
            if self.buf.len() < 3 {
                return self.take_garbage();
            }
            let n = self.buf[2];
            if !(3..=MAX_LEN_BYTE).contains(&n) {
                // Impossible length: the header was noise.
                self.buf.drain(..2);
                self.pending_garbage += 2;
                continue;
            }
            let total = 3 + usize::from(n);
            if self.buf.len() < total {
                // Incomplete: first report garbage seen before this header.
                return self.take_garbage();
            }
            if let Some(ev) = self.take_garbage() {
                return Some(ev);
            }
            let payload = &self.buf[3..total - 2];
            let want = u16::from_be_bytes([self.buf[total - 2], self.buf[total - 1]]);
            if checksum(payload) == want {
                let payload = payload.to_vec();
                self.buf.drain(..total);
                self.stats.packets += 1;
                return Some(ArcosEvent::Packet(RawPacket { payload }));
            }
            // Bad: resynchronise on the next header candidate after this one (it may lie inside
            // the rejected span when this packet was cut short or its length byte was hit).
            let next = self.buf[1..]
                .windows(2)
                .position(|w| w == [SYNC_A, SYNC_B])
                .map(|p| p + 1);
            let (kind, skip) = match next {
                Some(p) if p < total => (FaultKind::Truncated, p),
                Some(p) => (FaultKind::BadChecksum, p),
                None => {
                    let keep = usize::from(self.buf.last() == Some(&SYNC_A));
                    (FaultKind::BadChecksum, self.buf.len() - keep)
                }
            };
            match kind {
                FaultKind::Truncated => self.stats.truncated += 1,
                _ => self.stats.bad_checksums += 1,
            }
            self.buf.drain(..skip);
            return Some(ArcosEvent::Fault { kind, bytes: skip });
        }
    }
}

/// Iterator returned by [`ArcosDecoder::consume`].
pub struct Consume<'a> {
    dec: &'a mut ArcosDecoder,
    rest: &'a [u8],
}

impl Iterator for Consume<'_> {
    type Item = ArcosEvent;
    fn next(&mut self) -> Option<ArcosEvent> {
        loop {
            if let Some(ev) = self.dec.next_event() {
                return Some(ev);
            }
            if self.rest.is_empty() {
                return None;
            }
            let n = self.dec.push(self.rest);
            self.rest = &self.rest[n..];
        }
    }
}
