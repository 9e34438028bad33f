//! Shell module (does I/O), used by the binary only: a serial device or pseudo-terminal
//! (`serialport`), or a TCP socket (MobileSim/AMRISim and `vtm-sim` serve ARCOS on TCP 8101);
//! [`LinkSource`] (a spec, or `@FILE` re-read at every open) and [`Reopening`], a link that
//! opens itself again on the timing of a [`ReopenPolicy`].

use crate::error::{BaseError, BaseErrorKind};
use std::io::{ErrorKind, Read, Write};
use std::net::TcpStream;
use std::path::PathBuf;
use std::time::Duration;

use anyhow::{Context, Result};

use crate::driver::ReopenPolicy;

/// Where the robot (or compass) is.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum LinkSpec {
    /// A serial device or pty path.
    Serial(String),
    /// `tcp:HOST:PORT`.
    Tcp(String),
}

impl LinkSpec {
    /// Parses `tcp:HOST:PORT` or a device path.
    pub fn parse(s: &str) -> Result<LinkSpec, BaseError> {
        if let Some(addr) = s.strip_prefix("tcp:") {
            let ok = addr
                .rsplit_once(':')
                .map(|(h, p)| !h.is_empty() && p.parse::<u16>().is_ok())
                .unwrap_or(false);
            if !ok {
                return Err(BaseError::new(
                    BaseErrorKind::BadLinkSpec,
                    s,
                    "expected tcp:HOST:PORT, e.g. tcp:127.0.0.1:8101",
                ));
            }
            return Ok(LinkSpec::Tcp(addr.to_string()));
        }
        if s.is_empty() {
            return Err(BaseError::new(
                BaseErrorKind::BadLinkSpec,
                s,
                "empty link: give a device path (/dev/ttyUSB0, a pty) or tcp:HOST:PORT",
            ));
        }
        Ok(LinkSpec::Serial(s.to_string()))
    }

    pub fn describe(&self) -> String {
        match self {
            LinkSpec::Serial(p) => p.clone(),
            LinkSpec::Tcp(a) => format!("tcp:{a}"),
        }
    }
}

/// An open link.
pub enum Link {
    Serial(Box<dyn serialport::SerialPort>),
    Tcp(TcpStream),
}

impl std::fmt::Debug for Link {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Link::Serial(p) => write!(f, "Link::Serial({:?})", p.name()),
            Link::Tcp(s) => write!(f, "Link::Tcp({:?})", s.peer_addr().ok()),
        }
    }
}

impl Link {
    /// Opens `spec` (serial at `baud`, 8N1); a serial write waits at most `write_timeout`
    /// for room in the port. Reads never wait ([`Link::read`]).
    pub fn open(spec: &LinkSpec, baud: u32, write_timeout: Duration) -> Result<Link, BaseError> {
        match spec {
            LinkSpec::Serial(path) => {
                let port = serialport::new(path, baud)
                    .timeout(write_timeout)
                    .open()
                    .map_err(|e| {
                        BaseError::new(
                            BaseErrorKind::Open,
                            path,
                            format!(
                                "cannot open serial port at {baud} baud: {e}; check the path, \
                                 permissions (dialout group) and that nothing else holds it"
                            ),
                        )
                    })?;
                // Whatever waited in the line before we opened it is stale.
                let _ = port.clear(serialport::ClearBuffer::Input);
                Ok(Link::Serial(port))
            }
            LinkSpec::Tcp(addr) => {
                use std::net::ToSocketAddrs;
                let sa = addr
                    .to_socket_addrs()
                    .ok()
                    .and_then(|mut a| a.next())
                    .ok_or_else(|| {
                        BaseError::new(BaseErrorKind::Open, addr, "cannot resolve address")
                    })?;
                let s =
                    TcpStream::connect_timeout(&sa, Duration::from_millis(500)).map_err(|e| {
                        BaseError::new(
                            BaseErrorKind::Open,
                            addr,
                            format!(
                                "TCP connect failed: {e}; is the simulator running and listening?"
                            ),
                        )
                    })?;
                s.set_nodelay(true).ok();
                s.set_write_timeout(Some(write_timeout)).map_err(|e| {
                    BaseError::new(BaseErrorKind::Io, addr, format!("set_write_timeout: {e}"))
                })?;
                Ok(Link::Tcp(s))
            }
        }
    }

    /// Reads what is there without waiting (the binary waits for the port's bytes, steering
    /// or its tick elsewhere). `Ok(0)` means nothing was there; an `Err` means the link is
    /// gone (EOF, hang-up, I/O error).
    pub fn read(&mut self, buf: &mut [u8]) -> Result<usize, BaseError> {
        let r = match self {
            Link::Serial(p) => read_now(p.as_mut(), buf),
            Link::Tcp(s) => match tcp_read_now(s, buf) {
                Ok(0) => {
                    return Err(BaseError::new(
                        BaseErrorKind::Io,
                        self.name(),
                        "peer closed the connection",
                    ))
                }
                r => r,
            },
        };
        match r {
            Ok(n) => Ok(n),
            Err(e)
                if matches!(
                    e.kind(),
                    ErrorKind::TimedOut | ErrorKind::WouldBlock | ErrorKind::Interrupted
                ) =>
            {
                Ok(0)
            }
            Err(e) => Err(BaseError::new(
                BaseErrorKind::Io,
                self.name(),
                format!("read: {e}"),
            )),
        }
    }

    /// Writes all of `bytes`.
    pub fn write_all(&mut self, bytes: &[u8]) -> Result<(), BaseError> {
        if bytes.is_empty() {
            return Ok(());
        }
        let r = match self {
            Link::Serial(p) => p.write_all(bytes).and_then(|_| p.flush()),
            Link::Tcp(s) => s.write_all(bytes),
        };
        r.map_err(|e| BaseError::new(BaseErrorKind::Io, self.name(), format!("write: {e}")))
    }

    /// Changes the baud rate (serial only; a no-op on TCP).
    pub fn set_baud(&mut self, baud: u32) -> Result<(), BaseError> {
        match self {
            Link::Serial(p) => p.set_baud_rate(baud).map_err(|e| {
                BaseError::new(
                    BaseErrorKind::Io,
                    self.name(),
                    format!("set baud {baud}: {e}"),
                )
            }),
            Link::Tcp(_) => Ok(()),
        }
    }

    pub fn name(&self) -> String {
        match self {
            Link::Serial(p) => p.name().unwrap_or_else(|| "serial".into()),
            Link::Tcp(s) => s
                .peer_addr()
                .map(|a| format!("tcp:{a}"))
                .unwrap_or_else(|_| "tcp".into()),
        }
    }
}

/// A serial read that does not wait: the port's timeout (its writes' bound) is zero for it.
fn read_now(p: &mut dyn serialport::SerialPort, buf: &mut [u8]) -> std::io::Result<usize> {
    let write_timeout = p.timeout();
    p.set_timeout(Duration::ZERO)?;
    let r = p.read(buf);
    p.set_timeout(write_timeout)?;
    r
}

/// A TCP read that does not wait (the socket stays blocking for writes).
fn tcp_read_now(s: &mut TcpStream, buf: &mut [u8]) -> std::io::Result<usize> {
    s.set_nonblocking(true)?;
    let r = s.read(buf);
    s.set_nonblocking(false)?;
    r
}

/// How long a write waits for room in the port before the link counts as failed.
const WRITE_TIMEOUT: Duration = Duration::from_millis(50);

/// A link given as a spec or as `@FILE`.
#[derive(Debug, Clone)]
pub enum LinkSource {
    /// A device path or `tcp:HOST:PORT`.
    Spec(LinkSpec),
    /// `@FILE`: the file holds the spec, re-read at every open.
    File(PathBuf),
}

impl LinkSource {
    pub fn parse(s: &str) -> Result<LinkSource> {
        match s.strip_prefix('@') {
            Some(f) => Ok(LinkSource::File(PathBuf::from(f))),
            None => Ok(LinkSource::Spec(LinkSpec::parse(s)?)),
        }
    }

    pub fn resolve(&self) -> Result<LinkSpec> {
        match self {
            LinkSource::Spec(s) => Ok(s.clone()),
            LinkSource::File(f) => {
                // Never through a symlink: the file names the device we open.
                let bytes = vtm_runtime::files::read_state(f)
                    .with_context(|| format!("reading link path file {}", f.display()))?
                    .with_context(|| {
                        format!("link path file {} does not exist yet", f.display())
                    })?;
                Ok(LinkSpec::parse(String::from_utf8_lossy(&bytes).trim())?)
            }
        }
    }

    pub fn describe(&self) -> String {
        match self {
            LinkSource::Spec(s) => s.describe(),
            LinkSource::File(f) => format!("@{}", f.display()),
        }
    }
}

/// A link that reopens itself, on the timing and log levels of a [`ReopenPolicy`].
pub struct Reopening {
    pub source: LinkSource,
    pub link: Option<Link>,
    /// Baud rate of the next open (9600 for a fresh connection).
    pub baud: u32,
    pub policy: ReopenPolicy,
}

impl Reopening {
    pub fn new(source: LinkSource) -> Self {
        Reopening {
            source,
            link: None,
            baud: 9600,
            policy: ReopenPolicy::default(),
        }
    }

    /// Tries to open when closed; returns true when a link was just opened.
    pub fn ensure_open(&mut self, now_ns: u64, what: &str) -> bool {
        if self.link.is_some() || !self.policy.try_now(now_ns) {
            return false;
        }
        let r = self
            .source
            .resolve()
            .and_then(|spec| Ok(Link::open(&spec, self.baud, WRITE_TIMEOUT)?));
        match r {
            Ok(l) => {
                if self.policy.opened() {
                    tracing::debug!(link = %l.name(), "{what} link open");
                } else {
                    tracing::info!(link = %l.name(), "{what} link open");
                }
                self.link = Some(l);
                true
            }
            Err(e) => {
                let msg = format!("{e:#}");
                if self.policy.open_failed(&msg) {
                    tracing::warn!(
                        "{what} link {} not available: {msg}; retrying every 0.5 s",
                        self.source.describe()
                    );
                }
                false
            }
        }
    }

    /// Logs a link failure: once per outage at warn level, then at debug level.
    pub fn report_failure(&mut self, what: &str, e: &BaseError) {
        if self.policy.failed() {
            tracing::warn!("{what} link failed: {e}; reopening every 0.5 s");
        } else {
            tracing::debug!("{what} link failed: {e}");
        }
    }

    /// Reads; on error closes the link and returns Err.
    pub fn read(&mut self, buf: &mut [u8]) -> Result<usize, BaseError> {
        let Some(l) = self.link.as_mut() else {
            return Ok(0);
        };
        let r = l.read(buf);
        if r.is_err() {
            self.link = None;
        }
        r
    }

    /// Writes all of `bytes`; on error closes the link and returns Err.
    pub fn write(&mut self, bytes: &[u8]) -> Result<(), BaseError> {
        let Some(l) = self.link.as_mut() else {
            return Ok(());
        };
        let r = l.write_all(bytes);
        if r.is_err() {
            self.link = None;
        }
        r
    }
}
