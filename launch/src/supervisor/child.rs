//! Child processes: finding a service's binary, spawning it in its own
//! process group with the launch environment, forwarding its output lines,
//! reaping it and the reverse-order stop (SIGTERM, grace, SIGKILL).

use std::collections::VecDeque;
use std::io::{BufRead, BufReader, Read};
use std::os::fd::AsRawFd;
use std::os::fd::OwnedFd;
use std::os::unix::process::{CommandExt, ExitStatusExt};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use super::sys::pidfd_open;
use super::wait::{probe, Probe, MAX_WAIT_ERRORS};
use super::{log, notice, Supervisor};
use crate::error::{LaunchError, LaunchErrorKind, SystemError};
use crate::file::ServiceSpec;
use crate::output;
use crate::policy::{Action, ExitKind, Outcome, ServicePhase};

/// Longest output line forwarded as one line; longer ones are split.
const MAX_LINE: usize = 16 * 1024;
/// How long a SIGKILLed service may take to be reaped.
const KILL_WAIT: Duration = Duration::from_secs(2);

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

pub(super) struct Proc {
    pub(super) child: Child,
    pub(super) pid: u32,
    pub(super) pidfd: Option<OwnedFd>,
    /// `waitid` failures in a row ([`super::wait::probe`]).
    pub(super) wait_errors: u32,
}

impl Supervisor {
    pub(super) fn spawn(&mut self, i: usize) -> Result<(), SystemError> {
        let s = &self.file.services[i];
        // Datagrams an earlier instance left are not this one's heartbeats.
        let mut junk = [0u8; 512];
        while self.notify[i].0.recv(&mut junk).is_ok() {}
        // The last STATUS stays shown until the new instance sends one.
        let mut cmd = Command::new(&self.binaries[i]);
        cmd.args(&s.args)
            .envs(self.file.env.iter().map(|(k, v)| (k, v)))
            .envs(s.env.iter().map(|(k, v)| (k, v)))
            .env("VTM_NS", &self.file.namespace)
            .env("VTM_TIME_SCALE", format!("{}", self.file.time_scale))
            .env("VTM_CLOCK_EPOCH_NS", self.epoch_ns.to_string())
            .env("VTM_RUN_DIR", &self.file.run_dir)
            .env("VTM_SERVICE", &s.name)
            .env("NOTIFY_SOCKET", &self.notify[i].1)
            .env_remove("WATCHDOG_PID")
            .env_remove("WATCHDOG_USEC")
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .process_group(0);
        if let Some(w) = s.watchdog {
            cmd.env("WATCHDOG_USEC", w.as_micros().to_string());
        }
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
            .map_err(|e| SystemError::new("cannot start", &self.binaries[i], e))?;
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
        if self.core.restarts(i) > 0 {
            notice(format_args!(
                "started {name} (pid {pid}, restart {})",
                self.core.restarts(i)
            ));
        } else {
            log(format_args!("started {name} (pid {pid})"));
        }
        self.chaos_note_restarted(i);
        self.procs[i] = Some(Proc {
            child,
            pid,
            pidfd,
            wait_errors: 0,
        });
        Ok(())
    }

    /// If service `i`'s process exited, kills what is left of its process
    /// group (while the exited leader still holds the group id, so the id
    /// cannot have been reused), reaps it and returns how it ended. A failed
    /// `waitid` never counts as an exit ([`super::wait`]): the child is left
    /// running and looked at again at the next poll.
    pub(super) fn reap_one(&mut self, i: usize) -> Option<ExitKind> {
        let p = self.procs[i].as_mut()?;
        match probe(self.waiter.as_mut(), p) {
            Probe::Running => return None,
            Probe::Failed { error, in_a_row } => {
                if in_a_row == 1 || in_a_row % 10 == 0 {
                    log(format_args!(
                        "waitid({}) failed ({error}; {in_a_row} in a row): {} is left running \
                         and looked at again at the next poll",
                        p.pid, self.file.services[i].name
                    ));
                }
                return None;
            }
            Probe::ReapedElsewhere => {
                // Its pid may already be another process's: no signal.
                log(format_args!(
                    "{} (pid {}) was reaped elsewhere (waitid: no such child): exit status unknown",
                    self.file.services[i].name, p.pid
                ));
                self.procs[i] = None;
                return Some(ExitKind::Code(-1));
            }
            Probe::Exited => {}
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
    pub(super) fn reap(&mut self, queue: &mut VecDeque<Action>) {
        for i in 0..self.procs.len() {
            let Some(pid) = self.procs[i].as_ref().map(|p| p.pid) else {
                continue;
            };
            let Some(kind) = self.reap_one(i) else {
                self.stop_if_unwatchable(i, queue);
                continue;
            };
            let now = self.now();
            let acts = self.core.exited(i, now, kind);
            let next = match self.core.phase(i) {
                ServicePhase::Backoff { until_ns } => format!(
                    ", restarting in {} ms",
                    until_ns.saturating_sub(now) / 1_000_000
                ),
                _ => String::new(),
            };
            notice(format_args!(
                "{} (pid {pid}) ended: {}{next}",
                self.file.services[i].name,
                self.core.last_exit(i).unwrap_or(kind)
            ));
            queue.extend(acts);
            self.write_status("running");
        }
    }

    /// Stops the run in order once `waitid` failed [`MAX_WAIT_ERRORS`] times
    /// in a row for service `i`: the launcher cannot see whether it runs.
    fn stop_if_unwatchable(&mut self, i: usize, queue: &mut VecDeque<Action>) {
        let Some(p) = self.procs[i].as_ref() else {
            return;
        };
        if p.wait_errors == MAX_WAIT_ERRORS {
            notice(format_args!(
                "{} (pid {}): waitid failed {MAX_WAIT_ERRORS} times in a row, the launcher cannot \
                 tell whether it runs; stopping the run",
                self.file.services[i].name, p.pid
            ));
            queue.push_back(Action::StopAll(Outcome::ServiceFailed { service: i }));
        }
    }

    /// Waits up to `timeout` for service `i` to exit; true once reaped. A
    /// `graceful` wait ends early when a signal asks to hurry.
    pub(super) fn wait_exit(&mut self, i: usize, timeout: Duration, graceful: bool) -> bool {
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

    pub(super) fn stop_all(&mut self) {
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

pub(super) fn exit_kind(status: std::process::ExitStatus) -> ExitKind {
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
pub(super) fn pump(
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
                output::service_line(&name, text, to_stderr);
                if !more {
                    return;
                }
            }
        });
    if let Err(e) = spawned {
        log(format_args!("cannot start the output thread: {e}"));
    }
}
