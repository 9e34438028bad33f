//! Chunked, compressed MCAP output over any `Write + Seek` (the recorder's
//! file, a buffer in tests and benchmarks).
//!
//! Memory is bounded by the chunk size: a chunk is compressed and written
//! out when it holds `chunk_bytes`, and [`McapSink::flush`] (the recorder
//! calls it every second) closes the open chunk early, so a SIGKILLed
//! recorder loses at most the last second; everything before is readable.

use std::collections::BTreeMap;
use std::io::{Seek, Write};

use mcap::records::MessageHeader;
use mcap::{Compression, WriteOptions, Writer};

use crate::channels::{channel_table, Chan, ChannelDef, ImageMode, Record};
use crate::profile::Profile;
use crate::ros2;

/// Compression of the chunks.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Codec {
    Zstd,
    Lz4,
}

impl std::str::FromStr for Codec {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "zstd" => Ok(Codec::Zstd),
            "lz4" => Ok(Codec::Lz4),
            other => Err(format!("compression {other:?}: zstd or lz4")),
        }
    }
}

/// How a recording is written.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SinkOptions {
    pub image: ImageMode,
    pub codec: Codec,
    /// Uncompressed bytes per chunk.
    pub chunk_bytes: u64,
}

impl Default for SinkOptions {
    fn default() -> Self {
        SinkOptions {
            image: ImageMode::Raw,
            codec: Codec::Zstd,
            chunk_bytes: 4 << 20,
        }
    }
}

/// The MCAP profile name of vtm recordings.
pub const PROFILE: &str = "vtm";

/// An MCAP file being written, with every channel of its profile's table
/// declared ([`channel_table`], [`ros2::channel_table`]).
pub struct McapSink<W: Write + Seek> {
    writer: Writer<W>,
    ids: BTreeMap<Chan, u16>,
    messages: u64,
}

impl<W: Write + Seek> McapSink<W> {
    /// Starts a foxglove-profile recording on `w`: header, schemas and
    /// channels.
    pub fn new(w: W, opts: SinkOptions) -> mcap::McapResult<Self> {
        Self::with_profile(w, opts, Profile::Foxglove)
    }

    /// Starts a recording of `profile` on `w`: the header (MCAP profile
    /// [`PROFILE`], or [`crate::ros2::PROFILE`]), schemas and channels.
    pub fn with_profile(w: W, opts: SinkOptions, profile: Profile) -> mcap::McapResult<Self> {
        let compression = match opts.codec {
            Codec::Zstd => Compression::Zstd,
            Codec::Lz4 => Compression::Lz4,
        };
        let (name, table): (&str, Vec<(ChannelDef, ros2::ChannelMeta)>) = match profile {
            Profile::Foxglove => (
                PROFILE,
                channel_table(opts.image)
                    .into_iter()
                    .map(|d| (d, Vec::new()))
                    .collect(),
            ),
            Profile::Ros2 => (ros2::PROFILE, ros2::channel_table(opts.image)),
        };
        let mut writer = WriteOptions::new()
            .profile(name)
            .library(format!("vtm-record/{}", env!("CARGO_PKG_VERSION")))
            .compression(Some(compression))
            // zstd level 1: the recorder shares the robot's two cores.
            .compression_level(1)
            .chunk_size(Some(opts.chunk_bytes))
            .create(w)?;
        let mut ids = BTreeMap::new();
        for (d, meta) in table {
            let schema = writer.add_schema(&d.schema_name, &d.schema_encoding, &d.schema_data)?;
            let meta: BTreeMap<String, String> = meta.into_iter().collect();
            let id = writer.add_channel(schema, d.topic, &d.message_encoding, &meta)?;
            ids.insert(d.chan, id);
        }
        Ok(McapSink {
            writer,
            ids,
            messages: 0,
        })
    }

    /// Appends one record.
    pub fn write(&mut self, r: &Record) -> mcap::McapResult<()> {
        let header = MessageHeader {
            // A record of a channel the profile lacks (a caller's mistake)
            // is an error, not a panic.
            channel_id: *self
                .ids
                .get(&r.chan)
                .ok_or_else(|| mcap::McapError::UnknownChannel(r.sequence, u16::MAX))?,
            sequence: r.sequence,
            log_time: r.log_time_ns,
            publish_time: r.publish_time_ns,
        };
        self.writer.write_to_known_channel(&header, &r.data)?;
        self.messages += 1;
        Ok(())
    }

    /// Closes the open chunk and flushes it to the file.
    pub fn flush(&mut self) -> mcap::McapResult<()> {
        self.writer.flush()
    }

    /// Messages written so far.
    pub fn messages(&self) -> u64 {
        self.messages
    }

    /// Writes the summary and the footer.
    pub fn finish(mut self) -> mcap::McapResult<W> {
        self.writer.finish()?;
        Ok(self.writer.into_inner())
    }
}
