//! What a heartbeat costs the service that sends it:
//! `cargo run --release -p vtm-runtime --example heartbeat_cost`.
//!
//! Binds a notify socket as `vtm-launch` does, then times
//! `runtime::heartbeat()` when every call sends `WATCHDOG=1` (a watchdog of
//! 4 µs, so the quarter-period rate limit never holds one back) and when the
//! rate limit skips it (the usual case: one datagram per 250 ms with
//! `watchdog_ms = 1000`).

use std::os::unix::net::UnixDatagram;
use std::time::Instant;

fn main() {
    let dir = tempfile::tempdir().expect("temporary directory");
    let path = dir.path().join("hb.notify");
    let sock = UnixDatagram::bind(&path).expect("bind the notify socket");
    sock.set_nonblocking(true).unwrap();
    let mode = std::env::args().nth(1).unwrap_or_default();
    // Set before the first heartbeat reads them (single-threaded here).
    std::env::set_var("NOTIFY_SOCKET", &path);
    if mode == "--skip" {
        std::env::set_var("WATCHDOG_USEC", "1000000000");
    } else {
        std::env::set_var("WATCHDOG_USEC", "4");
    }
    let n = 20_000;
    let mut buf = [0u8; 64];
    vtm_runtime::runtime::heartbeat(); // READY=1
    let t0 = Instant::now();
    for _ in 0..n {
        vtm_runtime::runtime::heartbeat();
        while sock.recv(&mut buf).is_ok() {}
    }
    let per = t0.elapsed().as_secs_f64() / n as f64;
    println!(
        "{}: {:.2} µs per heartbeat() call (receiver draining included)",
        if mode == "--skip" {
            "rate-limited (nothing sent)"
        } else {
            "sending WATCHDOG=1 every call"
        },
        per * 1e6
    );
}
