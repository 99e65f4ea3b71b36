//! The stop conditions of a pull that depend on the wrist force and the estimate (paper sec. V-B),
//! as a small state machine testable alone:
//!
//! - (7)(8): |F| > F_th, where F_th = `max_force_n` until t_mv, the first tick the measured hook
//!   tip is `moved_distance_m` (10 cm) from its start, and min(|F(t_mv)| + `force_margin_n`,
//!   `max_force_n`) after it -> [`StopReason::ForceThreshold`] on `force_threshold_ticks` (1,
//!   the paper's rule) ticks in a row; on the ticks before, the CEP holds
//!   ([`StopMonitor::over_threshold_ticks`]). Our option (2 or more): a 0.1 s spike when a
//!   sliding bar's post catches the hook is not a blocked mechanism; a force that persists stops
//!   on the next tick, and the held tick costs force (config docs); above `max_force_n` it stops
//!   at once;
//! - |F| < `slip_force_n` (1 N) continuously for more than `slip_duration_s` (1 s) -> the hook
//!   slipped off, [`StopReason::HookSlipped`]; judged on the mean wrench of the tick's samples
//!   (`Inputs::wrench_mean_ft`, `CepConfig::wrench_window_s`), the question being whether the
//!   hook touched the handle at all during the tick;
//! - the estimate's opening >= the goal angle (rotary) or distance (prismatic), a goal of 0
//!   meaning none -> [`StopReason::GoalReached`].
//!
//! Checked in that order every tick; the workspace and input stops live in the controller.

use crate::config::CepConfig;
use crate::task::force_threshold_n;
use crate::types::{MechanismEstimate, PullGoal, StopReason};

/// The state the force stops carry from tick to tick (see the module docs).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct StopMonitor {
    /// |F| latched at t_mv (N); `None` before the hook has moved `moved_distance_m`.
    pub force_at_t_mv_n: Option<f64>,
    /// Time (s) since which |F| has stayed below `slip_force_n`.
    pub low_force_since_s: Option<f64>,
    /// Consecutive ticks with |F| > F_th so far (0 after a tick at or below it); while it is
    /// above 0 and below `force_threshold_ticks`, the controller holds the CEP.
    pub over_threshold_ticks: u32,
}

impl StopMonitor {
    /// Latches |F| at t_mv, the first call with the hook tip `travel_m` (m, 3-D distance from
    /// its start) at least `moved_distance_m`, eq. (8); returns F_th of eq. (7) (N).
    pub fn threshold(&mut self, travel_m: f64, force_magnitude_n: f64, cfg: &CepConfig) -> f64 {
        if self.force_at_t_mv_n.is_none() && travel_m >= cfg.moved_distance_m {
            self.force_at_t_mv_n = Some(force_magnitude_n);
        }
        force_threshold_n(self.force_at_t_mv_n, cfg)
    }

    /// The CEP holds this tick: |F| is above F_th, but not yet for `force_threshold_ticks`.
    pub fn holding(&self) -> bool {
        self.over_threshold_ticks > 0
    }

    /// The first force or goal stop that holds at time `time_s` (s) for |F| =
    /// `force_magnitude_n` (the newest sample) against `threshold_n`, the tick's mean |F|
    /// `contact_force_n` against the slip floor, and the estimate in use, with its message; the
    /// slip timer advances.
    #[allow(clippy::too_many_arguments)]
    pub fn check(
        &mut self,
        time_s: f64,
        force_magnitude_n: f64,
        contact_force_n: f64,
        threshold_n: f64,
        estimate: Option<&MechanismEstimate>,
        goal: &PullGoal,
        cfg: &CepConfig,
    ) -> Option<(StopReason, String)> {
        if force_magnitude_n > threshold_n {
            self.over_threshold_ticks += 1;
            let n = self.over_threshold_ticks;
            if n >= cfg.force_threshold_ticks || force_magnitude_n > cfg.max_force_n {
                let after = match self.force_at_t_mv_n {
                    Some(f) => format!("after t_mv (|F(t_mv)| = {f:.1} N)"),
                    None => "before t_mv".to_string(),
                };
                let ticks = if n > 1 { format!(", {n} ticks in a row") } else { String::new() };
                return Some((
                    StopReason::ForceThreshold,
                    format!("|F| = {force_magnitude_n:.1} N > F_th = {threshold_n:.1} N ({after}{ticks})"),
                ));
            }
            // Holding: the next tick decides (the slip timer and the goal wait for it).
            return None;
        }
        self.over_threshold_ticks = 0;
        if contact_force_n < cfg.slip_force_n {
            let since = *self.low_force_since_s.get_or_insert(time_s);
            if time_s - since > cfg.slip_duration_s {
                return Some((
                    StopReason::HookSlipped,
                    format!("|F| < {:.1} N for {:.2} s: the hook slipped off", cfg.slip_force_n, time_s - since),
                ));
            }
        } else {
            self.low_force_since_s = None;
        }
        let e = estimate?;
        let kind = e.kind?;
        let goal_value = goal.opening_goal(kind);
        (goal_value > 0.0 && e.opening >= goal_value).then(|| {
            let unit = kind.opening_unit();
            (StopReason::GoalReached, format!("opened {:.3} {unit} >= goal {goal_value:.3} {unit}", e.opening))
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use robot_model::{HookOrientation, MechanismKind};

    fn goal(angle: f64, distance: f64) -> PullGoal {
        PullGoal { hook: HookOrientation::Up, goal_angle_rad: angle, goal_distance_m: distance }
    }

    fn rotary(opening: f64) -> MechanismEstimate {
        MechanismEstimate {
            kind: Some(MechanismKind::Rotary),
            radius_m: 0.4,
            opening,
            num_points: 50,
            ..MechanismEstimate::unknown(0)
        }
    }

    #[test]
    fn the_threshold_is_80_n_until_t_mv_then_the_force_there_plus_30_n() {
        let cfg = CepConfig::default();
        let mut m = StopMonitor::default();
        assert_eq!(m.threshold(0.05, 12.0, &cfg), 80.0);
        assert_eq!(m.threshold(0.10, 12.0, &cfg), 42.0, "latched at 10 cm");
        assert_eq!(m.threshold(0.30, 70.0, &cfg), 42.0, "stays latched");
        let mut strong = StopMonitor::default();
        assert_eq!(strong.threshold(0.12, 60.0, &cfg), 80.0, "capped at max_force_n");
    }

    #[test]
    fn a_force_above_the_threshold_stops_first_and_says_when_it_was_latched() {
        assert_eq!(CepConfig::default().force_threshold_ticks, 1, "the paper's rule");
        let cfg = CepConfig { force_threshold_ticks: 2, ..CepConfig::default() };
        let mut m = StopMonitor { force_at_t_mv_n: Some(12.0), ..Default::default() };
        // The first tick above F_th holds (no stop, not even the goal that is reached).
        assert!(m.check(1.0, 50.0, 50.0, 42.0, Some(&rotary(2.0)), &goal(1.0, 0.0), &cfg).is_none());
        assert!(m.holding());
        let (reason, text) = m.check(1.1, 50.0, 50.0, 42.0, Some(&rotary(2.0)), &goal(1.0, 0.0), &cfg).unwrap();
        assert_eq!(reason, StopReason::ForceThreshold);
        assert!(text.contains("after t_mv (|F(t_mv)| = 12.0 N), 2 ticks in a row)"), "{text}");
        // With 1 tick (the paper's rule, the default) the first stops.
        let paper = CepConfig::default();
        let mut m = StopMonitor { force_at_t_mv_n: Some(12.0), ..Default::default() };
        let (reason, text) = m.check(1.0, 50.0, 50.0, 42.0, None, &goal(1.0, 0.0), &paper).unwrap();
        assert_eq!(
            (reason, text.as_str()),
            (StopReason::ForceThreshold, "|F| = 50.0 N > F_th = 42.0 N (after t_mv (|F(t_mv)| = 12.0 N))")
        );
    }

    #[test]
    fn a_one_tick_spike_over_the_threshold_holds_once_and_the_pull_goes_on() {
        let cfg = CepConfig { force_threshold_ticks: 2, ..CepConfig::default() };
        let g = goal(0.0, 0.0);
        let mut m = StopMonitor { force_at_t_mv_n: Some(2.0), ..Default::default() };
        assert!(m.check(1.0, 10.0, 10.0, 32.0, None, &g, &cfg).is_none());
        assert!(!m.holding());
        assert!(m.check(1.1, 33.4, 33.4, 32.0, None, &g, &cfg).is_none(), "the spike holds");
        assert!(m.holding());
        assert!(m.check(1.2, 12.0, 12.0, 32.0, None, &g, &cfg).is_none(), "gone: the pull goes on");
        assert!(!m.holding());
        // A new spike counts from 1 again.
        assert!(m.check(1.3, 40.0, 40.0, 32.0, None, &g, &cfg).is_none());
        assert!(m.check(1.4, 40.0, 40.0, 32.0, None, &g, &cfg).is_some(), "persists: stop");
        // Above max_force_n the first tick stops.
        let mut m = StopMonitor { force_at_t_mv_n: Some(2.0), ..Default::default() };
        let (reason, _) = m.check(1.0, 81.0, 81.0, 32.0, None, &g, &cfg).unwrap();
        assert_eq!(reason, StopReason::ForceThreshold);
    }

    #[test]
    fn the_hook_slipped_after_more_than_a_second_below_one_newton_and_contact_resets_the_timer() {
        let cfg = CepConfig::default();
        let mut m = StopMonitor::default();
        assert!(m.check(0.0, 0.5, 0.5, 80.0, None, &goal(0.0, 0.0), &cfg).is_none());
        assert!(m.check(0.9, 0.5, 0.5, 80.0, None, &goal(0.0, 0.0), &cfg).is_none());
        assert!(m.check(1.0, 3.0, 3.0, 80.0, None, &goal(0.0, 0.0), &cfg).is_none(), "contact again");
        assert!(m.check(1.1, 0.5, 0.5, 80.0, None, &goal(0.0, 0.0), &cfg).is_none());
        assert!(m.check(2.1, 0.5, 0.5, 80.0, None, &goal(0.0, 0.0), &cfg).is_none(), "exactly 1 s: not more");
        let (reason, _) = m.check(2.2, 0.5, 0.5, 80.0, None, &goal(0.0, 0.0), &cfg).unwrap();
        assert_eq!(reason, StopReason::HookSlipped);
    }

    #[test]
    fn the_slip_floor_judges_the_ticks_mean_and_the_threshold_the_newest_sample() {
        let cfg = CepConfig::default();
        let g = goal(0.0, 0.0);
        let mut m = StopMonitor::default();
        // Newest sample 0 N, the tick's mean 1.5 N (a contact that chatters): still in contact.
        for k in 0..30 {
            assert!(m.check(0.1 * k as f64, 0.0, 1.5, 80.0, None, &g, &cfg).is_none(), "tick {k}");
        }
        // Newest sample 3 N, the mean 0.5 N: no contact during the tick, the timer runs.
        assert!(m.check(3.0, 3.0, 0.5, 80.0, None, &g, &cfg).is_none());
        let (reason, _) = m.check(4.1, 3.0, 0.5, 80.0, None, &g, &cfg).unwrap();
        assert_eq!(reason, StopReason::HookSlipped);
        // The threshold is the newest sample's: a 90 N sample stops though the mean is 40 N.
        let (reason, _) = StopMonitor::default().check(0.0, 90.0, 40.0, 80.0, None, &g, &cfg).unwrap();
        assert_eq!(reason, StopReason::ForceThreshold);
    }

    #[test]
    fn the_goal_counts_for_its_own_kind_only_and_zero_means_none() {
        let cfg = CepConfig::default();
        let mut m = StopMonitor::default();
        assert!(m.check(0.0, 5.0, 5.0, 80.0, Some(&rotary(1.2)), &goal(0.0, 0.3), &cfg).is_none());
        let (reason, text) = m.check(0.0, 5.0, 5.0, 80.0, Some(&rotary(1.2)), &goal(1.0, 0.0), &cfg).unwrap();
        assert_eq!((reason, text.as_str()), (StopReason::GoalReached, "opened 1.200 rad >= goal 1.000 rad"));
        let drawer = MechanismEstimate { kind: Some(MechanismKind::Prismatic), ..rotary(0.31) };
        assert!(m.check(0.0, 5.0, 5.0, 80.0, Some(&drawer), &goal(1.0, 0.0), &cfg).is_none());
        assert!(m.check(0.0, 5.0, 5.0, 80.0, Some(&drawer), &goal(0.0, 0.3), &cfg).is_some());
        let unknown = MechanismEstimate { kind: None, ..rotary(5.0) };
        assert!(m.check(0.0, 5.0, 5.0, 80.0, Some(&unknown), &goal(1.0, 0.3), &cfg).is_none());
    }
}
