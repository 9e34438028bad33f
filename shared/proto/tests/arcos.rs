//! ARCOS codec against the worked examples of the reference (`docs/wire/p3at-arcos-tcm2.md`), plus
//! garbage, bit flips and arbitrary bytes.

use proptest::prelude::*;
use vtm_proto::arcos::{
    checksum, decode_command, encode, frame, wrap_delta, ArcosDecoder, ArcosEvent, Command,
    FaultKind, RawPacket, RobotIdentity, ServerPacket, Sip, SipTail, Tcm2Packet,
};

/// The worked examples table of the reference, verbatim.
const GOLDEN: &[(&str, &[u8])] = &[
    ("SYNC0", &[0xFA, 0xFB, 0x03, 0x00, 0x00, 0x00]),
    ("SYNC1", &[0xFA, 0xFB, 0x03, 0x01, 0x00, 0x01]),
    ("SYNC2", &[0xFA, 0xFB, 0x03, 0x02, 0x00, 0x02]),
    ("OPEN", &[0xFA, 0xFB, 0x03, 0x01, 0x00, 0x01]),
    (
        "ENABLE 1",
        &[0xFA, 0xFB, 0x06, 0x04, 0x3B, 0x01, 0x00, 0x05, 0x3B],
    ),
    (
        "VEL -200",
        &[0xFA, 0xFB, 0x06, 0x0B, 0x1B, 0xC8, 0x00, 0xD3, 0x1B],
    ),
    (
        "RVEL -15",
        &[0xFA, 0xFB, 0x06, 0x15, 0x1B, 0x0F, 0x00, 0x24, 0x1B],
    ),
    ("SETO", &[0xFA, 0xFB, 0x03, 0x07, 0x00, 0x07]),
    ("E-STOP", &[0xFA, 0xFB, 0x03, 0x37, 0x00, 0x37]),
];

/// The AMRISim SYNC2 echo capture from the reference.
fn amrisim_sync2() -> Vec<u8> {
    let mut v = vec![0xFA, 0xFB, 0x1B, 0x02];
    v.extend_from_slice(b"AMRISim\0Pioneer\0p3at-sh\0");
    v.extend_from_slice(&[0x5B, 0x4F]);
    v
}

fn golden_command(name: &str) -> Command {
    match name {
        "SYNC0" => Command::Sync0,
        "SYNC1" => Command::Sync1,
        "SYNC2" => Command::Sync2,
        "OPEN" => Command::Open,
        "ENABLE 1" => Command::Enable(true),
        "VEL -200" => Command::Vel(-200),
        "RVEL -15" => Command::RVel(-15),
        "SETO" => Command::SetO,
        "E-STOP" => Command::EStop,
        _ => unreachable!(),
    }
}

#[test]
fn golden_commands_encode_to_reference_bytes() {
    for (name, bytes) in GOLDEN {
        let mut out = Vec::new();
        encode(&golden_command(name), &mut out);
        assert_eq!(&out[..], *bytes, "{name}");
    }
}

#[test]
fn golden_commands_decode_from_reference_bytes() {
    for (name, bytes) in GOLDEN {
        let mut dec = ArcosDecoder::new();
        let evs: Vec<_> = dec.consume(bytes).collect();
        assert_eq!(evs.len(), 1, "{name}: {evs:?}");
        let ArcosEvent::Packet(p) = &evs[0] else {
            panic!("{name}: {evs:?}")
        };
        let cmd = decode_command(p.payload()).unwrap();
        let want = golden_command(name);
        // The wire cannot tell SYNCn from PULSE/OPEN/CLOSE: compare code and sync step.
        assert_eq!(cmd.code(), want.code(), "{name}");
        assert_eq!(cmd.arg(), want.arg(), "{name}");
        assert_eq!(cmd.sync_index(), want.sync_index(), "{name}");
    }
}

#[test]
fn checksum_matches_reference_examples() {
    // Each example's last two bytes are the big-endian checksum of bytes 3..len-2.
    for (name, bytes) in GOLDEN {
        let n = bytes.len();
        let ck = u16::from_be_bytes([bytes[n - 2], bytes[n - 1]]);
        assert_eq!(checksum(&bytes[3..n - 2]), ck, "{name}");
    }
    let cap = amrisim_sync2();
    let n = cap.len();
    assert_eq!(checksum(&cap[3..n - 2]), 0x5B4F);
}

#[test]
fn amrisim_sync2_capture_parses_and_round_trips() {
    let cap = amrisim_sync2();
    let mut dec = ArcosDecoder::new();
    let evs: Vec<_> = dec.consume(&cap).collect();
    let [ArcosEvent::Packet(p)] = &evs[..] else {
        panic!("{evs:?}")
    };
    let ServerPacket::Sync2(id) = ServerPacket::parse(p) else {
        panic!()
    };
    assert_eq!(id.name, "AMRISim");
    assert_eq!(id.class, "Pioneer");
    assert_eq!(id.subclass, "p3at-sh");
    let mut out = Vec::new();
    frame(&id.sync2_payload(), &mut out).unwrap();
    assert_eq!(out, cap);
}

#[test]
fn byte_by_byte_feeding_finds_every_packet() {
    let mut all = Vec::new();
    for (_, b) in GOLDEN {
        all.extend_from_slice(b);
    }
    all.extend_from_slice(&amrisim_sync2());
    let mut dec = ArcosDecoder::new();
    let mut n = 0;
    for b in &all {
        for ev in dec.consume(std::slice::from_ref(b)) {
            assert!(matches!(ev, ArcosEvent::Packet(_)), "{ev:?}");
            n += 1;
        }
    }
    assert_eq!(n, GOLDEN.len() + 1);
    assert_eq!(dec.stats().garbage_bytes, 0);
}

#[test]
fn int_arguments_sign_and_magnitude() {
    for v in [0i16, 1, -1, 255, -256, 32767, -32768] {
        let mut out = Vec::new();
        encode(&Command::Vel(v), &mut out);
        let want_type = if v < 0 { 0x1B } else { 0x3B };
        assert_eq!(out[4], want_type);
        assert_eq!(u16::from_le_bytes([out[5], out[6]]), v.unsigned_abs());
        assert_eq!(
            decode_command(&out[3..out.len() - 2]).unwrap(),
            Command::Vel(v)
        );
    }
    // VEL2: high byte left, low byte right, as one positive int.
    let mut out = Vec::new();
    encode(&Command::Vel2(-5, 10), &mut out);
    assert_eq!(&out[3..7], &[32, 0x3B, 10, 0xFB]);
    assert_eq!(decode_command(&out[3..7]).unwrap(), Command::Vel2(-5, 10));
}

#[test]
fn string_arguments_standard_and_soar_variant() {
    // Standard: 0x2B, length, bytes.
    let mut out = Vec::new();
    encode(&Command::Say(vec![1, 20, 60]), &mut out);
    assert_eq!(&out[3..9], &[15, 0x2B, 3, 1, 20, 60]);
    assert_eq!(
        decode_command(&out[3..out.len() - 2]).unwrap(),
        Command::Say(vec![1, 20, 60])
    );
    // soar: 0x2B, bytes, NUL — no length byte.
    assert_eq!(
        decode_command(&[3, 0x2B, 1, 2, 3, 0]).unwrap(),
        Command::Polling(vec![1, 2, 3])
    );
    // Unknown argument type is a typed error, not a panic.
    assert!(decode_command(&[11, 0x4B, 1, 0]).is_err());
    assert!(decode_command(&[]).is_err());
    assert!(decode_command(&[11]).is_err()); // VEL without argument
}

fn sample_sip() -> Sip {
    Sip {
        moving: true,
        x_raw: 0x7FF0,
        y_raw: 12,
        th_raw: -1024,
        left_vel: 300,
        right_vel: -300,
        battery: 130,
        stall_bumpers: 0x0103,
        control: 55,
        flags: 0x0003,
        compass: 45,
        sonars: vec![(0, 5000), (3, 812)],
        tail: SipTail {
            grip_state: Some(0),
            anport: Some(1),
            analog: Some(2),
            digin: Some(3),
            digout: Some(4),
            battery_x10: Some(1301),
            charge_state: Some(0),
            rot_vel: Some(-1500),
            fault_flags: None,
            lat_vel: None,
            temp: None,
            soc: None,
        },
    }
}

#[test]
fn sip_layout_matches_reference_offsets() {
    let s = sample_sip();
    let mut out = Vec::new();
    s.encode(&mut out);
    // Offsets count FA as 0.
    assert_eq!(out[3], 0x33);
    assert_eq!(u16::from_le_bytes([out[4], out[5]]), 0x7FF0);
    assert_eq!(u16::from_le_bytes([out[6], out[7]]), 12);
    assert_eq!(i16::from_le_bytes([out[8], out[9]]), -1024);
    assert_eq!(i16::from_le_bytes([out[10], out[11]]), 300);
    assert_eq!(i16::from_le_bytes([out[12], out[13]]), -300);
    assert_eq!(out[14], 130);
    assert_eq!(u16::from_le_bytes([out[15], out[16]]), 0x0103);
    assert_eq!(i16::from_le_bytes([out[17], out[18]]), 55);
    assert_eq!(u16::from_le_bytes([out[19], out[20]]), 3);
    assert_eq!(out[21], 45);
    assert_eq!(out[22], 2);
    assert_eq!(&out[23..26], &[0, 0x88, 0x13]);
    assert!(s.motors_on() && s.left_stall() && s.right_stall());
    assert_eq!(s.bumpers(), (1, 0));
    let mut dec = ArcosDecoder::new();
    let evs: Vec<_> = dec.consume(&out).collect();
    let [ArcosEvent::Packet(p)] = &evs[..] else {
        panic!()
    };
    assert_eq!(ServerPacket::parse(p), ServerPacket::Sip(s));
}

#[test]
fn sip_without_tail_and_cut_tail_fields() {
    let mut s = sample_sip();
    s.tail = SipTail::default();
    let p = s.payload();
    assert_eq!(p.len(), 20 + 2 * 3); // type..SONAR_COUNT (20 bytes) + 2 sonars
    assert_eq!(Sip::parse(&p).unwrap(), s);
    // A half u16 at the end is ignored, not an error.
    let mut p2 = sample_sip().payload();
    p2.push(7);
    assert_eq!(Sip::parse(&p2).unwrap().tail.fault_flags, None);
    // Missing mandatory field is a typed error.
    assert!(Sip::parse(&p[..10]).is_err());
    assert!(Sip::parse(&[0x20, 1, 2]).is_err());
}

#[test]
fn tcm2_packet_round_trip() {
    let t = Tcm2Packet {
        heading_x10: 2714,
        pitch_x10: -12,
        roll_x10: 7,
        bx_x100: 2000,
        by_x100: -150,
        bz_x100: 4000,
        temp_x10: 215,
        error: 0,
        cal_h: 9,
        cal_v: 8,
        cal_m_x100: 5,
    };
    let mut out = Vec::new();
    frame(&t.payload(), &mut out).unwrap();
    let mut dec = ArcosDecoder::new();
    let evs: Vec<_> = dec.consume(&out).collect();
    let [ArcosEvent::Packet(p)] = &evs[..] else {
        panic!()
    };
    assert_eq!(ServerPacket::parse(p), ServerPacket::Tcm2(t));
    assert!((t.heading_deg() - 271.4).abs() < 1e-9);
}

#[test]
fn wrap_delta_follows_reference_rule() {
    assert_eq!(wrap_delta(10, 5), 5);
    assert_eq!(wrap_delta(5, 0x7FFB), 10); // forward across the wrap
    assert_eq!(wrap_delta(0x7FFB, 5), -10); // backward across the wrap
    assert_eq!(wrap_delta(0xFFFF, 0x7FFF), 0); // AMRISim full int16: mask bit 15
    assert_eq!(wrap_delta(0x1000, 0), 0x1000);
    assert_eq!(wrap_delta(0x1001, 0), 0x1001 - 0x8000);
    assert_eq!(wrap_delta(0, 0x1001), 0x8000 - 0x1001);
}

#[test]
fn truncated_packet_then_valid_one() {
    let mut bytes = GOLDEN[4].1[..6].to_vec(); // ENABLE cut after 6 bytes
    bytes.extend_from_slice(GOLDEN[5].1); // VEL -200
    bytes.extend_from_slice(GOLDEN[8].1); // E-STOP (supplies the bytes the cut packet waits for)
    let mut dec = ArcosDecoder::new();
    let evs: Vec<_> = dec.consume(&bytes).collect();
    let pk: Vec<_> = evs
        .iter()
        .filter_map(|e| match e {
            ArcosEvent::Packet(p) => Some(decode_command(p.payload()).unwrap()),
            _ => None,
        })
        .collect();
    assert_eq!(pk, vec![Command::Vel(-200), Command::EStop]);
    assert_eq!(dec.stats().truncated, 1);
}

#[test]
fn bad_checksum_counted_and_skipped() {
    let mut bytes = GOLDEN[5].1.to_vec();
    bytes[6] ^= 0x10;
    bytes.extend_from_slice(GOLDEN[6].1);
    let mut dec = ArcosDecoder::new();
    let evs: Vec<_> = dec.consume(&bytes).collect();
    assert_eq!(
        evs[0],
        ArcosEvent::Fault {
            kind: FaultKind::BadChecksum,
            bytes: 9
        }
    );
    assert_eq!(evs.len(), 2);
    assert!(
        matches!(&evs[1], ArcosEvent::Packet(p) if decode_command(p.payload()).unwrap() == Command::RVel(-15))
    );
    assert_eq!(dec.stats().bad_checksums, 1);
}

#[test]
fn raw_packet_rejects_oversize() {
    assert!(RawPacket::from_payload(vec![]).is_err());
    assert!(RawPacket::from_payload(vec![0; 248]).is_err());
    assert!(RawPacket::from_payload(vec![0; 247]).is_ok());
    assert!(frame(&[0; 248], &mut Vec::new()).is_err());
    let id = RobotIdentity::parse(b"only");
    assert_eq!((id.name.as_str(), id.class.as_str()), ("only", ""));
}

fn arb_command() -> impl Strategy<Value = Command> {
    prop_oneof![
        Just(Command::Pulse),
        Just(Command::Open),
        Just(Command::Close),
        any::<bool>().prop_map(Command::Enable),
        any::<i16>().prop_map(Command::Vel),
        any::<i16>().prop_map(Command::RVel),
        any::<i16>().prop_map(Command::SetA),
        any::<u16>().prop_map(Command::SetV),
        any::<u16>().prop_map(Command::SetRv),
        (any::<i8>(), any::<i8>()).prop_map(|(l, r)| Command::Vel2(l, r)),
        Just(Command::SetO),
        Just(Command::Stop),
        Just(Command::EStop),
        (0u8..8).prop_map(Command::Tcm2),
        (0u8..5).prop_map(Command::HostBaud),
        proptest::collection::vec(1u8..=255, 0..40).prop_map(Command::Say),
    ]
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
    fn arbitrary_bytes_never_panic_and_buffer_bounded(bytes in proptest::collection::vec(any::<u8>(), 0..2048)) {
        let mut dec = ArcosDecoder::new();
        let mut rest = &bytes[..];
        loop {
            while let Some(ev) = dec.next_event() {
                if let ArcosEvent::Packet(p) = ev {
                    let _ = ServerPacket::parse(&p);
                    let _ = decode_command(p.payload());
                }
            }
            prop_assert!(dec.buffered() <= ArcosDecoder::CAPACITY);
            if rest.is_empty() { break; }
            let n = dec.push(rest);
            rest = &rest[n..];
        }
        prop_assert!(dec.buffered() <= ArcosDecoder::CAPACITY);
        // The parsers take any payload.
        let _ = Sip::parse(&bytes);
        let _ = Tcm2Packet::parse(&bytes);
        let _ = decode_command(&bytes);
    }

    #[test]
    fn commands_round_trip(cmd in arb_command()) {
        let mut out = Vec::new();
        encode(&cmd, &mut out);
        let mut dec = ArcosDecoder::new();
        let evs: Vec<_> = dec.consume(&out).collect();
        prop_assert_eq!(evs.len(), 1);
        let ArcosEvent::Packet(p) = &evs[0] else { panic!() };
        prop_assert_eq!(decode_command(p.payload()).unwrap(), cmd);
    }

    #[test]
    fn packet_embedded_in_garbage_is_found(
        pre in proptest::collection::vec(any::<u8>(), 0..300),
        post in proptest::collection::vec(any::<u8>(), 0..300),
        cmd in arb_command(),
    ) {
        // Garbage then a valid packet, then enough bytes that any false header the garbage
        // started has completed; the packet must come out intact.
        let mut bytes = pre.clone();
        let mut pkt = Vec::new();
        encode(&cmd, &mut pkt);
        bytes.extend_from_slice(&pkt);
        bytes.extend_from_slice(&post);
        bytes.extend_from_slice(&[0u8; 260]);
        let mut dec = ArcosDecoder::new();
        let found = dec.consume(&bytes).any(|e| matches!(&e, ArcosEvent::Packet(p) if decode_command(p.payload()).as_ref() == Ok(&cmd)));
        prop_assert!(found);
    }

    #[test]
    fn single_bit_flip_in_a_stream_loses_at_most_that_packet(
        which in 0usize..5, bit in 0usize..(8 * 9),
    ) {
        // A stream of five SIP-sized packets with one bit flipped in one of them: the other four
        // come out (the flipped one is dropped or, if the flip hit nothing checked, kept).
        let sip = sample_sip();
        let mut pkts = Vec::new();
        for i in 0..5 {
            let mut s = sip.clone();
            s.x_raw = i as u16;
            let mut out = Vec::new();
            s.encode(&mut out);
            pkts.push(out);
        }
        let pos = bit / 8 % pkts[which].len();
        pkts[which][pos] ^= 1 << (bit % 8);
        let mut bytes: Vec<u8> = pkts.concat();
        bytes.extend_from_slice(&[0u8; 260]);
        let mut dec = ArcosDecoder::new();
        let xs: Vec<u16> = dec.consume(&bytes).filter_map(|e| match e {
            ArcosEvent::Packet(p) => Sip::parse(p.payload()).ok().map(|s| s.x_raw),
            _ => None,
        }).collect();
        for i in 0..5u16 {
            if i as usize != which {
                prop_assert!(xs.contains(&i), "lost packet {} (flip in {}): {:?}", i, which, xs);
            }
        }
    }
}

/// AMRISim's CONFIG packet as captured on the wire (ariaprobe through a logging proxy).
const AMRISIM_CONFIG: &str = "fa fb 7c 20 50 69 6f 6e 65 65 72 00 70 33 61 74 2d 73 68 00 53 49 4d 00 00 0f 27 0f 27 0f 27 0f 27 90 01 41 4d 52 49 53 69 6d 00 64 00 00 00 00 01 00 01 00 00 00 00 d0 07 00 00 00 00 00 00 00 00 00 96 00 b8 0b 64 00 64 00 00 00 00 00 00 00 2c 01 2c 01 00 00 00 00 00 00 00 00 00 00 02 00 00 00 00 00 00 00 00 00 53 2e 30 00 00 00 00 00 00 0f 27 0f 27 00 00 00 00 00 00 00 00 73 82";

fn unhex(s: &str) -> Vec<u8> {
    s.split_whitespace()
        .map(|b| u8::from_str_radix(b, 16).unwrap())
        .collect()
}

/// The values ARIA's `ArRobotConfigPacketReader::log()` printed for that packet are what the
/// parser reads, and encoding the parse gives the same bytes back.
#[test]
fn config_packet_reads_amrisim_as_aria_does() {
    use vtm_proto::arcos::ConfigPacket;
    let wire = unhex(AMRISIM_CONFIG);
    let mut dec = ArcosDecoder::new();
    let pkts: Vec<RawPacket> = dec
        .consume(&wire)
        .filter_map(|e| match e {
            ArcosEvent::Packet(p) => Some(p),
            _ => None,
        })
        .collect();
    assert_eq!(pkts.len(), 1, "one valid packet");
    let c = match ServerPacket::parse(&pkts[0]) {
        ServerPacket::Config(c) => c,
        other => panic!("not a CONFIG packet: {other:?}"),
    };
    // ARIA's log of it: type 'Pioneer' subtype 'p3at-sh' serial 'SIM' name 'AMRISim',
    // firmware 'S.0', TransVelTop 9999 ... PWMMax 400, TransVelMax 3000 TransAccel 300
    // TransDecel 300, RotVelMax 150 RotAccel 100 RotDecel 100, FrontSonar/RearSonar true,
    // SipCycle 100, Watchdog 2000, ResetBaud true.
    assert_eq!(
        (
            c.robot_type.as_str(),
            c.subtype.as_str(),
            c.serial.as_str(),
            c.name.as_str()
        ),
        ("Pioneer", "p3at-sh", "SIM", "AMRISim")
    );
    assert_eq!(c.firmware_version, "S.0");
    assert_eq!(
        (
            c.trans_vel_top,
            c.trans_accel_top,
            c.rot_vel_top,
            c.rot_accel_top,
            c.pwm_max
        ),
        (9999, 9999, 9999, 9999, 400)
    );
    assert_eq!(
        (c.trans_vel_max, c.trans_accel, c.trans_decel),
        (3000, 300, 300)
    );
    assert_eq!((c.rot_vel_max, c.rot_accel, c.rot_decel), (150, 100, 100));
    assert_eq!((c.front_sonar, c.rear_sonar, c.has_gripper), (1, 1, 0));
    assert_eq!((c.sip_cycle, c.watchdog, c.reset_baud), (100, 2000, 2));
    let mut out = Vec::new();
    frame(&c.payload(), &mut out).unwrap();
    assert_eq!(out, wire);
    // Truncated anywhere: an error, never a panic.
    let payload = pkts[0].payload();
    for n in 0..payload.len() - c.trailer.len() {
        assert!(ConfigPacket::parse(&payload[..n]).is_err(), "cut at {n}");
    }
}
