//! ROS time. With `use_sim_time` false, the node's clock is the wall clock (system time, as
//! rclcpp's RCL_ROS_TIME without override). With `use_sim_time` true, time is the last
//! `/clock` (rosgraph_msgs/Clock) received, zero before the first one, as rcl's time source
//! does. [`Rate`] loops wait on whichever clock is active, so the same node code runs paced by
//! a simulator's `/clock` or by the wall clock. Time going backwards on `/clock` (a simulator
//! reset) restarts the rate's schedule instead of stalling it.

use std::sync::Arc;
use std::time::{Duration, SystemTime, UNIX_EPOCH};

use tokio::sync::watch;

/// Nanoseconds since the epoch of the active clock (wall: Unix epoch; sim: simulator's zero).
pub type TimeNs = i64;

pub fn time_to_ns(t: &epc_msgs::builtin_interfaces::msg::Time) -> TimeNs {
    t.sec as i64 * 1_000_000_000 + t.nanosec as i64
}

pub fn ns_to_time(ns: TimeNs) -> epc_msgs::builtin_interfaces::msg::Time {
    let sec = ns.div_euclid(1_000_000_000);
    epc_msgs::builtin_interfaces::msg::Time { sec: sec as i32, nanosec: ns.rem_euclid(1_000_000_000) as u32 }
}

pub fn duration_to_msg(d: Duration) -> epc_msgs::builtin_interfaces::msg::Duration {
    epc_msgs::builtin_interfaces::msg::Duration { sec: d.as_secs() as i32, nanosec: d.subsec_nanos() }
}

struct Inner {
    use_sim_time: watch::Receiver<bool>,
    /// Last /clock value, None before the first.
    sim_ns: watch::Sender<Option<TimeNs>>,
}

/// The node's clock. Cheap to clone; all clones see the same time.
#[derive(Clone)]
pub struct RosClock {
    inner: Arc<Inner>,
}

impl RosClock {
    /// A clock that switches between wall and sim time as `use_sim_time` says.
    pub fn new(use_sim_time: watch::Receiver<bool>) -> Self {
        let (sim_ns, _) = watch::channel(None);
        Self { inner: Arc::new(Inner { use_sim_time, sim_ns }) }
    }

    /// A wall clock (tests, tools).
    pub fn wall() -> Self {
        let (_tx, rx) = watch::channel(false);
        Self::new(rx)
    }

    /// A simulated clock, advanced with [`RosClock::set_sim_time`].
    pub fn simulated() -> Self {
        let (tx, rx) = watch::channel(true);
        std::mem::forget(tx); // the flag stays true for the clock's lifetime
        Self::new(rx)
    }

    pub fn is_sim(&self) -> bool {
        *self.inner.use_sim_time.borrow()
    }

    /// Feed a `/clock` sample.
    pub fn set_sim_time(&self, ns: TimeNs) {
        self.inner.sim_ns.send_replace(Some(ns));
    }

    /// Whether a `/clock` sample has been received (sim time only).
    pub fn sim_time_received(&self) -> bool {
        self.inner.sim_ns.borrow().is_some()
    }

    pub fn now_ns(&self) -> TimeNs {
        if self.is_sim() {
            self.inner.sim_ns.borrow().unwrap_or(0)
        } else {
            wall_ns()
        }
    }

    pub fn now(&self) -> epc_msgs::builtin_interfaces::msg::Time {
        ns_to_time(self.now_ns())
    }

    /// Wait until the clock reads at least `deadline_ns`. Returns early (with the time) if
    /// sim time jumps backwards, so callers can restart their schedule.
    pub async fn sleep_until(&self, deadline_ns: TimeNs) -> TimeNs {
        loop {
            if self.is_sim() {
                let mut rx = self.inner.sim_ns.subscribe();
                let mut use_sim = self.inner.use_sim_time.clone();
                let start = rx.borrow_and_update().unwrap_or(0);
                if start >= deadline_ns {
                    return start;
                }
                tokio::select! {
                    changed = rx.changed() => {
                        if changed.is_err() { return self.now_ns(); }
                        let now = rx.borrow().unwrap_or(0);
                        if now >= deadline_ns || now < start { return now; }
                    }
                    _ = use_sim.changed() => {}
                }
            } else {
                let now = wall_ns();
                if now >= deadline_ns {
                    return now;
                }
                let mut use_sim = self.inner.use_sim_time.clone();
                let wait = Duration::from_nanos((deadline_ns - now) as u64);
                tokio::select! {
                    _ = tokio::time::sleep(wait) => {}
                    _ = use_sim.changed() => {}
                }
            }
        }
    }

    /// Wait for a duration of this clock's time.
    pub async fn sleep(&self, d: Duration) {
        let deadline = self.now_ns() + d.as_nanos() as i64;
        while self.sleep_until(deadline).await < deadline {}
    }
}

fn wall_ns() -> TimeNs {
    SystemTime::now().duration_since(UNIX_EPOCH).map(|d| d.as_nanos() as i64).unwrap_or(0)
}

/// One tick of a [`Rate`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Tick {
    /// Clock time at the tick.
    pub now_ns: TimeNs,
    /// Clock time since the previous tick (0 at the first).
    pub dt_ns: TimeNs,
    /// Periods skipped because the loop ran late.
    pub missed: u64,
}

/// A fixed-rate loop on a [`RosClock`]: ticks at start + k * period. A late loop skips the
/// missed periods (and reports them) rather than bursting.
pub struct Rate {
    clock: RosClock,
    period_ns: TimeNs,
    next_ns: Option<TimeNs>,
    last_ns: Option<TimeNs>,
}

impl Rate {
    pub fn new(clock: RosClock, period: Duration) -> Self {
        Self { clock, period_ns: period.as_nanos().max(1) as i64, next_ns: None, last_ns: None }
    }

    pub fn hz(clock: RosClock, hz: f64) -> Self {
        Self::new(clock, Duration::from_secs_f64(1.0 / hz.max(1e-6)))
    }

    pub fn period(&self) -> Duration {
        Duration::from_nanos(self.period_ns as u64)
    }

    pub async fn tick(&mut self) -> Tick {
        // In sim time, do not start before the first /clock arrives.
        let next = match self.next_ns {
            Some(n) => n,
            None => {
                if self.clock.is_sim() && !self.clock.sim_time_received() {
                    self.clock.sleep_until(1).await;
                }
                self.clock.now_ns()
            }
        };
        let mut now = self.clock.sleep_until(next).await;
        if now < next {
            // The clock went backwards: restart the schedule from here.
            self.last_ns = None;
            now = self.clock.now_ns();
            self.next_ns = Some(now + self.period_ns);
            return Tick { now_ns: now, dt_ns: 0, missed: 0 };
        }
        let missed = ((now - next) / self.period_ns) as u64;
        self.next_ns = Some(next + (missed as i64 + 1) * self.period_ns);
        let dt = self.last_ns.map(|l| now - l).unwrap_or(0);
        self.last_ns = Some(now);
        Tick { now_ns: now, dt_ns: dt, missed }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[tokio::test]
    async fn rate_on_sim_time_ticks_only_when_clock_advances() {
        let clock = RosClock::simulated();
        let mut rate = Rate::new(clock.clone(), Duration::from_millis(100));
        let feeder = {
            let clock = clock.clone();
            tokio::spawn(async move {
                for ms in (0..=1000).step_by(10) {
                    clock.set_sim_time(1_000_000_000 + ms * 1_000_000);
                    tokio::task::yield_now().await;
                    tokio::time::sleep(Duration::from_micros(200)).await;
                }
            })
        };
        let mut ticks = Vec::new();
        for _ in 0..10 {
            ticks.push(rate.tick().await);
        }
        feeder.abort();
        let t0 = ticks[0].now_ns;
        for (i, t) in ticks.iter().enumerate() {
            let expected = t0 + i as i64 * 100_000_000;
            assert!(t.now_ns >= expected && t.now_ns < expected + 20_000_000, "tick {i} at {} not near {expected}", t.now_ns);
        }
    }

    #[tokio::test]
    async fn sim_clock_reads_zero_until_first_clock_message() {
        let clock = RosClock::simulated();
        assert_eq!(clock.now_ns(), 0);
        clock.set_sim_time(42);
        assert_eq!(clock.now_ns(), 42);
    }

    #[tokio::test]
    async fn sim_time_going_backwards_restarts_the_schedule() {
        let clock = RosClock::simulated();
        clock.set_sim_time(10_000_000_000);
        let mut rate = Rate::new(clock.clone(), Duration::from_millis(100));
        rate.tick().await;
        let c = clock.clone();
        let h = tokio::spawn(async move {
            tokio::time::sleep(Duration::from_millis(5)).await;
            c.set_sim_time(1_000_000_000);
        });
        let t = rate.tick().await;
        h.await.unwrap();
        assert_eq!(t.now_ns, 1_000_000_000);
        assert_eq!(t.dt_ns, 0);
    }

    #[tokio::test]
    async fn wall_rate_reports_missed_periods() {
        let mut rate = Rate::new(RosClock::wall(), Duration::from_millis(5));
        rate.tick().await;
        std::thread::sleep(Duration::from_millis(23));
        let t = rate.tick().await;
        assert!(t.missed >= 3, "{t:?}");
    }

    #[test]
    fn time_conversions_round_trip_including_negative() {
        for ns in [0, 1, 999_999_999, 1_000_000_000, -1, -1_500_000_000] {
            assert_eq!(time_to_ns(&ns_to_time(ns)), ns);
        }
    }
}
