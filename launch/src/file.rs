//! The launch file, format `vtm-launch/1`: parsing, `${VAR}` substitution and
//! defaults. [`parse`] is pure (text in, [`LaunchFile`] out); [`load`] reads
//! the file first.
//!
//! ```toml
//! format = "vtm-launch/1"
//! namespace = "vtm"            # VTM_NS of every service (default: $VTM_NS or "vtm")
//! time_scale = 1.0             # VTM_TIME_SCALE (number, or a string such as "${k}")
//! run_dir = "/tmp/vtm-${ns}"   # VTM_RUN_DIR
//! time_limit_s = 0             # 0: none
//! stop_grace_ms = 3000         # SIGTERM, then SIGKILL after this
//! remove_at_start = ["${run_dir}/explorer-state.json"]  # stale state of an earlier run
//!
//! [vars]                       # defaults for ${VAR}; `--set KEY=VALUE` overrides
//! world = "worlds/default.toml"
//!
//! [env]                        # environment of every service
//! VTM_LOG = "info"
//!
//! [[service]]
//! name = "sim"
//! binary = "vtm-sim"           # a project binary, or a path
//! args = ["--world", "${world}"]
//! env = { RUST_BACKTRACE = "1" }
//! restart = "on-failure"       # "always" | "on-failure" | "never"
//! backoff_ms = 100             # first restart delay, doubling ...
//! backoff_max_ms = 5000        # ... up to this
//! max_restarts = 10            # at most this many restarts ...
//! restart_window_s = 60        # ... within this window, else the run fails
//! ends_run = false             # exit 0 of this service completes the run
//! report_last_line = false     # print its last stdout line when the run ends
//! wait_for_file = "${run_dir}/sim.pty"  # start only once this file exists
//! wait_timeout_s = 10
//! fatal_exit_codes = [3]       # these exit codes fail the run, no restart
//! publishes = ["camera/frame"] # only for binaries not in topics::SERVICES;
//! subscribes = [{ topic = "sim/ground_truth", type = "vtm.GroundTruthPose.v1" }]
//! ```
//!
//! Built-in variables: `ns`, `run_dir`, `time_scale`, `time_limit_s`,
//! `launch_dir` (the directory holding the launch file).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Duration;

use serde::Deserialize;
use toml::Spanned;
use vtm_shared::config::line_of;

use crate::error::{LaunchError, LaunchErrorKind, LaunchErrors};
use crate::policy::{RestartMode, RestartPolicy};

/// The format tag every launch file starts with.
pub const FORMAT: &str = "vtm-launch/1";

/// A launch file with every variable substituted and every default applied.
#[derive(Debug, Clone, PartialEq)]
pub struct LaunchFile {
    pub path: PathBuf,
    pub namespace: String,
    pub time_scale: f64,
    pub run_dir: PathBuf,
    pub time_limit: Option<Duration>,
    pub stop_grace: Duration,
    /// Files removed before anything starts (state of a previous run).
    pub remove_at_start: Vec<PathBuf>,
    /// Environment of every service (before the `VTM_*` the launcher sets).
    pub env: Vec<(String, String)>,
    pub services: Vec<ServiceSpec>,
}

/// One `[[service]]` entry.
#[derive(Debug, Clone, PartialEq)]
pub struct ServiceSpec {
    pub name: String,
    /// Line of the `[[service]]` header.
    pub line: usize,
    pub binary: String,
    pub binary_line: usize,
    pub args: Vec<String>,
    pub env: Vec<(String, String)>,
    pub policy: RestartPolicy,
    pub ends_run: bool,
    pub report_last_line: bool,
    /// Declared ports, overriding `topics::SERVICES` (for other binaries).
    pub publishes: Option<Vec<PortDecl>>,
    pub subscribes: Option<Vec<PortDecl>>,
    /// Start only once this file exists and was written after the launch began.
    pub wait_for_file: Option<PathBuf>,
    pub wait_timeout: Duration,
    /// Exit codes that fail the run at once (no restart).
    pub fatal_exit_codes: Vec<i32>,
}

/// A topic a service declares it publishes or subscribes to.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PortDecl {
    /// Name below the namespace, e.g. `camera/frame`.
    pub topic: String,
    /// The payload type name the binary was built with, if declared.
    pub type_name: Option<String>,
    pub line: usize,
}

/// What the launch command sets: variables and overrides of the globals.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Overrides {
    /// `--set KEY=VALUE`: override `[vars]`.
    pub vars: BTreeMap<String, String>,
    pub namespace: Option<String>,
    pub run_dir: Option<PathBuf>,
    pub time_scale: Option<f64>,
    /// `Some(0)` removes the limit.
    pub time_limit_s: Option<f64>,
}

#[derive(Deserialize, Debug, Clone)]
#[serde(untagged)]
enum NumOrStr {
    Num(f64),
    Str(String),
}

#[derive(Deserialize, Debug)]
#[serde(untagged)]
enum RawPort {
    Name(String),
    Typed {
        topic: String,
        #[serde(rename = "type")]
        type_name: Option<String>,
    },
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
struct RawFile {
    format: Spanned<String>,
    namespace: Option<Spanned<String>>,
    time_scale: Option<Spanned<NumOrStr>>,
    run_dir: Option<Spanned<String>>,
    time_limit_s: Option<Spanned<NumOrStr>>,
    stop_grace_ms: Option<Spanned<u64>>,
    #[serde(default)]
    remove_at_start: Vec<Spanned<String>>,
    #[serde(default)]
    vars: BTreeMap<String, Spanned<String>>,
    #[serde(default)]
    env: BTreeMap<String, Spanned<String>>,
    #[serde(default)]
    service: Vec<Spanned<RawService>>,
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
struct RawService {
    name: Spanned<String>,
    binary: Spanned<String>,
    #[serde(default)]
    args: Vec<Spanned<String>>,
    #[serde(default)]
    env: BTreeMap<String, Spanned<String>>,
    restart: Option<Spanned<String>>,
    backoff_ms: Option<Spanned<u64>>,
    backoff_max_ms: Option<Spanned<u64>>,
    max_restarts: Option<u32>,
    restart_window_s: Option<Spanned<u64>>,
    #[serde(default)]
    ends_run: bool,
    #[serde(default)]
    report_last_line: bool,
    publishes: Option<Vec<Spanned<RawPort>>>,
    subscribes: Option<Vec<Spanned<RawPort>>>,
    wait_for_file: Option<Spanned<String>>,
    wait_timeout_s: Option<Spanned<u64>>,
    #[serde(default)]
    fatal_exit_codes: Vec<i32>,
}

/// Reads and parses a launch file.
pub fn load(path: &Path, overrides: &Overrides) -> Result<LaunchFile, LaunchErrors> {
    let text = std::fs::read_to_string(path).map_err(|e| {
        LaunchError::new(
            LaunchErrorKind::Read,
            path,
            None,
            format!("cannot read the launch file: {e}"),
            "check the path (launch files live in launch/*.toml)",
        )
    })?;
    parse(path, &text, overrides)
}

struct Ctx<'a> {
    path: &'a Path,
    text: &'a str,
    vars: BTreeMap<String, String>,
    errors: Vec<LaunchError>,
}

impl Ctx<'_> {
    fn line(&self, span: std::ops::Range<usize>) -> usize {
        line_of(self.text, span.start)
    }

    fn err(&mut self, kind: LaunchErrorKind, line: usize, msg: String, hint: &str) {
        self.errors
            .push(LaunchError::new(kind, self.path, Some(line), msg, hint));
    }

    /// Substitutes `${VAR}` in a spanned string; records an error and returns
    /// the raw text when a variable is undefined.
    fn subst(&mut self, s: &Spanned<String>) -> String {
        let line = self.line(s.span());
        match substitute(s.get_ref(), &self.vars) {
            Ok(v) => v,
            Err(msg) => {
                self.err(
                    LaunchErrorKind::Substitution,
                    line,
                    msg,
                    "define the variable under [vars] or pass --set NAME=VALUE",
                );
                s.get_ref().clone()
            }
        }
    }

    fn number(&mut self, v: &Spanned<NumOrStr>, what: &str) -> Option<f64> {
        let line = self.line(v.span());
        match v.get_ref() {
            NumOrStr::Num(n) => Some(*n),
            NumOrStr::Str(s) => {
                let s = self.subst(&Spanned::new(v.span(), s.clone()));
                match s.trim().parse::<f64>() {
                    Ok(n) => Some(n),
                    Err(_) => {
                        self.err(
                            LaunchErrorKind::Value,
                            line,
                            format!("{what} = {s:?} is not a number"),
                            "write a number, e.g. 1.0",
                        );
                        None
                    }
                }
            }
        }
    }
}

/// Substitutes every `${NAME}` of `s` from `vars`. A `$` not followed by `{`
/// is kept as is.
pub fn substitute(s: &str, vars: &BTreeMap<String, String>) -> Result<String, String> {
    let mut out = String::with_capacity(s.len());
    let mut rest = s;
    while let Some(i) = rest.find("${") {
        out.push_str(&rest[..i]);
        let after = &rest[i + 2..];
        let Some(end) = after.find('}') else {
            return Err(format!("unterminated ${{ in {s:?}"));
        };
        let name = &after[..end];
        match vars.get(name) {
            Some(v) => out.push_str(v),
            None => {
                let known: Vec<&str> = vars.keys().map(String::as_str).collect();
                return Err(format!(
                    "undefined variable ${{{name}}} in {s:?} (defined: {})",
                    known.join(", ")
                ));
            }
        }
        rest = &after[end + 1..];
    }
    out.push_str(rest);
    Ok(out)
}

fn valid_name(s: &str) -> bool {
    !s.is_empty()
        && s.len() <= 64
        && s.chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_')
}

/// Parses launch-file `text` read from `path`. Collects every problem it
/// can find before failing.
pub fn parse(path: &Path, text: &str, overrides: &Overrides) -> Result<LaunchFile, LaunchErrors> {
    let raw: RawFile = toml::from_str(text).map_err(|e| {
        LaunchError::new(
            LaunchErrorKind::Parse,
            path,
            e.span().map(|s| line_of(text, s.start)),
            e.message().trim().to_string(),
            "see the format described in launch/README.md",
        )
    })?;
    let launch_dir = path
        .parent()
        .map(|p| {
            if p.as_os_str().is_empty() {
                Path::new(".")
            } else {
                p
            }
        })
        .and_then(|p| std::fs::canonicalize(p).ok())
        .unwrap_or_else(|| PathBuf::from("."));
    let mut cx = Ctx {
        path,
        text,
        vars: BTreeMap::new(),
        errors: Vec::new(),
    };
    if raw.format.get_ref() != FORMAT {
        let line = cx.line(raw.format.span());
        cx.err(
            LaunchErrorKind::Parse,
            line,
            format!(
                "format is {:?}, this launcher reads {FORMAT:?}",
                raw.format.get_ref()
            ),
            "write format = \"vtm-launch/1\" as the first line",
        );
    }
    cx.vars
        .insert("launch_dir".into(), launch_dir.display().to_string());
    for (k, v) in &raw.vars {
        cx.vars.insert(k.clone(), v.get_ref().clone());
    }
    for (k, v) in &overrides.vars {
        cx.vars.insert(k.clone(), v.clone());
    }
    // [vars] may refer to each other only through built-ins; substitute them once.
    for (k, v) in &raw.vars {
        if overrides.vars.contains_key(k) {
            continue;
        }
        let s = cx.subst(v);
        cx.vars.insert(k.clone(), s);
    }

    // Globals, each available to the ones after it.
    let namespace = match (&overrides.namespace, &raw.namespace) {
        (Some(ns), _) => ns.clone(),
        (None, Some(ns)) => cx.subst(ns),
        (None, None) => vtm_shared::topics::namespace(),
    };
    if !valid_name(&namespace) {
        let line = raw
            .namespace
            .as_ref()
            .map(|n| cx.line(n.span()))
            .unwrap_or(1);
        cx.err(
            LaunchErrorKind::Value,
            line,
            format!("namespace {namespace:?} is not a valid name"),
            "use 1-64 letters, digits, '-' or '_'",
        );
    }
    cx.vars.insert("ns".into(), namespace.clone());

    let mut time_scale = 1.0;
    let mut ts_line = 1;
    if let Some(k) = overrides.time_scale {
        time_scale = k;
    } else if let Some(v) = &raw.time_scale {
        ts_line = cx.line(v.span());
        if let Some(k) = cx.number(v, "time_scale") {
            time_scale = k;
        }
    }
    if let Err(e) = vtm_shared::clock::LaunchClock::new(time_scale, 0) {
        cx.err(
            LaunchErrorKind::Value,
            ts_line,
            e,
            "pick a time scale such as 1, 5 or 20",
        );
    }
    cx.vars.insert("time_scale".into(), format!("{time_scale}"));

    let run_dir = match (&overrides.run_dir, &raw.run_dir) {
        (Some(d), _) => d.clone(),
        (None, Some(d)) => PathBuf::from(cx.subst(d)),
        (None, None) => std::env::temp_dir().join(format!("vtm-{namespace}")),
    };
    cx.vars
        .insert("run_dir".into(), run_dir.display().to_string());

    let mut limit_s = 0.0;
    let mut tl_line = 1;
    if let Some(s) = overrides.time_limit_s {
        limit_s = s;
    } else if let Some(v) = &raw.time_limit_s {
        tl_line = cx.line(v.span());
        if let Some(s) = cx.number(v, "time_limit_s") {
            limit_s = s;
        }
    }
    if !(limit_s.is_finite() && (0.0..1e7).contains(&limit_s)) {
        cx.err(
            LaunchErrorKind::Value,
            tl_line,
            format!("time limit {limit_s} s is out of range"),
            "give seconds >= 0 (0: no limit)",
        );
        limit_s = 0.0;
    }
    let time_limit = (limit_s > 0.0).then(|| Duration::from_secs_f64(limit_s));
    cx.vars.insert("time_limit_s".into(), format!("{limit_s}"));
    let stop_grace = Duration::from_millis(raw.stop_grace_ms.map(|g| *g.get_ref()).unwrap_or(3000));

    let remove_at_start = raw
        .remove_at_start
        .iter()
        .map(|p| PathBuf::from(cx.subst(p)))
        .collect();
    let env: Vec<(String, String)> = raw
        .env
        .iter()
        .map(|(k, v)| (k.clone(), cx.subst(v)))
        .collect();

    let mut services = Vec::with_capacity(raw.service.len());
    for s in &raw.service {
        let line = cx.line(s.span());
        let r = s.get_ref();
        let name = r.name.get_ref().clone();
        if !valid_name(&name) {
            let l = cx.line(r.name.span());
            cx.err(
                LaunchErrorKind::Value,
                l,
                format!("service name {name:?} is not a valid name"),
                "use 1-64 letters, digits, '-' or '_'",
            );
        }
        let binary = cx.subst(&r.binary);
        let binary_line = cx.line(r.binary.span());
        if binary.trim().is_empty() {
            cx.err(
                LaunchErrorKind::Value,
                binary_line,
                format!("service {name:?} has an empty binary"),
                "name a binary such as \"vtm-sim\" or a path",
            );
        }
        let args = r.args.iter().map(|a| cx.subst(a)).collect();
        let env = r
            .env
            .iter()
            .map(|(k, v)| (k.clone(), cx.subst(v)))
            .collect();
        let mode = match &r.restart {
            None => RestartMode::OnFailure,
            Some(m) => match m.get_ref().as_str() {
                "always" => RestartMode::Always,
                "on-failure" => RestartMode::OnFailure,
                "never" => RestartMode::Never,
                other => {
                    let l = cx.line(m.span());
                    cx.err(
                        LaunchErrorKind::Value,
                        l,
                        format!("restart = {other:?} is not a restart policy"),
                        "use \"always\", \"on-failure\" or \"never\"",
                    );
                    RestartMode::OnFailure
                }
            },
        };
        let d = RestartPolicy::default();
        let ms = |v: &Option<Spanned<u64>>, def: Duration| {
            v.as_ref()
                .map(|v| Duration::from_millis(*v.get_ref()))
                .unwrap_or(def)
        };
        let policy = RestartPolicy {
            mode,
            backoff_initial: ms(&r.backoff_ms, d.backoff_initial),
            backoff_max: ms(&r.backoff_max_ms, d.backoff_max),
            max_restarts: r.max_restarts.unwrap_or(d.max_restarts),
            window: r
                .restart_window_s
                .as_ref()
                .map(|v| Duration::from_secs(*v.get_ref()))
                .unwrap_or(d.window),
        };
        if policy.backoff_initial.is_zero() || policy.backoff_max < policy.backoff_initial {
            let l = r
                .backoff_ms
                .as_ref()
                .or(r.backoff_max_ms.as_ref())
                .map(|v| cx.line(v.span()))
                .unwrap_or(line);
            cx.err(
                LaunchErrorKind::Value,
                l,
                format!(
                    "service {name:?}: backoff must satisfy 0 < backoff_ms <= backoff_max_ms (got {} and {} ms)",
                    policy.backoff_initial.as_millis(),
                    policy.backoff_max.as_millis()
                ),
                "e.g. backoff_ms = 100, backoff_max_ms = 5000",
            );
        }
        if policy.window.is_zero() {
            let l = r
                .restart_window_s
                .as_ref()
                .map(|v| cx.line(v.span()))
                .unwrap_or(line);
            cx.err(
                LaunchErrorKind::Value,
                l,
                format!("service {name:?}: restart_window_s must be > 0"),
                "e.g. restart_window_s = 60",
            );
        }
        let ports = |cx: &mut Ctx, v: &Option<Vec<Spanned<RawPort>>>| {
            v.as_ref().map(|v| {
                v.iter()
                    .map(|p| {
                        let line = cx.line(p.span());
                        match p.get_ref() {
                            RawPort::Name(t) => PortDecl {
                                topic: t.clone(),
                                type_name: None,
                                line,
                            },
                            RawPort::Typed { topic, type_name } => PortDecl {
                                topic: topic.clone(),
                                type_name: type_name.clone(),
                                line,
                            },
                        }
                    })
                    .collect()
            })
        };
        let publishes = ports(&mut cx, &r.publishes);
        let subscribes = ports(&mut cx, &r.subscribes);
        let wait_for_file = r.wait_for_file.as_ref().map(|f| PathBuf::from(cx.subst(f)));
        let wait_timeout = Duration::from_secs(
            r.wait_timeout_s
                .as_ref()
                .map(|v| *v.get_ref())
                .unwrap_or(10),
        );
        services.push(ServiceSpec {
            name,
            line,
            binary,
            binary_line,
            args,
            env,
            policy,
            ends_run: r.ends_run,
            report_last_line: r.report_last_line,
            publishes,
            subscribes,
            wait_for_file,
            wait_timeout,
            fatal_exit_codes: r.fatal_exit_codes.clone(),
        });
    }
    if !cx.errors.is_empty() {
        return Err(LaunchErrors(cx.errors));
    }
    Ok(LaunchFile {
        path: path.to_path_buf(),
        namespace,
        time_scale,
        run_dir,
        time_limit,
        stop_grace,
        remove_at_start,
        env,
        services,
    })
}
