//! `vtm-view`'s front door, on the real binary with no pipeline running
//! (each test in a namespace of its own, the view on an ephemeral port): a
//! WebSocket handshake from a web page of another origin is refused (HTTP
//! 403, nothing of the server's sent, the log names the origin and the
//! flag), tricks on localhost too; one with no Origin, or from a localhost
//! page, or from an origin given with `--allow-origin`, is served (101,
//! subprotocol `foxglove.sdk.v1`, the `serverInfo` message first); an npm
//! `@foxglove/ws-protocol` client's `foxglove.websocket.v1` gets 400; and a
//! `--host` that is not this machine's is refused without `--expose`.
//!
//! Every wait is bounded: the view's first line within 60 s, each socket
//! read within 10 s, the exit within 30 s.

use std::io::{BufRead, BufReader, Read, Write};
use std::net::TcpStream;
use std::process::{Child, Command, Stdio};
use std::sync::mpsc;
use std::thread::JoinHandle;
use std::time::Duration;

use tungstenite::client::IntoClientRequest;
use tungstenite::http::HeaderValue;
use tungstenite::Message;

mod common;

const IO_TIMEOUT: Duration = Duration::from_secs(10);

/// A running `vtm-view`, killed when dropped.
struct View {
    child: Child,
    port: u16,
    err: Option<JoinHandle<String>>,
}

fn command(tag: &str, args: &[&str]) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_vtm-view"));
    c.args(args)
        .env("VTM_NS", format!("vtmview{tag}{}", std::process::id()))
        .env("VTM_LOG", "warn")
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    c
}

/// Starts `vtm-view --port 0 ARGS` and reads the port from its first line.
fn start(tag: &str, args: &[&str]) -> View {
    let mut all = vec!["--port", "0"];
    all.extend_from_slice(args);
    let mut child = command(tag, &all).spawn().expect("start vtm-view");
    let mut stderr = child.stderr.take().unwrap();
    let err = std::thread::spawn(move || {
        let mut s = String::new();
        let _ = stderr.read_to_string(&mut s);
        s
    });
    let stdout = child.stdout.take().unwrap();
    let (tx, rx) = mpsc::channel();
    std::thread::spawn(move || {
        for line in BufReader::new(stdout).lines().map_while(Result::ok) {
            let _ = tx.send(line);
        }
    });
    let mut view = View {
        child,
        port: 0,
        err: Some(err),
    };
    let Ok(line) = rx.recv_timeout(Duration::from_secs(60)) else {
        panic!("vtm-view printed no address: {}", view.stop());
    };
    view.port = line
        .rsplit_once(':')
        .and_then(|(_, p)| p.parse().ok())
        .unwrap_or_else(|| panic!("no port in {line:?}"));
    assert!(line.contains("ws://127.0.0.1:"), "{line}");
    view
}

impl View {
    /// Kills the view; what it logged.
    fn stop(&mut self) -> String {
        let _ = self.child.kill();
        let _ = self.child.wait();
        self.err
            .take()
            .map(|e| e.join().unwrap_or_default())
            .unwrap_or_default()
    }
}

impl Drop for View {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn connect(port: u16) -> TcpStream {
    let s = TcpStream::connect(("127.0.0.1", port)).expect("connect to vtm-view");
    s.set_read_timeout(Some(IO_TIMEOUT)).unwrap();
    s.set_write_timeout(Some(IO_TIMEOUT)).unwrap();
    s
}

/// A handshake by hand: everything the view sends back until it closes.
fn raw_handshake(port: u16, origin: Option<&str>, protocol: &str) -> String {
    let mut s = connect(port);
    let origin = origin.map_or(String::new(), |o| format!("Origin: {o}\r\n"));
    let req = format!(
        "GET / HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nUpgrade: websocket\r\n\
         Connection: Upgrade\r\nSec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\n\
         Sec-WebSocket-Version: 13\r\nSec-WebSocket-Protocol: {protocol}\r\n{origin}\r\n"
    );
    s.write_all(req.as_bytes()).unwrap();
    let mut out = Vec::new();
    s.read_to_end(&mut out)
        .unwrap_or_else(|e| panic!("the view did not close after answering {origin:?}: {e}"));
    String::from_utf8_lossy(&out).into_owned()
}

/// A WebSocket client's handshake offering `foxglove.sdk.v1`: the
/// negotiated subprotocol and the first message (text), or the failure.
fn served(port: u16, origin: Option<&str>) -> Result<(String, String), String> {
    let mut req = format!("ws://127.0.0.1:{port}/")
        .into_client_request()
        .unwrap();
    let h = req.headers_mut();
    h.insert(
        "Sec-WebSocket-Protocol",
        HeaderValue::from_static("foxglove.sdk.v1"),
    );
    if let Some(o) = origin {
        h.insert("Origin", HeaderValue::from_str(o).unwrap());
    }
    let (mut ws, resp) = tungstenite::client(req, connect(port)).map_err(|e| match e {
        tungstenite::HandshakeError::Failure(e) => format!("{origin:?}: {e}"),
        tungstenite::HandshakeError::Interrupted(_) => format!("{origin:?}: interrupted"),
    })?;
    assert_eq!(resp.status(), 101, "{origin:?}");
    let proto = resp
        .headers()
        .get("sec-websocket-protocol")
        .and_then(|v| v.to_str().ok())
        .unwrap_or("")
        .to_string();
    let first = match ws.read() {
        Ok(Message::Text(t)) => t.to_string(),
        other => panic!("{origin:?}: first message {other:?}"),
    };
    let _ = ws.close(None);
    Ok((proto, first))
}

fn assert_served(port: u16, origin: Option<&str>) {
    let (proto, first) = served(port, origin).unwrap_or_else(|e| panic!("not served: {e}"));
    assert_eq!(proto, "foxglove.sdk.v1", "{origin:?}");
    let v: serde_json::Value = serde_json::from_str(&first).unwrap();
    assert_eq!(v["op"], "serverInfo", "{origin:?}: {first}");
    assert_eq!(v["name"], "vtm", "{origin:?}: {first}");
}

fn assert_refused(port: u16, origin: &str) -> String {
    let answer = raw_handshake(port, Some(origin), "foxglove.sdk.v1");
    assert!(
        answer.starts_with("HTTP/1.1 403 "),
        "{origin}: not refused: {answer}"
    );
    assert!(!answer.contains("serverInfo"), "{origin}: {answer}");
    answer
}

#[test]
fn a_page_of_another_origin_is_refused() {
    let mut view = start("evil", &[]);
    let answer = assert_refused(view.port, "http://evil.example");
    assert!(
        answer.contains("--allow-origin http://evil.example"),
        "{answer}"
    );
    for trick in [
        "http://localhost.evil.example",
        "http://evil.example/localhost",
        "http://localhost@evil.example",
        "null",
    ] {
        assert_refused(view.port, trick);
    }
    // Still serving after the refusals.
    assert_served(view.port, None);
    let log = view.stop();
    assert!(
        log.contains("origin http://evil.example is not allowed")
            && log.contains("--allow-origin http://evil.example"),
        "{log}"
    );
}

#[test]
fn no_origin_and_localhost_pages_are_served() {
    let view = start("local", &[]);
    assert_served(view.port, None);
    assert_served(view.port, Some("http://localhost:3000"));
    assert_served(view.port, Some("http://127.0.0.1:8080"));
    assert_served(view.port, Some("https://app.foxglove.dev"));
    // The npm @foxglove/ws-protocol clients' subprotocol is not spoken.
    let answer = raw_handshake(view.port, None, "foxglove.websocket.v1");
    assert!(answer.starts_with("HTTP/1.1 400 "), "{answer}");
}

#[test]
fn allow_origin_serves_exactly_the_origin_given() {
    let view = start(
        "allow",
        &[
            "--allow-origin",
            "http://evil.example",
            "--allow-origin",
            "https://lab.example:8443/",
        ],
    );
    assert_served(view.port, Some("http://evil.example"));
    assert_served(view.port, Some("https://lab.example:8443"));
    assert_refused(view.port, "http://evil.example:8080");
    assert_refused(view.port, "https://lab.example");
}

/// Runs `vtm-view ARGS` to its exit (at most 30 s).
fn run_to_exit(tag: &str, args: &[&str]) -> std::process::Output {
    common::run_bounded(&mut command(tag, args), Duration::from_secs(30), "vtm-view")
}

#[test]
fn a_host_beyond_this_machine_needs_expose() {
    let out = run_to_exit("expose", &["--host", "0.0.0.0", "--port", "0"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "{}: {err}", out.status);
    assert!(
        err.contains("--host 0.0.0.0")
            && err.contains("--expose")
            && err.contains("no authentication"),
        "{err}"
    );
    assert!(
        out.stdout.is_empty(),
        "it served: {}",
        String::from_utf8_lossy(&out.stdout)
    );
}

#[test]
fn a_bad_allow_origin_is_refused_with_the_reason() {
    let out = run_to_exit("badorigin", &["--allow-origin", "http://evil.example/page"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "{err}");
    assert!(
        err.contains("--allow-origin") && err.contains("no path"),
        "{err}"
    );
}
