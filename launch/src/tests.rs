//! Unit tests of launch-file parsing and checking and of the restart core.

use std::path::Path;
use std::time::Duration;

use crate::check::check;
use crate::file::{parse, Overrides};
use crate::policy::*;

const MS: u64 = 1_000_000;

fn p(text: &str) -> Result<crate::LaunchFile, crate::LaunchErrors> {
    parse(Path::new("t.toml"), text, &Overrides::default())
}

/// The first error's line and message.
fn first_err(r: Result<crate::LaunchFile, crate::LaunchErrors>) -> (Option<usize>, String) {
    let e = r.expect_err("must fail");
    (e.0[0].line, e.0[0].to_string())
}

fn check_err(text: &str) -> Vec<(Option<usize>, String)> {
    let f = p(text).expect("parses");
    check(&f)
        .expect_err("check must fail")
        .0
        .into_iter()
        .map(|e| (e.line, e.to_string()))
        .collect()
}

mod file {
    use super::*;

    #[test]
    fn shipped_launch_files_parse_and_check() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR"));
        for name in ["sim.toml", "robot.toml"] {
            let path = dir.join(name);
            let ov = Overrides {
                vars: [("world".to_string(), "/w/small.toml".to_string())].into(),
                namespace: Some("nsx".into()),
                ..Default::default()
            };
            let f = crate::file::load(&path, &ov).unwrap_or_else(|e| panic!("{e}"));
            let r = check(&f).unwrap_or_else(|e| panic!("{e}"));
            assert_eq!(f.namespace, "nsx");
            assert_eq!(f.run_dir, Path::new("/tmp/vtm-nsx"));
            if name == "sim.toml" {
                assert_eq!(r.ports.len(), 5);
                let sim = &f.services[0];
                assert_eq!(sim.args[..2], ["--world", "/w/small.toml"]);
                let base = &f.services[1];
                assert_eq!(base.args[1], "@/tmp/vtm-nsx/sim-arcos.pty");
                assert_eq!(
                    base.wait_for_file.as_deref(),
                    Some(Path::new("/tmp/vtm-nsx/sim-tcm2.pty"))
                );
                assert_eq!(f.services.iter().filter(|s| s.ends_run).count(), 1);
                let cam = dir.join("config/camera.toml");
                assert!(f.services[2].args.contains(&cam.display().to_string()));
            }
        }
    }

    #[test]
    fn defaults_and_overrides() {
        let text = r#"format = "vtm-launch/1"
namespace = "a${x}"
time_scale = "${k}"
time_limit_s = 30
[vars]
x = "1"
k = "2.5"
[[service]]
name = "s"
binary = "vtm-explorer"
args = ["${ns}", "${time_scale}", "${run_dir}", "$HOME"]
"#;
        let f = p(text).unwrap();
        assert_eq!(f.namespace, "a1");
        assert_eq!(f.time_scale, 2.5);
        assert_eq!(f.time_limit, Some(Duration::from_secs(30)));
        assert_eq!(f.services[0].args, ["a1", "2.5", "/tmp/vtm-a1", "$HOME"]);
        let s = &f.services[0];
        assert_eq!(s.policy, RestartPolicy::default());
        assert_eq!(s.line, 8);
        assert_eq!(s.binary_line, 10);
        let ov = Overrides {
            vars: [("x".to_string(), "9".to_string())].into(),
            time_scale: Some(4.0),
            time_limit_s: Some(0.0),
            ..Default::default()
        };
        let f = parse(Path::new("t.toml"), text, &ov).unwrap();
        assert_eq!(f.namespace, "a9");
        assert_eq!(f.time_scale, 4.0);
        assert_eq!(f.time_limit, None);
    }

    #[test]
    fn undefined_variable_names_the_line() {
        let (line, msg) = first_err(p(
            "format = \"vtm-launch/1\"\n[[service]]\nname = \"s\"\nbinary = \"vtm-sim\"\nargs = [\"--world\",\n  \"${wrld}\"]\n",
        ));
        assert_eq!(line, Some(6), "{msg}");
        assert!(msg.starts_with("t.toml:6:"), "{msg}");
        assert!(msg.contains("${wrld}") && msg.contains("--set"), "{msg}");
        let (line, msg) = first_err(p("format = \"vtm-launch/1\"\nnamespace = \"${x\"\n"));
        assert_eq!(line, Some(2));
        assert!(msg.contains("unterminated"), "{msg}");
    }

    #[test]
    fn schema_errors_name_the_line() {
        let (line, msg) = first_err(p(
            "format = \"vtm-launch/1\"\n\n[[service]]\nname = \"s\"\nbinary = \"vtm-sim\"\nrestrat = \"always\"\n",
        ));
        assert_eq!(line, Some(6), "{msg}");
        assert!(msg.contains("restrat"), "{msg}");
        let (line, msg) = first_err(p("format = \"vtm-launch/2\"\n"));
        assert_eq!(line, Some(1));
        assert!(msg.contains("vtm-launch/1"), "{msg}");
        let (line, _) = first_err(p("format = \"vtm-launch/1\"\n[[service]]\nname = \"s\"\n"));
        assert!(line.is_some());
        let (line, msg) = first_err(p(
            "format = \"vtm-launch/1\"\n[[service]]\nname = \"s\"\nbinary = \"b\"\nbackoff_ms = 0\n",
        ));
        assert_eq!(line, Some(5), "{msg}");
        let (line, msg) = first_err(p("format = \"vtm-launch/1\"\ntime_scale = 0\n"));
        assert_eq!(line, Some(2), "{msg}");
        let (line, _) = first_err(p("format = \"vtm-launch/1\"\nnamespace = \"a b\"\n"));
        assert_eq!(line, Some(2));
        // Not TOML at all.
        let (line, _) = first_err(p("format = \"vtm-launch/1\"\n[[service]\n"));
        assert_eq!(line, Some(2));
    }

    #[test]
    fn substitute_leaves_plain_dollars() {
        let vars = [("a".to_string(), "x".to_string())].into();
        assert_eq!(
            crate::file::substitute("$a ${a}${a} $", &vars).unwrap(),
            "$a xx $"
        );
    }
}

mod checks {
    use super::*;

    const HEAD: &str = "format = \"vtm-launch/1\"\n";

    #[test]
    fn duplicate_names() {
        let e = check_err(&format!(
            "{HEAD}[[service]]\nname = \"x\"\nbinary = \"vtm-sim\"\n\n[[service]]\nname = \"x\"\nbinary = \"vtm-explorer\"\n"
        ));
        let d = e
            .iter()
            .find(|e| e.1.contains("duplicate"))
            .expect("duplicate found");
        assert_eq!(d.0, Some(6), "{}", d.1);
        assert!(d.1.contains("line 2"), "{}", d.1);
    }

    #[test]
    fn subscription_without_publisher() {
        // The explorer subscribes to vision/crossing; nobody publishes it.
        let e = check_err(&format!(
            "{HEAD}[[service]]\nname = \"explorer\"\nbinary = \"vtm-explorer\"\n"
        ));
        assert_eq!(e.len(), 1, "{e:?}");
        assert_eq!(e[0].0, Some(2));
        assert!(e[0].1.contains("vision/crossing") && e[0].1.contains("no service publishes"));
    }

    #[test]
    fn unknown_binary_needs_declared_ports() {
        let e = check_err(&format!(
            "{HEAD}[[service]]\nname = \"feeder\"\nbinary = \"/opt/feeder\"\n"
        ));
        assert_eq!(e[0].0, Some(4), "{e:?}");
        assert!(e[0].1.contains("declare publishes"), "{e:?}");
        // Declared, it checks: the feeder replays camera frames to vision's peers.
        let f = p(&format!(
            "{HEAD}[[service]]\nname = \"feeder\"\nbinary = \"/opt/feeder\"\npublishes = [\"camera/frame\"]\nsubscribes = []\n"
        ))
        .unwrap();
        let r = check(&f).unwrap();
        assert_eq!(r.ports[0].publishes[0].1, "vtm.FrameHeader.v1+[u8]");
    }

    #[test]
    fn unknown_topic_and_wrong_type() {
        let e = check_err(&format!(
            "{HEAD}[[service]]\nname = \"feeder\"\nbinary = \"feeder\"\npublishes = [\n  \"camera/frames\",\n  {{ topic = \"base/odometry\", type = \"vtm.Odometry.v0\" }},\n]\nsubscribes = []\n"
        ));
        assert_eq!(e.len(), 2, "{e:?}");
        assert_eq!(e[0].0, Some(6));
        assert!(
            e[0].1.contains("unknown topic \"camera/frames\""),
            "{}",
            e[0].1
        );
        assert_eq!(e[1].0, Some(7));
        assert!(e[1].1.contains("vtm.Odometry.v1"), "{}", e[1].1);
    }

    #[test]
    fn payload_type_mismatch_between_services() {
        // A subscriber built against an old contract of base/compass.
        let e = check_err(&format!(
            "{HEAD}[[service]]\nname = \"old\"\nbinary = \"old\"\npublishes = []\nsubscribes = [{{ topic = \"base/compass\", type = \"vtm.CompassHeading.v0\" }}]\n\n[[service]]\nname = \"feeder\"\nbinary = \"feeder\"\npublishes = [\"base/compass\"]\nsubscribes = []\n"
        ));
        assert!(
            e.iter()
                .any(|e| e.0 == Some(6) && e.1.contains("publishes it as")),
            "{e:?}"
        );
    }

    #[test]
    fn sim_camera_needs_the_simulator() {
        let text = |src: &str| {
            format!(
                "{HEAD}[[service]]\nname = \"camera\"\nbinary = \"vtm-camera\"\nargs = [\"--source\", \"{src}\"]\n"
            )
        };
        let e = check_err(&text("sim"));
        assert!(e[0].1.contains("sim/ground_truth"), "{e:?}");
        check(&p(&text("v4l")).unwrap()).unwrap();
    }

    #[test]
    fn qos_port_limits_and_single_end() {
        let svc = |n: &str| {
            format!("[[service]]\nname = \"{n}\"\nbinary = \"x\"\npublishes = [\"vision/steering\"]\nsubscribes = []\nends_run = true\n")
        };
        let e = check_err(&format!("{HEAD}{}{}{}", svc("a"), svc("b"), svc("c")));
        assert!(
            e.iter()
                .any(|e| e.1.contains("3 publishers") && e.0 == Some(17)),
            "{e:?}"
        );
        assert!(
            e.iter().any(|e| e.1.contains("second with ends_run")),
            "{e:?}"
        );
    }

    #[test]
    fn empty_file() {
        let e = check_err(HEAD);
        assert!(e[0].1.contains("no [[service]]"));
    }
}

mod restart {
    use super::*;

    fn plan(mode: RestartMode) -> ServicePlan {
        ServicePlan {
            policy: RestartPolicy {
                mode,
                backoff_initial: Duration::from_millis(100),
                backoff_max: Duration::from_millis(1000),
                max_restarts: 5,
                window: Duration::from_secs(10),
            },
            ends_run: false,
            fatal_codes: vec![],
        }
    }

    /// Starts every service in order, confirming each at `t`.
    fn start_all(c: &mut Core, n: usize, t: u64) {
        for i in 0..n {
            assert_eq!(c.poll(t), vec![Action::Start(i)]);
            c.started(i, t);
        }
        assert_eq!(c.poll(t), vec![]);
    }

    #[test]
    fn starts_in_order_one_after_the_other() {
        let mut c = Core::new(vec![plan(RestartMode::Always); 3], 0, None);
        assert_eq!(c.poll(0), vec![Action::Start(0)]);
        // Not confirmed yet: the next one waits.
        assert_eq!(c.poll(1), vec![]);
        c.started(0, 1);
        assert_eq!(c.poll(2), vec![Action::Start(1)]);
        c.started(1, 2);
        assert_eq!(c.poll(3), vec![Action::Start(2)]);
        c.started(2, 3);
        assert_eq!(c.poll(4), vec![]);
        assert_eq!(c.next_deadline(), None);
    }

    #[test]
    fn backoff_doubles_up_to_the_cap_and_the_first_is_fast() {
        let mut c = Core::new(
            vec![plan(RestartMode::Always), plan(RestartMode::Always)],
            0,
            None,
        );
        start_all(&mut c, 2, 0);
        let mut t = 1000 * MS;
        // Expected delays: 100, 200, 400, 800, 1000 ms (cap).
        for (k, want_ms) in [100u64, 200, 400, 800, 1000].into_iter().enumerate() {
            assert_eq!(
                c.exited(0, t, ExitKind::Signal(9)),
                vec![Action::Cleanup],
                "restart {k}"
            );
            assert_eq!(c.next_deadline(), Some(t + want_ms * MS));
            assert_eq!(c.poll(t + want_ms * MS - 1), vec![]);
            assert_eq!(c.poll(t + want_ms * MS), vec![Action::Start(0)]);
            c.started(0, t + want_ms * MS);
            t += want_ms * MS + 10 * MS;
        }
        assert_eq!(c.restarts(0), 5);
        // The other service was never touched.
        assert_eq!(c.phase(1), Phase::Running { since_ns: 0 });
        assert_eq!(c.restarts(1), 0);
    }

    #[test]
    fn restart_budget_fails_the_run() {
        let mut c = Core::new(vec![plan(RestartMode::OnFailure)], 0, None);
        start_all(&mut c, 1, 0);
        let mut t = 0;
        for _ in 0..5 {
            t += 1500 * MS;
            c.exited(0, t, ExitKind::Code(1));
            let due = c.next_deadline().unwrap();
            assert_eq!(c.poll(due), vec![Action::Start(0)]);
            c.started(0, due);
        }
        // The sixth failure within 10 s exceeds max_restarts = 5.
        t += 1500 * MS;
        let a = c.exited(0, t, ExitKind::Code(1));
        assert_eq!(
            a,
            vec![
                Action::Cleanup,
                Action::StopAll(Outcome::RestartBudget { service: 0 })
            ]
        );
        assert_eq!(Outcome::RestartBudget { service: 0 }.exit_code(), 4);
        assert_eq!(c.poll(t + 10_000 * MS), vec![]);
    }

    #[test]
    fn window_forgets_old_restarts_and_resets_the_backoff() {
        let mut c = Core::new(vec![plan(RestartMode::Always)], 0, None);
        start_all(&mut c, 1, 0);
        c.exited(0, 0, ExitKind::Signal(9));
        c.poll(100 * MS);
        c.started(0, 100 * MS);
        c.exited(0, 200 * MS, ExitKind::Signal(9));
        assert_eq!(c.next_deadline(), Some(400 * MS)); // 200 ms: second in window
        c.poll(400 * MS);
        c.started(0, 400 * MS);
        // 20 s later both earlier restarts are out of the 10 s window.
        c.exited(0, 20_400 * MS, ExitKind::Signal(9));
        assert_eq!(c.next_deadline(), Some(20_500 * MS));
    }

    #[test]
    fn modes_on_exit_zero_and_failure() {
        // on-failure: exit 0 stays stopped; when all are done the run is complete.
        let mut c = Core::new(
            vec![plan(RestartMode::OnFailure), plan(RestartMode::Never)],
            0,
            None,
        );
        start_all(&mut c, 2, 0);
        assert_eq!(c.exited(0, 5, ExitKind::Success), vec![Action::Cleanup]);
        assert_eq!(c.phase(0), Phase::Finished(ExitKind::Success));
        assert_eq!(
            c.exited(1, 6, ExitKind::Success),
            vec![Action::Cleanup, Action::StopAll(Outcome::Complete)]
        );
        // never: a failure fails the run.
        let mut c = Core::new(vec![plan(RestartMode::Never)], 0, None);
        start_all(&mut c, 1, 0);
        assert_eq!(
            c.exited(0, 5, ExitKind::Code(2)),
            vec![
                Action::Cleanup,
                Action::StopAll(Outcome::ServiceFailed { service: 0 })
            ]
        );
        // always: even exit 0 is restarted.
        let mut c = Core::new(vec![plan(RestartMode::Always)], 0, None);
        start_all(&mut c, 1, 0);
        c.exited(0, 5, ExitKind::Success);
        assert!(matches!(c.phase(0), Phase::Backoff { .. }));
    }

    #[test]
    fn ends_run_and_fatal_codes() {
        let mut end = plan(RestartMode::OnFailure);
        end.ends_run = true;
        end.fatal_codes = vec![3];
        let mut c = Core::new(vec![plan(RestartMode::Always), end.clone()], 0, None);
        start_all(&mut c, 2, 0);
        // A crash of the ending service restarts it ...
        assert_eq!(c.exited(1, 10, ExitKind::Signal(11)), vec![Action::Cleanup]);
        c.poll(100 * MS + 10);
        c.started(1, 100 * MS + 10);
        // ... its exit 0 completes the run.
        assert_eq!(
            c.exited(1, 200 * MS, ExitKind::Success),
            vec![Action::Cleanup, Action::StopAll(Outcome::Complete)]
        );
        assert_eq!(c.outcome(), Some(Outcome::Complete));
        // Exits during the stop cause nothing.
        assert_eq!(c.exited(0, 201 * MS, ExitKind::Signal(15)), vec![]);
        // A fatal code fails at once.
        let mut c = Core::new(vec![end], 0, None);
        start_all(&mut c, 1, 0);
        assert_eq!(
            c.exited(0, 5, ExitKind::Code(3)),
            vec![
                Action::Cleanup,
                Action::StopAll(Outcome::ServiceFailed { service: 0 })
            ]
        );
    }

    #[test]
    fn time_limit_and_interrupt() {
        let mut c = Core::new(
            vec![plan(RestartMode::Always)],
            1000,
            Some(Duration::from_secs(2)),
        );
        start_all(&mut c, 1, 1000);
        assert_eq!(c.next_deadline(), Some(1000 + 2_000 * MS));
        assert_eq!(c.poll(1000 + 2_000 * MS - 1), vec![]);
        assert_eq!(
            c.poll(1000 + 2_000 * MS),
            vec![Action::StopAll(Outcome::TimeLimit)]
        );
        assert_eq!(Outcome::TimeLimit.exit_code(), 3);
        assert_eq!(c.interrupt(), vec![]);
        let mut c = Core::new(vec![plan(RestartMode::Always)], 0, None);
        start_all(&mut c, 1, 0);
        assert_eq!(c.interrupt(), vec![Action::StopAll(Outcome::Interrupted)]);
        assert_eq!(c.interrupt(), vec![]);
        assert_eq!(Outcome::Interrupted.exit_code(), 130);
    }

    #[test]
    fn start_failures_follow_the_policy_without_cleanup() {
        let mut c = Core::new(vec![plan(RestartMode::OnFailure)], 0, None);
        assert_eq!(c.poll(0), vec![Action::Start(0)]);
        assert_eq!(c.exited(0, 0, ExitKind::StartFailed), vec![]);
        assert_eq!(c.next_deadline(), Some(100 * MS));
    }

    #[test]
    fn backoff_saturates() {
        let p = plan(RestartMode::Always).policy;
        assert_eq!(backoff(&p, 0), Duration::from_millis(100));
        assert_eq!(backoff(&p, 3), Duration::from_millis(800));
        assert_eq!(backoff(&p, 4), Duration::from_millis(1000));
        assert_eq!(backoff(&p, 1000), Duration::from_millis(1000));
    }
}

mod lines {
    use crate::supervisor::read_line_bounded;
    use std::io::{BufReader, Read};

    fn all(input: &[u8], max: usize, cap: usize) -> Vec<(Vec<u8>, bool)> {
        let mut r = BufReader::with_capacity(cap, input);
        let mut line = Vec::new();
        let mut out = Vec::new();
        loop {
            let more = read_line_bounded(&mut r, &mut line, max);
            out.push((line.clone(), more));
            if !more {
                return out;
            }
        }
    }

    #[test]
    fn splits_lines_and_keeps_a_last_partial_one() {
        let got = all(b"one\n\ntwo\nrest", 100, 3);
        let want: Vec<(Vec<u8>, bool)> = vec![
            (b"one".to_vec(), true),
            (b"".to_vec(), true),
            (b"two".to_vec(), true),
            (b"rest".to_vec(), false),
        ];
        assert_eq!(got, want);
        assert_eq!(all(b"", 100, 8), vec![(vec![], false)]);
    }

    #[test]
    fn long_lines_come_in_bounded_pieces() {
        let mut input = vec![b'x'; 40_000];
        input.extend_from_slice(b"\nend\n");
        let got = all(&input, 16_384, 4096);
        let lens: Vec<usize> = got.iter().map(|(l, _)| l.len()).collect();
        assert_eq!(lens, [16_384, 16_384, 7_232, 3, 0]);
        assert!(got.iter().all(|(l, _)| l.len() <= 16_384));
    }

    /// A reader that fails after some bytes: the line so far is kept, then it ends.
    struct Failing(usize);
    impl Read for Failing {
        fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
            if self.0 == 0 {
                return Err(std::io::Error::other("gone"));
            }
            let n = self.0.min(buf.len());
            buf[..n].fill(b'a');
            self.0 -= n;
            Ok(n)
        }
    }

    #[test]
    fn read_errors_end_the_stream() {
        let mut r = BufReader::new(Failing(5));
        let mut line = Vec::new();
        assert!(!read_line_bounded(&mut r, &mut line, 100));
        assert_eq!(line, b"aaaaa");
    }
}
