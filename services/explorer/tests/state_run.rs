//! The real `vtm-explorer` binary and its state file: a state belongs to one
//! run. A robot run never takes up the state a simulation left at the same
//! path (it is set aside and the robot starts afresh), resumes its own, and
//! refuses a symlink planted at the state path.

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::mpsc;
use std::time::Duration;

use nix::sys::signal::{kill, Signal};
use nix::unistd::Pid;

fn scratch() -> PathBuf {
    let d = std::env::temp_dir().join(format!("vtm-explorer-state-run-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Starts the explorer, waits (bounded) until it is ready or has exited,
/// stops it with SIGTERM and returns everything it logged.
fn run_until_ready(dir: &Path, args: &[&str]) -> String {
    let mut child: Child = Command::new(env!("CARGO_BIN_EXE_vtm-explorer"))
        .args(args)
        .env("VTM_NS", format!("vtmstate{}", std::process::id()))
        .env("VTM_RUN_DIR", dir.join("run"))
        .env("VTM_LOG", "info")
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start vtm-explorer");
    let (tx, rx) = mpsc::channel();
    let stderr = child.stderr.take().unwrap();
    std::thread::spawn(move || {
        for line in BufReader::new(stderr).lines().map_while(Result::ok) {
            if tx.send(line).is_err() {
                break;
            }
        }
    });
    let mut log = String::new();
    loop {
        match rx.recv_timeout(Duration::from_secs(60)) {
            Ok(line) => {
                let ready = line.contains("explorer ready");
                log.push_str(&line);
                log.push('\n');
                if ready {
                    break;
                }
            }
            Err(mpsc::RecvTimeoutError::Disconnected) => break, // it exited
            Err(mpsc::RecvTimeoutError::Timeout) => {
                let _ = child.kill();
                panic!("vtm-explorer neither became ready nor exited in 60 s:\n{log}");
            }
        }
    }
    let _ = kill(Pid::from_raw(child.id() as i32), Signal::SIGTERM);
    let status = child.wait().unwrap();
    while let Ok(line) = rx.recv_timeout(Duration::from_secs(5)) {
        log.push_str(&line);
        log.push('\n');
    }
    log.push_str(&format!("exit: {status}\n"));
    log
}

fn run_of(state: &Path) -> String {
    let v: serde_json::Value =
        serde_json::from_slice(&std::fs::read(state).expect("state file written")).unwrap();
    v["run"]
        .as_str()
        .expect("the state names its run")
        .to_string()
}

#[test]
fn a_robot_run_never_resumes_a_simulation_state() {
    let dir = scratch();
    let state = dir.join("state/explorer-state.json");
    let st = state.to_str().unwrap();
    let world = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../worlds/minimal.toml");
    let out = dir.join("out");
    let out = out.to_str().unwrap();

    // A simulation leaves its state at the path (`launch/sim.toml` names its run so).
    let sim = format!("sim:{}:1", world.display());
    let log = run_until_ready(&dir, &["--out", out, "--state", st, "--run", &sim]);
    let sim_run = run_of(&state);
    assert!(
        sim_run.starts_with("sim:") && sim_run.ends_with("minimal.toml:1"),
        "{sim_run}\n{log}"
    );
    // The state directory was made private.
    use std::os::unix::fs::PermissionsExt;
    let mode = std::fs::metadata(state.parent().unwrap())
        .unwrap()
        .permissions()
        .mode();
    assert_eq!(mode & 0o777, 0o700);

    // The robot does not take it up: it is set aside, the robot starts afresh.
    let log = run_until_ready(&dir, &["--out", out, "--state", st, "--run", "robot"]);
    assert!(log.contains("not resumed"), "{log}");
    assert!(!log.contains("resuming from the saved state"), "{log}");
    assert_eq!(run_of(&state), "robot");
    assert_eq!(run_of(&state.with_extension("json.other-run")), sim_run);

    // Its own state, it resumes.
    let log = run_until_ready(&dir, &["--out", out, "--state", st, "--run", "robot"]);
    assert!(log.contains("resuming from the saved state"), "{log}");

    // A symlink planted at the state path is refused, its target untouched.
    let victim = dir.join("victim");
    std::fs::write(&victim, b"precious").unwrap();
    std::fs::remove_file(&state).unwrap();
    std::os::unix::fs::symlink(&victim, &state).unwrap();
    let log = run_until_ready(&dir, &["--out", out, "--state", st, "--run", "robot"]);
    assert!(log.contains("symlink"), "{log}");
    assert!(!log.contains("explorer ready"), "{log}");
    assert_eq!(std::fs::read(&victim).unwrap(), b"precious");
    let _ = std::fs::remove_dir_all(&dir);
}
