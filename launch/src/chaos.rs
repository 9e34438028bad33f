//! Fault injection (`vtm-launch --chaos SEED --faults N`), the pure part: a
//! seeded schedule of faults and the end-of-run report. The supervisor
//! applies the schedule to the real processes and fills in the records.
//!
//! A fault SIGKILLs one service, or SIGSTOPs it (only a service with a
//! watchdog, which then notices the hang and kills it). Services with
//! `chaos = false` (the simulator) are never chosen. The same seed and
//! candidates always give the same schedule: the generator is a SplitMix64
//! of our own, not a crate whose stream might change between versions.

use std::time::Duration;

/// What a fault does to its service.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FaultKind {
    /// SIGKILL: the service dies at once.
    Kill,
    /// SIGSTOP: the service hangs until its watchdog kills it.
    Stop,
}

impl FaultKind {
    pub fn signal_name(self) -> &'static str {
        match self {
            FaultKind::Kill => "SIGKILL",
            FaultKind::Stop => "SIGSTOP",
        }
    }
}

/// One scheduled fault.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Fault {
    /// When, after every service first ran.
    pub at: Duration,
    /// Index of the service in the launch file.
    pub service: usize,
    pub kind: FaultKind,
}

/// A service that may be faulted.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Candidate {
    pub service: usize,
    /// Has a watchdog, so a SIGSTOP is noticed.
    pub can_stop: bool,
}

/// The shape of a schedule.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ChaosConfig {
    pub seed: u64,
    pub faults: usize,
    /// The first fault comes no earlier than this.
    pub first_after: Duration,
    /// Gaps between faults are drawn from `gap_min..=gap_max`.
    pub gap_min: Duration,
    pub gap_max: Duration,
}

impl ChaosConfig {
    /// Defaults that leave each faulted service time to come back (a
    /// watchdog of 1 s, a restart backoff of up to a few seconds) before the
    /// next fault.
    pub fn new(seed: u64, faults: usize) -> ChaosConfig {
        ChaosConfig {
            seed,
            faults,
            first_after: Duration::from_secs(3),
            gap_min: Duration::from_secs(4),
            gap_max: Duration::from_secs(12),
        }
    }
}

impl ChaosConfig {
    /// The same schedule shape with a fault exactly every `gap` (the first
    /// one `first_after` in).
    pub fn every(self, gap: Duration) -> ChaosConfig {
        ChaosConfig {
            gap_min: gap,
            gap_max: gap,
            ..self
        }
    }
}

/// SplitMix64 (Steele, Lea, Flood 2014).
#[derive(Debug, Clone)]
pub struct SplitMix64(u64);

impl SplitMix64 {
    pub fn new(seed: u64) -> Self {
        SplitMix64(seed)
    }

    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in `0..n` (`n > 0`), without modulo bias worth speaking of
    /// for the small `n` used here (128-bit multiply-shift).
    pub fn below(&mut self, n: u64) -> u64 {
        ((u128::from(self.next_u64()) * u128::from(n)) >> 64) as u64
    }
}

/// The faults of a chaos run, in time order. Services are drawn so that
/// every candidate is hit once before any is hit twice (in a seeded order),
/// never the same service twice in a row when there is a choice; a
/// candidate with a watchdog gets SIGSTOP or SIGKILL with equal chance.
/// Empty without candidates.
pub fn schedule(cfg: &ChaosConfig, candidates: &[Candidate]) -> Vec<Fault> {
    let mut out = Vec::with_capacity(cfg.faults);
    if candidates.is_empty() {
        return out;
    }
    let mut rng = SplitMix64::new(cfg.seed);
    let gap_span = cfg.gap_max.saturating_sub(cfg.gap_min).as_millis() as u64;
    let mut at = cfg.first_after;
    let mut bag: Vec<Candidate> = Vec::new();
    let mut last: Option<usize> = None;
    for k in 0..cfg.faults {
        if bag.is_empty() {
            bag = candidates.to_vec();
        }
        let mut pick = rng.below(bag.len() as u64) as usize;
        if bag.len() > 1 && Some(bag[pick].service) == last {
            pick = (pick + 1) % bag.len();
        }
        let c = bag.swap_remove(pick);
        let kind = if c.can_stop && rng.below(2) == 1 {
            FaultKind::Stop
        } else {
            FaultKind::Kill
        };
        if k > 0 {
            at += cfg.gap_min + Duration::from_millis(rng.below(gap_span + 1));
        } else {
            at += Duration::from_millis(rng.below(gap_span / 2 + 1));
        }
        out.push(Fault {
            at,
            service: c.service,
            kind,
        });
        last = Some(c.service);
    }
    out
}

/// What became of one fault, as the supervisor saw it (times in ns since
/// the launch began, on the launcher's monotonic clock).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FaultRecord {
    pub fault: Fault,
    pub service_name: String,
    /// When the signal was sent, and to which pid; `None`: not injected
    /// (the run ended first).
    pub injected_ns: Option<u64>,
    pub pid: Option<u32>,
    /// When the watchdog killed the stopped service.
    pub watchdog_ns: Option<u64>,
    /// When the service was started again.
    pub restarted_ns: Option<u64>,
}

impl FaultRecord {
    pub fn new(fault: Fault, service_name: String) -> FaultRecord {
        FaultRecord {
            fault,
            service_name,
            injected_ns: None,
            pid: None,
            watchdog_ns: None,
            restarted_ns: None,
        }
    }

    /// From the signal to the new process.
    pub fn restart_time(&self) -> Option<Duration> {
        Some(Duration::from_nanos(
            self.restarted_ns?.checked_sub(self.injected_ns?)?,
        ))
    }
}

/// The map verdict of a run, as far as the launcher can tell.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Verdict {
    /// The run completed. The launcher knows no ground truth, so whether
    /// the map is right is for a scorer to say (`vtm-score`, run by
    /// `launch/vtm sim` after the launch).
    Completed,
    /// The run-ending service failed with one of its fatal exit codes
    /// (the explorer's 4: it gave up, so there is no complete map).
    Wrong(String),
    /// The run ended otherwise (time limit, interrupt, a restart budget).
    Unknown(String),
}

/// The report printed at the end of a chaos run that ended at `end_ns`.
pub fn report(seed: u64, records: &[FaultRecord], verdict: &Verdict, end_ns: u64) -> String {
    let injected = records.iter().filter(|r| r.injected_ns.is_some()).count();
    let back = records
        .iter()
        .filter(|r| r.injected_ns.is_some() && r.restarted_ns.is_some())
        .count();
    let mut s = format!(
        "chaos report (seed {seed}): {injected} of {} faults injected, {back} of {injected} faulted services restarted\n",
        records.len()
    );
    let secs = |ns: u64| ns as f64 * 1e-9;
    for (k, r) in records.iter().enumerate() {
        let what = format!(
            "{:>2}. {} {:<9}",
            k + 1,
            r.fault.kind.signal_name(),
            r.service_name
        );
        match r.injected_ns {
            None => s.push_str(&format!(
                "{what} planned at +{:.1} s: not injected (the run ended first)\n",
                r.fault.at.as_secs_f64()
            )),
            Some(t) => {
                s.push_str(&format!(
                    "{what} at {:7.1} s (pid {})",
                    secs(t),
                    r.pid.unwrap_or(0)
                ));
                if let Some(w) = r.watchdog_ns {
                    s.push_str(&format!(
                        ", watchdog kill after {:.2} s",
                        secs(w.saturating_sub(t))
                    ));
                }
                match r.restart_time() {
                    Some(d) => s.push_str(&format!(", restarted after {:.2} s\n", d.as_secs_f64())),
                    None => s.push_str(&format!(
                        ", not restarted before the run ended {:.2} s later\n",
                        secs(end_ns.saturating_sub(t))
                    )),
                }
            }
        }
    }
    let times: Vec<f64> = records
        .iter()
        .filter_map(|r| r.restart_time())
        .map(|d| d.as_secs_f64())
        .collect();
    if !times.is_empty() {
        let max = times.iter().cloned().fold(0.0, f64::max);
        let mean = times.iter().sum::<f64>() / times.len() as f64;
        s.push_str(&format!(
            "restart times: mean {mean:.2} s, worst {max:.2} s\n"
        ));
    }
    s.push_str(&match verdict {
        Verdict::Completed => {
            "map: the run completed (the map is scored after the launch, by vtm-score)".to_string()
        }
        Verdict::Wrong(why) => format!("map: WRONG ({why})"),
        Verdict::Unknown(why) => format!("map: no verdict ({why})"),
    });
    s
}
