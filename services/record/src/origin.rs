//! Pure: who may open the live view. A browser sends the page's origin with
//! every WebSocket handshake (`Origin: scheme://host[:port]`); any page in
//! a browser on this machine could otherwise connect to the view on
//! 127.0.0.1 and watch the camera. [`decide`] says whether a handshake's
//! `Origin` header is allowed: none at all (Foxglove desktop and other
//! non-browser clients send none), the Foxglove web app
//! (`https://app.foxglove.dev`), pages served from this machine
//! (`localhost`, `127.0.0.1`, `[::1]`, any port, http or https), and the
//! origins given with `--allow-origin`. Matching is exact on scheme, host
//! and port, after the normalisation browsers apply themselves (lower case,
//! default port omitted): a path, user name, query or anything else in the
//! header makes it malformed, and malformed is refused.
//!
//! [`loopback_host`] says whether a `--host` to bind is this machine only.

use std::fmt;
use std::net::{IpAddr, Ipv6Addr};
use std::str::FromStr;

use thiserror::Error;

/// The Foxglove web app's origin, allowed by default.
pub const FOXGLOVE_APP: &str = "https://app.foxglove.dev";

/// The hosts of pages served from this machine, allowed on any port.
const LOCAL_HOSTS: [&str; 3] = ["localhost", "127.0.0.1", "[::1]"];

/// The scheme of an origin: only web pages' (`http`, `https`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Scheme {
    Http,
    Https,
}

impl Scheme {
    fn default_port(self) -> u16 {
        match self {
            Scheme::Http => 80,
            Scheme::Https => 443,
        }
    }

    fn as_str(self) -> &'static str {
        match self {
            Scheme::Http => "http",
            Scheme::Https => "https",
        }
    }
}

/// A web origin, normalised: the host in lower case (an IPv6 literal in its
/// canonical form, in brackets), the port explicit.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Origin {
    scheme: Scheme,
    host: String,
    port: u16,
}

/// Why a string is not an origin.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum OriginError {
    #[error("{0:?} is not an origin: it is not ASCII text")]
    NotAscii(String),
    #[error(
        "{0:?} is not an origin: expected http:// or https:// then a host (scheme://host[:port])"
    )]
    Scheme(String),
    #[error("{0:?} is not an origin: only scheme://host[:port], no path, user, query or fragment")]
    Extra(String),
    #[error("{0:?} is not an origin: the host is empty or not a host name or IP address")]
    Host(String),
    #[error("{0:?} is not an origin: the port is not a number from 1 to 65535")]
    Port(String),
}

impl Origin {
    /// Parses an `Origin` header's value (`scheme://host[:port]`) strictly:
    /// nothing else may follow the port, not even a `/`.
    pub fn parse_header(text: &str) -> Result<Origin, OriginError> {
        let err = |f: fn(String) -> OriginError| f(shorten(text));
        if !text.is_ascii() {
            return Err(err(OriginError::NotAscii));
        }
        let lower = text.to_ascii_lowercase();
        let (scheme, authority) = match lower.split_once("://") {
            Some(("http", rest)) => (Scheme::Http, rest),
            Some(("https", rest)) => (Scheme::Https, rest),
            _ => return Err(err(OriginError::Scheme)),
        };
        if authority.contains(['/', '?', '#', '@', '\\']) {
            return Err(err(OriginError::Extra));
        }
        let (host, port) = split_host_port(authority).ok_or_else(|| err(OriginError::Host))?;
        let host = normal_host(host).ok_or_else(|| err(OriginError::Host))?;
        let port = match port {
            None => scheme.default_port(),
            Some(p) => parse_port(p).ok_or_else(|| err(OriginError::Port))?,
        };
        Ok(Origin { scheme, host, port })
    }

    /// Whether this is a page served from this machine (any port).
    fn is_local(&self) -> bool {
        LOCAL_HOSTS.contains(&self.host.as_str())
    }
}

/// `--allow-origin`'s value: an origin as [`Origin::parse_header`] reads
/// it, one trailing `/` (as a pasted URL has) forgiven.
impl FromStr for Origin {
    type Err = OriginError;

    fn from_str(s: &str) -> Result<Origin, OriginError> {
        Origin::parse_header(s).or_else(|e| {
            let bare = s.strip_suffix('/').ok_or_else(|| e.clone())?;
            Origin::parse_header(bare).map_err(|_| e)
        })
    }
}

/// As browsers write it: the default port omitted.
impl fmt::Display for Origin {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}://{}", self.scheme.as_str(), self.host)?;
        if self.port != self.scheme.default_port() {
            write!(f, ":{}", self.port)?;
        }
        Ok(())
    }
}

/// At most 100 characters of `text`, for messages and the log.
fn shorten(text: &str) -> String {
    match text.char_indices().nth(100) {
        Some((i, _)) => format!("{}...", &text[..i]),
        None => text.to_string(),
    }
}

/// `host[:port]` or `[v6]:port`, the port's text if any.
fn split_host_port(authority: &str) -> Option<(&str, Option<&str>)> {
    if authority.starts_with('[') {
        let end = authority.find(']')?;
        let (host, rest) = authority.split_at(end + 1);
        match rest {
            "" => Some((host, None)),
            _ => Some((host, Some(rest.strip_prefix(':')?))),
        }
    } else {
        match authority.split_once(':') {
            Some((host, port)) => Some((host, Some(port))),
            None => Some((authority, None)),
        }
    }
}

/// A lower-case host name of non-empty dot-separated labels of letters,
/// digits and `-`; or an IPv6 literal in brackets, made canonical.
fn normal_host(host: &str) -> Option<String> {
    if let Some(v6) = host.strip_prefix('[').and_then(|h| h.strip_suffix(']')) {
        let ip: Ipv6Addr = v6.parse().ok()?;
        return Some(format!("[{ip}]"));
    }
    let label_ok =
        |l: &str| !l.is_empty() && l.bytes().all(|b| b.is_ascii_alphanumeric() || b == b'-');
    host.split('.').all(label_ok).then(|| host.to_string())
}

/// Digits only (no sign, no space), 1 to 65535.
fn parse_port(text: &str) -> Option<u16> {
    if text.is_empty() || text.len() > 5 || !text.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    text.parse().ok().filter(|&p| p != 0)
}

/// The origins allowed besides the defaults (`--allow-origin`).
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct OriginPolicy {
    extra: Vec<Origin>,
}

impl OriginPolicy {
    pub fn new(extra: Vec<Origin>) -> OriginPolicy {
        OriginPolicy { extra }
    }
}

/// What [`decide`] made of a handshake's `Origin` header.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Decision {
    /// No `Origin` header: not a browser page (Foxglove desktop, scripts).
    NoOrigin,
    /// A page served from this machine.
    Local(Origin),
    /// The Foxglove web app.
    FoxgloveApp,
    /// One of the origins given with `--allow-origin`.
    Listed(Origin),
    /// Refused: a well-formed origin not in the list (`--allow-origin` it).
    NotAllowed(Origin),
    /// Refused: the header is no origin (`null`, a path, garbage).
    Malformed(OriginError),
}

impl Decision {
    pub fn allowed(&self) -> bool {
        !matches!(self, Decision::NotAllowed(_) | Decision::Malformed(_))
    }
}

/// Whether a handshake with this `Origin` header value (`None`: no header)
/// may open the view.
pub fn decide(policy: &OriginPolicy, header: Option<&[u8]>) -> Decision {
    let Some(raw) = header else {
        return Decision::NoOrigin;
    };
    let text = String::from_utf8_lossy(raw);
    let origin = match Origin::parse_header(text.trim_matches([' ', '\t'])) {
        Ok(o) => o,
        Err(e) => return Decision::Malformed(e),
    };
    if origin.is_local() {
        Decision::Local(origin)
    } else if Ok(&origin) == Origin::parse_header(FOXGLOVE_APP).as_ref() {
        Decision::FoxgloveApp
    } else if policy.extra.contains(&origin) {
        Decision::Listed(origin)
    } else {
        Decision::NotAllowed(origin)
    }
}

/// Whether `--host` binds this machine only: `localhost`, 127.0.0.0/8 or
/// `::1` (bracketed or not; also as an IPv4-mapped address).
pub fn loopback_host(host: &str) -> bool {
    if host.eq_ignore_ascii_case("localhost") {
        return true;
    }
    let bare = host
        .strip_prefix('[')
        .and_then(|h| h.strip_suffix(']'))
        .unwrap_or(host);
    bare.parse::<IpAddr>()
        .is_ok_and(|ip| ip.to_canonical().is_loopback())
}

#[cfg(test)]
mod tests;
