//! A chaos run in the supervisor: the schedule over the eligible services,
//! injecting each fault when due, recording what became of it and the map
//! verdict for the report.

use std::time::Duration;

use vtm_runtime::clock::monotonic_ns;

use super::{describe, notice, Supervisor};
use crate::chaos::{Candidate, ChaosConfig, FaultKind, FaultRecord, Verdict};
use crate::policy::{ExitKind, Outcome, RestartMode, ServicePhase};

/// How long a fault waits for its service to run again before it is retried.
const FAULT_RETRY: Duration = Duration::from_millis(200);

/// A chaos run in progress: the schedule, applied from `t0_ns` on (once
/// every service first ran), and what became of each fault.
pub(super) struct ChaosRun {
    pub(super) seed: u64,
    pub(super) records: Vec<FaultRecord>,
    pub(super) next: usize,
    pub(super) t0_ns: Option<u64>,
    /// A fault that found its service down waits until then.
    pub(super) retry_ns: u64,
}

impl Supervisor {
    /// Makes this a chaos run: faults from [`crate::chaos::schedule`] over the
    /// services with `chaos = true` and a restart policy (SIGSTOP only for
    /// those with a watchdog). Returns the schedule's length.
    pub fn set_chaos(&mut self, cfg: ChaosConfig) -> usize {
        let candidates: Vec<Candidate> = self
            .file
            .services
            .iter()
            .enumerate()
            .filter(|(_, s)| s.chaos && s.policy.mode != RestartMode::Never)
            .map(|(i, s)| Candidate {
                service: i,
                can_stop: s.watchdog.is_some(),
            })
            .collect();
        let faults = crate::chaos::schedule(&cfg, &candidates);
        let plan: Vec<String> = faults
            .iter()
            .map(|f| {
                format!(
                    "+{:.1} s {} {}",
                    f.at.as_secs_f64(),
                    f.kind.signal_name(),
                    self.file.services[f.service].name
                )
            })
            .collect();
        notice(format_args!(
            "chaos seed {}: {} faults planned after all services run: {}",
            cfg.seed,
            faults.len(),
            plan.join(", ")
        ));
        let records = faults
            .into_iter()
            .map(|f| FaultRecord::new(f, self.file.services[f.service].name.clone()))
            .collect::<Vec<_>>();
        let n = records.len();
        self.chaos = Some(ChaosRun {
            seed: cfg.seed,
            records,
            next: 0,
            t0_ns: None,
            retry_ns: 0,
        });
        n
    }

    /// Injects the faults that are due; returns when the next one is.
    pub(super) fn chaos_step(&mut self, now: u64) -> Option<u64> {
        let all_running = (0..self.file.services.len())
            .all(|i| matches!(self.core.phase(i), ServicePhase::Running { .. }));
        let c = self.chaos.as_mut()?;
        if c.t0_ns.is_none() && all_running {
            c.t0_ns = Some(now);
        }
        let t0 = c.t0_ns?;
        let total = c.records.len();
        let r = c.records.get_mut(c.next)?;
        let due = t0
            .saturating_add(r.fault.at.as_nanos() as u64)
            .max(c.retry_ns);
        if now < due {
            return Some(due);
        }
        let i = r.fault.service;
        let running = matches!(self.core.phase(i), ServicePhase::Running { .. });
        let Some(pid) = self.procs[i].as_ref().map(|p| p.pid).filter(|_| running) else {
            // Down (restarting after an earlier fault): wait for it.
            c.retry_ns = now + FAULT_RETRY.as_nanos() as u64;
            return Some(c.retry_ns);
        };
        let sig = match r.fault.kind {
            FaultKind::Kill => libc::SIGKILL,
            FaultKind::Stop => libc::SIGSTOP,
        };
        // SAFETY: signalling the process group we created for this child.
        unsafe { libc::kill(-(pid as libc::pid_t), sig) };
        r.injected_ns = Some(now.saturating_sub(self.epoch_ns));
        r.pid = Some(pid);
        let kind = r.fault.kind;
        let k = c.next + 1;
        c.next += 1;
        notice(format_args!(
            "chaos: fault {k}/{total}: {} {} (pid {pid}) at {:.1} s",
            kind.signal_name(),
            self.file.services[i].name,
            now.saturating_sub(self.epoch_ns) as f64 * 1e-9
        ));
        let next = c.records.get(c.next)?;
        Some(t0.saturating_add(next.fault.at.as_nanos() as u64))
    }

    /// What the launcher can say of the map: the run completed, or its
    /// `ends_run` service failed with a fatal code (the explorer's 4: it
    /// gave up), or neither.
    pub(super) fn verdict(&self, o: Outcome) -> Verdict {
        match o {
            Outcome::Complete => Verdict::Completed,
            Outcome::ServiceFailed { service }
                if self.file.services[service].ends_run
                    && matches!(self.core.last_exit(service), Some(ExitKind::Code(c))
                        if self.file.services[service].fatal_exit_codes.contains(&c)) =>
            {
                Verdict::Wrong(format!(
                    "{} ended with {}",
                    self.file.services[service].name,
                    self.core
                        .last_exit(service)
                        .map(|e| e.to_string())
                        .unwrap_or_default()
                ))
            }
            o => Verdict::Unknown(format!("the run ended: {}", describe(o, &self.file))),
        }
    }

    /// Records that service `i` runs again after its injected faults.
    pub(super) fn chaos_note_restarted(&mut self, i: usize) {
        if let Some(c) = self.chaos.as_mut() {
            let now = monotonic_ns();
            for r in c.records.iter_mut().filter(|r| {
                r.fault.service == i && r.injected_ns.is_some() && r.restarted_ns.is_none()
            }) {
                r.restarted_ns = Some(now.saturating_sub(self.epoch_ns));
            }
        }
    }

    /// Records that the watchdog killed `service` after an injected fault.
    pub(super) fn chaos_note_watchdog(&mut self, service: usize) {
        let epoch = self.epoch_ns;
        let now = self.now();
        if let Some(c) = self.chaos.as_mut() {
            for r in c.records.iter_mut().filter(|r| {
                r.fault.service == service
                    && r.injected_ns.is_some()
                    && r.restarted_ns.is_none()
                    && r.watchdog_ns.is_none()
            }) {
                r.watchdog_ns = Some(now.saturating_sub(epoch));
            }
        }
    }
}
