//! Reading a recording back into the pipeline's payload types, streaming
//! (a recording of raw frames is gigabytes; only one chunk is held).
//!
//! Every problem names the file and a byte offset: the bytes of the file
//! read when it was found (a message sits in the chunk ending there). A
//! corrupt or truncated file ends the stream with [`ReadError::Corrupt`]
//! after every message before the damage (a SIGKILLed recorder's file is
//! readable up to its last finished chunk); a message on an unknown channel
//! or of the wrong size is reported and skipped; frames of another size
//! than the pipeline's are refused by name ([`ReadError::FrameSize`]).

use std::cell::Cell;
use std::io::Read;
use std::path::{Path, PathBuf};
use std::rc::Rc;

use foxglove::schemas::{CompressedImage, RawImage};
use foxglove::Decode;
use vtm_shared::payloads::{
    source_kind, CompassHeading, CrossingDescription, ExitDecision, FrameHeader, GroundTruthPose,
    Odometry, Steering, FRAME_BYTES, FRAME_HEIGHT_PX, FRAME_WIDTH_PX,
};

use crate::channels::Chan;
use crate::steering_compat::decode_steering;

/// A message of a recording, as the pipeline's payload.
#[derive(Debug, Clone, PartialEq)]
pub enum Replayed {
    /// A frame: header (capture time from the recording, source `REPLAY`)
    /// and its RGB8 pixels.
    Frame(FrameHeader, Vec<u8>),
    Odometry(Odometry),
    Compass(CompassHeading),
    Steering(Steering),
    Crossing(CrossingDescription),
    Decision(ExitDecision),
    GroundTruth(GroundTruthPose),
}

/// One message read, with its log time.
#[derive(Debug, Clone, PartialEq)]
pub struct Item {
    pub log_time_ns: u64,
    pub msg: Replayed,
}

/// What went wrong reading a recording.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ReadError {
    /// The file is damaged or cut short here; nothing after it is read.
    #[error("{file}: corrupt or truncated MCAP at byte {offset}: {what}; the messages before it were read, nothing after")]
    Corrupt {
        file: PathBuf,
        offset: u64,
        what: String,
    },
    /// A message this reader cannot use; it was skipped.
    #[error("{file}: message at byte {offset} on channel {topic:?} skipped: {what}")]
    BadMessage {
        file: PathBuf,
        offset: u64,
        topic: String,
        what: String,
    },
    /// The recording's frames are not the pipeline's size.
    #[error("{file}: the recording's frames on camera/frame are {width}x{height} (message at byte {offset}), but this pipeline carries {}x{} frames; record at {}x{} or replay it with a pipeline of that size", FRAME_WIDTH_PX, FRAME_HEIGHT_PX, FRAME_WIDTH_PX, FRAME_HEIGHT_PX)]
    FrameSize {
        file: PathBuf,
        offset: u64,
        width: u32,
        height: u32,
    },
}

impl ReadError {
    /// Whether reading goes on after this error.
    pub fn is_fatal(&self) -> bool {
        !matches!(self, ReadError::BadMessage { .. })
    }
}

/// A recording that cannot be opened.
#[derive(Debug, thiserror::Error)]
#[error("cannot open the recording {}: {source}; check the path (vtm-record writes it)", path.display())]
pub struct OpenError {
    pub path: PathBuf,
    pub source: std::io::Error,
}

/// Why one message cannot be used.
#[derive(Debug, Clone, PartialEq)]
pub enum DecodeError {
    Unknown(String),
    FrameSize(u32, u32),
}

/// Decodes one MCAP message (channel topic, schema name, data) into a
/// payload; `Ok(None)` for channels the feeder has no use for (poses,
/// transforms, the map: derived from payloads it does read).
pub fn decode(
    topic: &str,
    schema: &str,
    sequence: u32,
    data: &[u8],
) -> Result<Option<Replayed>, DecodeError> {
    let bad = |e: String| DecodeError::Unknown(e);
    let json_err = |e: serde_json::Error| bad(format!("not a {schema} JSON message: {e}"));
    let Some(chan) = Chan::by_topic(topic) else {
        return Err(bad("unknown channel (not a vtm topic)".into()));
    };
    Ok(Some(match chan {
        Chan::Frame => {
            let (header, pixels) = decode_frame(schema, sequence, data)?;
            Replayed::Frame(header, pixels)
        }
        Chan::Odometry => Replayed::Odometry(serde_json::from_slice(data).map_err(json_err)?),
        Chan::Compass => Replayed::Compass(serde_json::from_slice(data).map_err(json_err)?),
        Chan::Steering => Replayed::Steering(decode_steering(schema, data).map_err(bad)?),
        Chan::Crossing => Replayed::Crossing(serde_json::from_slice(data).map_err(json_err)?),
        Chan::Decision => Replayed::Decision(serde_json::from_slice(data).map_err(json_err)?),
        Chan::GroundTruth => Replayed::GroundTruth(serde_json::from_slice(data).map_err(json_err)?),
        Chan::OdometryPose | Chan::GroundTruthPose | Chan::Tf | Chan::Map => return Ok(None),
    }))
}

fn check_size(width: u32, height: u32) -> Result<(), DecodeError> {
    if (width, height) != (FRAME_WIDTH_PX, FRAME_HEIGHT_PX) {
        return Err(DecodeError::FrameSize(width, height));
    }
    Ok(())
}

fn decode_frame(
    schema: &str,
    sequence: u32,
    data: &[u8],
) -> Result<(FrameHeader, Vec<u8>), DecodeError> {
    let bad = DecodeError::Unknown;
    let (ts, pixels) = match schema {
        "foxglove.RawImage" => {
            let img = RawImage::decode(data).map_err(|e| bad(format!("not a RawImage: {e}")))?;
            check_size(img.width, img.height)?;
            if img.encoding != "rgb8" {
                return Err(bad(format!(
                    "image encoding {:?}, expected rgb8",
                    img.encoding
                )));
            }
            if img.step != img.width * 3 || img.data.len() != FRAME_BYTES {
                return Err(bad(format!(
                    "RawImage of {} bytes with step {}: a 640x480 rgb8 frame has {FRAME_BYTES} bytes, step 1920",
                    img.data.len(),
                    img.step
                )));
            }
            // Bytes into a Vec: no copy when the Bytes owns its buffer alone.
            (img.timestamp, Vec::from(img.data))
        }
        "foxglove.CompressedImage" => {
            let img = CompressedImage::decode(data)
                .map_err(|e| bad(format!("not a CompressedImage: {e}")))?;
            let rgb = image::load_from_memory(&img.data)
                .map_err(|e| bad(format!("{} image does not decode: {e}", img.format)))?
                .to_rgb8();
            check_size(rgb.width(), rgb.height())?;
            (img.timestamp, rgb.into_raw())
        }
        other => {
            return Err(bad(format!(
            "frames of schema {other:?}: expected foxglove.RawImage or foxglove.CompressedImage"
        )))
        }
    };
    let ts = ts.ok_or_else(|| bad("frame without a timestamp".into()))?;
    let capture = ts.sec() as u64 * 1_000_000_000 + ts.nsec() as u64;
    Ok((
        FrameHeader::rgb8(sequence as u64, capture, source_kind::REPLAY),
        pixels,
    ))
}

/// The largest record (or chunk, compressed or not) read: far above the
/// recorder's chunks (4 MiB by default), far below a machine's memory.
pub const RECORD_LIMIT: usize = 256 << 20;

/// Counts the bytes read through it.
struct Counting<R> {
    inner: R,
    read: Rc<Cell<u64>>,
}

impl<R: Read> Read for Counting<R> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        let n = self.inner.read(buf)?;
        self.read.set(self.read.get() + n as u64);
        Ok(n)
    }
}

/// A recording read as a stream of [`Item`]s and [`ReadError`]s. It ends
/// after the last message, or after the first fatal error.
pub struct Recording<R: Read> {
    file: PathBuf,
    inner: mcap::io::MessageReader<Counting<R>>,
    read: Rc<Cell<u64>>,
    done: bool,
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
            std::io::BufReader::with_capacity(1 << 20, f),
        ))
    }
}

impl<R: Read> Recording<R> {
    /// A recording read from `source`, named `file` in errors.
    pub fn new(file: &Path, source: R) -> Self {
        let read = Rc::new(Cell::new(0));
        Recording {
            file: file.to_path_buf(),
            inner: mcap::io::MessageReader::new_with_options(
                Counting {
                    inner: source,
                    read: read.clone(),
                },
                // A damaged chunk yields nothing (its CRC is checked first),
                // and a damaged length cannot make the reader allocate more
                // than a chunk may hold.
                mcap::sans_io::LinearReaderOptions::default()
                    .with_prevalidate_chunk_crcs(true)
                    .with_record_length_limit(RECORD_LIMIT),
            ),
            read,
            done: false,
        }
    }

    /// Bytes of the file read so far.
    pub fn offset(&self) -> u64 {
        self.read.get()
    }
}

impl<R: Read> Iterator for Recording<R> {
    type Item = Result<Item, ReadError>;

    fn next(&mut self) -> Option<Self::Item> {
        loop {
            if self.done {
                return None;
            }
            let m = match self.inner.next() {
                None => {
                    self.done = true;
                    return None;
                }
                Some(Err(e)) => {
                    self.done = true;
                    return Some(Err(ReadError::Corrupt {
                        file: self.file.clone(),
                        offset: self.offset(),
                        what: e.to_string(),
                    }));
                }
                Some(Ok(m)) => m,
            };
            let schema = m
                .channel
                .schema
                .as_ref()
                .map(|s| s.name.as_str())
                .unwrap_or("");
            match decode(&m.channel.topic, schema, m.sequence, &m.data) {
                Ok(Some(msg)) => {
                    return Some(Ok(Item {
                        log_time_ns: m.log_time,
                        msg,
                    }))
                }
                Ok(None) => continue,
                Err(DecodeError::FrameSize(width, height)) => {
                    self.done = true;
                    return Some(Err(ReadError::FrameSize {
                        file: self.file.clone(),
                        offset: self.offset(),
                        width,
                        height,
                    }));
                }
                Err(DecodeError::Unknown(what)) => {
                    return Some(Err(ReadError::BadMessage {
                        file: self.file.clone(),
                        offset: self.offset(),
                        topic: m.channel.topic.clone(),
                        what,
                    }))
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::channels::{self, ImageMode, Record};
    use crate::writer::{McapSink, SinkOptions};
    use std::io::Cursor;

    /// A frame of noise (xorshift, seeded by `seq`): chunks do not compress,
    /// so the file is mostly chunks and a cut lands inside one.
    fn frame(seq: u64, t: u64) -> (FrameHeader, Vec<u8>) {
        let mut x = seq.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
        let px = (0..FRAME_BYTES)
            .map(|_| {
                x ^= x << 13;
                x ^= x >> 7;
                x ^= x << 17;
                x as u8
            })
            .collect();
        (FrameHeader::rgb8(seq, t, source_kind::SIM), px)
    }

    /// A recording of `n` frames, each with an odometry message before it,
    /// in chunks of about one frame.
    fn recording(n: u64, image: ImageMode) -> Vec<u8> {
        let opts = SinkOptions {
            image,
            chunk_bytes: 1 << 20,
            ..Default::default()
        };
        let mut sink = McapSink::new(Cursor::new(Vec::new()), opts).unwrap();
        for i in 0..n {
            let o = Odometry {
                seq: i,
                time_ns: i * 66_000_000,
                x_m: i as f64 * 0.1,
                ..Default::default()
            };
            for r in channels::odometry_records(&o, i * 66_000_000 + 5) {
                sink.write(&r).unwrap();
            }
            let (h, px) = frame(i, i * 66_000_000 + 1);
            sink.write(&channels::frame_record(&h, &px, i * 66_000_000 + 9, image).unwrap())
                .unwrap();
        }
        sink.finish().unwrap().into_inner()
    }

    fn read_all(bytes: &[u8]) -> (Vec<Item>, Vec<ReadError>) {
        let (mut items, mut errs) = (vec![], vec![]);
        for r in Recording::new(Path::new("rec.mcap"), bytes) {
            match r {
                Ok(i) => items.push(i),
                Err(e) => errs.push(e),
            }
        }
        (items, errs)
    }

    #[test]
    fn round_trip_gives_back_the_payloads() {
        let bytes = recording(5, ImageMode::Raw);
        let (items, errs) = read_all(&bytes);
        assert!(errs.is_empty(), "{errs:?}");
        assert_eq!(items.len(), 10);
        let Replayed::Frame(h, px) = &items[3].msg else {
            panic!("{:?}", items[3].msg)
        };
        assert_eq!(
            (h.seq, h.capture_time_ns, h.source_kind),
            (1, 66_000_001, source_kind::REPLAY)
        );
        assert_eq!(px, &frame(1, 0).1);
        assert_eq!(items[3].log_time_ns, 66_000_009);
        let Replayed::Odometry(o) = &items[2].msg else {
            panic!()
        };
        assert_eq!(o.x_m, 0.1);
    }

    #[test]
    fn jpeg_frames_come_back_at_the_frame_size() {
        let bytes = recording(2, ImageMode::Jpeg { quality: 90 });
        let (items, errs) = read_all(&bytes);
        assert!(errs.is_empty(), "{errs:?}");
        let Replayed::Frame(h, px) = &items[1].msg else {
            panic!()
        };
        assert_eq!(px.len(), FRAME_BYTES);
        assert_eq!(h.capture_time_ns, 1);
    }

    #[test]
    fn a_truncated_file_names_file_and_offset_and_keeps_what_is_readable() {
        let bytes = recording(8, ImageMode::Raw);
        let cut = &bytes[..bytes.len() * 6 / 10];
        let (items, errs) = read_all(cut);
        assert_eq!(errs.len(), 1, "{errs:?}");
        let msg = errs[0].to_string();
        assert!(
            msg.starts_with("rec.mcap: corrupt or truncated MCAP at byte "),
            "{msg}"
        );
        let ReadError::Corrupt { offset, .. } = &errs[0] else {
            panic!()
        };
        assert!(*offset <= cut.len() as u64);
        // Whole chunks before the cut are all there.
        assert!(items.len() >= 6, "{} items", items.len());
        assert!(items.len() < 16);
    }

    #[test]
    fn corrupt_bytes_are_an_error_not_a_crash() {
        let mut bytes = recording(4, ImageMode::Raw);
        let mid = bytes.len() / 2;
        for b in &mut bytes[mid..mid + 64] {
            *b ^= 0x5a;
        }
        let (_, errs) = read_all(&bytes);
        assert!(errs.iter().any(|e| e.is_fatal()), "{errs:?}");
        let (_, errs) = read_all(b"not an mcap file at all");
        assert!(errs[0].to_string().contains("rec.mcap"), "{errs:?}");
    }

    #[test]
    fn another_frame_size_is_refused_by_name() {
        let img = RawImage {
            timestamp: Some(channels::timestamp(5)),
            frame_id: "camera".into(),
            width: 320,
            height: 240,
            encoding: "rgb8".into(),
            step: 960,
            data: vec![0u8; 320 * 240 * 3].into(),
        };
        let mut data = Vec::new();
        foxglove::Encode::encode(&img, &mut data).unwrap();
        let mut sink = McapSink::new(Cursor::new(Vec::new()), SinkOptions::default()).unwrap();
        sink.write(&Record {
            chan: Chan::Frame,
            sequence: 1,
            log_time_ns: 5,
            publish_time_ns: 5,
            data,
        })
        .unwrap();
        let bytes = sink.finish().unwrap().into_inner();
        let (items, errs) = read_all(&bytes);
        assert!(items.is_empty());
        let msg = errs[0].to_string();
        assert!(msg.contains("320x240") && msg.contains("640x480"), "{msg}");
    }

    #[test]
    fn unknown_channels_and_wrong_sizes_are_skipped_with_an_error() {
        assert!(matches!(
            decode("lidar/scan", "x", 1, b"{}"),
            Err(DecodeError::Unknown(e)) if e.contains("unknown channel")
        ));
        assert!(matches!(
            decode("base/odometry", "vtm.Odometry.v1", 1, b"{\"seq\":1}"),
            Err(DecodeError::Unknown(_))
        ));
        let img = RawImage {
            width: 640,
            height: 480,
            encoding: "rgb8".into(),
            step: 1920,
            data: vec![0u8; 100].into(),
            ..Default::default()
        };
        let mut data = Vec::new();
        foxglove::Encode::encode(&img, &mut data).unwrap();
        let e = decode("camera/frame", "foxglove.RawImage", 1, &data).unwrap_err();
        assert!(
            matches!(&e, DecodeError::Unknown(m) if m.contains("100 bytes")),
            "{e:?}"
        );
    }
}
