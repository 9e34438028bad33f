//! What a run shows and leaves: the status file, the progress display and
//! the [`RunReport`].

use std::time::Instant;

use super::{describe, log, Supervisor, PROGRESS_EVERY};
use crate::output;
use crate::policy::{Outcome, ServicePhase};
use crate::status::{write_status, LaunchStatus, ServiceStatus, STATUS_FORMAT};

/// How a run ended, for the launcher's exit status.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RunReport {
    pub outcome: Outcome,
    /// The last stdout line of each `report_last_line` service.
    pub last_lines: Vec<(String, String)>,
    pub restarts: Vec<(String, u32)>,
    /// The chaos report, on a chaos run.
    pub chaos_report: Option<String>,
}

impl Supervisor {
    pub(super) fn write_status(&self, state: &str) {
        let outcome = self.core.outcome();
        let st = LaunchStatus {
            format: STATUS_FORMAT.into(),
            namespace: self.file.namespace.clone(),
            launch_file: self.file.path.display().to_string(),
            launcher_pid: std::process::id(),
            state: state.into(),
            outcome: outcome.map(|o| describe(o, &self.file)),
            exit_code: outcome.map(Outcome::exit_code),
            services: self
                .file
                .services
                .iter()
                .enumerate()
                .map(|(i, s)| ServiceStatus {
                    name: s.name.clone(),
                    binary: self.binaries[i].display().to_string(),
                    pid: self.procs[i].as_ref().map(|p| p.pid),
                    restarts: self.core.restarts(i),
                    state: match self.core.phase(i) {
                        ServicePhase::Pending => "pending",
                        ServicePhase::Starting => "starting",
                        ServicePhase::Running { .. } => "running",
                        ServicePhase::Backoff { .. } => "backoff",
                        ServicePhase::Finished(_) => "finished",
                    }
                    .into(),
                    last_exit: self.core.last_exit(i).map(|e| e.to_string()),
                })
                .collect(),
        };
        if let Err(e) = write_status(&self.status_path, &st) {
            log(format_args!(
                "cannot write {}: {e}",
                self.status_path.display()
            ));
        }
    }

    /// Redraws the progress display's figures (at most every 250 ms).
    pub(super) fn update_progress(&mut self) {
        if output::mode() != output::Mode::Progress || self.last_progress.elapsed() < PROGRESS_EVERY
        {
            return;
        }
        self.last_progress = Instant::now();
        let wall = self.now().saturating_sub(self.epoch_ns) as f64 * 1e-9;
        let n = self.file.services.len();
        let running = (0..n)
            .filter(|&i| matches!(self.core.phase(i), ServicePhase::Running { .. }))
            .count();
        let restarts: u32 = (0..n).map(|i| self.core.restarts(i)).sum();
        let mut prefix = format!(
            "simulated {:.0} s (x{}) | wall {:.0} s | services {running}/{n} running | restarts {restarts}",
            wall * self.file.time_scale,
            self.file.time_scale,
            wall
        );
        if let Some(c) = &self.chaos {
            prefix.push_str(&format!(" | faults {}/{}", c.next, c.records.len()));
        }
        let msg: Vec<String> = self
            .file
            .services
            .iter()
            .zip(&self.statuses)
            .filter(|(_, st)| !st.is_empty())
            .map(|(s, st)| format!("{}: {st}", s.name))
            .collect();
        let msg = if msg.is_empty() {
            "waiting for the first progress report".to_string()
        } else {
            msg.join("  ")
        };
        output::progress(prefix, msg);
    }

    /// The run's report once everything stopped.
    pub(super) fn report(&self, outcome: Outcome, chaos_report: Option<String>) -> RunReport {
        RunReport {
            outcome,
            last_lines: self
                .file
                .services
                .iter()
                .enumerate()
                .filter(|(_, s)| s.report_last_line)
                .map(|(i, s)| {
                    let l = self.last_lines[i]
                        .lock()
                        .map(|l| l.clone())
                        .unwrap_or_default();
                    (s.name.clone(), l)
                })
                .collect(),
            restarts: self
                .file
                .services
                .iter()
                .enumerate()
                .map(|(i, s)| (s.name.clone(), self.core.restarts(i)))
                .collect(),
            chaos_report,
        }
    }
}
