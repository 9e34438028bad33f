//! TCM2 words and commands. Checksums of the literal words below were computed by hand
//! (XOR of the bytes between `$` and `*`) outside this crate.

use proptest::prelude::*;
use vtm_proto::tcm2::{
    format_nmea, format_standard, xor_checksum, OutputFormat, Tcm2Command, Tcm2CommandParser,
    Tcm2Event, Tcm2FaultKind, Tcm2Parser, Tcm2Reading, MAX_LINE,
};

const WORD: &str = "$C123.4P-1.2R0.5X12.34Y-5.60Z40.10T22.5*65\r\n";
const WORD_ERR: &str = "$C359.9P0.0R0.0X0.00Y0.00Z0.00T20.0E004*15\r\n";
const NMEA: &str = "$HCHDM,271.4,M*29\r\n";

fn reading() -> Tcm2Reading {
    Tcm2Reading {
        heading_deg: Some(123.4),
        pitch_deg: Some(-1.2),
        roll_deg: Some(0.5),
        bx_ut: Some(12.34),
        by_ut: Some(-5.6),
        bz_ut: Some(40.1),
        temp_c: Some(22.5),
        error: None,
    }
}

#[test]
fn golden_words_parse() {
    let mut p = Tcm2Parser::new();
    let evs = p.consume(format!("{WORD}{WORD_ERR}{NMEA}").as_bytes());
    assert_eq!(evs.len(), 3, "{evs:?}");
    assert_eq!(evs[0], Tcm2Event::Standard(reading()));
    let Tcm2Event::Standard(r) = &evs[1] else {
        panic!()
    };
    assert_eq!(r.error, Some(0x004));
    assert_eq!(r.heading_deg, Some(359.9));
    assert_eq!(evs[2], Tcm2Event::Nmea { heading_deg: 271.4 });
}

#[test]
fn golden_words_format() {
    assert_eq!(format_standard(&reading()), WORD);
    let mut r = Tcm2Reading {
        heading_deg: Some(359.9),
        pitch_deg: Some(0.0),
        roll_deg: Some(0.0),
        bx_ut: Some(0.0),
        by_ut: Some(0.0),
        bz_ut: Some(0.0),
        temp_c: Some(20.0),
        error: Some(4),
    };
    assert_eq!(format_standard(&r), WORD_ERR);
    r = Tcm2Reading {
        heading_deg: Some(45.0),
        ..Default::default()
    };
    assert_eq!(format_standard(&r), "$C45.0*5C\r\n");
    assert_eq!(xor_checksum(b"C045.0"), 0x6C);
    assert_eq!(format_nmea(271.4), NMEA);
}

#[test]
fn bad_checksum_and_truncation_are_faults() {
    let mut p = Tcm2Parser::new();
    let bad = WORD.replace("*65", "*66");
    let cut = &WORD[..20];
    let evs = p.consume(format!("{bad}{cut}{WORD}").as_bytes());
    assert!(matches!(
        evs[0],
        Tcm2Event::Fault {
            kind: Tcm2FaultKind::BadChecksum,
            ..
        }
    ));
    assert!(matches!(
        evs[1],
        Tcm2Event::Fault {
            kind: Tcm2FaultKind::Truncated,
            ..
        }
    ));
    assert_eq!(evs[2], Tcm2Event::Standard(reading()));
    assert_eq!(p.stats().bad_checksums, 1);
    assert_eq!(p.stats().truncated, 1);
    // No '*' at all and unknown field letters are malformed.
    let evs = p.consume(b"$C12.0\r\n$Q1.0*7E\r\n");
    assert!(evs.iter().all(|e| matches!(
        e,
        Tcm2Event::Fault {
            kind: Tcm2FaultKind::Malformed,
            ..
        }
    )));
}

#[test]
fn non_ascii_word_with_valid_checksum_is_malformed_not_a_panic() {
    // 'C', then the two-byte UTF-8 'é' (C3 A9): XOR = 43 ^ C3 ^ A9 = 29.
    let mut p = Tcm2Parser::new();
    let evs = p.consume(b"$C\xC3\xA9*29\r\n");
    assert!(
        matches!(
            evs[..],
            [Tcm2Event::Fault {
                kind: Tcm2FaultKind::Malformed,
                ..
            }]
        ),
        "{evs:?}"
    );
    let evs = p.consume(b"$\xC3\xA9*6A\r\n");
    assert!(
        matches!(
            evs[..],
            [Tcm2Event::Fault {
                kind: Tcm2FaultKind::Malformed,
                ..
            }]
        ),
        "{evs:?}"
    );
}

proptest! {
    #![proptest_config(ProptestConfig { cases: fuzz_cases(), ..ProptestConfig::default() })]

    /// Words whose checksum is right but whose body is arbitrary bytes.
    #[test]
    fn arbitrary_bodies_with_valid_checksums_never_panic(body in proptest::collection::vec(any::<u8>().prop_filter("no framing", |b| !matches!(b, b'$' | b'*' | b'\r' | b'\n')), 0..60)) {
        let mut w = vec![b'$'];
        w.extend_from_slice(&body);
        w.extend_from_slice(format!("*{:02X}\r\n", xor_checksum(&body)).as_bytes());
        let mut p = Tcm2Parser::new();
        let evs = p.consume(&w);
        prop_assert_eq!(evs.len(), 1);
    }
}

#[test]
fn replies_ok_and_error_codes() {
    let mut p = Tcm2Parser::new();
    let evs = p.consume(b":\r\n:E010\r\n::E040");
    assert_eq!(
        evs,
        vec![Tcm2Event::Ok, Tcm2Event::Error(0x010), Tcm2Event::Ok]
    );
    // A bare ':' followed directly by a word.
    let evs = p.consume(format!("\r\n:{WORD}").as_bytes());
    assert_eq!(evs[0], Tcm2Event::Error(0x040));
    assert_eq!(evs[1], Tcm2Event::Ok);
    assert_eq!(evs[2], Tcm2Event::Standard(reading()));
}

#[test]
fn overlong_line_is_bounded() {
    let mut p = Tcm2Parser::new();
    let mut junk = b"$C".to_vec();
    junk.extend(std::iter::repeat_n(b'1', 10_000));
    let evs = p.consume(&junk);
    assert!(p.buffered() <= MAX_LINE);
    assert!(matches!(
        evs[0],
        Tcm2Event::Fault {
            kind: Tcm2FaultKind::Overlong,
            ..
        }
    ));
    let evs = p.consume(format!("\r\n{WORD}").as_bytes());
    assert_eq!(evs.last(), Some(&Tcm2Event::Standard(reading())));
}

#[test]
fn commands_parse_and_print() {
    let mut cp = Tcm2CommandParser::new();
    // ARIA's direct driver init sequence.
    let got = cp.consume(b"h\rh\rsp=8\rsn=m\rsdo=n\rgo\r");
    let got: Vec<_> = got.into_iter().map(|r| r.unwrap()).collect();
    assert_eq!(got[0], Tcm2Command::Halt);
    assert_eq!(
        got[2],
        Tcm2Command::Set {
            key: "sp".into(),
            value: "8".into()
        }
    );
    assert_eq!(got[4], Tcm2Command::OutputFormat(OutputFormat::Nmea));
    assert_eq!(got[5], Tcm2Command::Go);
    let got = cp.consume(b"s?\r\nsdo=t\rec=d\ret=e\rxyz\rsdo=q\r");
    assert_eq!(got[0], Ok(Tcm2Command::Single));
    assert_eq!(
        got[1],
        Ok(Tcm2Command::OutputFormat(OutputFormat::Standard))
    );
    assert_eq!(
        got[2],
        Ok(Tcm2Command::EnableField {
            field: 'c',
            on: false
        })
    );
    assert_eq!(
        got[3],
        Ok(Tcm2Command::EnableField {
            field: 't',
            on: true
        })
    );
    assert!(got[4].is_err() && got[5].is_err());
    for c in [
        Tcm2Command::Go,
        Tcm2Command::Query('m'),
        Tcm2Command::EnableField {
            field: 'p',
            on: true,
        },
    ] {
        let mut out = Vec::new();
        c.encode(&mut out);
        assert_eq!(cp.consume(&out), vec![Ok(c)]);
    }
}

/// Cases per property: 256 by default (well under 2 s each); `VTM_FUZZ_CASES` raises it for
/// a longer, still bounded, fuzz run.
fn fuzz_cases() -> u32 {
    std::env::var("VTM_FUZZ_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(256)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: fuzz_cases(), ..ProptestConfig::default() })]

    #[test]
    fn arbitrary_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..2048)) {
        let mut p = Tcm2Parser::new();
        let _ = p.consume(&bytes);
        prop_assert!(p.buffered() <= MAX_LINE);
        let mut cp = Tcm2CommandParser::new();
        let _ = cp.consume(&bytes);
    }

    #[test]
    fn formatted_words_round_trip(h in 0.0f64..360.0, pitch in -90.0f64..90.0, t in -40.0f64..85.0, err in proptest::option::of(0u16..0x1000)) {
        let r = Tcm2Reading { heading_deg: Some(h), pitch_deg: Some(pitch), temp_c: Some(t), error: err, ..Default::default() };
        let w = format_standard(&r);
        let mut p = Tcm2Parser::new();
        let evs = p.consume(w.as_bytes());
        prop_assert_eq!(evs.len(), 1);
        let Tcm2Event::Standard(got) = &evs[0] else { panic!("{:?}", evs) };
        prop_assert!((got.heading_deg.unwrap() - h).abs() <= 0.05 + 1e-9);
        prop_assert!((got.pitch_deg.unwrap() - pitch).abs() <= 0.05 + 1e-9);
        prop_assert_eq!(got.error, err);
    }

    #[test]
    fn word_in_garbage_is_found(pre in proptest::collection::vec(any::<u8>(), 0..200)) {
        let mut bytes = pre;
        bytes.extend_from_slice(b"\r\n");
        bytes.extend_from_slice(WORD.as_bytes());
        let mut p = Tcm2Parser::new();
        let evs = p.consume(&bytes);
        prop_assert_eq!(evs.last(), Some(&Tcm2Event::Standard(reading())));
    }
}
