//! Whether a supervised child has exited, asked without reaping it.
//!
//! The supervisor asks `waitid(P_PID, pid, WEXITED | WNOHANG | WNOWAIT)`:
//! an exited child stays a zombie, so its process group can be SIGKILLed
//! while the zombie still holds the group id (it cannot have been reused),
//! and is reaped only then. The syscall sits behind [`ChildWait`], so tests
//! inject its errors.
//!
//! An error from `waitid` never counts as "exited": the kernel is asked
//! again, independently (the child's pidfd, else `/proc/PID/stat`), and a
//! child not known to have exited is left running and asked again at the next
//! poll. `ECHILD` with the child confirmed gone means it was reaped
//! elsewhere: its status is lost and its pid may already be reused, so its
//! group is not signalled. After [`MAX_WAIT_ERRORS`] failures in a row the
//! supervisor stops the run in order (SIGTERM, grace, SIGKILL) rather than
//! watch a child it cannot see.

use std::io;
use std::os::fd::AsRawFd;

use super::child::Proc;

/// Failed `waitid` calls in a row, with the child not known to have exited,
/// after which the supervisor stops the run.
pub(super) const MAX_WAIT_ERRORS: u32 = 30;

/// Asks the kernel whether a child exited, without reaping it.
pub(super) trait ChildWait: Send {
    /// `Ok(true)`: `pid` exited and waits to be reaped; `Ok(false)`: it runs.
    fn exited(&mut self, pid: u32) -> io::Result<bool>;
}

/// The real `waitid(2)`.
pub(super) struct Waitid;

impl ChildWait for Waitid {
    fn exited(&mut self, pid: u32) -> io::Result<bool> {
        loop {
            // SAFETY: siginfo_t is plain data; waitid fills it in.
            let mut info: libc::siginfo_t = unsafe { std::mem::zeroed() };
            // SAFETY: WNOWAIT only looks: the child stays a zombie until reaped.
            let r = unsafe {
                libc::waitid(
                    libc::P_PID,
                    pid as libc::id_t,
                    &mut info,
                    libc::WEXITED | libc::WNOHANG | libc::WNOWAIT,
                )
            };
            if r == 0 {
                // SAFETY: si_pid is valid for a filled-in SIGCHLD siginfo (0: none).
                return Ok(unsafe { info.si_pid() } != 0);
            }
            let e = io::Error::last_os_error();
            if e.kind() != io::ErrorKind::Interrupted {
                return Err(e);
            }
        }
    }
}

/// What a look at a child found.
#[derive(Debug)]
pub(super) enum Probe {
    Running,
    /// Exited and not reaped yet: its group may be SIGKILLed, then it is reaped.
    Exited,
    /// `ECHILD`, and the kernel confirms it is gone: reaped by someone else.
    ReapedElsewhere,
    /// `waitid` failed and the child is not known to have exited: left alone.
    Failed {
        error: io::Error,
        in_a_row: u32,
    },
}

/// Looks at child `p` through `wait`; on an error, asks the kernel again
/// another way before concluding anything.
pub(super) fn probe(wait: &mut dyn ChildWait, p: &mut Proc) -> Probe {
    let error = match wait.exited(p.pid) {
        Ok(exited) => {
            p.wait_errors = 0;
            return if exited {
                Probe::Exited
            } else {
                Probe::Running
            };
        }
        Err(e) => e,
    };
    if gone(p) == Some(true) {
        p.wait_errors = 0;
        return if error.raw_os_error() == Some(libc::ECHILD) {
            Probe::ReapedElsewhere
        } else {
            Probe::Exited
        };
    }
    p.wait_errors += 1;
    Probe::Failed {
        error,
        in_a_row: p.wait_errors,
    }
}

/// Whether the kernel says `p` has exited, asked without `waitid`: its pidfd
/// is readable once it exited; without one, `/proc/PID/stat` is gone or says
/// zombie. `None`: it cannot tell.
fn gone(p: &Proc) -> Option<bool> {
    if let Some(fd) = &p.pidfd {
        let mut pfd = libc::pollfd {
            fd: fd.as_raw_fd(),
            events: libc::POLLIN,
            revents: 0,
        };
        // SAFETY: one valid pollfd; a zero timeout never blocks.
        let n = unsafe { libc::poll(&mut pfd, 1, 0) };
        return (n >= 0).then_some(n > 0 && pfd.revents & libc::POLLIN != 0);
    }
    match std::fs::read_to_string(format!("/proc/{}/stat", p.pid)) {
        Err(e) if e.kind() == io::ErrorKind::NotFound => Some(true),
        Err(_) => None,
        // The state follows the command name's closing parenthesis.
        Ok(s) => s
            .rsplit_once(')')
            .and_then(|(_, rest)| rest.split_whitespace().next())
            .map(|state| matches!(state, "Z" | "X")),
    }
}

#[cfg(test)]
mod tests {
    //! A real child (`sleep`) under a real [`Supervisor`], with `waitid`'s
    //! answers injected.

    use super::*;
    use crate::file::{parse, Overrides};
    use crate::policy::ExitKind;
    use crate::supervisor::Supervisor;
    use std::path::Path;
    use std::time::{Duration, Instant};

    /// `waitid` failing with `errno` every time.
    struct Failing(i32);

    impl ChildWait for Failing {
        fn exited(&mut self, _pid: u32) -> io::Result<bool> {
            Err(io::Error::from_raw_os_error(self.0))
        }
    }

    /// A supervisor of one service, `sleep 30`, started.
    fn supervisor(tag: &str) -> Supervisor {
        let run_dir = std::env::temp_dir().join(format!("vtm-wait-{tag}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&run_dir);
        let text = format!(
            "format = \"vtm-launch/1\"\nnamespace = \"waittest\"\nrun_dir = \"{}\"\n\
             [[service]]\nname = \"sleeper\"\nbinary = \"sleep\"\nargs = [\"30\"]\n",
            run_dir.display()
        );
        let file = parse(Path::new("wait.toml"), &text, &Overrides::default()).unwrap();
        let sleep = ["/bin/sleep", "/usr/bin/sleep"]
            .into_iter()
            .find(|p| Path::new(p).exists())
            .expect("sleep(1)");
        let mut s = Supervisor::new(file, vec![sleep.into()]).unwrap();
        s.spawn(0).unwrap();
        s
    }

    /// Reaps service 0 through the supervisor (bounded: 10 s).
    fn reaped(s: &mut Supervisor) -> ExitKind {
        let deadline = Instant::now() + Duration::from_secs(10);
        loop {
            if let Some(k) = s.reap_one(0) {
                return k;
            }
            assert!(Instant::now() < deadline, "sleep not reaped within 10 s");
            std::thread::sleep(Duration::from_millis(10));
        }
    }

    fn pid(s: &Supervisor) -> u32 {
        s.procs[0].as_ref().expect("child running").pid
    }

    fn sigterm(pid: u32) {
        // SAFETY: signalling our own child.
        assert_eq!(unsafe { libc::kill(pid as libc::pid_t, libc::SIGTERM) }, 0);
    }

    /// An injected error leaves the child running and unsignalled: it then
    /// ends by the SIGTERM the test sends, not by a SIGKILL.
    #[test]
    fn a_waitid_error_never_kills_a_live_child() {
        for errno in [libc::EINVAL, libc::ECHILD, libc::EFAULT] {
            let mut s = supervisor(&format!("err{errno}"));
            let pid = pid(&s);
            s.waiter = Box::new(Failing(errno));
            for _ in 0..3 {
                assert!(s.reap_one(0).is_none(), "errno {errno}: counted as exited");
            }
            let p = s.procs[0].as_mut().expect("child still supervised");
            assert_eq!(p.wait_errors, 3);
            assert!(
                p.child.try_wait().unwrap().is_none(),
                "errno {errno}: child not running"
            );
            s.waiter = Box::new(Waitid);
            sigterm(pid);
            assert_eq!(
                reaped(&mut s),
                ExitKind::Signal(libc::SIGTERM),
                "errno {errno}"
            );
        }
    }

    /// With `waitid` failing, a child that did exit is still seen to (its
    /// pidfd says so) and reaped with its own status.
    #[test]
    fn an_exited_child_is_reaped_though_waitid_fails() {
        let mut s = supervisor("exited");
        let pid = pid(&s);
        s.waiter = Box::new(Failing(libc::EINVAL));
        sigterm(pid);
        assert_eq!(reaped(&mut s), ExitKind::Signal(libc::SIGTERM));
        assert!(s.procs[0].is_none());
    }

    /// `waitid` failing again and again ends the run in order, the child
    /// still running until the stop.
    #[test]
    fn failing_again_and_again_stops_the_run() {
        let mut s = supervisor("bound");
        s.waiter = Box::new(Failing(libc::EINVAL));
        let mut queue = std::collections::VecDeque::new();
        for _ in 0..MAX_WAIT_ERRORS {
            assert!(queue.is_empty(), "stopped before the bound");
            s.reap(&mut queue);
        }
        let p = s.procs[0].as_mut().unwrap();
        assert!(p.child.try_wait().unwrap().is_none(), "child not running");
        assert_eq!(
            queue.into_iter().collect::<Vec<_>>(),
            vec![crate::policy::Action::StopAll(
                crate::policy::Outcome::ServiceFailed { service: 0 }
            )]
        );
        s.stop_all();
        assert!(s.procs[0].is_none(), "not stopped");
    }
}
