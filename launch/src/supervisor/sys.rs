//! The OS side of waiting: the SIGINT/SIGTERM handler and its self-pipe,
//! pidfds, and the `poll(2)` sleep of the run loop.

use std::os::fd::{AsRawFd, FromRawFd, OwnedFd, RawFd};
use std::sync::atomic::{AtomicI32, AtomicUsize, Ordering};
use std::time::Duration;

use super::Supervisor;
use crate::error::{LaunchError, LaunchErrorKind};

pub(super) static INTERRUPTS: AtomicUsize = AtomicUsize::new(0);
pub(super) static SIGNAL_PIPE_W: AtomicI32 = AtomicI32::new(-1);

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

pub(super) fn pipe_nonblocking() -> std::io::Result<(OwnedFd, OwnedFd)> {
    let mut fds = [-1 as RawFd; 2];
    // SAFETY: pipe2 writes two fds into the array we own.
    if unsafe { libc::pipe2(fds.as_mut_ptr(), libc::O_CLOEXEC | libc::O_NONBLOCK) } != 0 {
        return Err(std::io::Error::last_os_error());
    }
    // SAFETY: both fds were just created and are owned by nobody else.
    Ok(unsafe { (OwnedFd::from_raw_fd(fds[0]), OwnedFd::from_raw_fd(fds[1])) })
}

pub(super) fn pidfd_open(pid: u32) -> Option<OwnedFd> {
    // SAFETY: plain syscall; returns a new fd or -1.
    let fd = unsafe { libc::syscall(libc::SYS_pidfd_open, pid as libc::pid_t, 0) };
    // SAFETY: a non-negative return is a fresh fd we own.
    (fd >= 0).then(|| unsafe { OwnedFd::from_raw_fd(fd as RawFd) })
}

impl Supervisor {
    pub(super) fn drain_signal_pipe(&self) {
        let mut buf = [0u8; 64];
        // SAFETY: reading into a buffer we own from our non-blocking pipe.
        while unsafe { libc::read(self.sig_r.as_raw_fd(), buf.as_mut_ptr().cast(), buf.len()) } > 0
        {
        }
    }

    pub(super) fn interrupted(&mut self) -> bool {
        let n = INTERRUPTS.load(Ordering::SeqCst);
        let new = n > self.interrupts_seen;
        self.interrupts_seen = n;
        new
    }

    /// Sleeps until a child exits, a signal arrives or `timeout` passes.
    pub(super) fn wait(&self, timeout: Duration) {
        let mut fds = vec![libc::pollfd {
            fd: self.sig_r.as_raw_fd(),
            events: libc::POLLIN,
            revents: 0,
        }];
        for (sock, _) in &self.notify {
            fds.push(libc::pollfd {
                fd: sock.as_raw_fd(),
                events: libc::POLLIN,
                revents: 0,
            });
        }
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
}
