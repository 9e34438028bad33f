//! The pure restart-policy core of the supervisor: a state machine that takes
//! exit events, heartbeats and times in and gives actions out. No processes,
//! no clock: the shell ([`crate::supervisor`]) feeds it `now_ns` readings.
//!
//! The watchdog works like systemd's `WatchdogSec=`: a service with a
//! [`ServicePlan::watchdog`] must send a heartbeat ([`RestartMachine::heartbeat`], from
//! `WATCHDOG=1` or `READY=1` on its notify socket) at least once per watchdog
//! period once it is running; until its first one it has
//! [`ServicePlan::watchdog_start`]. A silent service is killed
//! ([`Action::Kill`]) and, once reaped, restarted through its restart policy
//! like any other failure; its exit reads [`ExitKind::WatchdogTimeout`].

use std::collections::VecDeque;
use std::time::Duration;

/// When a service that exited is started again.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RestartMode {
    /// After any exit (an exit 0 of an `ends_run` service still completes the run).
    Always,
    /// After a non-zero exit or a signal; an exit 0 leaves it stopped.
    OnFailure,
    /// Never; a failure of such a service fails the run.
    Never,
}

/// Restart policy of one service.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RestartPolicy {
    pub mode: RestartMode,
    /// Delay before the first restart; doubles with each restart in the window.
    pub backoff_initial: Duration,
    pub backoff_max: Duration,
    /// At most this many restarts within `window`; one more fails the run.
    pub max_restarts: u32,
    pub window: Duration,
}

impl Default for RestartPolicy {
    fn default() -> Self {
        RestartPolicy {
            mode: RestartMode::OnFailure,
            backoff_initial: Duration::from_millis(100),
            backoff_max: Duration::from_secs(5),
            max_restarts: 10,
            window: Duration::from_secs(60),
        }
    }
}

/// What the core needs to know of a service.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ServicePlan {
    pub policy: RestartPolicy,
    pub ends_run: bool,
    /// Exit codes that fail the run at once, whatever the restart mode
    /// (e.g. the explorer's "the map is wrong").
    pub fatal_codes: Vec<i32>,
    /// Longest silence between heartbeats before the service counts as hung.
    pub watchdog: Option<Duration>,
    /// With a watchdog: how long a started service may take to its first heartbeat.
    pub watchdog_start: Duration,
    /// Its failure (past its restarts) does not fail the run.
    pub optional: bool,
}

/// How long a started service with a watchdog may take to its first heartbeat.
pub const WATCHDOG_START: Duration = Duration::from_secs(30);

/// How a service's process ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ExitKind {
    /// Exit status 0.
    Success,
    /// A non-zero exit status.
    Code(i32),
    /// Killed by a signal.
    Signal(i32),
    /// It could not be started (binary missing, waited file never appeared).
    StartFailed,
    /// Killed by the supervisor because its heartbeat stopped.
    WatchdogTimeout,
}

impl ExitKind {
    pub fn is_success(self) -> bool {
        self == ExitKind::Success
    }
}

impl std::fmt::Display for ExitKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ExitKind::Success => write!(f, "exit 0"),
            ExitKind::Code(c) => write!(f, "exit {c}"),
            ExitKind::Signal(s) => write!(f, "signal {s}"),
            ExitKind::StartFailed => write!(f, "start failed"),
            ExitKind::WatchdogTimeout => write!(f, "watchdog timeout (SIGKILL)"),
        }
    }
}

/// How a run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Outcome {
    /// An `ends_run` service exited 0, or every service finished with exit 0.
    Complete,
    /// The time limit passed first.
    TimeLimit,
    /// A service exceeded `max_restarts` within its window.
    RestartBudget { service: usize },
    /// A `restart = "never"` service failed.
    ServiceFailed { service: usize },
    /// SIGINT or SIGTERM reached the launcher.
    Interrupted,
}

impl Outcome {
    /// The launcher's exit status for this outcome.
    pub fn exit_code(self) -> i32 {
        match self {
            Outcome::Complete => 0,
            Outcome::TimeLimit => 3,
            Outcome::RestartBudget { .. } | Outcome::ServiceFailed { .. } => 4,
            Outcome::Interrupted => 130,
        }
    }
}

/// What the shell must do.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Action {
    /// Start (or restart) service `i`; report back with [`RestartMachine::started`] or
    /// [`RestartMachine::exited`] with [`ExitKind::StartFailed`].
    Start(usize),
    /// Remove the iceoryx2 resources of dead nodes (a service just died).
    Cleanup,
    /// Stop every service in reverse order, then exit with the outcome.
    StopAll(Outcome),
    /// Service `service` sent no heartbeat for `silent_ns`: SIGKILL its
    /// process group; its exit is then reported with [`RestartMachine::exited`] as usual.
    Kill { service: usize, silent_ns: u64 },
}

/// Where a service stands.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ServicePhase {
    /// Not started yet (initial start, in order).
    Pending,
    /// A start was asked for and not yet confirmed.
    Starting,
    Running {
        since_ns: u64,
    },
    /// Waiting to be restarted.
    Backoff {
        until_ns: u64,
    },
    /// Exited and not to be restarted.
    Finished(ExitKind),
}

/// The restart state machine over all services of a launch.
#[derive(Debug, Clone)]
pub struct RestartMachine {
    plans: Vec<ServicePlan>,
    phases: Vec<ServicePhase>,
    /// Restart times within the window, per service.
    history: Vec<VecDeque<u64>>,
    restarts: Vec<u32>,
    last_exit: Vec<Option<ExitKind>>,
    deadline_ns: Option<u64>,
    outcome: Option<Outcome>,
    /// Per service: when its watchdog fires, and the last heartbeat (or start).
    beat_deadline: Vec<Option<u64>>,
    last_beat: Vec<u64>,
    /// Per service: killed by the watchdog, exit not reported yet.
    watchdog_killed: Vec<bool>,
}

fn ns(d: Duration) -> u64 {
    u64::try_from(d.as_nanos()).unwrap_or(u64::MAX)
}

impl RestartMachine {
    /// A core for `plans`, started at `now_ns`, ending the run after
    /// `time_limit` if given.
    pub fn new(
        plans: Vec<ServicePlan>,
        now_ns: u64,
        time_limit: Option<Duration>,
    ) -> RestartMachine {
        let n = plans.len();
        RestartMachine {
            plans,
            phases: vec![ServicePhase::Pending; n],
            history: vec![VecDeque::new(); n],
            restarts: vec![0; n],
            last_exit: vec![None; n],
            deadline_ns: time_limit.map(|l| now_ns.saturating_add(ns(l))),
            outcome: None,
            beat_deadline: vec![None; n],
            last_beat: vec![0; n],
            watchdog_killed: vec![false; n],
        }
    }

    pub fn phase(&self, i: usize) -> ServicePhase {
        self.phases[i]
    }

    pub fn restarts(&self, i: usize) -> u32 {
        self.restarts[i]
    }

    pub fn last_exit(&self, i: usize) -> Option<ExitKind> {
        self.last_exit[i]
    }

    /// The outcome once the run is over.
    pub fn outcome(&self) -> Option<Outcome> {
        self.outcome
    }

    fn stop(&mut self, o: Outcome) -> Vec<Action> {
        if self.outcome.is_some() {
            return vec![];
        }
        self.outcome = Some(o);
        vec![Action::StopAll(o)]
    }

    /// What is due at `now_ns`: the next initial start (services start in
    /// order, each once the previous one is running), restarts whose
    /// backoff elapsed, the time limit.
    pub fn poll(&mut self, now_ns: u64) -> Vec<Action> {
        if self.outcome.is_some() {
            return vec![];
        }
        if self.deadline_ns.is_some_and(|d| now_ns >= d) {
            return self.stop(Outcome::TimeLimit);
        }
        let mut out = Vec::new();
        for i in 0..self.phases.len() {
            if let (ServicePhase::Running { .. }, Some(d)) = (self.phases[i], self.beat_deadline[i])
            {
                if now_ns >= d {
                    self.beat_deadline[i] = None;
                    self.watchdog_killed[i] = true;
                    out.push(Action::Kill {
                        service: i,
                        silent_ns: now_ns.saturating_sub(self.last_beat[i]),
                    });
                }
            }
            match self.phases[i] {
                ServicePhase::Backoff { until_ns } if now_ns >= until_ns => {
                    self.phases[i] = ServicePhase::Starting;
                    out.push(Action::Start(i));
                }
                _ => {}
            }
        }
        // Initial starts: the first pending one, once all before it are up
        // (or finished with exit 0).
        if let Some(i) = self.phases.iter().position(|p| *p == ServicePhase::Pending) {
            let before_ready = self.phases[..i].iter().all(|p| {
                matches!(
                    p,
                    ServicePhase::Running { .. } | ServicePhase::Finished(ExitKind::Success)
                )
            });
            if before_ready {
                self.phases[i] = ServicePhase::Starting;
                out.push(Action::Start(i));
            }
        }
        out
    }

    /// Service `i` is running (its process was spawned).
    pub fn started(&mut self, i: usize, now_ns: u64) {
        if self.phases[i] == ServicePhase::Starting {
            self.phases[i] = ServicePhase::Running { since_ns: now_ns };
            self.watchdog_killed[i] = false;
            self.last_beat[i] = now_ns;
            let plan = &self.plans[i];
            self.beat_deadline[i] = plan
                .watchdog
                .map(|_| now_ns.saturating_add(ns(plan.watchdog_start)));
        }
    }

    /// Service `i` sent a heartbeat (`WATCHDOG=1` or `READY=1`) at `now_ns`.
    /// Ignored unless it is running with a watchdog that has not fired.
    pub fn heartbeat(&mut self, i: usize, now_ns: u64) {
        if !matches!(self.phases[i], ServicePhase::Running { .. }) || self.watchdog_killed[i] {
            return;
        }
        if let Some(w) = self.plans[i].watchdog {
            self.last_beat[i] = now_ns;
            self.beat_deadline[i] = Some(now_ns.saturating_add(ns(w)));
        }
    }

    /// Service `i` asked to be treated as hung (`WATCHDOG=trigger`): its
    /// watchdog fires at the next [`RestartMachine::poll`].
    pub fn watchdog_trigger(&mut self, i: usize, now_ns: u64) {
        if matches!(self.phases[i], ServicePhase::Running { .. })
            && !self.watchdog_killed[i]
            && self.plans[i].watchdog.is_some()
        {
            self.beat_deadline[i] = Some(now_ns);
        }
    }

    /// When service `i`'s watchdog fires, if it is armed.
    pub fn watchdog_deadline(&self, i: usize) -> Option<u64> {
        self.beat_deadline[i]
    }

    /// Service `i`'s process ended (or could not start) at `now_ns`.
    pub fn exited(&mut self, i: usize, now_ns: u64, kind: ExitKind) -> Vec<Action> {
        self.beat_deadline[i] = None;
        // The SIGKILL the watchdog asked for is reported as what it was.
        let kind = if std::mem::take(&mut self.watchdog_killed[i]) && kind != ExitKind::Success {
            ExitKind::WatchdogTimeout
        } else {
            kind
        };
        self.last_exit[i] = Some(kind);
        if self.outcome.is_some() {
            self.phases[i] = ServicePhase::Finished(kind);
            return vec![];
        }
        let plan = &self.plans[i];
        let mut out = Vec::new();
        if kind != ExitKind::StartFailed {
            out.push(Action::Cleanup);
        }
        if let ExitKind::Code(c) = kind {
            if plan.fatal_codes.contains(&c) {
                self.phases[i] = ServicePhase::Finished(kind);
                out.extend(self.stop(Outcome::ServiceFailed { service: i }));
                return out;
            }
        }
        let (policy, ends_run) = (plan.policy, plan.ends_run);
        if kind.is_success() && ends_run {
            self.phases[i] = ServicePhase::Finished(kind);
            out.extend(self.stop(Outcome::Complete));
            return out;
        }
        let restart = match policy.mode {
            RestartMode::Always => true,
            RestartMode::OnFailure => !kind.is_success(),
            RestartMode::Never => false,
        };
        if !restart {
            self.phases[i] = ServicePhase::Finished(kind);
            if !kind.is_success() && !plan.optional {
                out.extend(self.stop(Outcome::ServiceFailed { service: i }));
            } else if self.phases.iter().zip(&self.plans).all(|(p, plan)| {
                *p == ServicePhase::Finished(ExitKind::Success)
                    || (plan.optional && matches!(p, ServicePhase::Finished(_)))
            }) {
                out.extend(self.stop(Outcome::Complete));
            }
            return out;
        }
        let window = ns(policy.window);
        let h = &mut self.history[i];
        while h
            .front()
            .is_some_and(|&t| now_ns.saturating_sub(t) >= window)
        {
            h.pop_front();
        }
        if h.len() >= policy.max_restarts as usize {
            self.phases[i] = ServicePhase::Finished(kind);
            out.extend(self.stop(Outcome::RestartBudget { service: i }));
            return out;
        }
        let delay = backoff(&policy, h.len());
        h.push_back(now_ns);
        self.restarts[i] += 1;
        self.phases[i] = ServicePhase::Backoff {
            until_ns: now_ns.saturating_add(ns(delay)),
        };
        out
    }

    /// SIGINT or SIGTERM arrived.
    pub fn interrupt(&mut self) -> Vec<Action> {
        self.stop(Outcome::Interrupted)
    }

    /// The next time [`RestartMachine::poll`] has something to do, if any.
    pub fn next_deadline(&self) -> Option<u64> {
        if self.outcome.is_some() {
            return None;
        }
        self.phases
            .iter()
            .filter_map(|p| match p {
                ServicePhase::Backoff { until_ns } => Some(*until_ns),
                _ => None,
            })
            .chain(self.beat_deadline.iter().flatten().copied())
            .chain(self.deadline_ns)
            .min()
    }
}

/// The delay before a restart, given `recent` restarts within the window:
/// `backoff_initial * 2^recent`, at most `backoff_max`.
pub fn backoff(p: &RestartPolicy, recent: usize) -> Duration {
    let factor = 1u32.checked_shl(recent.min(31) as u32).unwrap_or(u32::MAX);
    p.backoff_initial
        .checked_mul(factor)
        .unwrap_or(p.backoff_max)
        .min(p.backoff_max)
}
