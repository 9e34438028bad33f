//! Helpers shared by the integration tests: locating binaries, unique
//! namespaces, bounded waits.

#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// The workspace root.
pub fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .unwrap()
        .to_path_buf()
}

/// The directory holding the workspace's binaries for this profile
/// (`target/debug` for `cargo test`).
pub fn bin_dir() -> PathBuf {
    let exe = std::env::current_exe().expect("test executable path");
    // target/<profile>/deps/it-xxxx -> target/<profile>
    exe.parent().and_then(|p| p.parent()).unwrap().to_path_buf()
}

/// Path of a workspace binary, building it first when it is missing.
pub fn bin(name: &str) -> PathBuf {
    let p = bin_dir().join(name);
    if !p.exists() {
        let status = std::process::Command::new(env!("CARGO"))
            .args(["build", "--bin", name])
            .current_dir(root())
            .status()
            .expect("run cargo build");
        assert!(status.success(), "cargo build --bin {name} failed");
    }
    p
}

/// A namespace no other test (or run) uses.
pub fn unique_ns(tag: &str) -> String {
    use std::sync::atomic::{AtomicU32, Ordering};
    static N: AtomicU32 = AtomicU32::new(0);
    format!(
        "vtmit{}{}{}",
        tag,
        std::process::id(),
        N.fetch_add(1, Ordering::SeqCst)
    )
}

/// Polls `f` every 10 ms until it returns `Some`, or gives up after `timeout`.
pub fn wait_for<T>(timeout: Duration, mut f: impl FnMut() -> Option<T>) -> Option<T> {
    let deadline = Instant::now() + timeout;
    loop {
        if let Some(v) = f() {
            return Some(v);
        }
        if Instant::now() >= deadline {
            return None;
        }
        std::thread::sleep(Duration::from_millis(10));
    }
}

/// A scratch directory under the target dir, emptied first.
pub fn scratch(name: &str) -> PathBuf {
    let d = bin_dir().join("it-scratch").join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A `vtm-launch launch/sim.toml` run of a world in its own namespace and
/// scratch directory, as the pipeline, recovery and chaos tests start it.
pub struct SimRun {
    pub ns: String,
    pub dir: PathBuf,
    pub out: PathBuf,
    pub run_dir: PathBuf,
    pub world: PathBuf,
}

impl SimRun {
    /// Checks the service binaries are built and returns the run with the
    /// launcher command: namespace, run directory, world, output, seed 1,
    /// services logging warnings. The caller adds time scale, limits and
    /// stdio, and spawns it.
    pub fn new(tag: &str, world: &str) -> (SimRun, std::process::Command) {
        for b in [
            "vtm-sim",
            "vtm-base",
            "vtm-camera",
            "vtm-vision",
            "vtm-explorer",
        ] {
            bin(b);
        }
        let ns = unique_ns(tag);
        let dir = scratch(&ns);
        let out = dir.join("out");
        let run_dir = dir.join("run");
        let world = root().join(world);
        let mut cmd = std::process::Command::new(bin("vtm-launch"));
        cmd.arg(root().join("launch/sim.toml"))
            .args(["--bin-dir", bin_dir().to_str().unwrap()])
            .args(["--namespace", &ns])
            .args(["--run-dir", run_dir.to_str().unwrap()])
            .args(["--set", &format!("world={}", world.display())])
            .args(["--set", &format!("out={}", out.display())])
            .args(["--set", "seed=1"])
            .env("VTM_LOG", "warn")
            .current_dir(root());
        (
            SimRun {
                ns,
                dir,
                out,
                run_dir,
                world,
            },
            cmd,
        )
    }
}

impl SimRun {
    /// The explorer's final `map.json`, scored against the world: complete
    /// and correct; and `vtm-score`, whose verdict `launch/vtm sim` prints
    /// (the explorer never sees the world), agrees.
    pub fn assert_map_correct(&self) {
        let path = self.out.join("map.json");
        let map = std::fs::read_to_string(&path).expect("map.json written");
        let map = vtm_world::map::TopoMap::from_json_str(&map).unwrap();
        let w = vtm_world::World::load(&self.world).unwrap();
        let s = vtm_world::score::score(&map, &w);
        assert!(s.correct && map.complete, "map wrong: {:?}", s.reasons);
        let out = std::process::Command::new(bin("vtm-score"))
            .arg("--world")
            .arg(&self.world)
            .arg("--map")
            .arg(&path)
            .output()
            .expect("run vtm-score");
        // The world's notes first (one line each), then the verdict line.
        let verdict = String::from_utf8_lossy(&out.stdout);
        let last = verdict.lines().last().unwrap_or("");
        assert!(
            out.status.success() && last.starts_with("map correct for world"),
            "vtm-score disagrees ({}): {verdict}{}",
            out.status,
            String::from_utf8_lossy(&out.stderr)
        );
    }
}

/// Sends `sig` to `pid` (a negative pid: its process group); an error (the
/// process already gone) is ignored, as the callers only clean up or provoke.
pub fn signal(pid: i32, sig: nix::sys::signal::Signal) {
    let _ = nix::sys::signal::kill(nix::unistd::Pid::from_raw(pid), sig);
}

/// Reads a child's stream to the end on a thread of its own.
pub fn collect(stream: impl std::io::Read + Send + 'static) -> std::thread::JoinHandle<String> {
    std::thread::spawn(move || {
        let mut s = String::new();
        let _ = std::io::Read::read_to_string(&mut std::io::BufReader::new(stream), &mut s);
        s
    })
}

/// The Python interpreter of the tests' virtual environment, where
/// `launch/install-deps` installs the pinned packages of
/// `launch/requirements-test.txt`: `$VTM_PYTHON` (exported by `launch/vtm
/// test`), else `py-venv/bin/python` in the target directory. An error says
/// what is missing and to run `launch/install-deps`.
pub fn python() -> Result<PathBuf, String> {
    if let Some(p) = std::env::var_os("VTM_PYTHON").filter(|p| !p.is_empty()) {
        let p = PathBuf::from(p);
        return if p.exists() {
            Ok(p)
        } else {
            Err(format!(
                "VTM_PYTHON={} does not exist: run launch/install-deps",
                p.display()
            ))
        };
    }
    // target/<profile> -> target
    let venv = bin_dir().parent().unwrap().join("py-venv");
    let p = venv.join("bin").join("python");
    if p.exists() {
        Ok(p)
    } else {
        Err(format!(
            "the tests' Python environment {} is missing (and VTM_PYTHON is not set): \
             run launch/install-deps",
            venv.display()
        ))
    }
}

/// Whether a test whose prerequisites are missing must fail rather than be
/// skipped: `CI=true` (in CI every test runs) or `$require_env` = 1.
pub fn required(require_env: &str) -> bool {
    std::env::var(require_env).as_deref() == Ok("1") || std::env::var("CI").as_deref() == Ok("true")
}

/// Records that the running test was skipped, and why (`why`: a short
/// reason; `detail`: what is missing and what to do): a line on stderr, and
/// one in `it-skipped.txt` of the target directory's profile directory,
/// which `launch/vtm test` empties before and sums up after the run.
pub fn skip(why: &str, detail: &str) {
    let name = std::thread::current()
        .name()
        .unwrap_or("an it test")
        .to_string();
    eprintln!("skipped: {why} ({detail})");
    let line = format!("{name}\t{why}\n");
    let file = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(bin_dir().join("it-skipped.txt"));
    // One write of a short line to an O_APPEND file: tests running in parallel
    // do not interleave.
    if let Ok(mut f) = file {
        let _ = std::io::Write::write_all(&mut f, line.as_bytes());
    }
}

/// Whether a Python helper of `tests/python` can run under [`python`]:
/// `PYTHON SCRIPT --check` succeeds. Otherwise the test is skipped with a
/// message (false), or fails when `$REQUIRE_ENV` is 1 or `CI=true`.
pub fn python_ready(script: &str, what: &str, require_env: &str) -> bool {
    let why = match python() {
        Err(e) => e,
        Ok(py) => match std::process::Command::new(&py)
            .arg(root().join(script))
            .arg("--check")
            .output()
        {
            Ok(o) if o.status.success() => return true,
            Ok(o) => format!(
                "{} {}; run launch/install-deps",
                String::from_utf8_lossy(&o.stdout).trim(),
                String::from_utf8_lossy(&o.stderr).trim()
            ),
            Err(e) => format!(
                "{} not runnable: {e}; run launch/install-deps",
                py.display()
            ),
        },
    };
    let msg = format!("{what} unavailable: {why}");
    if required(require_env) {
        panic!("{msg} ({require_env}=1 or CI=true makes this a failure)");
    }
    skip(&format!("{what} not installed"), &msg);
    false
}

/// Waits for `child` to exit, calling `tick` every `every` meanwhile; past
/// `limit` it is killed and the test fails, saying `what` hung.
pub fn wait_child(
    child: &mut std::process::Child,
    limit: Duration,
    every: Duration,
    what: &str,
    mut tick: impl FnMut(),
) -> std::process::ExitStatus {
    let deadline = Instant::now() + limit;
    loop {
        if let Some(st) = child.try_wait().unwrap() {
            return st;
        }
        if Instant::now() >= deadline {
            let _ = child.kill();
            let _ = child.wait();
            panic!("{what} did not end within {limit:?}: it hangs");
        }
        tick();
        std::thread::sleep(every);
    }
}
