//! Shell module (does I/O): a pseudo-terminal whose slave side stands in for a serial
//! device. Used only by the binary; the protocol logic it carries is in the sans-io modules.

use std::ffi::CStr;
use std::io;
use std::os::fd::{AsRawFd, FromRawFd, OwnedFd, RawFd};
use std::path::PathBuf;

/// The master side (kept by the simulator) and the slave path clients open.
///
/// The simulator also keeps one slave descriptor open, so that the master never sees a
/// hang-up while no client is attached (clients such as `soar` close and reopen the port).
#[derive(Debug)]
pub struct Pty {
    master: OwnedFd,
    _slave: OwnedFd,
    path: PathBuf,
}

fn last_err(what: &str) -> io::Error {
    let e = io::Error::last_os_error();
    io::Error::new(e.kind(), format!("{what}: {e}"))
}

impl Pty {
    /// Opens a new pty in raw mode (no echo, no line discipline), master non-blocking.
    pub fn open() -> io::Result<Pty> {
        // SAFETY: plain libc calls on descriptors we own; results are checked.
        unsafe {
            let m = libc::posix_openpt(libc::O_RDWR | libc::O_NOCTTY | libc::O_NONBLOCK);
            if m < 0 {
                return Err(last_err("posix_openpt"));
            }
            let master = OwnedFd::from_raw_fd(m);
            if libc::grantpt(m) != 0 {
                return Err(last_err("grantpt"));
            }
            if libc::unlockpt(m) != 0 {
                return Err(last_err("unlockpt"));
            }
            let mut buf = [0 as libc::c_char; 128];
            if libc::ptsname_r(m, buf.as_mut_ptr(), buf.len()) != 0 {
                return Err(last_err("ptsname_r"));
            }
            let cpath = CStr::from_ptr(buf.as_ptr());
            let path = PathBuf::from(cpath.to_string_lossy().into_owned());
            let s = libc::open(cpath.as_ptr(), libc::O_RDWR | libc::O_NOCTTY);
            if s < 0 {
                return Err(last_err("open pty slave"));
            }
            let slave = OwnedFd::from_raw_fd(s);
            let mut t: libc::termios = std::mem::zeroed();
            if libc::tcgetattr(s, &mut t) != 0 {
                return Err(last_err("tcgetattr"));
            }
            libc::cfmakeraw(&mut t);
            libc::cfsetspeed(&mut t, libc::B9600);
            if libc::tcsetattr(s, libc::TCSANOW, &t) != 0 {
                return Err(last_err("tcsetattr"));
            }
            Ok(Pty {
                master,
                _slave: slave,
                path,
            })
        }
    }

    /// The slave device path (`/dev/pts/N`).
    pub fn path(&self) -> &PathBuf {
        &self.path
    }

    pub fn fd(&self) -> RawFd {
        self.master.as_raw_fd()
    }

    /// Reads what is there without blocking: `Ok(0)` when nothing is.
    pub fn read(&self, buf: &mut [u8]) -> io::Result<usize> {
        // SAFETY: buf is valid for buf.len() bytes.
        let n = unsafe { libc::read(self.fd(), buf.as_mut_ptr().cast(), buf.len()) };
        if n < 0 {
            let e = io::Error::last_os_error();
            if matches!(
                e.kind(),
                io::ErrorKind::WouldBlock | io::ErrorKind::Interrupted
            ) {
                return Ok(0);
            }
            // EIO: no slave open; cannot happen while we hold one, treat as nothing.
            if e.raw_os_error() == Some(libc::EIO) {
                return Ok(0);
            }
            return Err(e);
        }
        Ok(n as usize)
    }

    /// Writes without blocking; returns how many bytes were taken (the rest is dropped by the
    /// caller, as a serial line with nobody listening would).
    pub fn write(&self, bytes: &[u8]) -> usize {
        if bytes.is_empty() {
            return 0;
        }
        // SAFETY: bytes is valid for its length.
        let n = unsafe { libc::write(self.fd(), bytes.as_ptr().cast(), bytes.len()) };
        n.max(0) as usize
    }
}
