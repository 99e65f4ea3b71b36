//! ROS time. With `use_sim_time` false, the node's clock is the wall clock (system time, as
//! rclcpp's RCL_ROS_TIME without override). With `use_sim_time` true, time is the last
//! `/clock` (rosgraph_msgs/Clock) received, zero before the first one, as rcl's time source
//! does. [`Rate`] loops wait on whichever clock is active, so the same node code runs paced by
//! a simulator's `/clock` or by the wall clock. Time going backwards on `/clock` (a simulator
//! reset) restarts the rate's schedule instead of stalling it.

use std::sync::Arc;
use std::time::{Duration, SystemTime, UNIX_EPOCH};

use tokio::sync::watch;

/// Nanoseconds since the epoch of the active clock (wall: Unix epoch; sim: simulator's zero);
/// the conversions to and from `builtin_interfaces/Time` live with the other message conversions.
pub use msg_conversions::time::{duration_to_msg, ns_to_time, time_to_ns, TimeNs};

struct Inner {
    use_sim_time: watch::Receiver<bool>,
    /// Keeps the flag's sender alive for clocks that own it ([`RosClock::wall`], [`RosClock::simulated`]).
    _use_sim_time_tx: Option<watch::Sender<bool>>,
    /// Last /clock value, None before the first.
    sim_ns: watch::Sender<Option<TimeNs>>,
}

/// Why a sleep ended before its deadline: the time base changed under it (`use_sim_time`
/// switched, or sim time jumped backwards, e.g. a simulator reset). `now_ns` is the new time.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Interrupted {
    pub now_ns: TimeNs,
}

/// The node's clock. Cheap to clone; all clones see the same time.
#[derive(Clone)]
pub struct RosClock {
    inner: Arc<Inner>,
}

impl RosClock {
    /// A clock that switches between wall and sim time as `use_sim_time` says.
    pub fn new(use_sim_time: watch::Receiver<bool>) -> Self {
        Self::build(use_sim_time, None)
    }

    fn build(use_sim_time: watch::Receiver<bool>, tx: Option<watch::Sender<bool>>) -> Self {
        let (sim_ns, _) = watch::channel(None);
        Self { inner: Arc::new(Inner { use_sim_time, _use_sim_time_tx: tx, sim_ns }) }
    }

    /// A wall clock (tests, tools).
    pub fn wall() -> Self {
        let (tx, rx) = watch::channel(false);
        Self::build(rx, Some(tx))
    }

    /// A simulated clock, advanced with [`RosClock::set_sim_time`].
    pub fn simulated() -> Self {
        let (tx, rx) = watch::channel(true);
        Self::build(rx, Some(tx))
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

    /// Wait until the clock reads at least `deadline_ns` (Ok: the time then). Ends early with
    /// [`Interrupted`] if `use_sim_time` switches or sim time jumps backwards, so the caller can
    /// restart its schedule in the new time base.
    pub async fn sleep_until(&self, deadline_ns: TimeNs) -> Result<TimeNs, Interrupted> {
        let mut source = self.inner.use_sim_time.clone();
        let sim = *source.borrow_and_update();
        let interrupted = || Interrupted { now_ns: self.now_ns() };
        if sim {
            let mut rx = self.inner.sim_ns.subscribe();
            let mut prev = rx.borrow_and_update().unwrap_or(0);
            loop {
                if prev >= deadline_ns {
                    return Ok(prev);
                }
                tokio::select! {
                    changed = rx.changed() => {
                        if changed.is_err() { return Err(interrupted()); }
                        let now = rx.borrow_and_update().unwrap_or(0);
                        if now < prev { return Err(Interrupted { now_ns: now }); }
                        prev = now;
                    }
                    changed = source.changed() => {
                        if changed.is_err() || *source.borrow_and_update() != sim { return Err(interrupted()); }
                    }
                }
            }
        } else {
            loop {
                let now = wall_ns();
                if now >= deadline_ns {
                    return Ok(now);
                }
                let wait = Duration::from_nanos((deadline_ns - now) as u64);
                tokio::select! {
                    _ = tokio::time::sleep(wait) => {}
                    changed = source.changed() => {
                        if changed.is_err() || *source.borrow_and_update() != sim { return Err(interrupted()); }
                    }
                }
            }
        }
    }

    /// Wait for a duration of this clock's time; a change of time base restarts the wait.
    pub async fn sleep(&self, d: Duration) {
        loop {
            let deadline = self.now_ns() + d.as_nanos() as i64;
            if self.sleep_until(deadline).await.is_ok() {
                return;
            }
        }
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
    /// Clock time since the previous tick (0 at the first and after a restart).
    pub dt_ns: TimeNs,
    /// Periods skipped because the loop ran late.
    pub missed: u64,
    /// The schedule restarted: first tick, `use_sim_time` switched, or sim time went back.
    pub restarted: bool,
}

/// A fixed-rate loop on a [`RosClock`]: ticks at start + k * period. A late loop skips the
/// missed periods (and reports them) rather than bursting. In sim time it does not start
/// before the first `/clock`; a change of time base restarts the schedule.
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
        loop {
            let Some(next) = self.next_ns else {
                if self.clock.is_sim() && !self.clock.sim_time_received() {
                    // Wait for the first /clock (or a switch to wall time).
                    let _ = self.clock.sleep_until(1).await;
                    continue;
                }
                let now = self.clock.now_ns();
                self.next_ns = Some(now + self.period_ns);
                self.last_ns = Some(now);
                return Tick { now_ns: now, dt_ns: 0, missed: 0, restarted: true };
            };
            match self.clock.sleep_until(next).await {
                Ok(now) => {
                    let missed = ((now - next) / self.period_ns) as u64;
                    self.next_ns = Some(next + (missed as i64 + 1) * self.period_ns);
                    let dt = self.last_ns.map(|l| now - l).unwrap_or(0);
                    self.last_ns = Some(now);
                    return Tick { now_ns: now, dt_ns: dt, missed, restarted: false };
                }
                Err(_) => {
                    // New time base: start over from its current time.
                    self.next_ns = None;
                    self.last_ns = None;
                }
            }
        }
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
            assert!(
                t.now_ns >= expected && t.now_ns < expected + 20_000_000,
                "tick {i} at {} not near {expected}",
                t.now_ns
            );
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

    #[tokio::test]
    async fn switching_use_sim_time_restarts_the_rate_in_the_new_time_base_without_spinning() {
        let (tx, rx) = watch::channel(false);
        let clock = RosClock::new(rx);
        let mut rate = Rate::new(clock.clone(), Duration::from_millis(50));
        assert!(rate.tick().await.restarted);
        let c = clock.clone();
        let feeder = tokio::spawn(async move {
            tokio::time::sleep(Duration::from_millis(10)).await;
            tx.send_replace(true);
            for ms in 0..2000 {
                c.set_sim_time(5_000_000_000 + ms * 1_000_000);
                tokio::time::sleep(Duration::from_micros(100)).await;
            }
            tx
        });
        // The pending wall-time deadline must not hold the loop: the next ticks are in sim time.
        let t = tokio::time::timeout(Duration::from_secs(5), async {
            let mut ticks = vec![];
            while ticks.len() < 3 {
                ticks.push(rate.tick().await);
            }
            ticks
        })
        .await
        .expect("rate stalled after switching to sim time");
        assert!(t.iter().all(|t| t.now_ns >= 5_000_000_000 && t.now_ns < 7_000_000_000), "{t:?}");
        assert!(t[0].restarted && t[1].dt_ns >= 50_000_000 && t[1].dt_ns < 60_000_000, "{t:?}");
        feeder.abort();
    }

    #[test]
    fn sleeping_on_a_wall_clock_does_not_busy_loop() {
        let rt = tokio::runtime::Builder::new_current_thread().enable_all().build().unwrap();
        let cpu0 = cpu_time();
        rt.block_on(RosClock::wall().sleep(Duration::from_millis(300)));
        let used = cpu_time() - cpu0;
        assert!(used < Duration::from_millis(100), "a 300 ms sleep used {used:?} of CPU");
    }

    fn cpu_time() -> Duration {
        // This thread's CPU time (user + system) from /proc/thread-self/stat, in clock ticks of 10 ms.
        let stat = std::fs::read_to_string("/proc/thread-self/stat").unwrap_or_default();
        let after = stat.rsplit(')').next().unwrap_or("");
        let f: Vec<u64> = after.split_whitespace().filter_map(|x| x.parse().ok()).collect();
        // fields after ')' start at state (non-numeric, skipped): utime, stime are the 12th, 13th numbers
        let ticks = f.get(10).copied().unwrap_or(0) + f.get(11).copied().unwrap_or(0);
        Duration::from_millis(ticks * 10)
    }
}
