use super::*;
use crate::carry::SteerStamps;

const MS: u64 = 1_000_000;

fn sample(seq: u64, t: [u64; 4], written: Option<u64>) -> Sample {
    Sample {
        frame_seq: seq,
        capture_ns: t[0],
        vision_received_ns: t[1],
        vision_done_ns: t[2],
        base_received_ns: t[3],
        written_ns: written,
    }
}

#[test]
fn nearest_rank_percentiles_by_hand() {
    // Sorted 1 3 5 7 9: p50 is rank ceil(2.5) = 3, p99 rank ceil(4.95) = 5.
    let v = [1, 3, 5, 7, 9];
    assert_eq!(percentile(&v, 50.0), Some(5));
    assert_eq!(percentile(&v, 99.0), Some(9));
    assert_eq!(percentile(&v, 100.0), Some(9));
    // 1..=200: p50 rank 100, p99 rank 198.
    let v: Vec<u64> = (1..=200).collect();
    assert_eq!(percentile(&v, 50.0), Some(100));
    assert_eq!(percentile(&v, 99.0), Some(198));
    assert_eq!(percentile(&[], 50.0), None);
    assert_eq!(percentile(&[4], 99.0), Some(4));
}

#[test]
fn summary_per_hop_by_hand() {
    // Frame 1: 0.5 ms to vision, 3 ms in vision, 1.5 ms to the base, 1 ms
    // to the port. Frame 2: 1, 2, 0.5 ms, its command unchanged (not written).
    // Frame 3: 0.2, 4, 2.5 ms, 0.1 ms to the port.
    let s = summarize(
        vec![
            sample(1, [MS, 3 * MS / 2, 9 * MS / 2, 6 * MS], Some(7 * MS)),
            sample(2, [10 * MS, 11 * MS, 13 * MS, 27 * MS / 2], None),
            sample(
                3,
                [20 * MS, 20_200_000, 24_200_000, 26_700_000],
                Some(26_800_000),
            ),
        ],
        0,
    );
    assert_eq!((s.frames, s.written, s.dropped), (3, 2, 0));
    let fig = |i: usize| {
        let h = &s.hops[i];
        (h.count, h.p50_us, h.p99_us, h.max_us)
    };
    // capture -> vision received: 200, 500, 1000 us.
    assert_eq!(fig(0), (3, 500.0, 1000.0, 1000.0));
    // in vision: 2000, 3000, 4000 us.
    assert_eq!(fig(1), (3, 3000.0, 4000.0, 4000.0));
    // published -> base: 500, 1500, 2500 us.
    assert_eq!(fig(2), (3, 1500.0, 2500.0, 2500.0));
    // base -> written: 100, 1000 us (frame 2 has none); p50 rank 1.
    assert_eq!(fig(3), (2, 100.0, 1000.0, 1000.0));
    // capture -> published: 3000, 3500, 4200 us.
    assert_eq!(fig(4), (3, 3500.0, 4200.0, 4200.0));
    // capture -> written: 6000, 6800 us.
    assert_eq!(fig(5), (2, 6000.0, 6800.0, 6800.0));
    assert!(table(&s).contains("| total: capture -> ARCOS written | 2 | 6.000 | 6.800 | 6.800 |"));
}

#[test]
fn recorder_keeps_the_latest_and_counts_the_dropped() {
    let mut r = Recorder::new(2);
    for seq in 1..=3 {
        r.push(sample(seq, [0, 1, 2, 3], None));
    }
    let s = r.summary();
    assert_eq!(s.dropped, 1);
    let seqs: Vec<u64> = s.samples.iter().map(|x| x.frame_seq).collect();
    assert_eq!(seqs, [2, 3]);
}

#[test]
fn samples_only_for_frames_and_written_only_when_carried() {
    let stamps = SteerStamps {
        frame_seq: 4,
        capture_ns: 1,
        ..Default::default()
    };
    let r = |outcome| Resolved { stamps, outcome };
    let w = Sample::of(&r(Outcome::Written), Some(9)).unwrap();
    assert_eq!((w.frame_seq, w.written_ns), (4, Some(9)));
    assert_eq!(
        Sample::of(&r(Outcome::Superseded), Some(9))
            .unwrap()
            .written_ns,
        None
    );
    let none = Resolved {
        stamps: SteerStamps::default(),
        outcome: Outcome::Written,
    };
    assert_eq!(Sample::of(&none, Some(9)), None);
}

#[test]
fn summary_json_round_trips() {
    let s = summarize(vec![sample(1, [0, 1, 2, 3], Some(4))], 0);
    let text = serde_json::to_string(&s).unwrap();
    assert!(text.contains(r#""format":"vtm-latency/1""#));
    assert_eq!(serde_json::from_str::<Summary>(&text).unwrap(), s);
}
