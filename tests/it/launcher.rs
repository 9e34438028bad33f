//! The launcher with real processes: `vtm-launch` supervising `vtm-heartbeat`
//! services (each a real iceoryx2 node with a publisher/subscriber pair in an
//! `EventLoop`).
//!
//! Ground truth is the operating system, not the launcher's own view: pids
//! from the launcher's status file are checked against `/proc`, iceoryx2
//! nodes are read from their files under `/tmp/iceoryx2/nodes`, and leaks
//! are counted in `/dev/shm` and `/tmp/iceoryx2`. iceoryx2's shared-memory
//! file names carry the ids of the ports and nodes that own them (not the
//! service name), so the files of this test's namespace are those naming an
//! id harvested from this namespace's node directories during the test.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use serde_json::Value;

use crate::common::{bin, scratch, unique_ns, wait_for};

const IOX_ROOT: &str = "/tmp/iceoryx2";

/// An iceoryx2 node as its files describe it.
#[derive(Debug, Clone)]
struct NodeFile {
    name: String,
    pid: u32,
    /// Ports the node has opened so far (`*.port_tag` files).
    ports: usize,
}

/// True when `pid` is a live process (a zombie counts as dead).
fn process_alive(pid: u32) -> bool {
    match std::fs::read_to_string(format!("/proc/{pid}/stat")) {
        // The state follows the parenthesised command name.
        Ok(stat) => stat
            .rsplit_once(')')
            .and_then(|(_, rest)| rest.split_whitespace().next())
            .is_some_and(|state| state != "Z" && state != "X"),
        Err(_) => false,
    }
}

fn toml_value<'a>(text: &'a str, key: &str) -> Option<&'a str> {
    text.lines().find_map(|l| {
        let (k, v) = l.split_once('=')?;
        (k.trim() == key).then(|| v.trim().trim_matches('"'))
    })
}

/// The nodes of namespace `ns` (node names are `<ns>-<service>`), and the
/// ids (node and port ids) found in their directories, added to `ids`.
fn nodes_of(ns: &str, ids: &mut BTreeSet<String>) -> Vec<NodeFile> {
    let mut out = Vec::new();
    let Ok(dir) = std::fs::read_dir(Path::new(IOX_ROOT).join("nodes")) else {
        return out;
    };
    for e in dir.flatten() {
        let Ok(details) = std::fs::read_to_string(e.path().join("iox2_node.details")) else {
            continue;
        };
        let name = toml_value(&details, "name").unwrap_or_default().to_string();
        if !name.starts_with(&format!("{ns}-")) {
            continue;
        }
        ids.insert(e.file_name().to_string_lossy().to_string());
        let mut ports = 0;
        if let Ok(files) = std::fs::read_dir(e.path()) {
            for f in files.flatten() {
                let f = f.file_name().to_string_lossy().to_string();
                if let Some(port) = f
                    .strip_prefix("iox2_")
                    .and_then(|f| f.strip_suffix(".port_tag"))
                {
                    ids.insert(port.to_string());
                    ports += 1;
                }
            }
        }
        let pid = toml_value(&details, "process")
            .and_then(|p| p.parse().ok())
            .unwrap_or(0);
        out.push(NodeFile { name, pid, ports });
    }
    out
}

/// Static service files of namespace `ns` under /tmp/iceoryx2/services.
fn services_of(ns: &str) -> usize {
    let Ok(dir) = std::fs::read_dir(Path::new(IOX_ROOT).join("services")) else {
        return 0;
    };
    let tag = format!("service_name = \"{ns}/");
    dir.flatten()
        .filter(|e| std::fs::read_to_string(e.path()).is_ok_and(|t| t.contains(&tag)))
        .count()
}

/// Files in /dev/shm and directly under /tmp/iceoryx2 naming one of `ids`.
fn files_naming(ids: &BTreeSet<String>) -> Vec<String> {
    let mut out = Vec::new();
    for d in ["/dev/shm", IOX_ROOT] {
        let Ok(dir) = std::fs::read_dir(d) else {
            continue;
        };
        for e in dir.flatten() {
            let name = e.file_name().to_string_lossy().to_string();
            if ids.iter().any(|id| name.contains(&format!("_{id}"))) {
                out.push(format!("{d}/{name}"));
            }
        }
    }
    out.sort();
    out
}

/// A running `vtm-launch`, killed (with its services) if the test fails.
struct Launcher {
    child: Option<Child>,
    status: PathBuf,
    log: PathBuf,
}

impl Launcher {
    fn start(file: &Path, ns: &str, run_dir: &Path, extra: &[&str]) -> Launcher {
        let log = run_dir.with_extension("log");
        let out = std::fs::File::create(&log).expect("launcher log file");
        let child = Command::new(bin("vtm-launch"))
            .arg(file)
            .args(["--namespace", ns, "--run-dir"])
            .arg(run_dir)
            .args(extra)
            .stdout(out.try_clone().expect("log fd"))
            .stderr(out)
            .stdin(Stdio::null())
            .spawn()
            .expect("start vtm-launch");
        Launcher {
            child: Some(child),
            status: run_dir.join("launch-status.json"),
            log,
        }
    }

    fn status(&self) -> Option<Value> {
        let text = std::fs::read_to_string(&self.status).ok()?;
        serde_json::from_str(&text).ok()
    }

    /// `(name, pid)` of every service, `None` pid when not running.
    fn pids(&self) -> Option<Vec<(String, Option<u32>, u64)>> {
        let st = self.status()?;
        st["services"]
            .as_array()?
            .iter()
            .map(|s| {
                Some((
                    s["name"].as_str()?.to_string(),
                    s["pid"].as_u64().map(|p| p as u32),
                    s["restarts"].as_u64()?,
                ))
            })
            .collect()
    }

    fn log(&self) -> String {
        let text = std::fs::read_to_string(&self.log).unwrap_or_default();
        let lines: Vec<&str> = text.lines().collect();
        lines[lines.len().saturating_sub(40)..].join("\n")
    }

    fn pid(&self) -> u32 {
        self.child.as_ref().map(|c| c.id()).unwrap_or(0)
    }

    /// Waits (bounded) for the launcher to exit; its exit code.
    fn wait_exit(&mut self, timeout: Duration) -> Option<i32> {
        let child = self.child.as_mut()?;
        let st = wait_for(timeout, || child.try_wait().ok().flatten())?;
        self.child = None;
        Some(st.code().unwrap_or(-1))
    }
}

impl Drop for Launcher {
    fn drop(&mut self) {
        if let Some(mut c) = self.child.take() {
            if let Some(pids) = self.pids() {
                for (_, pid, _) in pids {
                    if let Some(p) = pid {
                        crate::common::signal(-(p as i32), nix::sys::signal::Signal::SIGKILL);
                    }
                }
            }
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

/// Sends signal number `sig` to `pid` (a process already gone is ignored).
fn kill(pid: u32, sig: i32) {
    let sig = nix::sys::signal::Signal::try_from(sig).expect("a valid signal number");
    crate::common::signal(pid as i32, sig);
}

/// Ports of heartbeats a, b, c below: a publisher and a notifier per
/// published topic, a subscriber and a listener per subscription.
const PORTS: [usize; 3] = [4, 4, 6];
/// Their files: one data segment per publisher (3), per listener an
/// `event_mgmt` in /dev/shm and an `.event` in /tmp/iceoryx2 (4 + 4), one
/// connection per publisher-subscriber pair (steering: b, c; odometry: a, c).
const FILES: usize = 3 + 4 + 4 + 4;

const SIGKILL: i32 = 9;
const SIGTERM: i32 = 15;

/// A `[[service]]` running `vtm-heartbeat` with its ports declared.
fn heartbeat_service(
    name: &str,
    publishes: &[&str],
    subscribes: &[&str],
    more_args: &[&str],
    extra: &str,
) -> String {
    let hb = bin("vtm-heartbeat");
    let mut args = vec![format!("\"--name\", \"{name}\"")];
    args.extend(publishes.iter().map(|t| format!("\"--publish\", \"{t}\"")));
    args.extend(
        subscribes
            .iter()
            .map(|t| format!("\"--subscribe\", \"{t}\"")),
    );
    args.extend(more_args.iter().map(|a| format!("\"{a}\"")));
    let list = |v: &[&str]| {
        v.iter()
            .map(|t| format!("\"{t}\""))
            .collect::<Vec<_>>()
            .join(", ")
    };
    format!(
        "[[service]]\nname = \"{name}\"\nbinary = \"{}\"\nargs = [{}]\npublishes = [{}]\nsubscribes = [{}]\n{extra}\n",
        hb.display(),
        args.join(", "),
        list(publishes),
        list(subscribes),
    )
}

/// Kill/restart cycles: each SIGKILLed service is back (the restart times
/// are printed, not asserted: the machine may be loaded), the others keep
/// their pids; after 50 cycles no dead node and no leaked file of
/// the namespace remain; after SIGTERM to the launcher nothing remains.
#[test]
fn launcher_restarts_killed_services_without_leaks() {
    let ns = unique_ns("launch");
    let dir = scratch(&ns);
    let run_dir = dir.join("run");
    let policy = "restart = \"always\"\nbackoff_ms = 20\nbackoff_max_ms = 200\nmax_restarts = 500\nrestart_window_s = 60";
    let file = dir.join("heartbeats.toml");
    let text = format!(
        "format = \"vtm-launch/1\"\nstop_grace_ms = 5000\n\n{}{}{}",
        heartbeat_service("a", &["vision/steering"], &["base/odometry"], &[], policy),
        heartbeat_service("b", &["base/odometry"], &["vision/steering"], &[], policy),
        heartbeat_service(
            "c",
            &["base/compass"],
            &["vision/steering", "base/odometry"],
            &[],
            policy
        ),
    );
    std::fs::write(&file, text).unwrap();

    let mut ids = BTreeSet::new();
    assert!(nodes_of(&ns, &mut ids).is_empty());
    assert_eq!(services_of(&ns), 0);

    let mut l = Launcher::start(&file, &ns, &run_dir, &[]);
    // All three up, each with its node alive.
    let complete = |ids: &mut BTreeSet<String>, k: usize, pid: u32| {
        nodes_of(&ns, ids)
            .iter()
            .any(|n| n.pid == pid && n.ports == PORTS[k] && process_alive(pid))
    };
    let pids = wait_for(Duration::from_secs(20), || {
        let p = l.pids()?;
        let pids: Vec<u32> = p.iter().filter_map(|s| s.1).collect();
        (pids.len() == 3 && services_of(&ns) == 6 && (0..3).all(|k| complete(&mut ids, k, pids[k])))
            .then_some(pids)
    })
    .unwrap_or_else(|| panic!("services did not come up; launcher log:\n{}", l.log()));
    let launched_services = services_of(&ns);
    assert!(
        launched_services >= 6,
        "3 topics + 3 event services, got {launched_services}"
    );
    // Connections appear as peers meet; wait for the full set.
    let baseline = wait_for(Duration::from_secs(10), || {
        Some(files_naming(&ids).len()).filter(|&n| n == FILES)
    })
    .unwrap_or_else(|| {
        panic!(
            "expected {FILES} files of the namespace, found:\n{}",
            files_naming(&ids).join("\n")
        )
    });

    let mut pids = pids;
    let mut worst = Duration::ZERO;
    for cycle in 0..50 {
        let victim = cycle % 3;
        let old = pids[victim];
        let t0 = Instant::now();
        kill(old, SIGKILL);
        // A generous bound: a restart takes ~0.2 s (the figure is printed below).
        let new = wait_for(Duration::from_secs(15), || {
            let p = l.pids()?;
            p[victim].1.filter(|&pid| pid != old)
        })
        .unwrap_or_else(|| panic!("cycle {cycle}: not restarted; log:\n{}", l.log()));
        let took = t0.elapsed();
        worst = worst.max(took);
        let now = l.pids().unwrap();
        for (k, pid) in pids.iter().enumerate() {
            if k != victim {
                assert_eq!(
                    now[k].1,
                    Some(*pid),
                    "cycle {cycle}: service {k} was touched"
                );
                assert!(process_alive(*pid));
            }
        }
        assert!(
            !process_alive(old),
            "cycle {cycle}: killed pid {old} is a zombie or alive"
        );
        pids[victim] = new;
        // The restarted process has its node (and ports) before the next kill.
        wait_for(Duration::from_secs(5), || {
            complete(&mut ids, victim, new).then_some(())
        })
        .unwrap_or_else(|| panic!("cycle {cycle}: no node for pid {new}; log:\n{}", l.log()));
    }
    let st = l.pids().unwrap();
    let restarts: u64 = st.iter().map(|s| s.2).sum();
    assert_eq!(restarts, 50, "{st:?}");

    // No dead node of the namespace: every node file belongs to a live process
    // that is one of the current services.
    let settled = wait_for(Duration::from_secs(5), || {
        let nodes = nodes_of(&ns, &mut ids);
        let mut names: Vec<String> = nodes.iter().map(|n| n.name.clone()).collect();
        names.sort();
        (names == [format!("{ns}-a"), format!("{ns}-b"), format!("{ns}-c")]
            && nodes
                .iter()
                .all(|n| process_alive(n.pid) && pids.contains(&n.pid)))
        .then_some(nodes)
    });
    let nodes = nodes_of(&ns, &mut ids);
    assert!(settled.is_some(), "nodes after 50 cycles: {nodes:?}");
    vtm_runtime::runtime::init_logging();
    // iceoryx2's own view agrees (other users' dead nodes may pass by; ours are gone).
    let (alive, dead) = wait_for(Duration::from_secs(5), || {
        vtm_runtime::runtime::count_nodes()
            .ok()
            .filter(|c| c.1 == 0)
    })
    .unwrap_or_else(|| vtm_runtime::runtime::count_nodes().unwrap());
    assert!(alive >= 3);
    if dead > 0 {
        // Not ours: ours were checked above against /proc.
        eprintln!("note: {dead} dead nodes of other users/namespaces are listed");
    }
    let files = wait_for(Duration::from_secs(10), || {
        Some(files_naming(&ids)).filter(|f| f.len() == baseline)
    })
    .unwrap_or_else(|| files_naming(&ids));
    assert!(
        files.len() <= baseline,
        "after 50 kill/restart cycles {} files of the namespace, {baseline} at the start:\n{}",
        files.len(),
        files.join("\n")
    );
    assert_eq!(services_of(&ns), launched_services);
    eprintln!(
        "50 kill/restart cycles: worst restart {worst:?}; {} namespace files (baseline {baseline}); {} node ids harvested",
        files.len(),
        ids.len()
    );

    // Clean shutdown: SIGTERM to the launcher stops everything, in reverse order.
    kill(l.pid(), SIGTERM);
    let code = l.wait_exit(Duration::from_secs(30));
    assert_eq!(code, Some(130), "launcher exit; log:\n{}", l.log());
    for pid in &pids {
        assert!(
            !process_alive(*pid),
            "service pid {pid} survived the launcher"
        );
    }
    let log = std::fs::read_to_string(&l.log).unwrap();
    let stop_order: Vec<&str> = log
        .lines()
        .filter_map(|line| line.strip_prefix("[vtm-launch] ")?.strip_suffix(" stopped"))
        .map(|s| s.split(' ').next().unwrap_or(""))
        .collect();
    assert_eq!(stop_order, ["c", "b", "a"], "stop order; log:\n{log}");
    let st = l.status().unwrap();
    assert_eq!(st["state"], "done");
    assert!(
        nodes_of(&ns, &mut ids).is_empty(),
        "nodes remain after shutdown"
    );
    assert_eq!(services_of(&ns), 0, "services remain after shutdown");
    let left = files_naming(&ids);
    assert!(
        left.is_empty(),
        "files remain after shutdown:\n{}",
        left.join("\n")
    );
}

/// Exit statuses: complete (ends_run service exits 0, its last line is the
/// summary), time limit, a `never` service failing, a fatal exit code.
#[test]
fn launcher_exit_status_says_how_the_run_ended() {
    let run = |tag: &str, services: String, extra: &[&str]| {
        let ns = unique_ns(tag);
        let dir = scratch(&ns);
        let file = dir.join("l.toml");
        std::fs::write(&file, format!("format = \"vtm-launch/1\"\n\n{services}")).unwrap();
        let mut l = Launcher::start(&file, &ns, &dir.join("run"), extra);
        let code = l.wait_exit(Duration::from_secs(20));
        let log = std::fs::read_to_string(&l.log).unwrap_or_default();
        (code, log, l.status())
    };
    let steady = heartbeat_service(
        "steady",
        &["vision/steering"],
        &[],
        &[],
        "restart = \"always\"",
    );
    let ender = heartbeat_service(
        "ender",
        &[],
        &["vision/steering"],
        &["--exit-after-ms", "300"],
        "ends_run = true\nreport_last_line = true",
    );
    let (code, log, st) = run("done", format!("{steady}{ender}"), &[]);
    assert_eq!(code, Some(0), "{log}");
    assert!(
        log.lines()
            .last()
            .unwrap_or("")
            .starts_with("heartbeat ender stopping: received"),
        "the summary line comes last:\n{log}"
    );
    assert_eq!(st.unwrap()["outcome"], "complete");

    let (code, log, st) = run("limit", steady.clone(), &["--time-limit", "0.5"]);
    assert_eq!(code, Some(3), "{log}");
    assert_eq!(st.unwrap()["outcome"], "time limit");

    let failing = |policy: &str| {
        heartbeat_service(
            "crasher",
            &[],
            &["vision/steering"],
            &["--exit-after-ms", "200", "--exit-code", "3"],
            policy,
        )
    };
    let (code, log, _) = run(
        "never",
        format!("{steady}{}", failing("restart = \"never\"")),
        &[],
    );
    assert_eq!(code, Some(4), "{log}");
    assert!(log.contains("crasher failed"), "{log}");
    let (code, log, st) = run(
        "budget",
        format!(
            "{steady}{}",
            failing("restart = \"on-failure\"\nbackoff_ms = 10\nmax_restarts = 2")
        ),
        &[],
    );
    assert_eq!(code, Some(4), "{log}");
    assert!(log.contains("exceeded its restart budget"), "{log}");
    assert_eq!(st.unwrap()["services"][1]["restarts"], 2);

    // A service that ignores SIGTERM is SIGKILLed after the grace period.
    let stubborn = "stop_grace_ms = 300\n\n[[service]]\nname = \"stubborn\"\nbinary = \"/bin/sh\"\nargs = [\"-c\", \"trap '' TERM; echo armed; while :; do sleep 0.05; done\"]\npublishes = []\nsubscribes = []\n";
    let t0 = Instant::now();
    let (code, log, _) = run(
        "stubborn",
        format!("{stubborn}{steady}{}", ender.replace("300", "500")),
        &[],
    );
    assert_eq!(code, Some(0), "{log}");
    assert!(log.contains("[stubborn] armed"), "{log}");
    assert!(log.contains("still running after 300 ms: SIGKILL"), "{log}");
    eprintln!(
        "stubborn service stopped (SIGKILL after the 300 ms grace) in {:?}",
        t0.elapsed()
    );
}

/// The watchdog: a SIGSTOPped service (its heartbeats stop, as with a
/// deadlock) is SIGKILLed and restarted by its restart policy, logged as a
/// watchdog timeout; the services that keep beating are never touched.
/// The time from SIGSTOP to the new process is printed, and bounded only
/// generously (it is ~watchdog_ms + backoff_ms when the machine is idle).
#[test]
fn watchdog_restarts_a_stopped_service() {
    const SIGSTOP: i32 = 19;
    let ns = unique_ns("wdog");
    let dir = scratch(&ns);
    let run_dir = dir.join("run");
    let policy = "restart = \"always\"\nwatchdog_ms = 500";
    let file = dir.join("watchdog.toml");
    let text = format!(
        "format = \"vtm-launch/1\"\nstop_grace_ms = 3000\n\n{}{}{}",
        heartbeat_service(
            "a",
            &["vision/steering"],
            &["base/odometry"],
            &["--tick-ms", "50"],
            policy
        ),
        heartbeat_service(
            "b",
            &["base/odometry"],
            &["vision/steering"],
            &["--tick-ms", "50"],
            policy
        ),
        // c has no watchdog: stopped, it stays stopped.
        heartbeat_service(
            "c",
            &["base/compass"],
            &[],
            &["--tick-ms", "50"],
            "restart = \"always\""
        ),
    );
    std::fs::write(&file, text).unwrap();
    let mut l = Launcher::start(&file, &ns, &run_dir, &[]);
    let pids = wait_for(Duration::from_secs(20), || {
        let p = l.pids()?;
        let pids: Vec<u32> = p.iter().filter_map(|s| s.1).collect();
        (pids.len() == 3).then_some(pids)
    })
    .unwrap_or_else(|| panic!("services did not come up; launcher log:\n{}", l.log()));
    // Beating services are left alone well past their watchdog period.
    let calm = Instant::now() + Duration::from_secs(3);
    while Instant::now() < calm {
        let p = l.pids().unwrap_or_default();
        assert!(
            p.iter().all(|s| s.2 == 0),
            "a beating service was restarted: {p:?}; log:\n{}",
            l.log()
        );
        std::thread::sleep(Duration::from_millis(100));
    }
    let mut took = Vec::new();
    for round in 0..3 {
        let victim = round % 2;
        let old = l.pids().unwrap()[victim].1.unwrap();
        let t0 = Instant::now();
        kill(old, SIGSTOP);
        let new = wait_for(Duration::from_secs(20), || {
            l.pids()?[victim].1.filter(|&p| p != old)
        })
        .unwrap_or_else(|| {
            panic!(
                "round {round}: stopped pid {old} not restarted; log:\n{}",
                l.log()
            )
        });
        took.push(t0.elapsed());
        assert!(
            !process_alive(old),
            "round {round}: stopped pid {old} left behind"
        );
        let st = l.status().unwrap();
        assert_eq!(
            st["services"][victim]["last_exit"], "watchdog timeout (SIGKILL)",
            "{st}"
        );
        // The other watched service kept its pid.
        let other = 1 - victim;
        let now = l.pids().unwrap();
        assert!(now[other].1.is_some_and(process_alive));
        // The new one beats: it is not killed in turn.
        wait_for(Duration::from_secs(20), || {
            let p = l.pids()?;
            (p[victim].1 == Some(new)).then_some(())
        })
        .unwrap();
        let _ = new;
    }
    // A service without a watchdog is not watched: stopped, it stays.
    let c = pids[2];
    kill(c, SIGSTOP);
    std::thread::sleep(Duration::from_millis(1500));
    let p = l.pids().unwrap();
    assert_eq!(p[2].1, Some(c), "an unwatched service was restarted");
    kill(c, 18); // SIGCONT
    let log = std::fs::read_to_string(&l.log).unwrap_or_default();
    assert_eq!(
        log.matches("watchdog timeout, SIGKILL").count(),
        3,
        "one watchdog kill per SIGSTOP; log:\n{log}"
    );
    let restarts: Vec<u64> = p.iter().map(|s| s.2).collect();
    assert_eq!(restarts, [2, 1, 0]);
    // A deadlocked loop (another thread of the process still busy) is hung
    // too: the heartbeat comes from the loop that does the work.
    let hung_file = dir.join("hung.toml");
    std::fs::write(
        &hung_file,
        format!(
            "format = \"vtm-launch/1\"\n\n{}",
            heartbeat_service(
                "d",
                &["vision/steering"],
                &[],
                &["--tick-ms", "50", "--hang-after-ms", "1000"],
                "restart = \"always\"\nwatchdog_ms = 500\nmax_restarts = 50",
            )
        ),
    )
    .unwrap();
    let ns2 = unique_ns("wdhang");
    let mut h = Launcher::start(&hung_file, &ns2, &dir.join("run2"), &[]);
    wait_for(Duration::from_secs(30), || {
        let st = h.status()?;
        (st["services"][0]["restarts"].as_u64()? >= 1).then_some(())
    })
    .unwrap_or_else(|| panic!("a deadlocked service was not restarted; log:\n{}", h.log()));
    let hlog = std::fs::read_to_string(&h.log).unwrap_or_default();
    assert!(hlog.contains("[d] heartbeat d deadlocks"), "{hlog}");
    assert!(hlog.contains("d (pid "), "{hlog}");
    assert!(hlog.contains("watchdog timeout, SIGKILL"), "{hlog}");
    kill(h.pid(), SIGTERM);
    assert_eq!(
        h.wait_exit(Duration::from_secs(30)),
        Some(130),
        "{}",
        h.log()
    );
    kill(l.pid(), SIGTERM);
    assert_eq!(
        l.wait_exit(Duration::from_secs(30)),
        Some(130),
        "{}",
        l.log()
    );
    eprintln!(
        "watchdog_ms = 500, backoff 100-200 ms: SIGSTOP to new process {}",
        took.iter()
            .map(|d| format!("{:.0} ms", d.as_secs_f64() * 1e3))
            .collect::<Vec<_>>()
            .join(", ")
    );
}

/// The launch environment reaches every service (one clock epoch for the
/// launch), stdout and stderr lines are prefixed, a service with
/// `wait_for_file` starts only once the file appears and the services after
/// it wait for it, and the `ends_run` service's last line is the summary.
#[test]
fn launcher_environment_order_and_wait_for_file() {
    let ns = unique_ns("env");
    let dir = scratch(&ns);
    let run_dir = dir.join("run");
    let flag = dir.join("ready.flag");
    let file = dir.join("l.toml");
    let text = format!(
        r#"format = "vtm-launch/1"
time_scale = 2.5

[vars]
greeting = "hi"
flag = "{flag}"

[[service]]
name = "env"
binary = "/bin/sh"
args = ["-c", "echo ns=$VTM_NS scale=$VTM_TIME_SCALE epoch=$VTM_CLOCK_EPOCH_NS run=$VTM_RUN_DIR svc=$VTM_SERVICE extra=$EXTRA; echo oops >&2; exec sleep 30"]
env = {{ EXTRA = "${{greeting}}-${{ns}}" }}
restart = "never"
publishes = []
subscribes = []

[[service]]
name = "late"
binary = "/bin/sh"
args = ["-c", "echo late up; exec sleep 30"]
wait_for_file = "${{flag}}"
publishes = []
subscribes = []

[[service]]
name = "ender"
binary = "/bin/sh"
args = ["-c", "echo working; echo all done"]
ends_run = true
report_last_line = true
publishes = []
subscribes = []
"#,
        flag = flag.display()
    );
    std::fs::write(&file, text).unwrap();
    let before = vtm_runtime::clock::monotonic_ns();
    let mut l = Launcher::start(&file, &ns, &run_dir, &[]);
    let log_path = l.log.clone();
    let log = || std::fs::read_to_string(&log_path).unwrap_or_default();
    wait_for(Duration::from_secs(10), || {
        log().contains("late waits for").then_some(())
    })
    .unwrap_or_else(|| panic!("late does not wait; log:\n{}", log()));
    // Waiting: neither it nor the service after it runs.
    let st = l.pids().unwrap();
    assert!(
        st[0].1.is_some() && st[1].1.is_none() && st[2].1.is_none(),
        "{st:?}"
    );
    assert!(!log().contains("[late] late up"));
    std::fs::write(&flag, "").unwrap();
    let code = l.wait_exit(Duration::from_secs(10));
    let after = vtm_runtime::clock::monotonic_ns();
    let log = log();
    assert_eq!(code, Some(0), "{log}");
    assert!(log.contains("[late] late up"), "{log}");

    let env_line = log
        .lines()
        .find_map(|l| l.strip_prefix("[env] ns="))
        .unwrap_or_else(|| panic!("no env line:\n{log}"));
    let want = format!(
        "{ns} scale=2.5 epoch=EPOCH run={} svc=env extra=hi-{ns}",
        run_dir.display()
    );
    let epoch: u64 = env_line
        .split_whitespace()
        .find_map(|w| w.strip_prefix("epoch="))
        .and_then(|e| e.parse().ok())
        .unwrap_or_else(|| panic!("bad epoch in {env_line}"));
    assert!(
        (before..=after).contains(&epoch),
        "{before} <= {epoch} <= {after}"
    );
    assert_eq!(
        env_line.replace(&format!("epoch={epoch}"), "epoch=EPOCH"),
        want
    );
    assert!(
        log.lines().any(|l| l == "[env] oops"),
        "stderr is prefixed too:\n{log}"
    );
    assert_eq!(log.lines().last(), Some("all done"), "{log}");
    // Stopped in reverse order: late (started after env) first.
    let late = log.find("[vtm-launch] late (pid").unwrap_or(usize::MAX);
    let env = log.find("[vtm-launch] env (pid").unwrap_or(0);
    assert!(late < env, "stop order:\n{log}");
}

/// When a service dies, what it left running in its process group dies too.
#[test]
fn launcher_kills_the_leftovers_of_a_dead_service() {
    let ns = unique_ns("group");
    let dir = scratch(&ns);
    let file = dir.join("l.toml");
    std::fs::write(
        &file,
        "format = \"vtm-launch/1\"\n\n[[service]]\nname = \"parent\"\nbinary = \"/bin/sh\"\nargs = [\"-c\", \"sleep 60 & echo child=$!; exec sleep 61\"]\nrestart = \"never\"\npublishes = []\nsubscribes = []\n",
    )
    .unwrap();
    let mut l = Launcher::start(&file, &ns, &dir.join("run"), &[]);
    let log_path = l.log.clone();
    let child: u32 = wait_for(Duration::from_secs(10), || {
        let log = std::fs::read_to_string(&log_path).ok()?;
        log.lines()
            .find_map(|l| l.strip_prefix("[parent] child="))
            .and_then(|p| p.trim().parse().ok())
    })
    .unwrap_or_else(|| panic!("no child pid; log:\n{}", l.log()));
    // The status file is written just after the spawn, so the child's first
    // line can come before it.
    let leader = wait_for(Duration::from_secs(10), || l.pids().and_then(|p| p[0].1))
        .unwrap_or_else(|| panic!("no leader pid in the status file; log:\n{}", l.log()));
    assert!(process_alive(child) && process_alive(leader));
    kill(leader, SIGKILL);
    // restart = "never": the run fails (4), and the orphan went with its leader.
    assert_eq!(l.wait_exit(Duration::from_secs(10)), Some(4), "{}", l.log());
    wait_for(Duration::from_secs(5), || {
        (!process_alive(child)).then_some(())
    })
    .unwrap_or_else(|| panic!("pid {child} of the dead service's group survived"));
}

/// A second launch in a namespace whose launcher is alive is refused (two
/// launches in one namespace share topics and run directory and disturb each
/// other); once the first is gone the namespace is free again.
#[test]
fn launcher_refuses_a_namespace_in_use() {
    let ns = unique_ns("busy");
    let dir = scratch(&ns);
    let file = dir.join("l.toml");
    let steady = heartbeat_service(
        "steady",
        &["vision/steering"],
        &[],
        &[],
        "restart = \"always\"",
    );
    std::fs::write(&file, format!("format = \"vtm-launch/1\"\n\n{steady}")).unwrap();
    let run_dir = dir.join("run");
    let mut first = Launcher::start(&file, &ns, &run_dir, &[]);
    wait_for(Duration::from_secs(20), || {
        first
            .pids()?
            .iter()
            .all(|(_, pid, _)| pid.is_some())
            .then_some(())
    })
    .unwrap_or_else(|| panic!("first launch did not start:\n{}", first.log()));
    let second = Command::new(bin("vtm-launch"))
        .arg(&file)
        .args(["--namespace", &ns, "--run-dir"])
        .arg(&run_dir)
        .output()
        .unwrap();
    assert_eq!(second.status.code(), Some(2));
    let err = String::from_utf8_lossy(&second.stderr);
    assert!(err.contains("is in use by vtm-launch pid"), "{err}");
    kill(first.pid(), SIGTERM);
    assert_eq!(first.wait_exit(Duration::from_secs(20)), Some(130));
    let mut again = Launcher::start(&file, &ns, &run_dir, &["--time-limit", "1"]);
    assert_eq!(
        again.wait_exit(Duration::from_secs(20)),
        Some(3),
        "{}",
        again.log()
    );
}
