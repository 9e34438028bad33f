//! The live view's front door. The `foxglove` crate's WebSocket server
//! (0.30) has no hook on the handshake's headers, so `vtm-view` binds it on
//! a loopback address of its own on an ephemeral port and puts this front
//! on the user's address: it reads each connection's HTTP request head
//! (at most [`HEAD_LIMIT`] bytes within [`HEAD_TIMEOUT`]), refuses with an
//! HTTP error what [`crate::origin::decide`] refuses, and otherwise pipes
//! the connection, the bytes already read first, to the server.
//!
//! [`inspect`] is pure (a request head in, what to do out); the rest is the
//! socket wiring: a thread accepting, a thread per connection (at most
//! [`MAX_CONNECTIONS`] at once) and one more per piped connection.

use std::io::{self, Read, Write};
use std::net::{Shutdown, SocketAddr, TcpListener, TcpStream, ToSocketAddrs};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;
use std::thread;
use std::time::{Duration, Instant};

use thiserror::Error;
use tracing::{debug, warn};

use crate::origin::{decide, Decision, OriginError, OriginPolicy};

/// The longest request head read before refusing it (431).
pub const HEAD_LIMIT: usize = 16 * 1024;
/// The time a client has to send its request head (then 408).
pub const HEAD_TIMEOUT: Duration = Duration::from_secs(10);
/// Connections handled at once; more are closed at once.
pub const MAX_CONNECTIONS: usize = 64;
/// The most headers a request head may have (then 431).
const MAX_HEADERS: usize = 64;

/// What to do with a connection, given what it sent so far.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Head {
    /// The head is not complete yet: read more.
    Incomplete,
    /// Forward the connection to the server.
    Forward(Decision),
    /// Answer with this HTTP status and close.
    Refuse(Refusal),
}

/// An HTTP error answer and the reason, for the log and the body.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Refusal {
    pub status: u16,
    pub reason: String,
}

impl Refusal {
    fn new(status: u16, reason: impl Into<String>) -> Refusal {
        Refusal {
            status,
            reason: reason.into(),
        }
    }

    /// The whole HTTP response: status line, plain-text body, then close.
    pub fn response(&self) -> Vec<u8> {
        let phrase = match self.status {
            400 => "Bad Request",
            403 => "Forbidden",
            408 => "Request Timeout",
            431 => "Request Header Fields Too Large",
            _ => "Service Unavailable",
        };
        let body = format!("vtm-view: {}\n", self.reason);
        format!(
            "HTTP/1.1 {} {phrase}\r\nContent-Type: text/plain; charset=utf-8\r\n\
             Content-Length: {}\r\nConnection: close\r\n\r\n{body}",
            self.status,
            body.len()
        )
        .into_bytes()
    }
}

/// What to do with a connection that has sent `buf` so far: read more,
/// forward it, or refuse it (a malformed or oversized head; an `Origin`
/// the policy refuses, or several). Never panics on any input.
pub fn inspect(buf: &[u8], policy: &OriginPolicy) -> Head {
    let mut headers = [httparse::EMPTY_HEADER; MAX_HEADERS];
    let mut req = httparse::Request::new(&mut headers);
    match req.parse(buf) {
        Ok(httparse::Status::Partial) if buf.len() >= HEAD_LIMIT => Head::Refuse(Refusal::new(
            431,
            format!("the request head is over {HEAD_LIMIT} bytes"),
        )),
        Ok(httparse::Status::Partial) => Head::Incomplete,
        Err(httparse::Error::TooManyHeaders) => Head::Refuse(Refusal::new(
            431,
            format!("the request has over {MAX_HEADERS} headers"),
        )),
        Err(e) => Head::Refuse(Refusal::new(400, format!("not an HTTP request ({e})"))),
        Ok(httparse::Status::Complete(_)) => {
            let mut origins = req
                .headers
                .iter()
                .filter(|h| h.name.eq_ignore_ascii_case("origin"));
            let first = origins.next().map(|h| h.value);
            if origins.next().is_some() {
                return Head::Refuse(Refusal::new(403, "several Origin headers"));
            }
            let d = decide(policy, first);
            match &d {
                Decision::NotAllowed(o) => Head::Refuse(Refusal::new(
                    403,
                    format!("origin {o} is not allowed (--allow-origin {o} allows it)"),
                )),
                Decision::Malformed(e) => Head::Refuse(Refusal::new(403, malformed(e))),
                _ => Head::Forward(d),
            }
        }
    }
}

fn malformed(e: &OriginError) -> String {
    format!("refused the Origin header: {e}")
}

/// Why the front could not start.
#[derive(Debug, Error)]
pub enum FrontError {
    #[error(
        "cannot bind the live view on {addr}: {source} (is the port in use? try another --port)"
    )]
    Bind { addr: String, source: io::Error },
    #[error("cannot start the live view's front thread: {0}")]
    Thread(io::Error),
}

/// The front, bound on the user's address, not yet accepting.
#[derive(Debug)]
pub struct Front {
    listener: TcpListener,
}

impl Front {
    /// Binds `host:port` (port 0: an ephemeral one).
    pub fn bind(host: &str, port: u16) -> Result<Front, FrontError> {
        let addr = || format!("{host}:{port}");
        let listener = (host, port)
            .to_socket_addrs()
            .and_then(|a| TcpListener::bind(&a.collect::<Vec<_>>()[..]))
            .map_err(|source| FrontError::Bind {
                addr: addr(),
                source,
            })?;
        Ok(Front { listener })
    }

    /// The port bound.
    pub fn port(&self) -> Option<u16> {
        self.listener.local_addr().ok().map(|a| a.port())
    }

    /// Accepts on a thread of its own for the rest of the process, each
    /// connection checked against `policy` and forwarded to `server`.
    pub fn spawn(self, server: SocketAddr, policy: OriginPolicy) -> Result<(), FrontError> {
        let policy = Arc::new(policy);
        thread::Builder::new()
            .name("view-front".into())
            .spawn(move || accept_loop(self.listener, server, policy))
            .map(|_| ())
            .map_err(FrontError::Thread)
    }
}

fn accept_loop(listener: TcpListener, server: SocketAddr, policy: Arc<OriginPolicy>) {
    let active = Arc::new(AtomicUsize::new(0));
    for conn in listener.incoming() {
        let client = match conn {
            Ok(c) => c,
            Err(e) => {
                // Out of descriptors, say: do not spin on the error.
                warn!("the live view cannot accept a connection: {e}");
                thread::sleep(Duration::from_millis(100));
                continue;
            }
        };
        let Some(slot) = Slot::take(&active) else {
            let busy = Refusal::new(503, format!("over {MAX_CONNECTIONS} connections"));
            let _ = client.set_nonblocking(true);
            let _ = (&client).write_all(&busy.response());
            continue;
        };
        let policy = policy.clone();
        let spawned = thread::Builder::new()
            .name("view-conn".into())
            .spawn(move || {
                serve(client, server, &policy);
                drop(slot);
            });
        if let Err(e) = spawned {
            warn!("the live view cannot start a connection thread: {e}");
        }
    }
}

/// One of the [`MAX_CONNECTIONS`], given back when dropped.
struct Slot(Arc<AtomicUsize>);

impl Slot {
    fn take(active: &Arc<AtomicUsize>) -> Option<Slot> {
        if active.fetch_add(1, Ordering::SeqCst) >= MAX_CONNECTIONS {
            active.fetch_sub(1, Ordering::SeqCst);
            return None;
        }
        Some(Slot(active.clone()))
    }
}

impl Drop for Slot {
    fn drop(&mut self) {
        self.0.fetch_sub(1, Ordering::SeqCst);
    }
}

/// One connection: its head read and inspected, then refused or piped.
fn serve(mut client: TcpStream, server: SocketAddr, policy: &OriginPolicy) {
    let peer = client
        .peer_addr()
        .map_or_else(|_| "?".to_string(), |a| a.to_string());
    let (buf, head) = match read_head(&mut client, policy) {
        Ok(r) => r,
        Err(e) => {
            debug!(%peer, "the live view dropped a connection before its request: {e}");
            return;
        }
    };
    match head {
        Head::Refuse(r) => {
            warn!(%peer, status = r.status, "refused a connection to the live view: {}", r.reason);
            refuse(&mut client, &r);
        }
        Head::Forward(d) => {
            debug!(%peer, decision = ?d, "forwarding a connection to the live view");
            if let Err(e) = forward(client, server, &buf) {
                warn!(%peer, "the live view's connection to its server {server} failed: {e}");
            }
        }
        Head::Incomplete => {}
    }
}

/// Sends the refusal and closes, reading (and dropping) what the client
/// still sends for a moment first: closing with unread bytes would reset
/// the connection, and the client might lose the answer.
fn refuse(client: &mut TcpStream, r: &Refusal) {
    let _ = client.set_write_timeout(Some(HEAD_TIMEOUT));
    if client.write_all(&r.response()).is_err() {
        return;
    }
    let _ = client.shutdown(Shutdown::Write);
    let _ = client.set_read_timeout(Some(Duration::from_secs(1)));
    let _ = io::copy(&mut client.take(HEAD_LIMIT as u64), &mut io::sink());
}

/// Reads until [`inspect`] decides, within [`HEAD_TIMEOUT`] in all: the
/// bytes read and the decision (a timeout is a 408 refusal).
fn read_head(client: &mut TcpStream, policy: &OriginPolicy) -> io::Result<(Vec<u8>, Head)> {
    let deadline = Instant::now() + HEAD_TIMEOUT;
    let mut buf = Vec::with_capacity(1024);
    let mut chunk = [0u8; 2048];
    loop {
        let left = deadline.saturating_duration_since(Instant::now());
        if left.is_zero() {
            let late = Refusal::new(408, "no complete request head in time");
            return Ok((buf, Head::Refuse(late)));
        }
        client.set_read_timeout(Some(left))?;
        let room = (HEAD_LIMIT - buf.len()).min(chunk.len());
        let n = match client.read(&mut chunk[..room]) {
            Ok(0) => return Err(io::ErrorKind::UnexpectedEof.into()),
            Ok(n) => n,
            Err(e)
                if matches!(
                    e.kind(),
                    io::ErrorKind::WouldBlock | io::ErrorKind::TimedOut
                ) =>
            {
                continue
            }
            Err(e) if e.kind() == io::ErrorKind::Interrupted => continue,
            Err(e) => return Err(e),
        };
        buf.extend_from_slice(&chunk[..n]);
        match inspect(&buf, policy) {
            Head::Incomplete => {}
            head => return Ok((buf, head)),
        }
    }
}

/// Connects to the server, sends it what the client sent so far, then
/// pipes both ways until either side closes.
fn forward(client: TcpStream, server: SocketAddr, head: &[u8]) -> io::Result<()> {
    let mut upstream = TcpStream::connect_timeout(&server, HEAD_TIMEOUT)?;
    client.set_read_timeout(None)?;
    let _ = client.set_nodelay(true);
    let _ = upstream.set_nodelay(true);
    upstream.write_all(head)?;
    let (mut c_read, mut u_write) = (client.try_clone()?, upstream.try_clone()?);
    let up = thread::Builder::new()
        .name("view-pipe".into())
        .spawn(move || {
            let _ = io::copy(&mut c_read, &mut u_write);
            close(&c_read, &u_write);
        })?;
    let (mut c_write, mut u_read) = (client, upstream);
    let _ = io::copy(&mut u_read, &mut c_write);
    close(&c_write, &u_read);
    let _ = up.join();
    Ok(())
}

/// Ends both directions of both sockets, so the other copy ends too.
fn close(a: &TcpStream, b: &TcpStream) {
    let _ = a.shutdown(Shutdown::Both);
    let _ = b.shutdown(Shutdown::Both);
}

#[cfg(test)]
mod tests;
