//! Reading a recording back into the pipeline's payload types, pure: a
//! [`Decoder`] takes the file's bytes as they come and gives back messages
//! (sans-io; the shell module [`crate::recording`] opens the file and feeds
//! it). It holds at most one record (a chunk of a recording of raw frames,
//! never the whole file: [`RECORD_LIMIT`]) and never panics on any bytes.
//!
//! Every problem names the file and a byte offset: the bytes of the file
//! fed when it was found (a message sits in the chunk ending there). A
//! corrupt or truncated file ends the stream with [`ReadError::Corrupt`]
//! after every message before the damage (a SIGKILLed recorder's file is
//! readable up to its last finished chunk); a message on an unknown channel
//! or of the wrong size is reported and skipped; frames of another size
//! than the pipeline's are refused by name ([`ReadError::FrameSize`]). It
//! reads the foxglove profile only: a `ros2`-profile recording is refused
//! at its first message, naming the profile ([`ReadError::Ros2Profile`]).

use std::path::{Path, PathBuf};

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
    /// The recording is of the `ros2` profile (`vtm-record --profile
    /// ros2`): this reader, and so `vtm-replay`, reads the foxglove profile
    /// only. Nothing of it is read.
    #[error("{file}: a ros2-profile recording (message encoding cdr on {topic:?}, as `vtm-record --profile ros2` writes): vtm-replay reads only foxglove-profile recordings; record with the default --profile foxglove to replay, and read this one with ros2 bag or the rosbags library")]
    Ros2Profile { file: PathBuf, topic: String },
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
        Chan::OdometryPose
        | Chan::GroundTruthPose
        | Chan::Tf
        | Chan::Map
        | Chan::MapScene
        | Chan::Overlay
        | Chan::Annotations
        | Chan::CameraInfo
        | Chan::TfStatic => return Ok(None),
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

/// What a [`Decoder`] has next.
#[derive(Debug, Clone, PartialEq)]
pub enum Step {
    /// It needs more of the file: [`Decoder::feed`] up to this many bytes
    /// (exactly what the next record still lacks), or an empty slice at the
    /// end of the file.
    NeedBytes(usize),
    /// A message.
    Item(Item),
    /// A problem: a skipped message (decoding goes on), or a fatal one
    /// ([`ReadError::is_fatal`]; [`Step::End`] follows).
    Error(ReadError),
    /// Nothing more: the file ended, or a fatal error was given.
    End,
}

/// A recording decoded from its bytes (sans-io: bytes in, [`Step`]s out).
pub struct Decoder {
    file: PathBuf,
    inner: mcap::sans_io::MessageReader,
    /// Bytes the last [`Step::NeedBytes`] asked for and not yet fed.
    wanted: Option<usize>,
    fed: u64,
    done: bool,
}

impl Decoder {
    /// A decoder of the recording named `file` in errors.
    pub fn new(file: &Path) -> Self {
        Decoder {
            file: file.to_path_buf(),
            inner: mcap::sans_io::MessageReader::new_with_options(
                // A damaged chunk yields nothing (its CRC is checked first),
                // and a damaged length cannot make the reader allocate more
                // than a chunk may hold.
                mcap::sans_io::LinearReaderOptions::default()
                    .with_prevalidate_chunk_crcs(true)
                    .with_record_length_limit(RECORD_LIMIT),
            ),
            wanted: None,
            fed: 0,
            done: false,
        }
    }

    /// Bytes of the file fed so far.
    pub fn offset(&self) -> u64 {
        self.fed
    }

    /// The file's name, as errors give it.
    pub fn file(&self) -> &Path {
        &self.file
    }

    /// Ends decoding: every step from now on is [`Step::End`] (the caller
    /// cannot go on feeding, e.g. the file cannot be read).
    pub fn stop(&mut self) {
        self.done = true;
    }

    /// Offers the next bytes of the file, an empty slice at its end. Takes
    /// at most what the last [`Step::NeedBytes`] asked for (nothing when it
    /// asked for none) and returns how many it took.
    pub fn feed(&mut self, bytes: &[u8]) -> usize {
        let Some(wanted) = self.wanted.take() else {
            return 0;
        };
        let n = wanted.min(bytes.len());
        self.inner.insert(n).copy_from_slice(&bytes[..n]);
        self.inner.notify_read(n);
        self.fed += n as u64;
        n
    }

    /// The next step: more bytes needed, a message, a problem or the end.
    pub fn step(&mut self) -> Step {
        loop {
            if self.done {
                return Step::End;
            }
            if let Some(n) = self.wanted {
                return Step::NeedBytes(n);
            }
            let m = match self.inner.next_event() {
                None => {
                    self.done = true;
                    return Step::End;
                }
                Some(Err(e)) => {
                    return self.fatal(|file, offset| ReadError::Corrupt {
                        file,
                        offset,
                        what: e.to_string(),
                    })
                }
                Some(Ok(mcap::sans_io::MessageReadEvent::ReadRequest(n))) => {
                    self.wanted = Some(n);
                    continue;
                }
                Some(Ok(mcap::sans_io::MessageReadEvent::Message(m))) => m,
            };
            if let Some(step) = self.message(&m) {
                return step;
            }
        }
    }

    /// Ends decoding with the error `make(file, offset)` gives.
    fn fatal(&mut self, make: impl FnOnce(PathBuf, u64) -> ReadError) -> Step {
        self.done = true;
        Step::Error(make(self.file.clone(), self.fed))
    }

    /// The step of message `m`; `None` for a channel of no use here.
    fn message(&mut self, m: &mcap::Message<'static>) -> Option<Step> {
        if m.channel.message_encoding == "cdr" {
            let topic = m.channel.topic.clone();
            return Some(self.fatal(|file, _| ReadError::Ros2Profile { file, topic }));
        }
        let schema = m.channel.schema.as_ref().map_or("", |s| s.name.as_str());
        Some(
            match decode(&m.channel.topic, schema, m.sequence, &m.data) {
                Ok(Some(msg)) => Step::Item(Item {
                    log_time_ns: m.log_time,
                    msg,
                }),
                Ok(None) => return None,
                Err(DecodeError::FrameSize(width, height)) => {
                    self.fatal(|file, offset| ReadError::FrameSize {
                        file,
                        offset,
                        width,
                        height,
                    })
                }
                Err(DecodeError::Unknown(what)) => Step::Error(ReadError::BadMessage {
                    file: self.file.clone(),
                    offset: self.fed,
                    topic: m.channel.topic.clone(),
                    what,
                }),
            },
        )
    }
}

#[cfg(test)]
mod tests;
