//! `vtm-view`: the live Foxglove view of a running pipeline. It subscribes
//! to every topic and logs each message, converted exactly as `vtm-record`
//! records it (`vtm_record::channels`), to Foxglove's WebSocket server
//! (the `foxglove` crate), bound to 127.0.0.1:8765 by default: camera,
//! poses and transforms, steering, crossings, decisions and, with `--map`,
//! the growing map. Open `ws://localhost:8765` in Foxglove.

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::time::Duration;

use anyhow::{Context, Result};
use clap::Parser;
use foxglove::{ChannelBuilder, RawChannel, Schema};
use tracing::info;

use vtm_record::channels::{self, Chan, ImageMode, TopicSelection};
use vtm_record::taps::{Frames, Taps};
use vtm_runtime::clock::LaunchClock;
use vtm_runtime::runtime::{create_node, init_logging, EventLoop, Flow, Shutdown};

/// Serves a running pipeline to Foxglove over WebSocket.
#[derive(Debug, Parser)]
#[command(name = "vtm-view", version, about)]
struct Args {
    /// Address to bind (127.0.0.1: this machine only).
    #[arg(long, default_value = "127.0.0.1")]
    host: String,
    #[arg(long, default_value_t = 8765)]
    port: u16,
    /// Send frames as JPEG of this quality (1-100; raw RGB8 is 14 MB/s).
    #[arg(long, default_value_t = 80, value_parser = clap::value_parser!(u8).range(1..=100))]
    jpeg: u8,
    /// The explorer's map.json, sent at every change (`explorer/map`).
    #[arg(long)]
    map: Option<PathBuf>,
}

fn main() -> Result<()> {
    init_logging();
    let args = Args::parse();
    let shutdown = Shutdown::install()?;
    let clock = LaunchClock::from_env()?;
    let image = ImageMode::Jpeg { quality: args.jpeg };
    let server = foxglove::WebSocketServer::new()
        .name("vtm")
        .bind(&args.host, args.port)
        .start_blocking()
        .with_context(|| format!("cannot serve Foxglove on {}:{}", args.host, args.port))?;
    let mut out: BTreeMap<Chan, std::sync::Arc<RawChannel>> = BTreeMap::new();
    for d in channels::channel_table(image) {
        let ch = ChannelBuilder::new(d.topic)
            .message_encoding(&d.message_encoding)
            .schema(Schema::new(d.schema_name, d.schema_encoding, d.schema_data))
            .build_raw()
            .with_context(|| format!("cannot open the Foxglove channel {}", d.topic))?;
        out.insert(d.chan, ch);
    }
    let node = create_node("vtm-view")?;
    let taps = Taps::new(&node, args.map.clone())?;
    // The first line of its output, which scripts and tests read.
    println!(
        "vtm-view: Foxglove WebSocket server on ws://{}:{}",
        args.host,
        server.port()
    );
    info!(host = %args.host, port = server.port(), "serving");
    let all = TopicSelection::all();
    let ev = EventLoop::new(taps.listeners(), Duration::from_millis(100));
    ev.run::<anyhow::Error>(&shutdown, |_| {
        let recs = taps.take(clock.now_ns(), &all, image, Frames::Newest)?;
        for r in &recs {
            out[&r.chan].log_with_meta(
                &r.data,
                foxglove::PartialMetadata::with_log_time(r.log_time_ns),
            );
        }
        Ok(Flow::Continue)
    })?;
    server.stop().wait_blocking();
    info!("view stopped");
    Ok(())
}
