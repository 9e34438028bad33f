//! A little-endian plain CDR (XCDR1) writer, the serialisation of ROS 2
//! messages in rosbag2 files: the encapsulation header `00 01 00 00`, then
//! every primitive aligned to its own size counted from the first byte after
//! the header; strings as a `u32` length that counts the closing NUL, the
//! bytes and the NUL; sequences as a `u32` count and the elements; fixed
//! arrays as their elements alone.
//!
//! Writing into a `Vec` cannot fail, so no method returns an error; a length
//! past `u32::MAX` is the one thing CDR cannot say ([`CdrError`]).

/// The encapsulation header of little-endian plain CDR.
pub const CDR_LE_HEADER: [u8; 4] = [0x00, 0x01, 0x00, 0x00];

/// Why a message cannot be written as CDR.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum CdrError {
    /// A string or sequence longer than a CDR length (`u32`) can count.
    #[error("a CDR {what} of {len} elements is longer than a u32 length can say")]
    TooLong { what: &'static str, len: usize },
}

/// A CDR message being written.
#[derive(Debug, Clone)]
pub struct CdrWriter {
    buf: Vec<u8>,
}

impl Default for CdrWriter {
    fn default() -> Self {
        Self::with_capacity(64)
    }
}

impl CdrWriter {
    /// A message with room for `n` bytes after the header.
    pub fn with_capacity(n: usize) -> Self {
        let mut buf = Vec::with_capacity(n + 4);
        buf.extend_from_slice(&CDR_LE_HEADER);
        CdrWriter { buf }
    }

    /// Pads with zeros to a multiple of `n` after the header.
    fn align(&mut self, n: usize) {
        let pos = self.buf.len() - CDR_LE_HEADER.len();
        let pad = (n - pos % n) % n;
        self.buf.resize(self.buf.len() + pad, 0);
    }

    pub fn u8(&mut self, v: u8) -> &mut Self {
        self.buf.push(v);
        self
    }

    pub fn bool(&mut self, v: bool) -> &mut Self {
        self.u8(v as u8)
    }

    pub fn u32(&mut self, v: u32) -> &mut Self {
        self.align(4);
        self.buf.extend_from_slice(&v.to_le_bytes());
        self
    }

    pub fn i32(&mut self, v: i32) -> &mut Self {
        self.align(4);
        self.buf.extend_from_slice(&v.to_le_bytes());
        self
    }

    pub fn f64(&mut self, v: f64) -> &mut Self {
        self.align(8);
        self.buf.extend_from_slice(&v.to_le_bytes());
        self
    }

    /// A length or count.
    fn len(&mut self, what: &'static str, len: usize) -> Result<&mut Self, CdrError> {
        let n = u32::try_from(len).map_err(|_| CdrError::TooLong { what, len })?;
        Ok(self.u32(n))
    }

    /// A string: its length counting the NUL, its bytes, the NUL.
    pub fn string(&mut self, s: &str) -> Result<&mut Self, CdrError> {
        self.len("string", s.len() + 1)?;
        self.buf.extend_from_slice(s.as_bytes());
        self.buf.push(0);
        Ok(self)
    }

    /// A `uint8[]`: its count and the bytes.
    pub fn bytes(&mut self, b: &[u8]) -> Result<&mut Self, CdrError> {
        self.len("sequence", b.len())?;
        self.buf.extend_from_slice(b);
        Ok(self)
    }

    /// A `float64[]`: its count and the values.
    pub fn f64_seq(&mut self, v: &[f64]) -> Result<&mut Self, CdrError> {
        self.len("sequence", v.len())?;
        Ok(self.f64_array(v))
    }

    /// A fixed `float64[N]`: the values alone.
    pub fn f64_array(&mut self, v: &[f64]) -> &mut Self {
        for &x in v {
            self.f64(x);
        }
        self
    }

    /// The count of a sequence of structures (written next by the caller).
    pub fn seq_len(&mut self, len: usize) -> Result<&mut Self, CdrError> {
        self.len("sequence", len)
    }

    /// The message: header and body.
    pub fn finish(self) -> Vec<u8> {
        self.buf
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn primitives_align_from_the_byte_after_the_header() {
        let mut w = CdrWriter::default();
        w.u8(7).u32(0x0102_0304).u8(1).f64(1.0);
        let b = w.finish();
        assert_eq!(
            b,
            [
                0, 1, 0, 0, // header
                7, 0, 0, 0, // u8 and padding to 4
                4, 3, 2, 1, // u32
                1, 0, 0, 0, 0, 0, 0, 0, // u8 and padding to 8
                0, 0, 0, 0, 0, 0, 0xf0, 0x3f, // 1.0
            ]
        );
    }

    #[test]
    fn strings_count_their_nul() {
        let mut w = CdrWriter::default();
        w.string("ab").unwrap().string("").unwrap();
        assert_eq!(
            w.finish(),
            [0, 1, 0, 0, 3, 0, 0, 0, b'a', b'b', 0, 0, 1, 0, 0, 0, 0]
        );
    }
}
