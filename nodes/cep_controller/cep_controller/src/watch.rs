//! Liveness of the nodes a pull depends on. A node that dies mid-pull ends the goal with
//! STOP_FAULT naming it, within `node_timeout_s` of the node clock.
//!
//! Each producer's periodic output is its heartbeat:
//!
//! | node                   | heartbeat topic              | rate (node clock) |
//! |------------------------|------------------------------|-------------------|
//! | `arm_impedance`        | `arm_impedance/applied_jep`  | 10 Hz             |
//! | `kinematics_estimator` | `mechanism/kinematics`       | 5 Hz              |
//! | `base_controller`      | `base_controller/state`      | 10 Hz             |
//! | `visual_odometry`      | `visual_odometry/status`     | 20 Hz (per frame) |
//!
//! A pull watches the producers heard within `node_timeout_s` when it starts, and says which in
//! its log. A node that is not running then is not watched: the base fixed has no base
//! controller and no visual odometry, and rclpy test harnesses stand in for some nodes. The
//! required sensor streams (`/joint_states`, `ft/wrench`, `odom`) are checked separately, with
//! `sensor_timeout_s` and STOP_SENSOR_TIMEOUT. The heartbeats are checked first, so a dead
//! visual odometry (whose `odom` stops at the same time as its status) is named as the fault.

/// A node whose output a pull relies on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Producer {
    ArmImpedance,
    KinematicsEstimator,
    BaseController,
    VisualOdometry,
}

impl Producer {
    pub(crate) const ALL: [Producer; 4] =
        [Producer::ArmImpedance, Producer::KinematicsEstimator, Producer::BaseController, Producer::VisualOdometry];

    /// The node's name.
    pub(crate) fn node(self) -> &'static str {
        match self {
            Producer::ArmImpedance => "arm_impedance",
            Producer::KinematicsEstimator => "kinematics_estimator",
            Producer::BaseController => "base_controller",
            Producer::VisualOdometry => "visual_odometry",
        }
    }

    /// Its heartbeat topic (relative: resolved in this node's namespace).
    pub(crate) fn topic(self) -> &'static str {
        match self {
            Producer::ArmImpedance => "arm_impedance/applied_jep",
            Producer::KinematicsEstimator => "mechanism/kinematics",
            Producer::BaseController => "base_controller/state",
            Producer::VisualOdometry => "visual_odometry/status",
        }
    }

    fn index(self) -> usize {
        self as usize
    }
}

/// When each producer was last heard (ns, node clock).
#[derive(Debug, Default, Clone)]
pub(crate) struct Heartbeats {
    last_rx_ns: [Option<i64>; 4],
}

fn age_s(now_ns: i64, rx_ns: i64) -> f64 {
    (now_ns - rx_ns) as f64 * 1e-9
}

impl Heartbeats {
    pub(crate) fn beat(&mut self, p: Producer, rx_ns: i64) {
        self.last_rx_ns[p.index()] = Some(rx_ns);
    }

    /// The producers heard within `timeout_s` before `now_ns`: what a pull starting now watches.
    /// A heartbeat received more than `CLOCK_BACK_S` after `now_ns` came before the clock went
    /// back (a restarted simulation): it does not count.
    pub(crate) fn alive(&self, now_ns: i64, timeout_s: f64) -> Vec<Producer> {
        Producer::ALL
            .into_iter()
            .filter(|p| {
                self.last_rx_ns[p.index()]
                    .is_some_and(|t| (-crate::CLOCK_BACK_S..=timeout_s).contains(&age_s(now_ns, t)))
            })
            .collect()
    }

    /// The first of `watched` silent for longer than `timeout_s`, as the stop message.
    pub(crate) fn silent(&self, watched: &[Producer], now_ns: i64, timeout_s: f64) -> Option<String> {
        watched.iter().find_map(|&p| {
            let age = age_s(now_ns, self.last_rx_ns[p.index()]?);
            (age > timeout_s).then(|| {
                format!(
                    "{} stopped: nothing on {} for {age:.2} s (> node_timeout_s = {timeout_s} s); the CEP holds",
                    p.node(),
                    p.topic()
                )
            })
        })
    }
}

/// The log line of what a pull watches.
pub(crate) fn describe(watched: &[Producer]) -> String {
    let names = |ps: &mut dyn Iterator<Item = Producer>| ps.map(|p| p.node()).collect::<Vec<_>>().join(", ");
    let on = names(&mut watched.iter().copied());
    let off = names(&mut Producer::ALL.into_iter().filter(|p| !watched.contains(p)));
    format!("watching [{on}]; not running at start, not watched: [{off}]")
}

#[cfg(test)]
mod tests {
    use super::*;

    const S: i64 = 1_000_000_000;

    #[test]
    fn a_pull_watches_what_was_heard_and_names_the_first_that_goes_silent() {
        let mut h = Heartbeats::default();
        h.beat(Producer::ArmImpedance, 10 * S);
        h.beat(Producer::KinematicsEstimator, 10 * S);
        h.beat(Producer::VisualOdometry, 8 * S); // stopped before the pull
        let watched = h.alive(10 * S + S / 10, 0.5);
        assert_eq!(watched, vec![Producer::ArmImpedance, Producer::KinematicsEstimator]);
        assert_eq!(h.silent(&watched, 10 * S + S / 2, 0.5), None, "0.5 s is not more than 0.5 s");
        h.beat(Producer::KinematicsEstimator, 11 * S);
        let why = h.silent(&watched, 11 * S, 0.5).unwrap();
        assert!(why.starts_with("arm_impedance stopped: nothing on arm_impedance/applied_jep for 1.00 s"), "{why}");
        assert_eq!(describe(&watched), "watching [arm_impedance, kinematics_estimator]; not running at start, not watched: [base_controller, visual_odometry]");
    }

    #[test]
    fn a_producer_never_heard_is_not_watched() {
        let h = Heartbeats::default();
        assert!(h.alive(S, 0.5).is_empty());
        assert_eq!(h.silent(&[Producer::BaseController], 100 * S, 0.5), None);
    }

    #[test]
    fn a_heartbeat_from_before_the_clock_went_back_does_not_count() {
        let mut h = Heartbeats::default();
        h.beat(Producer::ArmImpedance, 50 * S);
        assert!(h.alive(2 * S, 0.5).is_empty());
        // One that arrived just after `now` was taken (a race of a few ms) counts.
        h.beat(Producer::KinematicsEstimator, 2 * S + S / 100);
        assert_eq!(h.alive(2 * S, 0.5), vec![Producer::KinematicsEstimator]);
    }
}
