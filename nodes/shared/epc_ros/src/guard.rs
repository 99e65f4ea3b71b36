//! Input guards: every message a node accepts goes through the one conversion rule of its type
//! ([`msg_conversions`]: non-finite used fields, lengths, frames, ranges, each a typed
//! [`InputError`] naming the field); an [`InputGuard`] per topic counts the rejections and
//! reports them with the topic, at most once a second, so a bad stream cannot flood the log. The
//! node keeps its last good input (or degrades to its safe state) and says why.

use std::time::{Duration, Instant};

pub use msg_conversions::{check_range, InputError};
use serde::Serialize;

/// Allows one event per period; counts the ones it suppressed.
#[derive(Debug, Clone)]
pub struct RateLimiter {
    period: Duration,
    last: Option<Instant>,
    suppressed: u64,
}

impl RateLimiter {
    /// One event per `period`.
    pub fn new(period: Duration) -> Self {
        Self { period, last: None, suppressed: 0 }
    }

    /// `Some(n)` if this event should be reported (`n` = events suppressed since the last
    /// report), `None` if it should be suppressed.
    pub fn allow(&mut self, now: Instant) -> Option<u64> {
        match self.last {
            Some(last) if now.duration_since(last) < self.period => {
                self.suppressed += 1;
                None
            }
            _ => {
                self.last = Some(now);
                Some(std::mem::take(&mut self.suppressed))
            }
        }
    }
}

/// Counts and reports the rejected messages of one topic, rate limited.
pub struct InputGuard {
    topic: String,
    limiter: RateLimiter,
    rejected: u64,
}

impl InputGuard {
    /// A guard for `topic` (its resolved name, as the reports show it).
    pub fn new(topic: &str) -> Self {
        Self { topic: topic.into(), limiter: RateLimiter::new(Duration::from_secs(1)), rejected: 0 }
    }

    /// The topic.
    pub fn topic(&self) -> &str {
        &self.topic
    }

    /// Total messages rejected.
    pub fn rejected(&self) -> u64 {
        self.rejected
    }

    /// The converted (or otherwise validated) value, or `None` after counting the rejection and
    /// reporting it through `report` (`rejected input: <topic>: <reason>`), at most once per
    /// second.
    pub fn admit<T, E: std::fmt::Display>(&mut self, converted: Result<T, E>, report: impl FnOnce(&str)) -> Option<T> {
        match converted {
            Ok(v) => Some(v),
            Err(e) => {
                self.reject(&e, report);
                None
            }
        }
    }

    /// For messages whose every field is used: Ok if every float in `msg` is finite and `extra`
    /// (field-specific checks) passes; otherwise the error, counted and reported as by
    /// [`InputGuard::admit`].
    pub fn check<M: Serialize>(
        &mut self,
        msg: &M,
        extra: impl FnOnce(&M) -> Result<(), InputError>,
        report: impl FnOnce(&str),
    ) -> Result<(), InputError> {
        let result = msg_conversions::all_finite(msg).and_then(|()| extra(msg));
        if let Err(e) = &result {
            self.reject(e, report);
        }
        result
    }

    fn reject(&mut self, e: &dyn std::fmt::Display, report: impl FnOnce(&str)) {
        self.rejected += 1;
        if let Some(suppressed) = self.limiter.allow(Instant::now()) {
            let more = if suppressed > 0 {
                format!(" ({suppressed} more rejected since the last report)")
            } else {
                String::new()
            };
            report(&format!("rejected input: {}: {e}{more}", self.topic));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use epc_msgs::sensor_msgs::msg::JointState;

    #[test]
    fn guard_rejects_and_reports_at_most_once_per_second() {
        let mut guard = InputGuard::new("/jep");
        let bad = JointState { position: vec![f64::NAN], ..Default::default() };
        let mut reports = Vec::new();
        for _ in 0..5 {
            let r = guard.check(&bad, |_| Ok(()), |m| reports.push(m.to_string()));
            assert!(matches!(r, Err(InputError::NonFinite { .. })));
        }
        assert_eq!(guard.rejected(), 5);
        assert_eq!(reports.len(), 1);
        assert!(reports[0].contains("/jep") && reports[0].contains("position[0]"), "{}", reports[0]);
        let good = JointState { position: vec![0.5], ..Default::default() };
        let range = |m: &JointState| check_range("position[0]", m.position[0], -1.0, 1.0).map(|_| ());
        assert!(guard.check(&good, range, |_| ()).is_ok());
        let far = JointState { position: vec![3.0], ..Default::default() };
        let range = |m: &JointState| check_range("position[0]", m.position[0], -1.0, 1.0).map(|_| ());
        assert!(matches!(guard.check(&far, range, |_| ()), Err(InputError::OutOfRange { .. })));
    }

    #[test]
    fn rate_limiter_counts_suppressed_events() {
        let mut l = RateLimiter::new(Duration::from_secs(1));
        let t0 = Instant::now();
        assert_eq!(l.allow(t0), Some(0));
        assert_eq!(l.allow(t0 + Duration::from_millis(10)), None);
        assert_eq!(l.allow(t0 + Duration::from_millis(20)), None);
        assert_eq!(l.allow(t0 + Duration::from_millis(1100)), Some(2));
    }
}
