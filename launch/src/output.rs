//! Where the launcher's and the services' output lines go.
//!
//! - [`Mode::Lines`] (no terminal: CI, systemd, tests): every line on the
//!   launcher's stdout/stderr, prefixed `[name]`, as always.
//! - [`Mode::Progress`] (a terminal): one progress display (indicatif) with
//!   the services' `STATUS=` texts and the launcher's own figures; the lines
//!   go to the log file only, except the launcher's notices (restarts,
//!   watchdog kills, faults, failures), printed above the display.
//!
//! Either way, with a `log_file` every line goes there too.

use crate::error::SystemError;
use std::fs::File;
use std::io::Write;
use std::path::Path;
use std::sync::{Mutex, OnceLock};
use std::time::Duration;

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

/// How output is shown.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mode {
    Lines,
    Progress,
}

struct Output {
    mode: Mode,
    log: Mutex<Option<File>>,
    bar: Option<ProgressBar>,
}

static OUT: OnceLock<Output> = OnceLock::new();

fn out() -> &'static Output {
    OUT.get_or_init(|| Output {
        mode: Mode::Lines,
        log: Mutex::new(None),
        bar: None,
    })
}

/// Sets the mode and opens the log file (truncated). Call once, before the
/// first line; later calls change nothing.
pub fn init(mode: Mode, log_file: Option<&Path>) -> Result<(), SystemError> {
    let log = match log_file {
        Some(p) => {
            if let Some(d) = p.parent().filter(|d| !d.as_os_str().is_empty()) {
                std::fs::create_dir_all(d)
                    .map_err(|e| SystemError::new("cannot create the directory", d, e))?;
            }
            Some(
                File::create(p)
                    .map_err(|e| SystemError::new("cannot create the log file", p, e))?,
            )
        }
        None => None,
    };
    let bar = (mode == Mode::Progress).then(|| {
        let b = ProgressBar::with_draw_target(None, ProgressDrawTarget::stderr());
        b.set_style(
            ProgressStyle::with_template("{spinner} {prefix}\n  {wide_msg}")
                .unwrap_or_else(|_| ProgressStyle::default_spinner()),
        );
        b.enable_steady_tick(Duration::from_millis(250));
        b
    });
    let _ = OUT.set(Output {
        mode,
        log: Mutex::new(log),
        bar,
    });
    Ok(())
}

pub fn mode() -> Mode {
    out().mode
}

fn to_log(line: &str) {
    if let Ok(mut l) = out().log.lock() {
        if let Some(f) = l.as_mut() {
            let _ = f.write_all(format!("{line}\n").as_bytes());
        }
    }
}

/// Writes one line, newline included, in a single `write` call. Unbuffered
/// stderr would otherwise write the text and the newline apart, and a line
/// on stdout (when both go to one file) could land in between.
fn emit(line: &str, stderr: bool) {
    let bytes = format!("{line}\n");
    let _ = if stderr {
        std::io::stderr().lock().write_all(bytes.as_bytes())
    } else {
        std::io::stdout().lock().write_all(bytes.as_bytes())
    };
}

/// A line of a service's output (`[name] text`).
pub fn service_line(name: &str, text: &str, stderr: bool) {
    let line = format!("[{name}] {text}");
    to_log(&line);
    if out().mode == Mode::Lines {
        emit(&line, stderr);
    }
}

/// A routine line of the launcher's own (starts, stops).
pub fn info(msg: std::fmt::Arguments) {
    let line = format!("[vtm-launch] {msg}");
    to_log(&line);
    if out().mode == Mode::Lines {
        emit(&line, true);
    }
}

/// A line a person watching must see (a restart, a watchdog kill, a fault,
/// a failure, the end of the run): above the progress display on a terminal.
pub fn notice(msg: std::fmt::Arguments) {
    let line = format!("[vtm-launch] {msg}");
    to_log(&line);
    match &out().bar {
        Some(b) => b.println(&line),
        None => emit(&line, true),
    }
}

/// Writes text (possibly several lines) to the log and, in either mode, to stderr.
pub fn report(text: &str) {
    for l in text.lines() {
        notice(format_args!("{l}"));
    }
}

/// Updates the progress display (nothing without one).
pub fn progress(prefix: String, msg: String) {
    if let Some(b) = &out().bar {
        b.set_prefix(prefix);
        b.set_message(msg);
    }
}

/// Removes the progress display (before the final summary is printed).
pub fn finish() {
    if let Some(b) = &out().bar {
        b.finish_and_clear();
    }
}
