//! The process shell around [`crate::policy::RestartMachine`]: spawns each service as
//! a child in its own process group with the launch environment, prefixes
//! its output lines with `[name]`, reaps every child, cleans up dead
//! iceoryx2 nodes before a restart, forwards SIGINT/SIGTERM and stops the
//! services in reverse order (SIGTERM, then SIGKILL after the grace period).
//!
//! Waiting is event driven: the loop sleeps in `poll(2)` on one pidfd per
//! child, one notify socket per service and a self-pipe written by the
//! SIGINT/SIGTERM handler, with a timeout at the core's next deadline (and
//! at most 1 s).
//!
//! Each service gets its own `NOTIFY_SOCKET`, a unix datagram socket the
//! launcher binds in the private run directory, and with a watchdog a
//! `WATCHDOG_USEC`: the sd_notify protocol, so the very calls that reach
//! systemd on the robot reach the launcher here. `READY=1` and `WATCHDOG=1`
//! are heartbeats for the core's watchdog, `WATCHDOG=trigger` asks for a
//! kill, `STATUS=...` feeds the progress display.
//!
//! With [`Supervisor::set_chaos`] the loop also applies a fault schedule
//! ([`crate::chaos`]) and reports what became of each fault at the end.
//!
//! The module is split by concern: [`child`] (spawning, reaping, stopping
//! and output forwarding), [`wait`] (whether a child exited: `waitid`,
//! whose errors never count as an exit), [`sys`] (the signal self-pipe,
//! pidfds and the `poll(2)` wait), [`notify`] (the sd_notify sockets), [`chaos_run`] (fault
//! injection), [`report`] (status file, progress display, run report). This
//! file holds the [`Supervisor`] and its run loop.

mod chaos_run;
mod child;
mod notify;
mod report;
mod sys;
mod wait;

use std::collections::VecDeque;
use std::os::fd::{AsRawFd, OwnedFd};
use std::os::unix::net::UnixDatagram;
use std::path::{Path, PathBuf};
use std::sync::atomic::Ordering;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use vtm_runtime::clock::monotonic_ns;
use vtm_runtime::runtime;

use crate::error::{LaunchError, LaunchErrorKind};
use crate::file::LaunchFile;
use crate::output;
use crate::policy::{Action, ExitKind, Outcome, RestartMachine, ServicePlan};
use crate::status::status_path;

use chaos_run::ChaosRun;
use child::Proc;
pub use child::{read_line_bounded, resolve_binary};
use notify::bind_notify;
pub use notify::{parse_notification, Notification};
pub use report::RunReport;
pub use sys::install_signal_handler;
use sys::{pipe_nonblocking, INTERRUPTS, SIGNAL_PIPE_W};

/// How often a `wait_for_file` is looked at.
const FILE_POLL: Duration = Duration::from_millis(50);
/// How often the progress display's figures are recomputed.
const PROGRESS_EVERY: Duration = Duration::from_millis(250);

/// One run of a launch file.
pub struct Supervisor {
    file: LaunchFile,
    binaries: Vec<PathBuf>,
    core: RestartMachine,
    procs: Vec<Option<Proc>>,
    /// Services waiting for their `wait_for_file`, with the deadline.
    waiting: Vec<(usize, Instant)>,
    last_lines: Vec<Arc<Mutex<String>>>,
    epoch_ns: u64,
    status_path: PathBuf,
    sig_r: OwnedFd,
    _sig_w: OwnedFd,
    interrupts_seen: usize,
    /// Wall-clock start, for `wait_for_file` freshness (a filesystem time);
    /// one second early to allow for coarse file timestamps.
    started_wall: std::time::SystemTime,
    /// Set by a signal during the stop: SIGKILL without grace.
    hurry: bool,
    /// Per service: its notify socket and path (`NOTIFY_SOCKET`).
    notify: Vec<(UnixDatagram, PathBuf)>,
    /// Per service: the last `STATUS=` it sent.
    statuses: Vec<String>,
    chaos: Option<ChaosRun>,
    last_progress: Instant,
    /// How a child's exit is seen (`waitid`; injected by tests).
    waiter: Box<dyn wait::ChildWait>,
}

fn describe(o: Outcome, f: &LaunchFile) -> String {
    let name = |i: usize| f.services.get(i).map(|s| s.name.as_str()).unwrap_or("?");
    match o {
        Outcome::Complete => "complete".into(),
        Outcome::TimeLimit => "time limit".into(),
        Outcome::RestartBudget { service } => {
            format!("{} exceeded its restart budget", name(service))
        }
        Outcome::ServiceFailed { service } => format!("{} failed", name(service)),
        Outcome::Interrupted => "interrupted".into(),
    }
}

fn log(msg: std::fmt::Arguments) {
    output::info(msg);
}

fn notice(msg: std::fmt::Arguments) {
    output::notice(msg);
}

impl Supervisor {
    /// Prepares a run of `file` whose services' binaries were resolved to
    /// `binaries` (one per service, in order).
    pub fn new(file: LaunchFile, binaries: Vec<PathBuf>) -> Result<Supervisor, LaunchError> {
        let io = |what: &str, e: std::io::Error| {
            LaunchError::new(
                LaunchErrorKind::Io,
                &file.path,
                None,
                format!("{what}: {e}"),
                "check permissions of the run directory",
            )
        };
        vtm_runtime::files::private_dir(&file.run_dir).map_err(|e| {
            LaunchError::new(
                LaunchErrorKind::Io,
                &file.path,
                None,
                format!("run directory: {e}"),
                "set run_dir (or VTM_RUN_DIR) to a directory of your own",
            )
        })?;
        for f in &file.remove_at_start {
            match std::fs::remove_file(f) {
                Ok(()) => log(format_args!("removed {} (remove_at_start)", f.display())),
                Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
                Err(e) => return Err(io(&format!("cannot remove {}", f.display()), e)),
            }
        }
        let (sig_r, sig_w) = pipe_nonblocking().map_err(|e| io("cannot create a pipe", e))?;
        let mut notify = Vec::with_capacity(file.services.len());
        for s in &file.services {
            notify.push(bind_notify(&file.run_dir, &s.name).map_err(|e| {
                LaunchError::new(
                    LaunchErrorKind::Io,
                    &file.path,
                    Some(s.line),
                    format!("service {:?}: {e}", s.name),
                    "give a shorter run_dir (or --run-dir) that you own",
                )
            })?);
        }
        SIGNAL_PIPE_W.store(sig_w.as_raw_fd(), Ordering::SeqCst);
        let plans = file
            .services
            .iter()
            .map(|s| ServicePlan {
                policy: s.policy,
                ends_run: s.ends_run,
                fatal_codes: s.fatal_exit_codes.clone(),
                watchdog: s.watchdog,
                watchdog_start: crate::policy::WATCHDOG_START,
                optional: s.optional,
            })
            .collect();
        let epoch_ns = monotonic_ns();
        let n = file.services.len();
        Ok(Supervisor {
            status_path: status_path(&file.run_dir),
            core: RestartMachine::new(plans, epoch_ns, file.time_limit),
            file,
            binaries,
            procs: (0..n).map(|_| None).collect(),
            waiting: Vec::new(),
            last_lines: (0..n)
                .map(|_| Arc::new(Mutex::new(String::new())))
                .collect(),
            epoch_ns,
            sig_r,
            _sig_w: sig_w,
            interrupts_seen: INTERRUPTS.load(Ordering::SeqCst),
            started_wall: std::time::SystemTime::now() - Duration::from_secs(1),
            hurry: false,
            notify,
            statuses: vec![String::new(); n],
            chaos: None,
            last_progress: Instant::now() - PROGRESS_EVERY,
            waiter: Box::new(wait::Waitid),
        })
    }

    /// True when `f` exists and was written since this launch began (a file
    /// left by an earlier run does not count).
    fn fresh(&self, f: &Path) -> bool {
        std::fs::metadata(f)
            .and_then(|m| m.modified())
            .is_ok_and(|t| t >= self.started_wall)
    }

    fn now(&self) -> u64 {
        monotonic_ns()
    }

    /// Handles one action; returns the outcome once everything must stop.
    fn act(&mut self, a: Action, queue: &mut VecDeque<Action>) -> Option<Outcome> {
        match a {
            Action::Start(i) => {
                if let Some(f) = &self.file.services[i].wait_for_file {
                    if !self.fresh(f) {
                        log(format_args!(
                            "{} waits for {}",
                            self.file.services[i].name,
                            f.display()
                        ));
                        let deadline = Instant::now() + self.file.services[i].wait_timeout;
                        self.waiting.push((i, deadline));
                        return None;
                    }
                }
                self.start_now(i, queue);
            }
            Action::Cleanup => match runtime::cleanup_dead_nodes() {
                Ok(r) if r.dead_removed > 0 || r.dead_failed > 0 => log(format_args!(
                    "dead-node cleanup: removed {}, failed {}",
                    r.dead_removed, r.dead_failed
                )),
                Ok(_) => {}
                Err(e) => log(format_args!("dead-node cleanup failed: {e}")),
            },
            Action::StopAll(o) => return Some(o),
            Action::Kill { service, silent_ns } => {
                if let Some(p) = self.procs[service].as_ref() {
                    notice(format_args!(
                        "{} (pid {}) sent no heartbeat for {} ms: watchdog timeout, SIGKILL",
                        self.file.services[service].name,
                        p.pid,
                        silent_ns / 1_000_000
                    ));
                    // SAFETY: signalling the process group we created for this child.
                    unsafe { libc::kill(-(p.pid as libc::pid_t), libc::SIGKILL) };
                    self.chaos_note_watchdog(service);
                }
            }
        }
        None
    }

    fn start_now(&mut self, i: usize, queue: &mut VecDeque<Action>) {
        let now = self.now();
        match self.spawn(i) {
            Ok(()) => self.core.started(i, now),
            Err(e) => {
                log(format_args!("{}: {e}", self.file.services[i].name));
                queue.extend(self.core.exited(i, now, ExitKind::StartFailed));
            }
        }
        self.write_status("running");
    }

    fn check_waiting(&mut self, queue: &mut VecDeque<Action>) {
        let mut k = 0;
        while k < self.waiting.len() {
            let (i, deadline) = self.waiting[k];
            let f = self.file.services[i].wait_for_file.clone();
            if f.as_ref().is_none_or(|f| self.fresh(f)) {
                self.waiting.swap_remove(k);
                self.start_now(i, queue);
            } else if Instant::now() >= deadline {
                self.waiting.swap_remove(k);
                log(format_args!(
                    "{}: {} did not appear within {} s",
                    self.file.services[i].name,
                    f.map(|f| f.display().to_string()).unwrap_or_default(),
                    self.file.services[i].wait_timeout.as_secs()
                ));
                let now = self.now();
                queue.extend(self.core.exited(i, now, ExitKind::StartFailed));
                self.write_status("running");
            } else {
                k += 1;
            }
        }
    }

    /// Runs the launch until it completes, fails, or is interrupted.
    pub fn run(mut self) -> RunReport {
        log(format_args!(
            "{}: {} services, namespace {}, time scale {}, run dir {}{}",
            self.file.path.display(),
            self.file.services.len(),
            self.file.namespace,
            self.file.time_scale,
            self.file.run_dir.display(),
            self.file
                .time_limit
                .map(|l| format!(", time limit {} s", l.as_secs_f64()))
                .unwrap_or_default()
        ));
        if let Ok(r) = runtime::cleanup_dead_nodes() {
            if r.dead_removed > 0 {
                log(format_args!("removed {} stale dead nodes", r.dead_removed));
            }
        }
        self.write_status("running");
        let outcome = self.run_loop();
        notice(format_args!(
            "stopping ({}), services in reverse order",
            describe(outcome, &self.file)
        ));
        self.waiting.clear();
        self.write_status("stopping");
        self.stop_all();
        if let Ok(r) = runtime::cleanup_dead_nodes() {
            if r.dead_removed > 0 {
                log(format_args!("removed {} dead nodes", r.dead_removed));
            }
        }
        self.write_status("done");
        for (_, path) in &self.notify {
            let _ = std::fs::remove_file(path);
        }
        output::finish();
        notice(format_args!(
            "run ended: {} (exit status {})",
            describe(outcome, &self.file),
            outcome.exit_code()
        ));
        let chaos_report = self.chaos.as_ref().map(|c| {
            let end = monotonic_ns().saturating_sub(self.epoch_ns);
            crate::chaos::report(c.seed, &c.records, &self.verdict(outcome), end)
        });
        if let Some(r) = &chaos_report {
            output::report(r);
        }
        self.report(outcome, chaos_report)
    }

    /// The event loop: reaps, heartbeats, restarts, faults, until the core
    /// says everything must stop; returns why.
    fn run_loop(&mut self) -> Outcome {
        let mut queue: VecDeque<Action> = VecDeque::new();
        loop {
            if self.interrupted() {
                queue.extend(self.core.interrupt());
            }
            self.read_notifications();
            self.reap(&mut queue);
            self.check_waiting(&mut queue);
            let now = self.now();
            queue.extend(self.core.poll(now));
            let next_fault = self.chaos_step(now);
            self.update_progress();
            let acted = !queue.is_empty();
            while let Some(a) = queue.pop_front() {
                if let Some(o) = self.act(a, &mut queue) {
                    return o;
                }
            }
            if acted {
                // A start may make the next service due at once.
                continue;
            }
            self.wait(self.next_timeout(next_fault));
        }
    }

    /// How long the loop may sleep: until the core's next deadline or the
    /// next fault, at most 1 s, shorter while a service waits for its file or
    /// a progress display is shown.
    fn next_timeout(&self, next_fault: Option<u64>) -> Duration {
        let now = self.now();
        let mut timeout = Duration::from_secs(1);
        if let Some(d) = self.core.next_deadline() {
            timeout = timeout.min(Duration::from_nanos(d.saturating_sub(now)));
        }
        if let Some(f) = next_fault {
            timeout = timeout.min(Duration::from_nanos(f.saturating_sub(now)));
        }
        if !self.waiting.is_empty() {
            timeout = timeout.min(FILE_POLL);
        }
        if output::mode() == output::Mode::Progress {
            timeout = timeout.min(PROGRESS_EVERY);
        }
        timeout
    }
}
