//! The launch file, format `vtm-launch/1`: parsing, `${VAR}` substitution and
//! defaults. [`parse`] is pure (text in, [`LaunchFile`] out); [`load`] reads
//! the file first.
//!
//! ```toml
//! format = "vtm-launch/1"
//! namespace = "vtm"            # VTM_NS of every service (default: $VTM_NS or "vtm")
//! time_scale = 1.0             # VTM_TIME_SCALE (number, or a string such as "${k}")
//! run_dir = "${run_dir}"      # VTM_RUN_DIR; default: the per-user private
//!                              # $XDG_RUNTIME_DIR/vtm-${ns}, else <tmp>/vtm-<uid>-${ns}
//! time_limit_s = 0             # wall-clock seconds of the launch, not scaled
//!                              # by time_scale (exit status 3); 0: none
//! stop_grace_ms = 3000         # SIGTERM, then SIGKILL after this
//! remove_at_start = ["${run_dir}/explorer-state.json"]  # stale state of an earlier run
//! log_file = "${out}/run.log"  # every output line of every service and of the
//!                              # launcher, prefixed [name]; default: none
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
//! watchdog_ms = 1000           # hung = no heartbeat for this long: SIGKILL, then
//!                              # restart by the policy above (default 0: off).
//!                              # The service gets NOTIFY_SOCKET and WATCHDOG_USEC
//!                              # and sends READY=1 / WATCHDOG=1 (sd_notify, see
//!                              # vtm_runtime::runtime::heartbeat); until its first
//!                              # heartbeat it has policy::WATCHDOG_START (30 s)
//! only_if = "${record}"       # start this service only when the value is not empty
//! optional = false             # true: its failure is logged and the run goes on
//!                              # (with restart = "never": a recorder whose disk is full)
//! chaos = true                 # `vtm-launch --chaos SEED` may fault it (SIGKILL;
//!                              # SIGSTOP too with a watchdog); false: never
//! publishes = ["camera/frame"] # only for binaries not in topics::SERVICES;
//! subscribes = [{ topic = "sim/ground_truth", type = "vtm.GroundTruthPose.v1" }]
//! ```
//!
//! Built-in variables: `ns`, `run_dir`, `time_scale`, `time_limit_s`,
//! `launch_dir` (the directory holding the launch file), `state_dir` (state
//! that outlives a reboot: `$STATE_DIRECTORY`, `$XDG_STATE_HOME/vtm` or
//! `~/.local/state/vtm`; see `vtm_runtime::files::default_state_dir`).
//! The supervisor creates the run directory private (0700, owner checked).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Duration;

use serde::Deserialize;
use toml::Spanned;
use vtm_runtime::config::line_of;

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
    /// Where every output line goes as well (`log_file`).
    pub log_file: Option<PathBuf>,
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
    /// Heartbeat timeout (`watchdog_ms`), if the watchdog is on.
    pub watchdog: Option<Duration>,
    /// May `--chaos` fault this service (`chaos`, default true)?
    pub chaos: bool,
    /// Its failure does not fail the run (`optional`, default false).
    pub optional: bool,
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
    log_file: Option<Spanned<String>>,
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
    watchdog_ms: Option<Spanned<u64>>,
    only_if: Option<Spanned<String>>,
    #[serde(default)]
    optional: bool,
    chaos: Option<bool>,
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
            Err(e) => {
                self.err(
                    LaunchErrorKind::Substitution,
                    line,
                    e.to_string(),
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

/// Why a `${NAME}` substitution failed.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum SubstError {
    #[error("unterminated ${{ in {0:?}")]
    Unterminated(String),
    #[error("undefined variable ${{{name}}} in {text:?} (defined: {known})")]
    Undefined {
        name: String,
        text: String,
        known: String,
    },
}

/// Substitutes every `${NAME}` of `s` from `vars`. A `$` not followed by `{`
/// is kept as is.
pub fn substitute(s: &str, vars: &BTreeMap<String, String>) -> Result<String, SubstError> {
    let mut out = String::with_capacity(s.len());
    let mut rest = s;
    while let Some(i) = rest.find("${") {
        out.push_str(&rest[..i]);
        let after = &rest[i + 2..];
        let Some(end) = after.find('}') else {
            return Err(SubstError::Unterminated(s.into()));
        };
        let name = &after[..end];
        match vars.get(name) {
            Some(v) => out.push_str(v),
            None => {
                let known: Vec<&str> = vars.keys().map(String::as_str).collect();
                return Err(SubstError::Undefined {
                    name: name.into(),
                    text: s.into(),
                    known: known.join(", "),
                });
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
        .insert("launch_dir".into(), launch_dir(path).display().to_string());
    cx.vars.insert(
        "state_dir".into(),
        vtm_runtime::files::default_state_dir()
            .display()
            .to_string(),
    );
    cx.user_vars(&raw, overrides);

    // Globals, each available to the ones after it.
    let namespace = cx.namespace(&raw, overrides);
    cx.vars.insert("ns".into(), namespace.clone());
    let time_scale = cx.time_scale(&raw, overrides);
    cx.vars.insert("time_scale".into(), format!("{time_scale}"));
    let run_dir = match (&overrides.run_dir, &raw.run_dir) {
        (Some(d), _) => d.clone(),
        (None, Some(d)) => PathBuf::from(cx.subst(d)),
        (None, None) => vtm_runtime::files::default_run_dir(&namespace),
    };
    cx.vars
        .insert("run_dir".into(), run_dir.display().to_string());
    let limit_s = cx.time_limit_s(&raw, overrides);
    let time_limit = (limit_s > 0.0).then(|| Duration::from_secs_f64(limit_s));
    cx.vars.insert("time_limit_s".into(), format!("{limit_s}"));
    let stop_grace = Duration::from_millis(raw.stop_grace_ms.map(|g| *g.get_ref()).unwrap_or(3000));

    let remove_at_start = raw
        .remove_at_start
        .iter()
        .map(|p| PathBuf::from(cx.subst(p)))
        .collect();
    let log_file = raw.log_file.as_ref().map(|p| PathBuf::from(cx.subst(p)));
    let env: Vec<(String, String)> = raw
        .env
        .iter()
        .map(|(k, v)| (k.clone(), cx.subst(v)))
        .collect();
    // `only_if` empty after substitution: the service is not part of this launch.
    let mut services = Vec::new();
    for s in &raw.service {
        let skip = match &s.get_ref().only_if {
            Some(v) => cx.subst(v).trim().is_empty(),
            None => false,
        };
        if !skip {
            services.push(cx.service(s));
        }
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
        log_file,
        env,
        services,
    })
}

/// The directory holding the launch file, canonical (`.` if that fails).
fn launch_dir(path: &Path) -> PathBuf {
    path.parent()
        .map(|p| {
            if p.as_os_str().is_empty() {
                Path::new(".")
            } else {
                p
            }
        })
        .and_then(|p| std::fs::canonicalize(p).ok())
        .unwrap_or_else(|| PathBuf::from("."))
}

/// The globals of [`parse`], each an error recorded rather than a failure.
impl Ctx<'_> {
    /// `[vars]`, then `--set` over them; `[vars]` may refer to each other
    /// only through built-ins, so they are substituted once.
    fn user_vars(&mut self, raw: &RawFile, overrides: &Overrides) {
        for (k, v) in &raw.vars {
            self.vars.insert(k.clone(), v.get_ref().clone());
        }
        for (k, v) in &overrides.vars {
            self.vars.insert(k.clone(), v.clone());
        }
        for (k, v) in &raw.vars {
            if overrides.vars.contains_key(k) {
                continue;
            }
            let s = self.subst(v);
            self.vars.insert(k.clone(), s);
        }
    }

    fn namespace(&mut self, raw: &RawFile, overrides: &Overrides) -> String {
        let namespace = match (&overrides.namespace, &raw.namespace) {
            (Some(ns), _) => ns.clone(),
            (None, Some(ns)) => self.subst(ns),
            (None, None) => vtm_shared::topics::namespace(),
        };
        if !valid_name(&namespace) {
            let line = raw
                .namespace
                .as_ref()
                .map(|n| self.line(n.span()))
                .unwrap_or(1);
            self.err(
                LaunchErrorKind::Value,
                line,
                format!("namespace {namespace:?} is not a valid name"),
                "use 1-64 letters, digits, '-' or '_'",
            );
        }
        namespace
    }

    /// A numeric setting: the command line's override, else the file's value
    /// (an error recorded if it is no number), else `default`; with the line
    /// to name in an error (1 when it does not come from the file).
    fn setting(
        &mut self,
        over: Option<f64>,
        raw: &Option<Spanned<NumOrStr>>,
        what: &str,
        default: f64,
    ) -> (f64, usize) {
        match (over, raw) {
            (Some(k), _) => (k, 1),
            (None, Some(v)) => (self.number(v, what).unwrap_or(default), self.line(v.span())),
            (None, None) => (default, 1),
        }
    }

    fn time_scale(&mut self, raw: &RawFile, overrides: &Overrides) -> f64 {
        let (time_scale, ts_line) =
            self.setting(overrides.time_scale, &raw.time_scale, "time_scale", 1.0);
        if let Err(e) = vtm_runtime::clock::LaunchClock::new(time_scale, 0) {
            self.err(
                LaunchErrorKind::Value,
                ts_line,
                e.to_string(),
                "pick a time scale such as 1, 5 or 20",
            );
        }
        time_scale
    }

    /// The time limit in seconds, 0 for none (also after an error).
    fn time_limit_s(&mut self, raw: &RawFile, overrides: &Overrides) -> f64 {
        let (mut limit_s, tl_line) = self.setting(
            overrides.time_limit_s,
            &raw.time_limit_s,
            "time_limit_s",
            0.0,
        );
        if !(limit_s.is_finite() && (0.0..1e7).contains(&limit_s)) {
            self.err(
                LaunchErrorKind::Value,
                tl_line,
                format!("time limit {limit_s} s is out of range"),
                "give seconds >= 0 (0: no limit)",
            );
            limit_s = 0.0;
        }
        limit_s
    }
}

mod service;
