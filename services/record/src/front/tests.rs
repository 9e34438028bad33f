use super::*;

use proptest::prelude::*;

fn request(extra: &str) -> Vec<u8> {
    format!(
        "GET / HTTP/1.1\r\nHost: 127.0.0.1:8765\r\nUpgrade: websocket\r\n\
         Connection: Upgrade\r\nSec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\n\
         Sec-WebSocket-Version: 13\r\nSec-WebSocket-Protocol: foxglove.sdk.v1\r\n{extra}\r\n"
    )
    .into_bytes()
}

fn refusal(head: Head) -> Refusal {
    match head {
        Head::Refuse(r) => r,
        other => panic!("not refused: {other:?}"),
    }
}

#[test]
fn a_handshake_without_origin_is_forwarded() {
    let p = OriginPolicy::default();
    assert_eq!(inspect(&request(""), &p), Head::Forward(Decision::NoOrigin));
}

#[test]
fn a_localhost_page_is_forwarded_whatever_the_header_name_case() {
    let p = OriginPolicy::default();
    let h = inspect(&request("oRiGiN: http://localhost:3000\r\n"), &p);
    assert!(matches!(h, Head::Forward(Decision::Local(_))), "{h:?}");
}

#[test]
fn another_origin_is_refused_naming_it_and_the_flag() {
    let p = OriginPolicy::default();
    let r = refusal(inspect(&request("Origin: http://evil.example\r\n"), &p));
    assert_eq!(r.status, 403);
    assert!(
        r.reason.contains("http://evil.example") && r.reason.contains("--allow-origin"),
        "{}",
        r.reason
    );
    let resp = String::from_utf8(r.response()).unwrap();
    assert!(resp.starts_with("HTTP/1.1 403 Forbidden\r\n"), "{resp}");
    let (head, body) = resp.split_once("\r\n\r\n").unwrap();
    assert!(
        head.contains(&format!("Content-Length: {}", body.len())),
        "{resp}"
    );
}

#[test]
fn a_path_trick_is_refused_as_malformed() {
    let p = OriginPolicy::default();
    let r = refusal(inspect(
        &request("Origin: http://evil.example/localhost\r\n"),
        &p,
    ));
    assert_eq!(r.status, 403);
    assert!(r.reason.contains("no path"), "{}", r.reason);
}

#[test]
fn several_origin_headers_are_refused() {
    let p = OriginPolicy::default();
    let two = "Origin: http://localhost\r\nOrigin: http://evil.example\r\n";
    assert_eq!(refusal(inspect(&request(two), &p)).status, 403);
}

#[test]
fn a_head_in_pieces_is_read_until_complete() {
    let p = OriginPolicy::default();
    let full = request("");
    for cut in [0, 1, 10, full.len() - 1] {
        assert_eq!(inspect(&full[..cut], &p), Head::Incomplete, "cut at {cut}");
    }
    // What follows the head (a first frame, pipelined) changes nothing.
    let mut more = full.clone();
    more.extend_from_slice(&[0x81, 0x80, 1, 2, 3, 4]);
    assert_eq!(inspect(&more, &p), Head::Forward(Decision::NoOrigin));
}

#[test]
fn oversized_heads_and_too_many_headers_are_refused() {
    let p = OriginPolicy::default();
    let mut big = b"GET / HTTP/1.1\r\nX: ".to_vec();
    big.resize(HEAD_LIMIT, b'a');
    assert_eq!(refusal(inspect(&big, &p)).status, 431);
    let many: String = (0..MAX_HEADERS + 1)
        .map(|i| format!("X-{i}: y\r\n"))
        .collect();
    assert_eq!(refusal(inspect(&request(&many), &p)).status, 431);
}

#[test]
fn garbage_is_a_bad_request() {
    let p = OriginPolicy::default();
    assert_eq!(
        refusal(inspect(b"\x16\x03\x01\x02\x00\x01\x00", &p)).status,
        400
    );
    assert_eq!(
        refusal(inspect(b"GET / HTTP/1.1\r\nOri gin: x\r\n\r\n", &p)).status,
        400
    );
}

proptest! {
    #[test]
    fn inspect_never_panics(bytes in proptest::collection::vec(any::<u8>(), 0..2048)) {
        let _ = inspect(&bytes, &OriginPolicy::default());
    }

    #[test]
    fn inspect_never_panics_on_odd_origins(origin in "[ -~]{0,80}") {
        let head = request(&format!("Origin: {origin}\r\n"));
        let _ = inspect(&head, &OriginPolicy::default());
    }
}
