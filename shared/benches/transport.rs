//! Frame transport benchmark: 640x480 RGB8 frames at 15 Hz from one process to
//! another, through the project's iceoryx2 ports (event wake-up, the consumer
//! reads pixels in place) and, in the same run, through a Unix domain socket
//! (the consumer must read every byte into its own buffer).
//!
//! Latency is measured from the start of publishing (before the frame is
//! written into the loaned sample, or before `write` on the socket) to the
//! moment the consumer holds the complete frame. Both processes read
//! `CLOCK_MONOTONIC`.
//!
//! Run: `cargo bench -p vtm-shared --bench transport` (add `-- --frames N
//! --hz F` to change the defaults of 300 frames at 15 Hz).

use std::io::{Read, Write};
use std::os::unix::net::{UnixListener, UnixStream};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use vtm_shared::clock::monotonic_ns;
use vtm_shared::payloads::{source_kind, FrameHeader, FRAME_BYTES};
use vtm_shared::ports::{CopyFrame, FramePublisher, FrameSubscriber};
use vtm_shared::runtime::{create_node, EventLoop, Flow, Shutdown};
use vtm_shared::topics::CAMERA_FRAME;

fn arg(args: &[String], name: &str) -> Option<String> {
    args.iter()
        .position(|a| a == name)
        .and_then(|i| args.get(i + 1).cloned())
}

fn cpu_time_ns() -> u64 {
    let mut ru: libc::rusage = unsafe { std::mem::zeroed() };
    // SAFETY: getrusage fills the struct we own.
    unsafe { libc::getrusage(libc::RUSAGE_SELF, &mut ru) };
    let us = |t: libc::timeval| t.tv_sec as u64 * 1_000_000 + t.tv_usec as u64;
    (us(ru.ru_utime) + us(ru.ru_stime)) * 1000
}

/// Touches one byte per page of the frame in place (no copy) so the consumer
/// really reads the shared memory; returns a checksum.
fn touch(pixels: &[u8]) -> u64 {
    pixels.iter().step_by(4096).map(|&b| b as u64).sum()
}

fn consumer_iox(frames: usize) {
    let node = create_node("bench-consumer").expect("node");
    let sub = FrameSubscriber::new(&node, &CAMERA_FRAME).expect("subscriber");
    let shutdown = Shutdown::default();
    let mut lat = Vec::with_capacity(frames);
    let mut sum = 0u64;
    let cpu0 = cpu_time_ns();
    let ev = EventLoop::new(vec![sub.listener()], Duration::from_secs(5));
    println!("ready");
    ev.run::<vtm_shared::IpcError>(&shutdown, |_| {
        while let Some(s) = sub.next()? {
            let now = monotonic_ns();
            sum = sum.wrapping_add(touch(s.payload()));
            lat.push(now.saturating_sub(s.user_header().capture_time_ns));
            if lat.len() >= frames {
                return Ok(Flow::Stop);
            }
        }
        Ok(Flow::Continue)
    })
    .expect("event loop");
    let cpu = cpu_time_ns() - cpu0;
    report(&lat, cpu, sum);
}

fn consumer_uds(path: &str, frames: usize) {
    let mut s = UnixStream::connect(path).expect("connect");
    let mut buf = vec![0u8; 8 + FRAME_BYTES];
    let mut lat = Vec::with_capacity(frames);
    let mut sum = 0u64;
    let cpu0 = cpu_time_ns();
    for _ in 0..frames {
        s.read_exact(&mut buf).expect("read frame");
        let now = monotonic_ns();
        let stamp = u64::from_le_bytes(buf[..8].try_into().unwrap());
        sum = sum.wrapping_add(touch(&buf[8..]));
        lat.push(now.saturating_sub(stamp));
    }
    let cpu = cpu_time_ns() - cpu0;
    report(&lat, cpu, sum);
}

fn report(lat: &[u64], cpu_ns: u64, sum: u64) {
    let l: Vec<String> = lat.iter().map(|v| v.to_string()).collect();
    println!("cpu_ns {cpu_ns}");
    println!("checksum {sum}");
    println!("lat {}", l.join(","));
}

struct Result {
    lat_ns: Vec<u64>,
    cpu_ns: u64,
}

fn parse(out: &str) -> Result {
    let mut r = Result {
        lat_ns: vec![],
        cpu_ns: 0,
    };
    for line in out.lines() {
        if let Some(v) = line.strip_prefix("cpu_ns ") {
            r.cpu_ns = v.parse().unwrap();
        } else if let Some(v) = line.strip_prefix("lat ") {
            r.lat_ns = v.split(',').filter_map(|x| x.parse().ok()).collect();
        }
    }
    r.lat_ns.sort_unstable();
    r
}

fn pct(v: &[u64], p: f64) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    let i = ((v.len() - 1) as f64 * p).round() as usize;
    v[i] as f64 / 1000.0
}

fn pattern() -> Vec<u8> {
    (0..FRAME_BYTES).map(|i| (i * 7 % 253) as u8).collect()
}

fn run_iox(exe: &str, frames: usize, period: Duration) -> Result {
    let node = create_node("bench-producer").expect("node");
    let publ = FramePublisher::new(&node, &CAMERA_FRAME).expect("publisher");
    let mut child = Command::new(exe)
        .args(["--consumer", "iox", "--frames", &frames.to_string()])
        .stdout(Stdio::piped())
        .spawn()
        .expect("spawn consumer");
    let mut out = child.stdout.take().unwrap();
    let mut ready = [0u8; 6];
    out.read_exact(&mut ready).expect("consumer ready");
    let src = pattern();
    // Wait (bounded) until the subscriber is connected.
    let deadline = Instant::now() + Duration::from_secs(10);
    let mut seq = 0u64;
    let mut sent = 0usize;
    let mut next = Instant::now();
    while sent < frames {
        let h = FrameHeader::rgb8(seq, monotonic_ns(), source_kind::SIM);
        let n = publ
            .publish_filled(h, CopyFrame(&src))
            .expect("publish")
            .unwrap();
        seq += 1;
        if n > 0 {
            sent += 1;
        } else {
            assert!(Instant::now() < deadline, "consumer never connected");
        }
        next += period;
        if let Some(d) = next.checked_duration_since(Instant::now()) {
            std::thread::sleep(d);
        }
    }
    let mut s = String::new();
    out.read_to_string(&mut s).unwrap();
    child.wait().unwrap();
    parse(&s)
}

fn run_uds(exe: &str, frames: usize, period: Duration) -> Result {
    let path = std::env::temp_dir().join(format!("vtm-bench-{}.sock", std::process::id()));
    let _ = std::fs::remove_file(&path);
    let listener = UnixListener::bind(&path).expect("bind");
    let mut child = Command::new(exe)
        .args([
            "--consumer",
            "uds",
            "--frames",
            &frames.to_string(),
            "--path",
            path.to_str().unwrap(),
        ])
        .stdout(Stdio::piped())
        .spawn()
        .expect("spawn consumer");
    let (mut conn, _) = listener.accept().expect("accept");
    let src = pattern();
    let mut buf = vec![0u8; 8 + FRAME_BYTES];
    let mut next = Instant::now();
    for _ in 0..frames {
        let stamp = monotonic_ns();
        buf[..8].copy_from_slice(&stamp.to_le_bytes());
        buf[8..].copy_from_slice(&src);
        conn.write_all(&buf).expect("write");
        next += period;
        if let Some(d) = next.checked_duration_since(Instant::now()) {
            std::thread::sleep(d);
        }
    }
    let mut s = String::new();
    child.stdout.take().unwrap().read_to_string(&mut s).unwrap();
    child.wait().unwrap();
    let _ = std::fs::remove_file(&path);
    parse(&s)
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let frames: usize = arg(&args, "--frames")
        .and_then(|v| v.parse().ok())
        .unwrap_or(300);
    if std::env::var("VTM_NS").is_err() {
        std::env::set_var("VTM_NS", format!("vtmbench{}", std::process::id()));
    }
    match arg(&args, "--consumer").as_deref() {
        Some("iox") => return consumer_iox(frames),
        Some("uds") => return consumer_uds(&arg(&args, "--path").unwrap(), frames),
        _ => {}
    }
    let hz: f64 = arg(&args, "--hz")
        .and_then(|v| v.parse().ok())
        .unwrap_or(15.0);
    let period = Duration::from_secs_f64(1.0 / hz);
    let exe = std::env::current_exe().unwrap();
    let exe = exe.to_str().unwrap();
    println!("frame transport: {frames} frames of 640x480 RGB8 ({FRAME_BYTES} bytes) at {hz} Hz");
    let iox = run_iox(exe, frames, period);
    let uds = run_uds(exe, frames, period);
    let line = |name: &str, r: &Result| {
        println!(
            "{name:<28} median {:>8.1} us   p99 {:>8.1} us   max {:>8.1} us   consumer cpu {:>6.1} us/frame   ({} frames)",
            pct(&r.lat_ns, 0.5),
            pct(&r.lat_ns, 0.99),
            pct(&r.lat_ns, 1.0),
            r.cpu_ns as f64 / 1000.0 / r.lat_ns.len().max(1) as f64,
            r.lat_ns.len()
        )
    };
    line("iceoryx2 (event wake-up)", &iox);
    line("unix domain socket", &uds);
    println!(
        "ratio socket/iceoryx2: median {:.2}x, p99 {:.2}x, consumer cpu {:.2}x",
        pct(&uds.lat_ns, 0.5) / pct(&iox.lat_ns, 0.5),
        pct(&uds.lat_ns, 0.99) / pct(&iox.lat_ns, 0.99),
        (uds.cpu_ns as f64 / uds.lat_ns.len().max(1) as f64)
            / (iox.cpu_ns as f64 / iox.lat_ns.len().max(1) as f64)
    );
    println!("iceoryx2 consumer: pixels read in place from shared memory (zero copies); socket consumer: one read of every byte into its buffer");
}
