//! Process plumbing shared by every service binary: the node, clean shutdown
//! on SIGINT/SIGTERM, dead-node cleanup, logging, the event loop and the
//! liveness heartbeat to the service manager ([`heartbeat`], [`status`]).
//!
//! iceoryx2's own signal handling is disabled on nodes and WaitSets (it
//! swallows SIGINT/SIGTERM); `ctrlc` with its `termination` feature sets a
//! flag instead, and every wait has a timeout, so the loop notices the flag
//! within one tick and drops its ports cleanly.

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, OnceLock};
use std::time::{Duration, Instant};

use iceoryx2::port::listener::Listener;
use iceoryx2::prelude::*;

use crate::error::{IpcError, IpcErrorKind};
use crate::ports::{Svc, VtmNode};

/// The SIGINT/SIGTERM handler could not be installed (another one is, or
/// the system refused).
#[derive(Debug, thiserror::Error)]
#[error("cannot install the SIGINT/SIGTERM handler: {0}")]
pub struct SignalHandlerError(#[from] ctrlc::Error);

/// Set when SIGINT or SIGTERM arrives (or when asked).
#[derive(Debug, Clone, Default)]
pub struct Shutdown(Arc<AtomicBool>);

impl Shutdown {
    /// Installs the process-wide SIGINT/SIGTERM handler. Call once per process.
    pub fn install() -> Result<Shutdown, SignalHandlerError> {
        let s = Shutdown::default();
        let flag = s.0.clone();
        ctrlc::set_handler(move || flag.store(true, Ordering::SeqCst))?;
        Ok(s)
    }

    pub fn requested(&self) -> bool {
        self.0.load(Ordering::SeqCst)
    }

    pub fn request(&self) {
        self.0.store(true, Ordering::SeqCst)
    }
}

/// Sets up `tracing` for a service: `VTM_LOG` (or `RUST_LOG`) filters, default
/// `info`; iceoryx2's own logger is limited to errors (its "no config file"
/// warning is noise).
pub fn init_logging() {
    use tracing_subscriber::EnvFilter;
    let filter = std::env::var("VTM_LOG")
        .or_else(|_| std::env::var("RUST_LOG"))
        .unwrap_or_else(|_| "info".to_string());
    let _ = tracing_subscriber::fmt()
        .with_env_filter(EnvFilter::new(filter))
        .with_target(false)
        .with_ansi(false)
        .with_writer(std::io::stderr)
        .try_init();
    iceoryx2::prelude::set_log_level_from_env_or(LogLevel::Error);
}

/// Creates this process's node, named after the service, with iceoryx2 signal
/// handling disabled. Creating a node also cleans up dead nodes.
pub fn create_node(name: &str) -> Result<VtmNode, IpcError> {
    // iceoryx2 warns about its missing config file at every start; keep its
    // logger to errors unless IOX2_LOG_LEVEL says otherwise.
    iceoryx2::prelude::set_log_level_from_env_or(LogLevel::Error);
    let node_name = NodeName::new(name).map_err(|e| {
        IpcError::new(
            IpcErrorKind::Node,
            name,
            format!("invalid node name: {e:?}"),
        )
    })?;
    NodeBuilder::new()
        .name(&node_name)
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<Svc>()
        .map_err(|e| IpcError::new(IpcErrorKind::Node, name, format!("{e:?}")))
}

/// What one cleanup pass found.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct CleanupReport {
    pub alive: usize,
    pub dead_removed: usize,
    pub dead_failed: usize,
    pub inaccessible: usize,
}

/// Lists all nodes and removes the stale resources of dead ones (what a
/// SIGKILL leaves in `/dev/shm` and `/tmp/iceoryx2`).
pub fn cleanup_dead_nodes() -> Result<CleanupReport, IpcError> {
    let mut r = CleanupReport::default();
    Node::<Svc>::list(Config::global_config(), |state| {
        match state {
            NodeState::Alive(_) => r.alive += 1,
            NodeState::Dead(view) => match view.try_remove_stale_resources() {
                Ok(()) => r.dead_removed += 1,
                Err(_) => r.dead_failed += 1,
            },
            NodeState::Inaccessible(_) | NodeState::Undefined(_) => r.inaccessible += 1,
        }
        CallbackProgression::Continue
    })
    .map_err(|e| IpcError::new(IpcErrorKind::Node, "node list", format!("{e:?}")))?;
    Ok(r)
}

/// Counts nodes by state without changing anything: `(alive, dead)`.
pub fn count_nodes() -> Result<(usize, usize), IpcError> {
    let (mut alive, mut dead) = (0, 0);
    Node::<Svc>::list(Config::global_config(), |state| {
        match state {
            NodeState::Alive(_) => alive += 1,
            NodeState::Dead(_) => dead += 1,
            _ => {}
        }
        CallbackProgression::Continue
    })
    .map_err(|e| IpcError::new(IpcErrorKind::Node, "node list", format!("{e:?}")))?;
    Ok((alive, dead))
}

/// The run directory of this launch: `$VTM_RUN_DIR`, or the per-user
/// [`crate::files::default_run_dir`] of the namespace. Holds pseudo-terminal
/// path files, state files and the like; create it with
/// [`crate::files::private_dir`] before writing into it.
pub fn run_dir() -> PathBuf {
    match std::env::var_os("VTM_RUN_DIR") {
        Some(d) if !d.is_empty() => PathBuf::from(d),
        _ => crate::files::default_run_dir(&vtm_shared::topics::namespace()),
    }
}

/// The service manager this process reports to: `NOTIFY_SOCKET` (set by
/// `vtm-launch` or by systemd for `Type=notify`) and, with a watchdog,
/// `WATCHDOG_USEC`.
struct Notifier {
    /// Heartbeats are sent at most this often: a quarter of the watchdog
    /// period (none without a watchdog).
    every_ns: Option<u64>,
    last_ns: AtomicU64,
    ready_sent: AtomicBool,
    failed_logged: AtomicBool,
}

fn notifier() -> Option<&'static Notifier> {
    static N: OnceLock<Option<Notifier>> = OnceLock::new();
    N.get_or_init(|| {
        std::env::var_os("NOTIFY_SOCKET").filter(|s| !s.is_empty())?;
        let every_ns = sd_notify::watchdog_enabled()
            .map(|w| u64::try_from(w.as_nanos() / 4).unwrap_or(u64::MAX).max(1));
        Some(Notifier {
            every_ns,
            last_ns: AtomicU64::new(0),
            ready_sent: AtomicBool::new(false),
            failed_logged: AtomicBool::new(false),
        })
    })
    .as_ref()
}

fn send_notify(n: &Notifier, states: &[sd_notify::NotifyState]) {
    if let Err(e) = sd_notify::notify(states) {
        if !n.failed_logged.swap(true, Ordering::Relaxed) {
            tracing::warn!(
                "cannot notify the service manager on NOTIFY_SOCKET: {e} (is the supervisor gone?)"
            );
        }
    }
}

/// Tells the service manager this service is alive: the first call sends
/// `READY=1` (call it once the ports are open, from the loop that does the
/// work), later calls `WATCHDOG=1`, at most every quarter of the watchdog
/// period, so calling it on every iteration costs one clock read. Call it
/// from the thread that does the work, so that a deadlock or a SIGSTOP
/// stops the heartbeats and the supervisor (`watchdog_ms` in a launch file,
/// `WatchdogSec=` under systemd) kills and restarts the service. Nothing
/// happens when no service manager listens. [`EventLoop::run`] calls it on
/// every iteration.
pub fn heartbeat() {
    let Some(n) = notifier() else {
        return;
    };
    let now = crate::clock::monotonic_ns();
    if !n.ready_sent.swap(true, Ordering::Relaxed) {
        n.last_ns.store(now, Ordering::Relaxed);
        let mut states = vec![sd_notify::NotifyState::Ready];
        if n.every_ns.is_some() {
            states.push(sd_notify::NotifyState::Watchdog);
        }
        send_notify(n, &states);
        return;
    }
    let Some(every) = n.every_ns else {
        return;
    };
    let last = n.last_ns.load(Ordering::Relaxed);
    if now.saturating_sub(last) < every {
        return;
    }
    n.last_ns.store(now, Ordering::Relaxed);
    send_notify(n, &[sd_notify::NotifyState::Watchdog]);
}

/// Sends a one-line status text to the service manager (`STATUS=`; shown by
/// `systemctl status` and by `vtm-launch`'s progress display). Newlines
/// become spaces. Nothing happens when no service manager listens.
pub fn status(text: &str) {
    let Some(n) = notifier() else {
        return;
    };
    let one_line: String = text
        .chars()
        .map(|c| if c.is_control() { ' ' } else { c })
        .collect();
    send_notify(n, &[sd_notify::NotifyState::Status(&one_line)]);
}

/// Why the event loop's callback was called.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Wake {
    /// At least one attached listener was notified.
    Event,
    /// The tick elapsed with no event.
    Tick,
}

/// Whether the loop goes on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Flow {
    Continue,
    Stop,
}

/// Sleeps in a WaitSet on a set of listeners, waking on any event or after
/// `tick` at the latest, until the callback says stop or shutdown is requested.
pub struct EventLoop<'a> {
    listeners: Vec<&'a Listener<Svc>>,
    tick: Duration,
    cleanup_every: Duration,
}

impl<'a> EventLoop<'a> {
    /// A loop over `listeners` that wakes at least every `tick` (real time).
    pub fn new(listeners: Vec<&'a Listener<Svc>>, tick: Duration) -> Self {
        EventLoop {
            listeners,
            tick,
            cleanup_every: Duration::from_secs(5),
        }
    }

    /// Runs the loop. Every `cleanup_every` (5 s) it also removes the
    /// resources of dead nodes, so restarted peers find their ports free.
    /// Each iteration sends a [`heartbeat`] before it waits, so a callback
    /// that hangs stops the heartbeats.
    pub fn run<E: From<IpcError>>(
        &self,
        shutdown: &Shutdown,
        mut on_wake: impl FnMut(Wake) -> Result<Flow, E>,
    ) -> Result<(), E> {
        let ws = WaitSetBuilder::new()
            .signal_handling_mode(SignalHandlingMode::Disabled)
            .create::<Svc>()
            .map_err(|e| IpcError::new(IpcErrorKind::Wait, "waitset", format!("{e:?}")))?;
        let mut guards = Vec::with_capacity(self.listeners.len());
        for l in &self.listeners {
            guards.push(ws.attach_notification(*l).map_err(|e| {
                IpcError::new(IpcErrorKind::Wait, "waitset", format!("attach: {e:?}"))
            })?);
        }
        let mut last_cleanup = Instant::now();
        while !shutdown.requested() {
            heartbeat();
            let mut woke = false;
            if guards.is_empty() {
                std::thread::sleep(self.tick);
            } else {
                ws.wait_and_process_once_with_timeout(
                    |_| {
                        woke = true;
                        CallbackProgression::Continue
                    },
                    self.tick,
                )
                .map_err(|e| IpcError::new(IpcErrorKind::Wait, "waitset", format!("{e:?}")))?;
                for l in &self.listeners {
                    // Consume the notifications; the callback drains the data.
                    let _ = l.try_wait(|_| {});
                }
            }
            if shutdown.requested() {
                break;
            }
            if on_wake(if woke { Wake::Event } else { Wake::Tick })? == Flow::Stop {
                break;
            }
            if last_cleanup.elapsed() >= self.cleanup_every {
                last_cleanup = Instant::now();
                if let Ok(r) = cleanup_dead_nodes() {
                    if r.dead_removed > 0 {
                        tracing::info!(removed = r.dead_removed, "cleaned up dead nodes");
                    }
                }
            }
        }
        drop(guards);
        Ok(())
    }
}
