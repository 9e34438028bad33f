//! `launch/vtm check` and `vtm-launch --check` on good and bad launch files:
//! a bad file is a clear error naming the file and the line, exit status 2.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn launcher() -> PathBuf {
    PathBuf::from(env!("CARGO_BIN_EXE_vtm-launch"))
}

fn script() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("vtm")
}

/// Runs `launch/vtm ARGS` with the binaries cargo just built (no release build).
fn vtm(args: &[&str]) -> Output {
    let bin_dir = launcher().parent().unwrap().to_path_buf();
    Command::new("bash")
        .arg(script())
        .args(args)
        .env("VTM_BIN_DIR", bin_dir)
        .output()
        .expect("run launch/vtm")
}

fn scratch_file(name: &str, text: &str) -> PathBuf {
    // Under the target directory, next to the binaries, so nothing leaks into /tmp.
    let dir = launcher()
        .parent()
        .unwrap()
        .join("launch-cli-scratch")
        .join(std::process::id().to_string());
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

#[test]
fn vtm_check_of_a_bad_launch_file_names_the_line() {
    // Line 7: the explorer subscribes to vision/crossing, which nobody
    // publishes (vision is missing). Line 10: a duplicate name.
    let bad = scratch_file(
        "bad.toml",
        "format = \"vtm-launch/1\"\n\n[[service]]\nname = \"sim\"\nbinary = \"vtm-sim\"\n\n[[service]]\nname = \"explorer\"\nbinary = \"vtm-explorer\"\n[[service]]\nname = \"sim\"\nbinary = \"vtm-base\"\n",
    );
    let out = vtm(&["check", bad.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "stderr: {err}");
    let file = bad.display().to_string();
    assert!(
        err.contains(&format!("{file}:7: service \"explorer\" subscribes to \"vision/crossing\" but no service publishes it")),
        "{err}"
    );
    assert!(
        err.contains(&format!(
            "{file}:10: duplicate service name \"sim\" (first defined on line 3)"
        )),
        "{err}"
    );
    // The base driver needs steering: also reported, on its own line.
    assert!(
        err.contains(&format!(
            "{file}:10: service \"sim\" subscribes to \"vision/steering\""
        )),
        "{err}"
    );

    // A TOML syntax error is reported with its line too.
    let broken = scratch_file(
        "broken.toml",
        "format = \"vtm-launch/1\"\n[[service]]\nname = \"x\nbinary = 3\n",
    );
    let out = vtm(&["check", broken.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains(&format!("{}:3:", broken.display())), "{err}");
}

#[test]
fn vtm_check_accepts_the_shipped_launch_files() {
    for f in ["sim.toml", "robot.toml", "replay.toml"] {
        let p = Path::new(env!("CARGO_MANIFEST_DIR")).join(f);
        let out = vtm(&["check", p.to_str().unwrap()]);
        let so = String::from_utf8_lossy(&out.stdout);
        assert!(
            out.status.success(),
            "{f}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        assert!(so.contains(": ok: "), "{so}");
    }
}

#[test]
fn reserved_and_unknown_subcommands() {
    let out = vtm(&["record"]);
    assert_eq!(out.status.code(), Some(64));
    assert!(String::from_utf8_lossy(&out.stderr).contains("sim --record FILE"));
    let out = vtm(&["replay"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("usage: launch/vtm replay FILE"));
    let out = vtm(&["replay", "/nonexistent/r.mcap", "--step"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("/nonexistent/r.mcap not found"));
    let out = vtm(&["frobnicate"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("unknown command frobnicate"));
    let out = vtm(&["sim", "--world", "/nonexistent/w.toml"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("/nonexistent/w.toml not found"));
}

#[test]
fn launcher_usage_errors() {
    let out = Command::new(launcher()).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    let out = Command::new(launcher())
        .args(["--check", "/nonexistent.toml"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("cannot read the launch file"));
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("sim.toml");
    let out = Command::new(launcher())
        .arg("--check")
        .arg(&p)
        .args(["--set", "novalue"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
}

#[test]
fn cleanup_reports_what_it_found() {
    let out = Command::new(launcher()).arg("--cleanup").output().unwrap();
    let so = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(so.starts_with("iceoryx2 cleanup: "), "{so}");
    assert!(so.contains("dead nodes removed"), "{so}");
}

#[test]
fn status_prints_the_status_file() {
    let file = scratch_file(
        "launch-status.json",
        r#"{"format":"vtm-launch-status/1","namespace":"nsq","launch_file":"launch/sim.toml","launcher_pid":42,"state":"running","outcome":null,"exit_code":null,
           "services":[{"name":"sim","binary":"/b/vtm-sim","pid":100,"restarts":0,"state":"running","last_exit":null},
                       {"name":"vision","binary":"/b/vtm-vision","pid":null,"restarts":3,"state":"backoff","last_exit":"signal 9"}]}"#,
    );
    let out = vtm(&[
        "status",
        "--run-dir",
        file.parent().unwrap().to_str().unwrap(),
    ]);
    let so = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let lines: Vec<&str> = so.lines().collect();
    assert_eq!(
        lines[0],
        "launch/sim.toml (namespace nsq, launcher pid 42): running"
    );
    assert!(
        lines[2]
            .split_whitespace()
            .eq(["sim", "running", "100", "0", "-"]),
        "{so}"
    );
    assert!(
        lines[3]
            .split_whitespace()
            .eq(["vision", "backoff", "-", "3", "signal", "9"]),
        "{so}"
    );
    let out = vtm(&["status", "--run-dir", "/nonexistent"]);
    assert_eq!(out.status.code(), Some(1));
}

/// `install-deps --find-libclang` on faked library layouts: the C library
/// bindgen loads counts, the C++ library `libclang-cpp` alone does not (the
/// fresh-machine image ships only `libclang-cpp.so.14`).
#[test]
fn libclang_detection_accepts_what_bindgen_loads_and_nothing_else() {
    let install = Path::new(env!("CARGO_MANIFEST_DIR")).join("install-deps");
    let root = launcher()
        .parent()
        .unwrap()
        .join("libclang-layouts")
        .join(std::process::id().to_string());
    let find = |layout: &str, files: &[&str]| -> Output {
        let d = root.join(layout);
        std::fs::create_dir_all(&d).unwrap();
        for f in files {
            std::fs::write(d.join(f), b"").unwrap();
        }
        Command::new("bash")
            .arg(&install)
            .arg("--find-libclang")
            .env(
                "VTM_LIBCLANG_DIRS",
                format!("{} {}", root.join("none").display(), d.display()),
            )
            .output()
            .expect("run install-deps")
    };
    // The fresh machine: Debian's libclang-cpp14 alone.
    let out = find("cpp-only", &["libclang-cpp.so.14", "libclang-cpp.so"]);
    assert_eq!(out.status.code(), Some(1), "{out:?}");
    assert!(out.stdout.is_empty(), "{out:?}");
    // Debian's libclang1-14 and libclang-14-dev, in the system and the LLVM layouts.
    for (layout, files, want) in [
        (
            "libclang1",
            &["libclang-cpp.so.14", "libclang-14.so.1"][..],
            "libclang-14.so.1",
        ),
        (
            "llvm-dev",
            &["libclang.so", "libclang-cpp.so"][..],
            "libclang.so",
        ),
        ("llvm-runtime", &["libclang.so.1"][..], "libclang.so.1"),
        (
            "versioned",
            &["libclang-14.0.6.so"][..],
            "libclang-14.0.6.so",
        ),
    ] {
        let out = find(layout, files);
        assert_eq!(out.status.code(), Some(0), "{layout}: {out:?}");
        let got = String::from_utf8_lossy(&out.stdout);
        assert_eq!(
            got.trim(),
            root.join(layout).join(want).display().to_string(),
            "{layout}"
        );
    }
    let _ = std::fs::remove_dir_all(&root);
}
