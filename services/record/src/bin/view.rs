//! `vtm-view`: the live Foxglove view of a running pipeline. It subscribes
//! to every topic and logs each message, converted exactly as `vtm-record`
//! records it (`vtm_record::channels`), to Foxglove's WebSocket server
//! (the `foxglove` crate): camera, poses and transforms, steering,
//! crossings, decisions and, with `--map`, the growing map. Open
//! `ws://localhost:8765` in Foxglove.
//!
//! The server listens on a loopback address of its own, on an ephemeral
//! port; the address the user gives (127.0.0.1:8765 by default) is the
//! front's (`vtm_record::front`), which refuses handshakes from web pages
//! outside the allowed origins (`vtm_record::origin`, `--allow-origin`)
//! and forwards the rest. A `--host` other than this machine's needs
//! `--expose`.

use std::collections::BTreeMap;
use std::hash::{BuildHasher, RandomState};
use std::net::{Ipv4Addr, SocketAddr};
use std::path::PathBuf;
use std::time::Duration;

use anyhow::{bail, Context, Result};
use clap::Parser;
use foxglove::{ChannelBuilder, RawChannel, Schema, WebSocketServerHandle};
use tracing::{info, warn};

use vtm_record::channels::{self, Chan, ImageMode, TopicSelection};
use vtm_record::front::Front;
use vtm_record::origin::{loopback_host, Origin, OriginPolicy};
use vtm_record::profile::Conversion;
use vtm_record::taps::{Frames, Taps};
use vtm_runtime::clock::LaunchClock;
use vtm_runtime::runtime::{create_node, init_logging, EventLoop, Flow, Shutdown};

/// What the view serves, for the `--expose` warning.
const SERVED: &str = "the camera frames, odometry and poses, compass, steering, crossings, \
    the explorer's decisions, the simulator's true pose and (with --map) the map";

/// Serves a running pipeline to Foxglove over WebSocket.
#[derive(Debug, Parser)]
#[command(name = "vtm-view", version, about)]
struct Args {
    /// Address to bind: 127.0.0.1 (the default), ::1 or localhost is this
    /// machine only; any other needs --expose.
    #[arg(long, default_value = "127.0.0.1")]
    host: String,
    #[arg(long, default_value_t = 8765)]
    port: u16,
    /// Allow a --host that is not this machine's: anyone who reaches it
    /// sees everything the view serves, with no authentication.
    #[arg(long)]
    expose: bool,
    /// A web page origin (scheme://host[:port]) that may open the view,
    /// besides no Origin (Foxglove desktop, scripts), https://app.foxglove.dev
    /// and localhost pages. Repeatable.
    #[arg(long = "allow-origin", value_name = "ORIGIN")]
    allow_origin: Vec<Origin>,
    /// Send frames as JPEG of this quality (1-100; raw RGB8 is 14 MB/s).
    #[arg(long, default_value_t = 80, value_parser = clap::value_parser!(u8).range(1..=100))]
    jpeg: u8,
    /// The explorer's map.json, sent at every change (`explorer/map`).
    #[arg(long)]
    map: Option<PathBuf>,
}

/// `--host` as the socket API takes it (no brackets round an IPv6 address).
fn bare_host(host: &str) -> &str {
    host.strip_prefix('[')
        .and_then(|h| h.strip_suffix(']'))
        .unwrap_or(host)
}

/// Refuses a `--host` that is not this machine's without `--expose`;
/// whether the view is exposed.
fn check_exposure(args: &Args) -> Result<bool> {
    if loopback_host(&args.host) {
        return Ok(false);
    }
    if !args.expose {
        bail!(
            "--host {} is not this machine only (127.0.0.1, ::1, localhost): the view would \
             serve {SERVED} to anyone who reaches it, with no authentication. Add --expose \
             to do so, or bind 127.0.0.1 and reach it over an SSH tunnel",
            args.host
        );
    }
    Ok(true)
}

/// The Foxglove server on `ip`, on an ephemeral port.
fn serve_on(ip: Ipv4Addr) -> Result<(WebSocketServerHandle, SocketAddr), foxglove::FoxgloveError> {
    let s = foxglove::WebSocketServer::new()
        .name("vtm")
        .bind(ip.to_string(), 0)
        .start_blocking()?;
    let addr = SocketAddr::from((ip, s.port()));
    Ok((s, addr))
}

/// The Foxglove server, on a random address of 127.0.0.0/8 (so a page
/// cannot find it by scanning 127.0.0.1's ports), or on 127.0.0.1 if that
/// address cannot be bound.
fn start_server() -> Result<(WebSocketServerHandle, SocketAddr)> {
    let r = RandomState::new()
        .hash_one(std::process::id())
        .to_le_bytes();
    let hidden = Ipv4Addr::new(127, r[0], r[1], 1 + r[2] % 254);
    serve_on(hidden).or_else(|e| {
        warn!("cannot serve Foxglove on {hidden}: {e}; trying 127.0.0.1");
        serve_on(Ipv4Addr::LOCALHOST).context("cannot start the Foxglove server on 127.0.0.1")
    })
}

/// A Foxglove channel per entry of the channel table.
fn open_channels(image: ImageMode) -> Result<BTreeMap<Chan, std::sync::Arc<RawChannel>>> {
    let mut out = BTreeMap::new();
    for d in channels::channel_table(image) {
        let ch = ChannelBuilder::new(d.topic)
            .message_encoding(&d.message_encoding)
            .schema(Schema::new(d.schema_name, d.schema_encoding, d.schema_data))
            .build_raw()
            .with_context(|| format!("cannot open the Foxglove channel {}", d.topic))?;
        out.insert(d.chan, ch);
    }
    Ok(out)
}

fn main() -> Result<()> {
    init_logging();
    let args = Args::parse();
    let exposed = check_exposure(&args)?;
    let shutdown = Shutdown::install()?;
    let clock = LaunchClock::from_env()?;
    let image = ImageMode::Jpeg { quality: args.jpeg };
    let front = Front::bind(bare_host(&args.host), args.port)?;
    let port = front
        .port()
        .context("the live view's bound port is unknown")?;
    let (server, server_addr) = start_server()?;
    front.spawn(server_addr, OriginPolicy::new(args.allow_origin.clone()))?;
    let out = open_channels(image)?;
    let node = create_node("vtm-view")?;
    let taps = Taps::new(&node, args.map.clone())?;
    let shown = match bare_host(&args.host) {
        h if h.contains(':') => format!("[{h}]"),
        h => h.to_string(),
    };
    if exposed {
        // Not a log line: no log filter may hide it.
        eprintln!(
            "vtm-view: warning: --expose: serving {SERVED} on {shown}:{port} to anyone who \
             reaches it, with no authentication (browser pages are still held to the allowed \
             origins)"
        );
    }
    // The first line of its output, which scripts and tests read.
    println!("vtm-view: Foxglove WebSocket server on ws://{shown}:{port}");
    info!(host = %args.host, port, server = %server_addr, "serving");
    let all = TopicSelection::all();
    let ev = EventLoop::new(taps.listeners(), Duration::from_millis(100));
    ev.run::<anyhow::Error>(&shutdown, |_| {
        let conv = Conversion::Foxglove(image);
        let recs = taps.take(clock.now_ns(), &all, &conv, Frames::Newest)?;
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
