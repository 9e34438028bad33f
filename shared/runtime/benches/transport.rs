//! Frame hand-off benchmark: 640x480 RGB8 frames at 15 Hz from one process
//! to another, through the project's iceoryx2 ports (event wake-up, the
//! consumer reads pixels in place) and, in the same run, through a Unix
//! domain socket (the consumer must read every byte into its own buffer).
//!
//! Every path is timed from the same point, **frame ready in the producer's
//! memory**, to the consumer holding the complete frame and having read it
//! (one byte per page). Three producers:
//! - `iceoryx2, in place`: the producer writes the frame straight into the
//!   loaned sample, as `vtm-camera` renders into it; the frame is ready when
//!   the last byte is written, so the hand-off is `send` + `notify` + wake-up.
//! - `iceoryx2, copied`: the frame is ready in a producer buffer and copied
//!   into the loan with one `memcpy` (a recording being replayed); the copy
//!   is part of the hand-off, as the socket's copy into the kernel is.
//! - `unix socket`: the frame is ready in a producer buffer; `write` copies
//!   it into the kernel, the consumer `read`s it into its own buffer.
//!
//! Each frame is broken down into producer (ready -> the producer's call
//! returns: copy, send, notify; for the socket the writes, which block while
//! the consumer drains), wake-up (ready -> the consumer runs with the frame's
//! first bytes available) and consumer (awake -> frame received and read).
//! CPU time per frame is measured in both processes (`getrusage`). Both
//! processes read `CLOCK_MONOTONIC`.
//!
//! Run: `cargo bench -p vtm-runtime --bench transport` (add `-- --frames N
//! --hz F` to change the defaults of 300 frames at 15 Hz).

use std::cell::Cell;
use std::collections::HashMap;
use std::io::{Read, Write};
use std::mem::MaybeUninit;
use std::os::unix::net::{UnixListener, UnixStream};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use vtm_runtime::clock::monotonic_ns;
use vtm_runtime::ports::{CopyFrame, FillFrame, FrameLenMismatch, FramePublisher, FrameSubscriber};
use vtm_runtime::runtime::{create_node, EventLoop, Flow, Shutdown};
use vtm_shared::payloads::{source_kind, FrameHeader, FRAME_BYTES};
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
/// really reads the memory; returns a checksum.
fn touch(pixels: &[u8]) -> u64 {
    pixels.iter().step_by(4096).map(|&b| b as u64).sum()
}

/// One frame as the consumer saw it: when it ran with the frame available,
/// and when it had read it.
struct Seen {
    seq: u64,
    awake_ns: u64,
    done_ns: u64,
}

fn report(seen: &[Seen], cpu_ns: u64, sum: u64) {
    println!("cpu_ns {cpu_ns}");
    println!("checksum {sum}");
    for s in seen {
        println!("f {} {} {}", s.seq, s.awake_ns, s.done_ns);
    }
}

fn consumer_iox(frames: usize) {
    let node = create_node("bench-consumer").expect("node");
    let sub = FrameSubscriber::new(&node, &CAMERA_FRAME).expect("subscriber");
    let shutdown = Shutdown::default();
    let mut seen = Vec::with_capacity(frames);
    let mut sum = 0u64;
    let cpu0 = cpu_time_ns();
    let ev = EventLoop::new(vec![sub.listener()], Duration::from_secs(5));
    println!("ready");
    ev.run::<vtm_runtime::IpcError>(&shutdown, |_| {
        let awake_ns = monotonic_ns();
        while let Some(s) = sub.next()? {
            sum = sum.wrapping_add(touch(s.payload()));
            seen.push(Seen {
                seq: s.user_header().seq,
                awake_ns,
                done_ns: monotonic_ns(),
            });
            if seen.len() >= frames {
                return Ok(Flow::Stop);
            }
        }
        Ok(Flow::Continue)
    })
    .expect("event loop");
    let cpu = cpu_time_ns() - cpu0;
    report(&seen, cpu, sum);
}

fn consumer_uds(path: &str, frames: usize) {
    let mut s = UnixStream::connect(path).expect("connect");
    let mut seq = [0u8; 8];
    let mut buf = vec![0u8; FRAME_BYTES];
    let mut seen = Vec::with_capacity(frames);
    let mut sum = 0u64;
    let cpu0 = cpu_time_ns();
    for _ in 0..frames {
        s.read_exact(&mut seq).expect("read frame header");
        let awake_ns = monotonic_ns();
        s.read_exact(&mut buf).expect("read frame");
        sum = sum.wrapping_add(touch(&buf));
        seen.push(Seen {
            seq: u64::from_le_bytes(seq),
            awake_ns,
            done_ns: monotonic_ns(),
        });
    }
    let cpu = cpu_time_ns() - cpu0;
    report(&seen, cpu, sum);
}

/// One frame as the producer made it.
#[derive(Clone, Copy)]
struct Made {
    ready_ns: u64,
    returned_ns: u64,
}

/// The frames of one path, matched by sequence number.
struct Run {
    name: &'static str,
    frames: Vec<(Made, Seen)>,
    consumer_cpu_ns: u64,
    producer_cpu_ns: u64,
}

fn collect(
    name: &'static str,
    child: &mut Child,
    made: &HashMap<u64, Made>,
    producer_cpu_ns: u64,
) -> Run {
    let mut out = String::new();
    child
        .stdout
        .take()
        .expect("piped stdout")
        .read_to_string(&mut out)
        .expect("consumer output");
    child.wait().expect("consumer exit");
    let mut run = Run {
        name,
        frames: vec![],
        consumer_cpu_ns: 0,
        producer_cpu_ns,
    };
    for line in out.lines() {
        if let Some(v) = line.strip_prefix("cpu_ns ") {
            run.consumer_cpu_ns = v.parse().expect("cpu_ns");
        } else if let Some(v) = line.strip_prefix("f ") {
            let n: Vec<u64> = v.split(' ').filter_map(|x| x.parse().ok()).collect();
            if let (&[seq, awake_ns, done_ns], Some(m)) = (&n[..], made.get(&n[0])) {
                let seen = Seen {
                    seq,
                    awake_ns,
                    done_ns,
                };
                run.frames.push((*m, seen));
            }
        }
    }
    run
}

fn pattern() -> Vec<u8> {
    (0..FRAME_BYTES).map(|i| (i * 7 % 253) as u8).collect()
}

/// The producer's frame: `src` written into the loan, with the moment it is
/// complete recorded when the frame is produced in place.
struct Produce<'a> {
    src: &'a [u8],
    ready_after: Option<&'a Cell<u64>>,
}

// SAFETY: returns Ok only when `CopyFrame` did, which wrote every byte.
unsafe impl FillFrame for Produce<'_> {
    type Error = FrameLenMismatch;
    fn fill(self, buf: &mut [MaybeUninit<u8>]) -> Result<(), FrameLenMismatch> {
        CopyFrame(self.src).fill(buf)?;
        if let Some(c) = self.ready_after {
            c.set(monotonic_ns());
        }
        Ok(())
    }
}

fn pace(next: &mut Instant, period: Duration) {
    *next += period;
    if let Some(d) = next.checked_duration_since(Instant::now()) {
        std::thread::sleep(d);
    }
}

fn run_iox(exe: &str, frames: usize, period: Duration, in_place: bool) -> Run {
    let node = create_node("bench-producer").expect("node");
    let publ = FramePublisher::new(&node, &CAMERA_FRAME).expect("publisher");
    let mut child = Command::new(exe)
        .args(["--consumer", "iox", "--frames", &frames.to_string()])
        .stdout(Stdio::piped())
        .spawn()
        .expect("spawn consumer");
    let mut ready = [0u8; 6];
    child
        .stdout
        .as_mut()
        .expect("piped stdout")
        .read_exact(&mut ready)
        .expect("consumer ready");
    let src = pattern();
    let mut made = HashMap::new();
    // Publish (bounded) until the subscriber is connected.
    let deadline = Instant::now() + Duration::from_secs(10);
    let (mut seq, mut sent) = (0u64, 0usize);
    let mut next = Instant::now();
    let cpu0 = cpu_time_ns();
    while sent < frames {
        let ready_in_loan = Cell::new(0);
        let ready_before_copy = monotonic_ns();
        let h = FrameHeader::rgb8(seq, ready_before_copy, source_kind::SIM);
        let fill = Produce {
            src: &src,
            ready_after: in_place.then_some(&ready_in_loan),
        };
        let n = publ
            .publish_filled(h, fill)
            .expect("publish")
            .expect("fill");
        let returned_ns = monotonic_ns();
        let ready_ns = if in_place {
            ready_in_loan.get()
        } else {
            ready_before_copy
        };
        made.insert(
            seq,
            Made {
                ready_ns,
                returned_ns,
            },
        );
        seq += 1;
        if n > 0 {
            sent += 1;
        } else {
            assert!(Instant::now() < deadline, "consumer never connected");
        }
        pace(&mut next, period);
    }
    let cpu = cpu_time_ns() - cpu0;
    let name = if in_place {
        "iceoryx2, in place"
    } else {
        "iceoryx2, copied"
    };
    collect(name, &mut child, &made, cpu)
}

fn run_uds(exe: &str, frames: usize, period: Duration) -> Run {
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
            path.to_str().expect("a UTF-8 temp dir"),
        ])
        .stdout(Stdio::piped())
        .spawn()
        .expect("spawn consumer");
    let (mut conn, _) = listener.accept().expect("accept");
    let src = pattern();
    let mut made = HashMap::new();
    let mut next = Instant::now();
    let cpu0 = cpu_time_ns();
    for seq in 0..frames as u64 {
        let ready_ns = monotonic_ns();
        conn.write_all(&seq.to_le_bytes()).expect("write");
        conn.write_all(&src).expect("write");
        let returned_ns = monotonic_ns();
        made.insert(
            seq,
            Made {
                ready_ns,
                returned_ns,
            },
        );
        pace(&mut next, period);
    }
    let cpu = cpu_time_ns() - cpu0;
    let run = collect("unix socket", &mut child, &made, cpu);
    let _ = std::fs::remove_file(&path);
    run
}

/// Percentile `p` of `v`, microseconds.
fn pct(mut v: Vec<i64>, p: f64) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_unstable();
    let i = ((v.len() - 1) as f64 * p).round() as usize;
    v[i] as f64 / 1000.0
}

impl Run {
    fn series(&self, f: impl Fn(&Made, &Seen) -> u64) -> Vec<i64> {
        self.frames
            .iter()
            .map(|(m, s)| f(m, s) as i64 - m.ready_ns as i64)
            .collect()
    }
    fn total(&self) -> Vec<i64> {
        self.series(|_, s| s.done_ns)
    }
    fn per_frame_us(&self, ns: u64) -> f64 {
        ns as f64 / 1000.0 / self.frames.len().max(1) as f64
    }
    fn print(&self) {
        let total = self.total();
        println!(
            "{:<20} {:>8.1} {:>8.1} {:>8.1} | {:>9.1} {:>8.1} {:>9.1} | {:>8.1} {:>8.1} | {}",
            self.name,
            pct(total.clone(), 0.5),
            pct(total.clone(), 0.99),
            pct(total, 1.0),
            pct(self.series(|m, _| m.returned_ns), 0.5),
            pct(self.series(|_, s| s.awake_ns), 0.5),
            pct(
                self.frames
                    .iter()
                    .map(|(_, s)| s.done_ns as i64 - s.awake_ns as i64)
                    .collect(),
                0.5
            ),
            self.per_frame_us(self.producer_cpu_ns),
            self.per_frame_us(self.consumer_cpu_ns),
            self.frames.len()
        );
    }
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
        Some("uds") => {
            let path = arg(&args, "--path").expect("--path SOCKET");
            return consumer_uds(&path, frames);
        }
        _ => {}
    }
    let hz: f64 = arg(&args, "--hz")
        .and_then(|v| v.parse().ok())
        .unwrap_or(15.0);
    let period = Duration::from_secs_f64(1.0 / hz);
    let exe = std::env::current_exe().expect("the bench's own path");
    let exe = exe.to_str().expect("a UTF-8 path");
    println!("frame hand-off: {frames} frames of 640x480 RGB8 ({FRAME_BYTES} bytes) at {hz} Hz, from frame ready in the producer's memory");
    let runs = [
        run_iox(exe, frames, period, true),
        run_iox(exe, frames, period, false),
        run_uds(exe, frames, period),
    ];
    println!(
        "{:<20} {:>8} {:>8} {:>8} | {:>9} {:>8} {:>9} | {:>8} {:>8} |",
        "", "ready->", "frame", "read", "producer", "wake-up", "consumer", "cpu us/", "frame"
    );
    println!(
        "{:<20} {:>8} {:>8} {:>8} | {:>9} {:>8} {:>9} | {:>8} {:>8} | frames",
        "path (us)", "median", "p99", "max", "returns", "awake", "awake->", "producer", "consumer"
    );
    for r in &runs {
        r.print();
    }
    let [inplace, copied, uds] = &runs;
    for iox in [inplace, copied] {
        println!(
            "socket / {}: median {:.2}x, p99 {:.2}x, consumer cpu {:.2}x",
            iox.name,
            pct(uds.total(), 0.5) / pct(iox.total(), 0.5),
            pct(uds.total(), 0.99) / pct(iox.total(), 0.99),
            uds.per_frame_us(uds.consumer_cpu_ns) / iox.per_frame_us(iox.consumer_cpu_ns),
        );
    }
    println!("producer: ready -> its publish/write returned; wake-up: ready -> consumer runs with the frame; consumer: awake -> frame received and read (iceoryx2 in place, zero copies; socket: every byte read into the consumer's buffer)");
}
