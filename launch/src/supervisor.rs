//! The process shell around [`crate::policy::Core`]: spawns each service as
//! a child in its own process group with the launch environment, prefixes
//! its output lines with `[name]`, reaps every child, cleans up dead
//! iceoryx2 nodes before a restart, forwards SIGINT/SIGTERM and stops the
//! services in reverse order (SIGTERM, then SIGKILL after the grace period).
//!
//! Waiting is event driven: the loop sleeps in `poll(2)` on one pidfd per
//! child plus a self-pipe written by the SIGINT/SIGTERM handler, with a
//! timeout at the core's next deadline (and at most 1 s).

use std::collections::VecDeque;
use std::io::{BufRead, BufReader, Read, Write};
use std::os::fd::{AsRawFd, FromRawFd, OwnedFd, RawFd};
use std::os::unix::process::{CommandExt, ExitStatusExt};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::atomic::{AtomicI32, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use vtm_shared::clock::monotonic_ns;
use vtm_shared::runtime;

use crate::error::{LaunchError, LaunchErrorKind};
use crate::file::{LaunchFile, ServiceSpec};
use crate::policy::{Action, Core, ExitKind, Outcome, Phase, ServicePlan};
use crate::status::{status_path, write_status, LaunchStatus, ServiceStatus, STATUS_FORMAT};

/// Longest output line forwarded as one line; longer ones are split.
const MAX_LINE: usize = 16 * 1024;
/// How often a `wait_for_file` is looked at.
const FILE_POLL: Duration = Duration::from_millis(50);
/// How long a SIGKILLed service may take to be reaped.
const KILL_WAIT: Duration = Duration::from_secs(2);

static INTERRUPTS: AtomicUsize = AtomicUsize::new(0);
static SIGNAL_PIPE_W: AtomicI32 = AtomicI32::new(-1);

/// Installs the SIGINT/SIGTERM handler (ctrlc, `termination` feature) that
/// wakes the supervisor. Call once per process, before [`Supervisor::run`].
pub fn install_signal_handler() -> Result<(), LaunchError> {
    ctrlc::set_handler(|| {
        INTERRUPTS.fetch_add(1, Ordering::SeqCst);
        let fd = SIGNAL_PIPE_W.load(Ordering::SeqCst);
        if fd >= 0 {
            // SAFETY: writing one byte from a static buffer to our own pipe.
            unsafe { libc::write(fd, b"x".as_ptr().cast(), 1) };
        }
    })
    .map_err(|e| {
        LaunchError::new(
            LaunchErrorKind::Io,
            "vtm-launch",
            None,
            format!("cannot install the SIGINT/SIGTERM handler: {e}"),
            "install it once per process",
        )
    })
}

fn pipe_nonblocking() -> std::io::Result<(OwnedFd, OwnedFd)> {
    let mut fds = [-1 as RawFd; 2];
    // SAFETY: pipe2 writes two fds into the array we own.
    if unsafe { libc::pipe2(fds.as_mut_ptr(), libc::O_CLOEXEC | libc::O_NONBLOCK) } != 0 {
        return Err(std::io::Error::last_os_error());
    }
    // SAFETY: both fds were just created and are owned by nobody else.
    Ok(unsafe { (OwnedFd::from_raw_fd(fds[0]), OwnedFd::from_raw_fd(fds[1])) })
}

fn pidfd_open(pid: u32) -> Option<OwnedFd> {
    // SAFETY: plain syscall; returns a new fd or -1.
    let fd = unsafe { libc::syscall(libc::SYS_pidfd_open, pid as libc::pid_t, 0) };
    // SAFETY: a non-negative return is a fresh fd we own.
    (fd >= 0).then(|| unsafe { OwnedFd::from_raw_fd(fd as RawFd) })
}

/// Finds a service binary: a path (with a `/`) as given, else the first of
/// `bin_dirs`, then `$PATH`, that holds an executable of that name.
pub fn resolve_binary(
    file: &Path,
    s: &ServiceSpec,
    bin_dirs: &[PathBuf],
) -> Result<PathBuf, LaunchError> {
    let is_exec = |p: &Path| {
        use std::os::unix::fs::PermissionsExt;
        std::fs::metadata(p)
            .map(|m| m.is_file() && m.permissions().mode() & 0o111 != 0)
            .unwrap_or(false)
    };
    let mut looked = Vec::new();
    if s.binary.contains('/') {
        let p = PathBuf::from(&s.binary);
        if is_exec(&p) {
            return Ok(p);
        }
        looked.push(p.display().to_string());
    } else {
        let path_dirs = std::env::var_os("PATH")
            .map(|p| std::env::split_paths(&p).collect::<Vec<_>>())
            .unwrap_or_default();
        for d in bin_dirs.iter().chain(path_dirs.iter()) {
            let p = d.join(&s.binary);
            if is_exec(&p) {
                return Ok(p);
            }
        }
        looked.extend(bin_dirs.iter().map(|d| d.display().to_string()));
        looked.push("$PATH".into());
    }
    Err(LaunchError::new(
        LaunchErrorKind::Start,
        file,
        Some(s.binary_line),
        format!(
            "service {:?}: binary {:?} not found or not executable (looked in {})",
            s.name,
            s.binary,
            looked.join(", ")
        ),
        format!(
            "build it (cargo build --release -p {}) or pass --bin-dir",
            crate::check::program_name(&s.binary)
        ),
    ))
}

struct Proc {
    child: Child,
    pid: u32,
    pidfd: Option<OwnedFd>,
}

/// One run of a launch file.
pub struct Supervisor {
    file: LaunchFile,
    binaries: Vec<PathBuf>,
    core: Core,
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
}

/// How a run ended, for the launcher's exit status.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RunReport {
    pub outcome: Outcome,
    /// The last stdout line of each `report_last_line` service.
    pub last_lines: Vec<(String, String)>,
    pub restarts: Vec<(String, u32)>,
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
    let mut e = std::io::stderr().lock();
    let _ = writeln!(e, "[vtm-launch] {msg}");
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
        std::fs::create_dir_all(&file.run_dir)
            .map_err(|e| io(&format!("cannot create {}", file.run_dir.display()), e))?;
        for f in &file.remove_at_start {
            match std::fs::remove_file(f) {
                Ok(()) => log(format_args!("removed {} (remove_at_start)", f.display())),
                Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
                Err(e) => return Err(io(&format!("cannot remove {}", f.display()), e)),
            }
        }
        let (sig_r, sig_w) = pipe_nonblocking().map_err(|e| io("cannot create a pipe", e))?;
        SIGNAL_PIPE_W.store(sig_w.as_raw_fd(), Ordering::SeqCst);
        let plans = file
            .services
            .iter()
            .map(|s| ServicePlan {
                policy: s.policy,
                ends_run: s.ends_run,
                fatal_codes: s.fatal_exit_codes.clone(),
            })
            .collect();
        let epoch_ns = monotonic_ns();
        let n = file.services.len();
        Ok(Supervisor {
            status_path: status_path(&file.run_dir),
            core: Core::new(plans, epoch_ns, file.time_limit),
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
        })
    }

    fn write_status(&self, state: &str) {
        let outcome = self.core.outcome();
        let st = LaunchStatus {
            format: STATUS_FORMAT.into(),
            namespace: self.file.namespace.clone(),
            launch_file: self.file.path.display().to_string(),
            launcher_pid: std::process::id(),
            state: state.into(),
            outcome: outcome.map(|o| describe(o, &self.file)),
            exit_code: outcome.map(Outcome::exit_code),
            services: self
                .file
                .services
                .iter()
                .enumerate()
                .map(|(i, s)| ServiceStatus {
                    name: s.name.clone(),
                    binary: self.binaries[i].display().to_string(),
                    pid: self.procs[i].as_ref().map(|p| p.pid),
                    restarts: self.core.restarts(i),
                    state: match self.core.phase(i) {
                        Phase::Pending => "pending",
                        Phase::Starting => "starting",
                        Phase::Running { .. } => "running",
                        Phase::Backoff { .. } => "backoff",
                        Phase::Finished(_) => "finished",
                    }
                    .into(),
                    last_exit: self.core.last_exit(i).map(|e| e.to_string()),
                })
                .collect(),
        };
        if let Err(e) = write_status(&self.status_path, &st) {
            log(format_args!(
                "cannot write {}: {e}",
                self.status_path.display()
            ));
        }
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

    fn spawn(&mut self, i: usize) -> Result<(), String> {
        let s = &self.file.services[i];
        let mut cmd = Command::new(&self.binaries[i]);
        cmd.args(&s.args)
            .envs(self.file.env.iter().map(|(k, v)| (k, v)))
            .envs(s.env.iter().map(|(k, v)| (k, v)))
            .env("VTM_NS", &self.file.namespace)
            .env("VTM_TIME_SCALE", format!("{}", self.file.time_scale))
            .env("VTM_CLOCK_EPOCH_NS", self.epoch_ns.to_string())
            .env("VTM_RUN_DIR", &self.file.run_dir)
            .env("VTM_SERVICE", &s.name)
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .process_group(0);
        // If the launcher dies without stopping it (SIGKILL), the service gets
        // SIGTERM instead of living on as an orphan.
        // SAFETY: prctl is async-signal-safe and touches no memory of ours.
        unsafe {
            cmd.pre_exec(|| {
                libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGTERM as libc::c_ulong);
                Ok(())
            });
        }
        let mut child = cmd
            .spawn()
            .map_err(|e| format!("cannot start {}: {e}", self.binaries[i].display()))?;
        let pid = child.id();
        let name = s.name.clone();
        if let Some(out) = child.stdout.take() {
            let last = s.report_last_line.then(|| self.last_lines[i].clone());
            pump(out, name.clone(), false, last);
        }
        if let Some(err) = child.stderr.take() {
            pump(err, name.clone(), true, None);
        }
        let pidfd = pidfd_open(pid);
        log(format_args!(
            "started {name} (pid {pid}{})",
            if self.core.restarts(i) > 0 {
                format!(", restart {}", self.core.restarts(i))
            } else {
                String::new()
            }
        ));
        self.procs[i] = Some(Proc { child, pid, pidfd });
        Ok(())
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

    /// If service `i`'s process exited, kills what is left of its process
    /// group (while the exited leader still holds the group id, so the id
    /// cannot have been reused), reaps it and returns how it ended.
    fn reap_one(&mut self, i: usize) -> Option<ExitKind> {
        let p = self.procs[i].as_mut()?;
        // SAFETY: siginfo_t is plain data; waitid fills it in.
        let mut info: libc::siginfo_t = unsafe { std::mem::zeroed() };
        // SAFETY: WNOWAIT only looks: the child stays a zombie until try_wait.
        let r = unsafe {
            libc::waitid(
                libc::P_PID,
                p.pid as libc::id_t,
                &mut info,
                libc::WEXITED | libc::WNOHANG | libc::WNOWAIT,
            )
        };
        // SAFETY: si_pid is valid for a filled-in SIGCHLD siginfo.
        let exited = r != 0 || unsafe { info.si_pid() } != 0;
        if !exited {
            return None;
        }
        // SAFETY: signalling the process group we created for this child.
        unsafe { libc::kill(-(p.pid as libc::pid_t), libc::SIGKILL) };
        let kind = match p.child.try_wait() {
            Ok(Some(st)) => exit_kind(st),
            Ok(None) => return None,
            Err(e) => {
                log(format_args!("waitpid({}) failed: {e}", p.pid));
                ExitKind::Code(-1)
            }
        };
        self.procs[i] = None;
        Some(kind)
    }

    /// Reaps every child that exited; returns the actions its exit causes.
    fn reap(&mut self, queue: &mut VecDeque<Action>) {
        for i in 0..self.procs.len() {
            let Some(pid) = self.procs[i].as_ref().map(|p| p.pid) else {
                continue;
            };
            let Some(kind) = self.reap_one(i) else {
                continue;
            };
            let now = self.now();
            let acts = self.core.exited(i, now, kind);
            let next = match self.core.phase(i) {
                Phase::Backoff { until_ns } => format!(
                    ", restarting in {} ms",
                    until_ns.saturating_sub(now) / 1_000_000
                ),
                _ => String::new(),
            };
            log(format_args!(
                "{} (pid {pid}) ended: {kind}{next}",
                self.file.services[i].name
            ));
            queue.extend(acts);
            self.write_status("running");
        }
    }

    fn drain_signal_pipe(&self) {
        let mut buf = [0u8; 64];
        // SAFETY: reading into a buffer we own from our non-blocking pipe.
        while unsafe { libc::read(self.sig_r.as_raw_fd(), buf.as_mut_ptr().cast(), buf.len()) } > 0
        {
        }
    }

    fn interrupted(&mut self) -> bool {
        let n = INTERRUPTS.load(Ordering::SeqCst);
        let new = n > self.interrupts_seen;
        self.interrupts_seen = n;
        new
    }

    /// Sleeps until a child exits, a signal arrives or `timeout` passes.
    fn wait(&self, timeout: Duration) {
        let mut fds = vec![libc::pollfd {
            fd: self.sig_r.as_raw_fd(),
            events: libc::POLLIN,
            revents: 0,
        }];
        let mut all_pidfds = true;
        for p in self.procs.iter().flatten() {
            match &p.pidfd {
                Some(fd) => fds.push(libc::pollfd {
                    fd: fd.as_raw_fd(),
                    events: libc::POLLIN,
                    revents: 0,
                }),
                None => all_pidfds = false,
            }
        }
        // Without pidfds (old kernels), look at the children every 20 ms.
        let timeout = if all_pidfds {
            timeout
        } else {
            timeout.min(Duration::from_millis(20))
        };
        // Round up, so a deadline 0.4 ms away is not polled for in a spin.
        let ms = timeout.as_nanos().div_ceil(1_000_000).min(1000) as libc::c_int;
        // SAFETY: fds is a valid array of pollfd of the given length.
        unsafe { libc::poll(fds.as_mut_ptr(), fds.len() as libc::nfds_t, ms) };
        self.drain_signal_pipe();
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
        let mut queue: VecDeque<Action> = VecDeque::new();
        let outcome = 'run: loop {
            if self.interrupted() {
                queue.extend(self.core.interrupt());
            }
            self.reap(&mut queue);
            self.check_waiting(&mut queue);
            let now = self.now();
            queue.extend(self.core.poll(now));
            let acted = !queue.is_empty();
            while let Some(a) = queue.pop_front() {
                if let Some(o) = self.act(a, &mut queue) {
                    break 'run o;
                }
            }
            if acted {
                // A start may make the next service due at once.
                continue;
            }
            let now = self.now();
            let mut timeout = Duration::from_secs(1);
            if let Some(d) = self.core.next_deadline() {
                timeout = timeout.min(Duration::from_nanos(d.saturating_sub(now)));
            }
            if !self.waiting.is_empty() {
                timeout = timeout.min(FILE_POLL);
            }
            self.wait(timeout);
        };
        log(format_args!(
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
        log(format_args!(
            "run ended: {} (exit status {})",
            describe(outcome, &self.file),
            outcome.exit_code()
        ));
        RunReport {
            outcome,
            last_lines: self
                .file
                .services
                .iter()
                .enumerate()
                .filter(|(_, s)| s.report_last_line)
                .map(|(i, s)| {
                    let l = self.last_lines[i]
                        .lock()
                        .map(|l| l.clone())
                        .unwrap_or_default();
                    (s.name.clone(), l)
                })
                .collect(),
            restarts: self
                .file
                .services
                .iter()
                .enumerate()
                .map(|(i, s)| (s.name.clone(), self.core.restarts(i)))
                .collect(),
        }
    }

    /// Waits up to `timeout` for service `i` to exit; true once reaped. A
    /// `graceful` wait ends early when a signal asks to hurry.
    fn wait_exit(&mut self, i: usize, timeout: Duration, graceful: bool) -> bool {
        let deadline = Instant::now() + timeout;
        loop {
            let Some(has_pidfd) = self.procs[i].as_ref().map(|p| p.pidfd.is_some()) else {
                return true;
            };
            if let Some(kind) = self.reap_one(i) {
                let now = self.now();
                self.core.exited(i, now, kind);
                return true;
            }
            let left = deadline.saturating_duration_since(Instant::now());
            if left.is_zero() {
                return false;
            }
            // A SIGINT/SIGTERM during the stop cuts the grace periods short.
            if self.interrupted() {
                self.hurry = true;
            }
            if self.hurry && graceful {
                return false;
            }
            let step = left.min(Duration::from_millis(if has_pidfd { 1000 } else { 20 }));
            let Some(p) = self.procs[i].as_ref() else {
                return true;
            };
            let mut fds = vec![libc::pollfd {
                fd: self.sig_r.as_raw_fd(),
                events: libc::POLLIN,
                revents: 0,
            }];
            if let Some(fd) = &p.pidfd {
                fds.push(libc::pollfd {
                    fd: fd.as_raw_fd(),
                    events: libc::POLLIN,
                    revents: 0,
                });
            }
            // SAFETY: fds is a valid array of pollfd.
            unsafe {
                libc::poll(
                    fds.as_mut_ptr(),
                    fds.len() as libc::nfds_t,
                    step.as_millis().max(1) as libc::c_int,
                )
            };
            self.drain_signal_pipe();
        }
    }

    fn stop_all(&mut self) {
        let grace = self.file.stop_grace;
        for i in (0..self.procs.len()).rev() {
            let Some(p) = self.procs[i].as_ref() else {
                continue;
            };
            let (pid, name) = (p.pid, self.file.services[i].name.clone());
            // SAFETY: signalling the process group we created for this child.
            unsafe { libc::kill(-(pid as libc::pid_t), libc::SIGTERM) };
            if self.wait_exit(i, grace, true) {
                log(format_args!("{name} (pid {pid}) stopped"));
            } else {
                log(format_args!(
                    "{name} (pid {pid}) still running after {} ms: SIGKILL",
                    grace.as_millis()
                ));
                // SAFETY: as above.
                unsafe { libc::kill(-(pid as libc::pid_t), libc::SIGKILL) };
                if !self.wait_exit(i, KILL_WAIT, false) {
                    log(format_args!("{name} (pid {pid}) could not be reaped"));
                }
            }
            self.procs[i] = None;
            self.write_status("stopping");
        }
    }
}

fn exit_kind(status: std::process::ExitStatus) -> ExitKind {
    match (status.code(), status.signal()) {
        (Some(0), _) => ExitKind::Success,
        (Some(c), _) => ExitKind::Code(c),
        (None, Some(s)) => ExitKind::Signal(s),
        (None, None) => ExitKind::Code(-1),
    }
}

/// Reads one line (without its `\n`) into `line`, at most `max` bytes: a
/// longer line comes out in pieces. Returns false once the stream ended (or
/// failed); `line` then holds what came before the end, possibly nothing.
pub fn read_line_bounded(r: &mut impl BufRead, line: &mut Vec<u8>, max: usize) -> bool {
    line.clear();
    while line.len() < max {
        let buf = match r.fill_buf() {
            Ok(b) => b,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
            Err(_) => return false,
        };
        if buf.is_empty() {
            return false;
        }
        let take = buf.len().min(max - line.len());
        match buf[..take].iter().position(|&b| b == b'\n') {
            Some(nl) => {
                line.extend_from_slice(&buf[..nl]);
                r.consume(nl + 1);
                return true;
            }
            None => {
                line.extend_from_slice(&buf[..take]);
                r.consume(take);
            }
        }
    }
    true
}

/// Forwards a child's output stream line by line, each prefixed `[name] `.
fn pump(
    stream: impl Read + Send + 'static,
    name: String,
    to_stderr: bool,
    last: Option<Arc<Mutex<String>>>,
) {
    let spawned = std::thread::Builder::new()
        .name(format!("pump-{name}"))
        .spawn(move || {
            let mut r = BufReader::with_capacity(MAX_LINE, stream);
            let mut line = Vec::with_capacity(256);
            loop {
                let more = read_line_bounded(&mut r, &mut line, MAX_LINE);
                if line.is_empty() && !more {
                    return;
                }
                let text = String::from_utf8_lossy(&line);
                let text = text.trim_end_matches('\r');
                if let Some(last) = last.as_ref().filter(|_| !text.trim().is_empty()) {
                    if let Ok(mut l) = last.lock() {
                        text.clone_into(&mut l);
                    }
                }
                let _ = if to_stderr {
                    writeln!(std::io::stderr().lock(), "[{name}] {text}")
                } else {
                    writeln!(std::io::stdout().lock(), "[{name}] {text}")
                };
                if !more {
                    return;
                }
            }
        });
    if let Err(e) = spawned {
        log(format_args!("cannot start the output thread: {e}"));
    }
}
