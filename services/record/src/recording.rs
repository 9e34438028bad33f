//! A recording read from a file or any `Read` (shell module, used by
//! `vtm-replay` and the tests): opens the file and feeds its bytes, as the
//! pure [`Decoder`] asks for them, into the decoder.

use std::io::Read;
use std::path::{Path, PathBuf};

use crate::reader::{Decoder, Item, ReadError, Step};

/// The bytes read from the source at a time, at most.
const READ_BYTES: usize = 1 << 20;

/// A recording that cannot be opened.
#[derive(Debug, thiserror::Error)]
#[error("cannot open the recording {}: {source}; check the path (vtm-record writes it)", path.display())]
pub struct OpenError {
    pub path: PathBuf,
    pub source: std::io::Error,
}

/// A recording read as a stream of [`Item`]s and [`ReadError`]s. It ends
/// after the last message, or after the first fatal error (a read error of
/// the source is one: [`ReadError::Corrupt`]).
pub struct Recording<R: Read> {
    source: R,
    decoder: Decoder,
    buf: Vec<u8>,
}

impl Recording<std::io::BufReader<std::fs::File>> {
    /// Opens the recording at `path`. The error names the file.
    pub fn open(path: &Path) -> Result<Self, OpenError> {
        let f = std::fs::File::open(path).map_err(|source| OpenError {
            path: path.to_path_buf(),
            source,
        })?;
        Ok(Recording::new(
            path,
            std::io::BufReader::with_capacity(READ_BYTES, f),
        ))
    }
}

impl<R: Read> Recording<R> {
    /// A recording read from `source`, named `file` in errors.
    pub fn new(file: &Path, source: R) -> Self {
        Recording {
            source,
            decoder: Decoder::new(file),
            buf: Vec::new(),
        }
    }

    /// Bytes of the file read so far.
    pub fn offset(&self) -> u64 {
        self.decoder.offset()
    }

    /// Reads up to `n` bytes of the source (fewer at its end, none past it)
    /// into the decoder.
    fn fill(&mut self, n: usize) -> Result<(), ReadError> {
        self.buf.resize(n.clamp(1, READ_BYTES), 0);
        let got = loop {
            match self.source.read(&mut self.buf) {
                Ok(got) => break got,
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
                Err(e) => {
                    return Err(ReadError::Corrupt {
                        file: self.decoder.file().to_path_buf(),
                        offset: self.decoder.offset(),
                        what: format!("reading failed: {e}"),
                    })
                }
            }
        };
        self.decoder.feed(&self.buf[..got]);
        Ok(())
    }
}

impl<R: Read> Iterator for Recording<R> {
    type Item = Result<Item, ReadError>;

    fn next(&mut self) -> Option<Self::Item> {
        loop {
            match self.decoder.step() {
                Step::NeedBytes(n) => {
                    if let Err(e) = self.fill(n) {
                        self.decoder.stop();
                        return Some(Err(e));
                    }
                }
                Step::Item(item) => return Some(Ok(item)),
                Step::Error(e) => return Some(Err(e)),
                Step::End => return None,
            }
        }
    }
}
