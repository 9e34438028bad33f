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

    fn load_with(name: &str, vars: &[(&str, &str)]) -> Result<crate::LaunchFile, String> {
        let ov = Overrides {
            vars: vars
                .iter()
                .map(|(k, v)| (k.to_string(), v.to_string()))
                .collect(),
            namespace: Some("nsx".into()),
            ..Default::default()
        };
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(name);
        crate::file::load(&path, &ov).map_err(|e| e.to_string())
    }

    #[test]
    fn the_recorder_runs_only_with_record_set_and_fails_alone() {
        for name in ["sim.toml", "robot.toml"] {
            let f = load_with(name, &[("record", "/r/run.mcap")]).unwrap();
            check(&f).unwrap_or_else(|e| panic!("{name}: {e}"));
            let rec = &f.services[0];
            assert_eq!(
                (rec.name.as_str(), rec.binary.as_str()),
                ("record", "vtm-record")
            );
            assert_eq!(rec.args[..2], ["--out", "/r/run.mcap"]);
            assert!(rec.optional && !rec.chaos);
            let f = load_with(name, &[]).unwrap();
            assert!(f.services.iter().all(|s| s.name != "record"), "{name}");
        }
    }

    #[test]
    fn the_feeder_stands_in_for_camera_or_camera_and_base() {
        // camera,base: no simulator, no base; the feeder publishes odometry and compass.
        let f = load_with(
            "replay.toml",
            &[
                ("replace", "camera,base"),
                ("live_base", ""),
                ("pace", "step"),
            ],
        )
        .unwrap();
        let names: Vec<&str> = f.services.iter().map(|s| s.name.as_str()).collect();
        assert_eq!(names, ["explorer", "vision", "replay"]);
        check(&f).unwrap_or_else(|e| panic!("{e}"));
        // camera: the simulated base drives.
        let f = load_with("replay.toml", &[]).unwrap();
        assert_eq!(f.services.len(), 5);
        check(&f).unwrap_or_else(|e| panic!("{e}"));
        // camera alone without a base: vision's odometry and compass have no publisher.
        let f = load_with("replay.toml", &[("live_base", "")]).unwrap();
        let e = check(&f).unwrap_err().to_string();
        assert!(
            e.contains("base/odometry") && e.contains("no service publishes"),
            "{e}"
        );
    }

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
            let rd = vtm_runtime::files::default_run_dir("nsx");
            assert_eq!(f.run_dir, rd);
            if name == "sim.toml" {
                assert_eq!(r.ports.len(), 5);
                let sim = &f.services[0];
                assert_eq!(sim.args[..2], ["--world", "/w/small.toml"]);
                let base = &f.services[1];
                assert_eq!(base.args[1], format!("@{}/sim-arcos.pty", rd.display()));
                assert_eq!(
                    base.wait_for_file.as_deref(),
                    Some(rd.join("sim-tcm2.pty").as_path())
                );
                assert_eq!(f.services.iter().filter(|s| s.ends_run).count(), 1);
                let cam = dir.join("config/camera.toml");
                assert!(f.services[2].args.contains(&cam.display().to_string()));
            } else {
                // The robot's map outlives a reboot and is never a simulation's:
                // it lives in the state directory under its own run tag.
                let ex = f.services.iter().find(|s| s.name == "explorer").unwrap();
                let state = vtm_runtime::files::default_state_dir().join("explorer-state.json");
                let at = ex.args.iter().position(|a| a == "--state").unwrap();
                assert_eq!(ex.args[at + 1], state.display().to_string());
                assert!(!state.starts_with(&rd));
                let at = ex.args.iter().position(|a| a == "--run").unwrap();
                assert_eq!(ex.args[at + 1], "robot");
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
        let rd = vtm_runtime::files::default_run_dir("a1")
            .display()
            .to_string();
        assert_eq!(f.services[0].args, ["a1", "2.5", rd.as_str(), "$HOME"]);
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
            watchdog: None,
            watchdog_start: WATCHDOG_START,
            optional: false,
        }
    }

    /// Starts every service in order, confirming each at `t`.
    fn start_all(c: &mut RestartMachine, n: usize, t: u64) {
        for i in 0..n {
            assert_eq!(c.poll(t), vec![Action::Start(i)]);
            c.started(i, t);
        }
        assert_eq!(c.poll(t), vec![]);
    }

    #[test]
    fn starts_in_order_one_after_the_other() {
        let mut c = RestartMachine::new(vec![plan(RestartMode::Always); 3], 0, None);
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
        let mut c = RestartMachine::new(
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
        assert_eq!(c.phase(1), ServicePhase::Running { since_ns: 0 });
        assert_eq!(c.restarts(1), 0);
    }

    #[test]
    fn restart_budget_fails_the_run() {
        let mut c = RestartMachine::new(vec![plan(RestartMode::OnFailure)], 0, None);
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
        let mut c = RestartMachine::new(vec![plan(RestartMode::Always)], 0, None);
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
        let mut c = RestartMachine::new(
            vec![plan(RestartMode::OnFailure), plan(RestartMode::Never)],
            0,
            None,
        );
        start_all(&mut c, 2, 0);
        assert_eq!(c.exited(0, 5, ExitKind::Success), vec![Action::Cleanup]);
        assert_eq!(c.phase(0), ServicePhase::Finished(ExitKind::Success));
        assert_eq!(
            c.exited(1, 6, ExitKind::Success),
            vec![Action::Cleanup, Action::StopAll(Outcome::Complete)]
        );
        // never: a failure fails the run.
        let mut c = RestartMachine::new(vec![plan(RestartMode::Never)], 0, None);
        start_all(&mut c, 1, 0);
        assert_eq!(
            c.exited(0, 5, ExitKind::Code(2)),
            vec![
                Action::Cleanup,
                Action::StopAll(Outcome::ServiceFailed { service: 0 })
            ]
        );
        // always: even exit 0 is restarted.
        let mut c = RestartMachine::new(vec![plan(RestartMode::Always)], 0, None);
        start_all(&mut c, 1, 0);
        c.exited(0, 5, ExitKind::Success);
        assert!(matches!(c.phase(0), ServicePhase::Backoff { .. }));
    }

    #[test]
    fn an_optional_service_fails_alone() {
        // A recorder whose disk is full (restart never, optional) stops; the
        // run goes on and completes as the others do.
        let optional = ServicePlan {
            optional: true,
            ..plan(RestartMode::Never)
        };
        let mut c = RestartMachine::new(vec![optional, plan(RestartMode::OnFailure)], 0, None);
        start_all(&mut c, 2, 0);
        assert_eq!(c.exited(0, 5, ExitKind::Code(1)), vec![Action::Cleanup]);
        assert_eq!(c.phase(0), ServicePhase::Finished(ExitKind::Code(1)));
        assert_eq!(c.phase(1), ServicePhase::Running { since_ns: 0 });
        assert_eq!(
            c.exited(1, 6, ExitKind::Success),
            vec![Action::Cleanup, Action::StopAll(Outcome::Complete)]
        );
    }

    #[test]
    fn ends_run_and_fatal_codes() {
        let mut end = plan(RestartMode::OnFailure);
        end.ends_run = true;
        end.fatal_codes = vec![3];
        let mut c = RestartMachine::new(vec![plan(RestartMode::Always), end.clone()], 0, None);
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
        let mut c = RestartMachine::new(vec![end], 0, None);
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
        let mut c = RestartMachine::new(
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
        let mut c = RestartMachine::new(vec![plan(RestartMode::Always)], 0, None);
        start_all(&mut c, 1, 0);
        assert_eq!(c.interrupt(), vec![Action::StopAll(Outcome::Interrupted)]);
        assert_eq!(c.interrupt(), vec![]);
        assert_eq!(Outcome::Interrupted.exit_code(), 130);
    }

    #[test]
    fn start_failures_follow_the_policy_without_cleanup() {
        let mut c = RestartMachine::new(vec![plan(RestartMode::OnFailure)], 0, None);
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

mod watchdog {
    use super::*;

    fn watched(ms: u64) -> ServicePlan {
        ServicePlan {
            policy: RestartPolicy {
                mode: RestartMode::Always,
                ..RestartPolicy::default()
            },
            ends_run: false,
            fatal_codes: vec![],
            watchdog: Some(Duration::from_millis(ms)),
            watchdog_start: Duration::from_secs(5),
            optional: false,
        }
    }

    fn start(c: &mut RestartMachine, t: u64) {
        assert_eq!(c.poll(t), vec![Action::Start(0)]);
        c.started(0, t);
    }

    #[test]
    fn silent_after_start_is_killed_after_the_start_grace() {
        let mut c = RestartMachine::new(vec![watched(1000)], 0, None);
        start(&mut c, 0);
        assert_eq!(c.next_deadline(), Some(5_000 * MS));
        assert_eq!(c.poll(5_000 * MS - 1), vec![]);
        assert_eq!(
            c.poll(5_000 * MS),
            vec![Action::Kill {
                service: 0,
                silent_ns: 5_000 * MS
            }]
        );
        // Asked once, not again while the kill is under way.
        assert_eq!(c.poll(6_000 * MS), vec![]);
        assert_eq!(c.next_deadline(), None);
    }

    #[test]
    fn heartbeats_keep_it_alive_and_silence_kills_then_restarts() {
        let mut c = RestartMachine::new(vec![watched(1000)], 0, None);
        start(&mut c, 0);
        for k in 1..=20 {
            c.heartbeat(0, k * 250 * MS);
            assert_eq!(c.poll(k * 250 * MS + 999 * MS), vec![]);
        }
        let last = 20 * 250 * MS;
        assert_eq!(c.watchdog_deadline(0), Some(last + 1_000 * MS));
        // SIGSTOP: no more heartbeats.
        assert_eq!(
            c.poll(last + 1_000 * MS),
            vec![Action::Kill {
                service: 0,
                silent_ns: 1_000 * MS
            }]
        );
        // A late heartbeat (queued before the stop) does not call it off.
        c.heartbeat(0, last + 1_001 * MS);
        assert_eq!(c.watchdog_deadline(0), None);
        // The SIGKILL's exit is a watchdog timeout, restarted by the policy.
        let t = last + 1_010 * MS;
        assert_eq!(c.exited(0, t, ExitKind::Signal(9)), vec![Action::Cleanup]);
        assert_eq!(c.last_exit(0), Some(ExitKind::WatchdogTimeout));
        assert_eq!(
            c.phase(0),
            ServicePhase::Backoff {
                until_ns: t + 100 * MS
            }
        );
        assert_eq!(c.poll(t + 100 * MS), vec![Action::Start(0)]);
        c.started(0, t + 100 * MS);
        assert_eq!(c.restarts(0), 1);
        // Re-armed with the start grace.
        assert_eq!(c.watchdog_deadline(0), Some(t + 100 * MS + 5_000 * MS));
        // A crash of its own is still a crash.
        assert_eq!(
            c.exited(0, t + 200 * MS, ExitKind::Signal(11)),
            vec![Action::Cleanup]
        );
        assert_eq!(c.last_exit(0), Some(ExitKind::Signal(11)));
    }

    #[test]
    fn trigger_fires_at_once_and_no_watchdog_means_no_kill() {
        let mut c = RestartMachine::new(vec![watched(1000)], 0, None);
        start(&mut c, 0);
        c.heartbeat(0, 10);
        c.watchdog_trigger(0, 20);
        assert!(matches!(c.poll(20)[..], [Action::Kill { service: 0, .. }]));
        let mut plan = watched(1000);
        plan.watchdog = None;
        let mut c = RestartMachine::new(vec![plan], 0, None);
        start(&mut c, 0);
        c.heartbeat(0, 10);
        c.watchdog_trigger(0, 20);
        assert_eq!(c.poll(3_600_000 * MS), vec![]);
        assert_eq!(c.next_deadline(), None);
    }

    #[test]
    fn budget_still_applies_to_watchdog_restarts() {
        let mut p = watched(100);
        p.policy.max_restarts = 1;
        let mut c = RestartMachine::new(vec![p], 0, None);
        start(&mut c, 0);
        c.heartbeat(0, 0);
        assert!(matches!(c.poll(100 * MS)[..], [Action::Kill { .. }]));
        c.exited(0, 101 * MS, ExitKind::Signal(9));
        assert_eq!(c.poll(201 * MS), vec![Action::Start(0)]);
        c.started(0, 201 * MS);
        c.heartbeat(0, 201 * MS);
        assert!(matches!(c.poll(301 * MS)[..], [Action::Kill { .. }]));
        assert_eq!(
            c.exited(0, 302 * MS, ExitKind::Signal(9)),
            vec![
                Action::Cleanup,
                Action::StopAll(Outcome::RestartBudget { service: 0 })
            ]
        );
    }

    #[test]
    fn notifications_parse() {
        use crate::supervisor::parse_notification;
        let n = parse_notification(b"READY=1\nWATCHDOG=1\nSTATUS=vertices 3\n");
        assert!(n.alive && !n.trigger);
        assert_eq!(n.status.as_deref(), Some("vertices 3"));
        assert!(parse_notification(b"WATCHDOG=1").alive);
        assert!(parse_notification(b"WATCHDOG=trigger").trigger);
        let n = parse_notification(b"READY=0\nMAINPID=4\n\xff");
        assert_eq!(n, Default::default());
    }

    #[test]
    fn launch_file_setting() {
        let f = p(r#"format = "vtm-launch/1"
log_file = "${run_dir}/run.log"
[[service]]
name = "v"
binary = "vtm-explorer"
watchdog_ms = 1500
chaos = false
[[service]]
name = "w"
binary = "vtm-explorer"
"#)
        .unwrap();
        assert_eq!(f.services[0].watchdog, Some(Duration::from_millis(1500)));
        assert!(!f.services[0].chaos);
        assert_eq!(f.services[1].watchdog, None);
        assert!(f.services[1].chaos);
        assert_eq!(f.log_file, Some(f.run_dir.join("run.log")));
        let (line, msg) = first_err(p(r#"format = "vtm-launch/1"
[[service]]
name = "v"
binary = "vtm-explorer"
watchdog_ms = 5
"#));
        assert_eq!(line, Some(5));
        assert!(msg.contains("watchdog_ms = 5 is too short"), "{msg}");
    }
}

mod chaos {
    use crate::chaos::*;
    use std::time::Duration;

    fn cands() -> Vec<Candidate> {
        [(1, true), (2, true), (3, false), (4, true)]
            .iter()
            .map(|&(service, can_stop)| Candidate { service, can_stop })
            .collect()
    }

    #[test]
    fn a_schedule_every_gap_has_its_faults_that_far_apart() {
        let cfg = ChaosConfig::new(5, 6).every(Duration::from_secs(7));
        let at: Vec<u128> = schedule(&cfg, &cands())
            .iter()
            .map(|f| f.at.as_millis())
            .collect();
        // The first at first_after (a zero span leaves no random part), then every 7 s.
        assert_eq!(at, vec![3000, 10_000, 17_000, 24_000, 31_000, 38_000]);
    }

    #[test]
    fn same_seed_same_schedule_other_seed_other() {
        let a = schedule(&ChaosConfig::new(7, 6), &cands());
        assert_eq!(a, schedule(&ChaosConfig::new(7, 6), &cands()));
        assert_ne!(a, schedule(&ChaosConfig::new(8, 6), &cands()));
        assert_eq!(a.len(), 6);
    }

    #[test]
    fn every_candidate_before_repeats_spaced_and_stop_only_with_a_watchdog() {
        for seed in 0..200 {
            let cfg = ChaosConfig::new(seed, 9);
            let f = schedule(&cfg, &cands());
            let mut first4: Vec<usize> = f[..4].iter().map(|f| f.service).collect();
            first4.sort();
            assert_eq!(first4, [1, 2, 3, 4], "seed {seed}: {f:?}");
            assert!(f[0].at >= cfg.first_after);
            for w in f.windows(2) {
                let gap = w[1].at - w[0].at;
                assert!(
                    gap >= cfg.gap_min && gap <= cfg.gap_max,
                    "seed {seed}: {f:?}"
                );
                assert_ne!(w[0].service, w[1].service, "seed {seed}: {f:?}");
            }
            assert!(f
                .iter()
                .all(|f| f.service != 3 || f.kind == FaultKind::Kill));
        }
        // Both kinds occur over the seeds.
        let all: Vec<Fault> = (0..20)
            .flat_map(|s| schedule(&ChaosConfig::new(s, 4), &cands()))
            .collect();
        assert!(all.iter().any(|f| f.kind == FaultKind::Stop));
        assert!(all.iter().any(|f| f.kind == FaultKind::Kill));
    }

    #[test]
    fn no_candidates_no_faults_and_one_candidate_repeats() {
        assert!(schedule(&ChaosConfig::new(1, 5), &[]).is_empty());
        let one = [Candidate {
            service: 2,
            can_stop: false,
        }];
        let f = schedule(&ChaosConfig::new(1, 3), &one);
        assert!(f
            .iter()
            .all(|f| f.service == 2 && f.kind == FaultKind::Kill));
    }

    #[test]
    fn report_lists_each_fault_and_the_verdict() {
        let f = schedule(&ChaosConfig::new(3, 3), &cands());
        let mut r: Vec<FaultRecord> = f
            .iter()
            .map(|f| FaultRecord::new(*f, format!("s{}", f.service)))
            .collect();
        r[0].injected_ns = Some(10_000_000_000);
        r[0].pid = Some(42);
        r[0].restarted_ns = Some(10_250_000_000);
        r[1].injected_ns = Some(20_000_000_000);
        r[1].pid = Some(43);
        r[1].watchdog_ns = Some(21_000_000_000);
        let text = report(
            3,
            &r,
            &Verdict::Wrong("explorer ended with exit 4".into()),
            21_500_000_000,
        );
        assert!(
            text.starts_with(
                "chaos report (seed 3): 2 of 3 faults injected, 1 of 2 faulted services restarted"
            ),
            "{text}"
        );
        assert!(text.contains("(pid 42), restarted after 0.25 s"), "{text}");
        assert!(
            text.contains(
                "watchdog kill after 1.00 s, not restarted before the run ended 1.50 s later"
            ),
            "{text}"
        );
        assert!(
            text.contains("not injected (the run ended first)"),
            "{text}"
        );
        assert!(
            text.contains("restart times: mean 0.25 s, worst 0.25 s"),
            "{text}"
        );
        assert!(
            text.ends_with("map: WRONG (explorer ended with exit 4)"),
            "{text}"
        );
        assert_eq!(r[0].restart_time(), Some(Duration::from_millis(250)));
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
