//! `vtm-heartbeat`: a stand-in service for launcher tests.
//!
//! Creates an iceoryx2 node (via `vtm_runtime::runtime::create_node`), opens
//! publishers and subscribers on the named topics (via `vtm_runtime::ports`),
//! and runs an `EventLoop`: every tick it publishes a default payload on each
//! published topic and drains its subscriptions. It stops cleanly on
//! SIGINT/SIGTERM, or after `--exit-after-ms` with `--exit-code`. With
//! `--hang-after-ms` its loop blocks for good (a stand-in for a deadlock, for
//! watchdog tests) while a helper thread it started keeps running.
//!
//! `vtm-heartbeat --name NAME [--publish TOPIC]... [--subscribe TOPIC]...
//!  [--tick-ms N] [--exit-after-ms N] [--exit-code C] [--hang-after-ms N]`

use std::process::ExitCode;
use std::time::{Duration, Instant};

use vtm_runtime::ports::{Publisher, Subscriber, VtmNode};
use vtm_runtime::runtime::{self, EventLoop, Flow, Shutdown};
use vtm_runtime::IpcError;
use vtm_shared::payloads::*;
use vtm_shared::topics;

struct Args {
    name: String,
    publish: Vec<String>,
    subscribe: Vec<String>,
    tick: Duration,
    exit_after: Option<Duration>,
    exit_code: u8,
    hang_after: Option<Duration>,
}

fn parse_args() -> Result<Args, String> {
    let mut a = Args {
        name: String::new(),
        publish: vec![],
        subscribe: vec![],
        tick: Duration::from_millis(100),
        exit_after: None,
        exit_code: 0,
        hang_after: None,
    };
    let mut it = std::env::args().skip(1);
    while let Some(flag) = it.next() {
        let mut value = || {
            it.next()
                .ok_or_else(|| format!("{flag} needs a value (see the header of vtm-heartbeat.rs)"))
        };
        let num = |v: String| {
            v.parse::<u64>()
                .map_err(|e| format!("{flag} {v:?} is not a whole number: {e}"))
        };
        match flag.as_str() {
            "--name" => a.name = value()?,
            "--publish" => a.publish.push(value()?),
            "--subscribe" => a.subscribe.push(value()?),
            "--tick-ms" => a.tick = Duration::from_millis(num(value()?)?),
            "--exit-after-ms" => a.exit_after = Some(Duration::from_millis(num(value()?)?)),
            "--hang-after-ms" => a.hang_after = Some(Duration::from_millis(num(value()?)?)),
            "--exit-code" => {
                a.exit_code = u8::try_from(num(value()?)?)
                    .map_err(|_| "--exit-code must be 0..=255".to_string())?
            }
            other => return Err(format!("unknown argument {other:?}")),
        }
    }
    if a.name.is_empty() {
        return Err("--name NAME is required".into());
    }
    Ok(a)
}

enum Pub {
    Steering(Publisher<Steering>),
    Odometry(Publisher<Odometry>),
    Compass(Publisher<CompassHeading>),
    Truth(Publisher<GroundTruthPose>),
    Crossing(Publisher<CrossingDescription>),
    Decision(Publisher<ExitDecision>),
}

enum Sub {
    Steering(Subscriber<Steering>),
    Odometry(Subscriber<Odometry>),
    Compass(Subscriber<CompassHeading>),
    Truth(Subscriber<GroundTruthPose>),
    Crossing(Subscriber<CrossingDescription>),
    Decision(Subscriber<ExitDecision>),
}

fn open_pub(node: &VtmNode, name: &str) -> Result<Pub, String> {
    let e = |e: IpcError| e.to_string();
    Ok(match name {
        "vision/steering" => Pub::Steering(Publisher::new(node, &topics::STEERING).map_err(e)?),
        "base/odometry" => Pub::Odometry(Publisher::new(node, &topics::ODOMETRY).map_err(e)?),
        "base/compass" => Pub::Compass(Publisher::new(node, &topics::COMPASS).map_err(e)?),
        "sim/ground_truth" => Pub::Truth(Publisher::new(node, &topics::GROUND_TRUTH).map_err(e)?),
        "vision/crossing" => Pub::Crossing(Publisher::new(node, &topics::CROSSING).map_err(e)?),
        "explorer/decision" => Pub::Decision(Publisher::new(node, &topics::DECISION).map_err(e)?),
        other => return Err(format!("vtm-heartbeat cannot publish {other:?}")),
    })
}

fn open_sub(node: &VtmNode, name: &str) -> Result<Sub, String> {
    let e = |e: IpcError| e.to_string();
    Ok(match name {
        "vision/steering" => Sub::Steering(Subscriber::new(node, &topics::STEERING).map_err(e)?),
        "base/odometry" => Sub::Odometry(Subscriber::new(node, &topics::ODOMETRY).map_err(e)?),
        "base/compass" => Sub::Compass(Subscriber::new(node, &topics::COMPASS).map_err(e)?),
        "sim/ground_truth" => Sub::Truth(Subscriber::new(node, &topics::GROUND_TRUTH).map_err(e)?),
        "vision/crossing" => Sub::Crossing(Subscriber::new(node, &topics::CROSSING).map_err(e)?),
        "explorer/decision" => Sub::Decision(Subscriber::new(node, &topics::DECISION).map_err(e)?),
        other => return Err(format!("vtm-heartbeat cannot subscribe to {other:?}")),
    })
}

impl Pub {
    fn beat(&self) -> Result<usize, IpcError> {
        match self {
            Pub::Steering(p) => p.send(&Steering::default()),
            Pub::Odometry(p) => p.send(&Odometry::default()),
            Pub::Compass(p) => p.send(&CompassHeading::default()),
            Pub::Truth(p) => p.send(&GroundTruthPose::default()),
            Pub::Crossing(p) => p.send(&CrossingDescription::default()),
            Pub::Decision(p) => p.send(&ExitDecision::default()),
        }
    }
}

impl Sub {
    fn drain(&self) -> Result<usize, IpcError> {
        match self {
            Sub::Steering(s) => s.drain(|_| {}),
            Sub::Odometry(s) => s.drain(|_| {}),
            Sub::Compass(s) => s.drain(|_| {}),
            Sub::Truth(s) => s.drain(|_| {}),
            Sub::Crossing(s) => s.drain(|_| {}),
            Sub::Decision(s) => s.drain(|_| {}),
        }
    }
}

fn run(a: Args) -> Result<u8, String> {
    runtime::init_logging();
    let shutdown = Shutdown::install().map_err(|e| e.to_string())?;
    let node_name = format!("{}-{}", topics::namespace(), a.name);
    let node = runtime::create_node(&node_name).map_err(|e| e.to_string())?;
    let pubs = a
        .publish
        .iter()
        .map(|t| open_pub(&node, t))
        .collect::<Result<Vec<_>, _>>()?;
    let subs = a
        .subscribe
        .iter()
        .map(|t| open_sub(&node, t))
        .collect::<Result<Vec<_>, _>>()?;
    println!(
        "heartbeat {} up: pid {}, publishes {:?}, subscribes {:?}",
        a.name,
        std::process::id(),
        a.publish,
        a.subscribe
    );
    let start = Instant::now();
    // Inline match: the listener type is inferred (no direct iceoryx2 dependency).
    let listeners = subs
        .iter()
        .map(|s| match s {
            Sub::Steering(s) => s.listener(),
            Sub::Odometry(s) => s.listener(),
            Sub::Compass(s) => s.listener(),
            Sub::Truth(s) => s.listener(),
            Sub::Crossing(s) => s.listener(),
            Sub::Decision(s) => s.listener(),
        })
        .collect();
    let mut received = 0usize;
    let mut exit = 0u8;
    let mut last_beat: Option<Instant> = None;
    EventLoop::new(listeners, a.tick)
        .run::<IpcError>(&shutdown, |_| {
            // Beat once per tick, not on every wake-up: two heartbeats waking
            // each other would otherwise ping-pong as fast as they can.
            if last_beat.is_none_or(|t| t.elapsed() >= a.tick) {
                last_beat = Some(Instant::now());
                for p in &pubs {
                    p.beat()?;
                }
            }
            for s in &subs {
                received += s.drain()?;
            }
            if let Some(after) = a.exit_after {
                if start.elapsed() >= after {
                    exit = a.exit_code;
                    return Ok(Flow::Stop);
                }
            }
            if a.hang_after.is_some_and(|h| start.elapsed() >= h) {
                println!("heartbeat {} deadlocks", a.name);
                // Another thread stays busy: liveness must come from this one.
                std::thread::spawn(|| loop {
                    std::thread::sleep(Duration::from_millis(10));
                });
                // Blocked for good, as in a deadlock.
                loop {
                    std::thread::park();
                }
            }
            Ok(Flow::Continue)
        })
        .map_err(|e| e.to_string())?;
    println!("heartbeat {} stopping: received {received} samples", a.name);
    Ok(exit)
}

fn main() -> ExitCode {
    match parse_args().and_then(run) {
        Ok(code) => ExitCode::from(code),
        Err(e) => {
            eprintln!("vtm-heartbeat: {e}");
            ExitCode::from(1)
        }
    }
}
