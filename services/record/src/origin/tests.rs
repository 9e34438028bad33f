use super::*;

fn decide_str(policy: &OriginPolicy, header: &str) -> Decision {
    decide(policy, Some(header.as_bytes()))
}

fn allowed(policy: &OriginPolicy, header: &str) -> bool {
    decide_str(policy, header).allowed()
}

fn listed(origins: &[&str]) -> OriginPolicy {
    OriginPolicy::new(origins.iter().map(|o| o.parse().unwrap()).collect())
}

#[test]
fn no_origin_header_is_served() {
    assert_eq!(decide(&OriginPolicy::default(), None), Decision::NoOrigin);
}

#[test]
fn localhost_pages_on_any_port_and_scheme_are_served() {
    let p = OriginPolicy::default();
    for o in [
        "http://localhost",
        "http://localhost:3000",
        "https://localhost:8443",
        "http://127.0.0.1",
        "http://127.0.0.1:8080",
        "https://127.0.0.1",
        "http://[::1]",
        "http://[::1]:3000",
        "https://[::1]:1",
        // Browsers write origins in lower case; a hand-made header may not.
        "HTTP://LocalHost:3000",
        "http://[0:0:0:0:0:0:0:1]:3000",
    ] {
        assert!(
            matches!(decide_str(&p, o), Decision::Local(_)),
            "{o}: {:?}",
            decide_str(&p, o)
        );
    }
}

#[test]
fn the_foxglove_web_app_is_served_and_only_it() {
    let p = OriginPolicy::default();
    assert_eq!(
        decide_str(&p, "https://app.foxglove.dev"),
        Decision::FoxgloveApp
    );
    assert_eq!(
        decide_str(&p, "https://app.foxglove.dev:443"),
        Decision::FoxgloveApp
    );
    for o in [
        "http://app.foxglove.dev",
        "https://app.foxglove.dev:8443",
        "https://app.foxglove.dev.evil.example",
        "https://evil.foxglove.dev.example",
        "https://docs.foxglove.dev",
        "https://foxglove.dev",
        "https://xapp.foxglove.dev",
    ] {
        assert!(!allowed(&p, o), "{o} allowed");
    }
}

#[test]
fn other_origins_are_refused_by_name() {
    let p = OriginPolicy::default();
    let d = decide_str(&p, "http://evil.example");
    assert_eq!(
        d,
        Decision::NotAllowed("http://evil.example".parse().unwrap())
    );
    assert!(!d.allowed());
    for o in [
        "http://localhost.evil.example",
        "http://127.0.0.1.evil.example",
        "http://evil-localhost",
        "http://localhostx:3000",
        "http://127.0.0.2",
        "http://127.1",
        "http://[::2]",
    ] {
        assert!(matches!(decide_str(&p, o), Decision::NotAllowed(_)), "{o}");
    }
}

#[test]
fn tricks_with_paths_users_and_odd_text_are_malformed() {
    let p = OriginPolicy::default();
    for o in [
        "http://evil.example/localhost",
        "http://evil.example/http://localhost",
        "http://localhost/",
        "http://localhost@evil.example",
        "http://evil.example@localhost",
        "http://localhost:3000@evil.example",
        "http://localhost?x",
        "http://localhost#x",
        "http://localhost\\evil.example",
        "http://localhost.",
        "http://localhost:",
        "http://localhost:+80",
        "http://localhost:0",
        "http://localhost:65536",
        "http://localhost:80:80",
        "http://[::1",
        "http://[::1]x",
        "http://[::1]:",
        "http://[evil.example]",
        "http://local host",
        "http://",
        "localhost",
        "//localhost",
        "null",
        "",
        "file://localhost",
        "ws://localhost",
        "chrome-extension://abc",
        "http://lоcalhost",
    ] {
        let d = decide_str(&p, o);
        assert!(matches!(d, Decision::Malformed(_)), "{o:?}: {d:?}");
    }
    // Bytes that are not UTF-8 at all.
    assert!(!decide(&p, Some(b"http://\xffocalhost")).allowed());
}

#[test]
fn allow_origin_adds_exactly_that_origin() {
    let p = listed(&["http://evil.example:8080", "https://viewer.lab/"]);
    assert!(matches!(
        decide_str(&p, "http://evil.example:8080"),
        Decision::Listed(_)
    ));
    assert!(allowed(&p, "https://viewer.lab"));
    assert!(allowed(&p, "https://VIEWER.lab:443"));
    for o in [
        "http://evil.example",
        "https://evil.example:8080",
        "http://evil.example:8081",
        "http://viewer.lab",
        "https://sub.viewer.lab",
        "https://viewer.lab.evil.example",
    ] {
        assert!(!allowed(&p, o), "{o} allowed");
    }
}

#[test]
fn allow_origin_refuses_what_is_no_origin_with_the_reason() {
    for (text, want) in [
        ("evil.example", "expected http:// or https://"),
        ("http://evil.example/page", "no path"),
        ("http://evil.example:99999", "the port"),
        ("http://", "the host"),
    ] {
        let e = text.parse::<Origin>().unwrap_err().to_string();
        assert!(e.contains(want) && e.contains(text), "{text}: {e}");
    }
}

#[test]
fn origins_print_as_browsers_write_them() {
    let o = |s: &str| s.parse::<Origin>().unwrap().to_string();
    assert_eq!(
        o("https://App.Foxglove.dev:443"),
        "https://app.foxglove.dev"
    );
    assert_eq!(o("http://localhost:3000"), "http://localhost:3000");
    assert_eq!(o("http://[0::1]:80"), "http://[::1]");
}

#[test]
fn loopback_hosts_are_this_machine_only() {
    for h in [
        "localhost",
        "LOCALHOST",
        "127.0.0.1",
        "127.1.2.3",
        "::1",
        "[::1]",
        "::ffff:127.0.0.1",
    ] {
        assert!(loopback_host(h), "{h}");
    }
    for h in [
        "0.0.0.0",
        "::",
        "192.168.1.10",
        "10.0.0.1",
        "128.0.0.1",
        "localhost.evil.example",
        "myhost",
        "",
        "127.0.0.1:80",
    ] {
        assert!(!loopback_host(h), "{h}");
    }
}
