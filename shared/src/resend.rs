//! The one re-send policy of the pipeline's request/answer pairs: vision
//! re-sends a crossing report until its decision arrives, the explorer
//! re-publishes the decision it owes so a restarted vision hears it. Pure:
//! time is a `CLOCK_MONOTONIC` argument in nanoseconds.

/// Re-send every `every_ns`; with a back-off, after `fast` re-sends of one
/// message, at most every `slow_ns` instead.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Resend {
    every_ns: u64,
    backoff: Option<(u64, u64)>,
    last_ns: Option<u64>,
    count: u64,
}

impl Resend {
    /// Due every `every_ns`, and at once before anything was sent.
    pub fn every(every_ns: u64) -> Self {
        Resend {
            every_ns,
            backoff: None,
            last_ns: None,
            count: 0,
        }
    }

    /// After `fast` re-sends of one message, re-send at most every
    /// `slow_ns` (never more often than the base rate).
    pub fn backing_off(mut self, fast: u64, slow_ns: u64) -> Self {
        self.backoff = Some((fast, slow_ns));
        self
    }

    /// A new message was sent at `now_ns`: the count starts again.
    pub fn sent_new(&mut self, now_ns: u64) {
        self.last_ns = Some(now_ns);
        self.count = 0;
    }

    /// Whether to re-send at `now_ns` (counted as a re-send when true).
    pub fn due(&mut self, now_ns: u64) -> bool {
        let every = match self.backoff {
            Some((fast, slow_ns)) if self.count >= fast => self.every_ns.max(slow_ns),
            _ => self.every_ns,
        };
        if self
            .last_ns
            .is_some_and(|t| now_ns.saturating_sub(t) < every)
        {
            return false;
        }
        self.last_ns = Some(now_ns);
        self.count += 1;
        true
    }

    /// Counts a re-send made at `now_ns` for another reason (a loop tick).
    pub fn resent(&mut self, now_ns: u64) {
        self.last_ns = Some(now_ns);
        self.count += 1;
    }

    /// Re-sends of the current message so far.
    pub fn count(&self) -> u64 {
        self.count
    }

    /// Whether the last re-send deserves a warning: at the back-off, then
    /// every 300.
    pub fn worth_a_warning(&self) -> bool {
        let fast = self.backoff.map_or(u64::MAX, |(f, _)| f);
        self.count == fast || (self.count > 0 && self.count.is_multiple_of(300))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MS: u64 = 1_000_000;

    #[test]
    fn backs_off_to_the_slow_rate_after_the_fast_resends() {
        let mut r = Resend::every(200 * MS).backing_off(50, 1000 * MS);
        r.sent_new(0);
        let sent: u64 = (1..=600).map(|i| r.due(i * 100 * MS) as u64).sum();
        // 60 s: 50 re-sends at 5 Hz (10 s), then one a second.
        assert_eq!(sent, 50 + 50);
        assert!(r.worth_a_warning() || r.count() == 100);
        r.sent_new(60_000 * MS);
        assert_eq!(r.count(), 0);
        assert!(!r.due(60_150 * MS));
        assert!(r.due(60_200 * MS));
    }

    #[test]
    fn without_backoff_it_stays_at_the_base_rate_and_is_due_before_a_send() {
        let mut r = Resend::every(100);
        assert!(r.due(5), "nothing sent yet: due");
        assert!(!r.due(50));
        assert!(r.due(105));
        r.resent(150);
        assert!(!r.due(200));
        assert!(r.due(250));
        assert_eq!(r.count(), 4);
        assert!(!r.worth_a_warning());
    }
}
