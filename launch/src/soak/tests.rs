use super::*;

fn sample(sim_h: f64, exploration: u32, rss_kb: u64, shm: usize) -> Sample {
    let mut services = BTreeMap::new();
    services.insert(
        "vtm-vision".to_string(),
        ProcSample {
            rss_kb,
            threads: 4,
            fds: 20,
        },
    );
    Sample {
        sim_h,
        exploration,
        services,
        shm_mapped: shm,
        shm_entries: shm + 3,
    }
}

#[test]
fn samples_round_trip_and_a_torn_last_line_is_left_out() {
    let a = sample(0.5, 1, 1024, 9);
    let text = format!(
        "{}\n{{\"sim_h\": 0.6, \"explo",
        serde_json::to_string(&a).unwrap()
    );
    assert_eq!(parse_samples(&text, "s.jsonl").unwrap(), vec![a.clone()]);
    let bad = format!("oops\n{}\n", serde_json::to_string(&a).unwrap());
    let e = parse_samples(&bad, "s.jsonl").unwrap_err();
    assert!(
        e.to_string().starts_with("s.jsonl:1: not a soak sample"),
        "{e}"
    );
}

#[test]
fn verdicts_parse_and_a_bad_line_is_named() {
    let text = "1\t0\tmap correct for world \"w\" (90 paths)\n\n2\t3\ttime limit: no map\n";
    let v = parse_verdicts(text, "v.tsv").unwrap();
    assert_eq!(v.len(), 2);
    assert_eq!((v[1].number, v[1].exit_status), (2, 3));
    assert_eq!(v[1].verdict, "time limit: no map");
    let e = parse_verdicts("1\t0\tok\nx\n", "v.tsv").unwrap_err();
    assert_eq!(e.to_string(), "v.tsv:2: not NUMBER<TAB>STATUS<TAB>VERDICT");
}

#[test]
fn the_report_judges_from_the_second_exploration_on() {
    // Warm-up in exploration 1 (RSS climbing), then flat at 2048 KiB = 2 MiB.
    let samples = vec![
        sample(0.0, 1, 512, 9),
        sample(0.5, 1, 1536, 9),
        sample(1.0, 2, 2048, 9),
        sample(1.5, 2, 2048, 9),
        sample(2.0, 3, 2048, 9),
    ];
    assert_eq!(steady_from(&samples), 2);
    let rss = series(&samples, "vtm-vision", Metric::RssMib, 2);
    assert_eq!(rss, vec![(1.0, 2.0), (1.5, 2.0), (2.0, 2.0)]);
    let ex = [
        Exploration {
            number: 1,
            exit_status: 0,
            verdict: "map correct for world \"w\" (90 paths)".into(),
        },
        Exploration {
            number: 2,
            exit_status: 4,
            verdict: "map WRONG for world \"w\" (90 paths): a | b".into(),
        },
    ];
    let md = report("Command: `x`", &samples, &ex, "soak.svg");
    assert!(
        md.contains(
            "| vtm-vision | RSS (MiB) | 2.0 | 2.0 | 2.0 | +0.00 (+0.00%) | 0.0% | 0.0% | yes |"
        ),
        "{md}"
    );
    assert!(
        md.contains("| shared memory | mapped by the services | 9.0 | 9.0 | 9.0 |"),
        "{md}"
    );
    assert!(
        md.contains("| 2 | 4 | map WRONG for world \"w\" (90 paths): a / b |"),
        "{md}"
    );
    assert!(md.contains("1 of 2 explorations ended with a map the scorer calls correct."));
    assert!(md.contains("![soak](soak.svg)"));
    let svg = plot(&samples);
    assert_eq!(
        svg.matches("<polyline").count(),
        5,
        "3 metrics x 1 service + 2 shm lines"
    );
}

#[test]
fn one_exploration_is_judged_whole() {
    let samples = vec![sample(0.0, 1, 1024, 9), sample(0.1, 1, 1024, 9)];
    assert_eq!(steady_from(&samples), 1);
}
