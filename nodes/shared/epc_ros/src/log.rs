//! Node logging: each line goes to stderr (`[LEVEL] [time] [node]: text`, as rcutils formats
//! it) and to `/rosout` (rcl_interfaces/Log) stamped with the node's ROS clock. Warnings that
//! can repeat every cycle go through [`Logger::warn_throttled`], one line per key per period.

use std::collections::HashMap;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use ros2_client::rosout::RosoutRaw;

use crate::args::LogLevel;
use crate::clock::RosClock;
use crate::guard::RateLimiter;

/// A node's logger. Cheap to clone.
#[derive(Clone)]
pub struct Logger {
    name: String,
    min_level: LogLevel,
    clock: RosClock,
    rosout: Option<Arc<ros2_client::NodeLoggingHandle>>,
    throttles: Arc<Mutex<HashMap<String, RateLimiter>>>,
}

impl Logger {
    pub fn new(
        name: &str,
        min_level: LogLevel,
        clock: RosClock,
        rosout: Option<ros2_client::NodeLoggingHandle>,
    ) -> Self {
        let rosout = rosout.map(Arc::new);
        Self { name: name.into(), min_level, clock, rosout, throttles: Arc::default() }
    }

    /// A logger that writes to stderr only (tools, tests).
    pub fn stderr(name: &str) -> Self {
        Self::new(name, LogLevel::Info, RosClock::wall(), None)
    }

    pub fn log(&self, level: LogLevel, text: &str) {
        if level < self.min_level {
            return;
        }
        let ns = self.clock.now_ns();
        let tag = match level {
            LogLevel::Debug => "DEBUG",
            LogLevel::Info => "INFO",
            LogLevel::Warn => "WARN",
            LogLevel::Error => "ERROR",
            LogLevel::Fatal => "FATAL",
        };
        eprintln!(
            "[{tag}] [{}.{:09}] [{}]: {text}",
            ns.div_euclid(1_000_000_000),
            ns.rem_euclid(1_000_000_000),
            self.name
        );
        if let Some(handle) = &self.rosout {
            let ros_level = match level {
                LogLevel::Debug => ros2_client::ros2::LogLevel::Debug,
                LogLevel::Info => ros2_client::ros2::LogLevel::Info,
                LogLevel::Warn => ros2_client::ros2::LogLevel::Warn,
                LogLevel::Error => ros2_client::ros2::LogLevel::Error,
                LogLevel::Fatal => ros2_client::ros2::LogLevel::Fatal,
            };
            let stamp = ros2_client::builtin_interfaces::Time::from_nanos(ns);
            handle.rosout_raw(stamp, ros_level, &self.name, text, file!(), "", line!());
        }
    }

    pub fn debug(&self, text: &str) {
        self.log(LogLevel::Debug, text)
    }
    pub fn info(&self, text: &str) {
        self.log(LogLevel::Info, text)
    }
    pub fn warn(&self, text: &str) {
        self.log(LogLevel::Warn, text)
    }
    pub fn error(&self, text: &str) {
        self.log(LogLevel::Error, text)
    }

    /// Log at most once per `period` per `key` (wall time); says how many were suppressed.
    pub fn throttled(&self, level: LogLevel, key: &str, period: Duration, text: &str) {
        let allowed = {
            let mut map = crate::lock(&self.throttles);
            map.entry(key.to_string()).or_insert_with(|| RateLimiter::new(period)).allow(Instant::now())
        };
        match allowed {
            Some(0) => self.log(level, text),
            Some(n) => self.log(level, &format!("{text} ({n} similar messages suppressed)")),
            None => {}
        }
    }

    pub fn warn_throttled(&self, key: &str, text: &str) {
        self.throttled(LogLevel::Warn, key, Duration::from_secs(1), text)
    }
}
