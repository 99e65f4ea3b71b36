//! [`CepConfig`]: every constant of the pulling controller (paper sec. V, eqs. (5)-(8)), with
//! the paper's values (and the released code's radial-gain asymmetry) as defaults.

use robot_model::IkConfig;
use serde::{Deserialize, Serialize};

use crate::error::CepError;

/// Settings of [`crate::CepController`] (read once at construction; see each field for unit
/// and default).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CepConfig {
    /// |m| of eq. (5): CEP step along v_tan per tick (m). Default 0.01 (the paper's 1 cm).
    pub step_m: f64,
    /// Radial force the hook should keep on the handle, eq. (6) (N). Default 5.
    pub radial_force_target_n: f64,
    /// Gain of eq. (6) when F_rad - target > 0, i.e. the hook pushes the handle out too hard
    /// (m/N). Default 0.001 (the paper's 0.1 cm/N).
    pub radial_gain_push_m_per_n: f64,
    /// Gain of eq. (6) when F_rad - target < 0, i.e. the hook is about to lose the handle (m/N).
    /// Default 0.002 (the released code's 0.2 cm/N).
    pub radial_gain_slack_m_per_n: f64,
    /// Cap on |h| of eq. (6) per tick (m). Default 0.03. Not in the paper: with the 80 N force
    /// stop, eq. (6) alone could ask for 7.5 cm in one tick; 3 cm is above anything (6) asks
    /// for below 35 N of radial force.
    pub max_radial_step_m: f64,
    /// Hook UP only (our extension, not in the paper): the upward force the hook's crook keeps
    /// on a horizontal bar (N); 0 = none (the CEP stays at its start height). Default 2. Eq. (6)
    /// keeps a LEFT hook on its vertical bar; on a horizontal bar the radial direction runs along
    /// the bar, where only friction ties the hook to the door, and the lightest seeded doors
    /// (0.13-0.9 Nm of friction at 0.55-0.85 m) need 0.3-1 N. Without a preload the bar slid
    /// 25-180 mm through the hook, the track was the straight pull (estimates prismatic, or r =
    /// 0.12-0.2 m for 0.6-0.8 m doors), |F| stayed at 0.1-1.4 N (HookSlipped while touching the
    /// bar) and F_th latched at 31 N (ForceThreshold once the hook met a post): 14 of the 16
    /// moving-base failures of `generate.py --random 100 --seed 1`. 2 N keeps |F| above the 1 N
    /// slip floor and gives ~1.4 N of friction along the bar (hook 0.9 with the bar's 0.5: 0.7);
    /// 3-5 N needed 3-5 cm of lift on the arm's ~125 N/m vertical springs (measured), and the
    /// raised hook ran out of reach near the robot (IkFailed at 0.3 m of pull).
    pub lift_force_target_n: f64,
    /// Gain of that regulation (m/N): each tick the CEP rises by gain x (target - upward force
    /// on the bar), |step| capped at `max_radial_step_m`. Default 0.002 (the released code's
    /// eq. (6) slack gain, 0.2 cm/N): on the arm's ~125 N/m vertical springs a loop gain of 0.25
    /// per tick, no overshoot, 94 % of the lift in the 10 ticks before t_mv, so F_th of eq. (7)
    /// is latched with it (0.1 cm/N: 72 %).
    pub lift_gain_m_per_n: f64,
    /// Largest height of the CEP above its start for the lift (m); after a real slip the CEP
    /// rises to this and stays. Default 0.03 (2 N needs ~1.6 cm; 4 cm and more cost reach).
    pub max_lift_m: f64,
    /// Force threshold before t_mv and upper bound after it, eq. (7) (N). Default 80.
    pub max_force_n: f64,
    /// Margin over |F(t_mv)| of the threshold after t_mv, eq. (7) (N). Default 30.
    pub force_margin_n: f64,
    /// Hook-tip travel from its start that defines t_mv, eq. (8) (m). Default 0.10.
    pub moved_distance_m: f64,
    /// Eq. (7) stops the pull when |F| > F_th on this many ticks in a row (1 = the paper, which
    /// stops on the first; more is our option). On the ticks before, the CEP holds in w (its JEP
    /// solved again where the torso is) and the base stops (`cep` MODE_HOLD); |F| >
    /// `max_force_n` stops at once. More than 1 lets a 0.1 s spike pass: a post catching an Up
    /// hook that slid along a long bar (over DDS, Right Door 2 t3 stopped on one at 38 deg, 33.4 N
    /// against F_th = 31.4 N). It costs force: with 2, a drawer's end stop, met with the base
    /// backing away, rose 8-12 N more during the held tick (peak |F| - F_th +12.0 N over the
    /// paper's 40 trials on VO, against +7.7 N with 1). Within 1 .. 10. Default 1.
    pub force_threshold_ticks: u32,
    /// On a [`crate::StopReason::ForceThreshold`] stop the CEP moves back towards the measured
    /// hook tip to this fraction of its offset from it (our addition; 1 = the paper, which holds
    /// the CEP that pressed past F_th). On the arm's springs |F| is about proportional to that
    /// offset, so the arm rests pressing with about this fraction of the stopping force instead
    /// of its full value against a blocked mechanism (a drawer's end stop: 55 N held against
    /// F_th = 34 N before). Within 0 .. 1. Default 0.5.
    pub force_stop_release: f64,
    /// |F| below this counts as "no contact" for the slip stop (N). Default 1.
    pub slip_force_n: f64,
    /// The hook slipped when |F| < `slip_force_n` for longer than this (s, on `time_s`).
    /// Default 1.
    pub slip_duration_s: f64,
    /// Consecutive ticks without a joint equilibrium point for the new CEP after which the CEP
    /// has left the arm's workspace (STOP_LEFT_WORKSPACE). Default 3 (0.3 s at 10 Hz).
    pub ik_fail_limit: u32,
    /// Consecutive ticks the CEP may be held where only another IK branch reaches it before the
    /// pull stops (STOP_IK_FAILED; our addition: the paper stops when the CEP leaves the
    /// workspace). The hold keeps the compliant arm from jumping branches while the base (eq.
    /// (12), the standoff and the door clearance) goes on moving, which carries the CEP, fixed
    /// in w, back to where the arm's current branch reaches it. On Right Door 2 t3 (an Up hook
    /// slid 19 cm along the bar to its post, so the hook pulls on a 0.74 m circle and the handle
    /// ends 0.48 m to the torso's right) `ik_fail_limit`'s 3 ticks stopped it at 59 deg; with 20
    /// the base came 14 cm to the right within 1.2 s and the door opened 101 deg. Within
    /// `ik_fail_limit` .. 100. Default 20 (2 s, as `frozen_tick_limit`).
    pub branch_wait_tick_limit: u32,
    /// Non-finite inputs for longer than this (s, on `time_s`) end the pull with
    /// STOP_SENSOR_TIMEOUT. Default 0.5.
    pub sensor_timeout_s: f64,
    /// Nominal tick period (s), used only to age non-finite inputs when `time_s` itself is not
    /// finite. Default 0.1 (10 Hz).
    pub tick_period_s: f64,
    /// The slip stop's window (ours; the paper is silent): it judges
    /// [`crate::Inputs::wrench_mean_ft`], the mean of the `ft/wrench` samples of the last
    /// `wrench_window_s`, which the node and the composition form (0 = the newest sample). The
    /// slip stop asks whether the hook touched the handle during the tick; the newest 10 ms
    /// sample of a 100 Hz stream answers for one tenth of it. A hook tapping a light door open
    /// (impacts on one step in three, means of 0.5-2 N per 0.1 s, the 10 ms samples between them
    /// at 0 N) then read as slipped at 11-20 deg (`generate.py --random 100 --seed 2`, doors 13
    /// and 14). The force threshold and eq. (6) keep the newest sample, as in the paper: a
    /// safety stop is not delayed by a mean (s). Default 0.1 (the tick period).
    pub wrench_window_s: f64,
    /// A rotary or prismatic estimate is used (task frame, PULL mode) once it is fitted to at
    /// least this many points. Default 10 (the estimator's own minimum).
    pub min_estimate_points: u32,
    /// Largest rotation of the hook about z_w away from its start orientation relative to the
    /// torso (rad: the hook's yaw minus the base's turn since the start, so a base that turns
    /// with the door lets the hook follow it), to stay inside the wrist's joint limits.
    /// Default 0.349 (20 deg): J5 and J6 have +-45 deg, and
    /// beyond ~20 deg of hook yaw the seeded IK walks a wrist joint into its limit as a door
    /// swings, so the next JEP must come from another IK branch (jumps of up to 0.5 rad on J2
    /// measured with 60 deg in `fixed_base_table`); with 20 deg the largest JEP step there is
    /// 0.22 rad and every door pull is smooth.
    pub max_hook_yaw_rad: f64,
    /// Largest change of that rotation per tick (rad). Default 0.0873 (5 deg).
    pub max_hook_yaw_step_rad: f64,
    /// The hook's yaw goal (from the estimate's tangent) is kept within this of the chord
    /// rule's (rad; 0 = no bound): a handle starts moving along the straight pull's direction
    /// (a door's handle leaves the panel along its normal), and a chord from the start to the
    /// hook tip now subtends half the turn of the tangent, so the door has turned twice the
    /// chord's angle from the straight pull (the chord counts once it is 3 cm long; shorter,
    /// the rule's turn is 0). Default 0.175 (10 deg). Our addition: the first
    /// estimates of a large door have small radii and ask the hook (and, following it, the base)
    /// to turn 20 deg at 8 deg of door.
    pub max_yaw_lead_rad: f64,
    /// Hook LEFT with the base coordinating (a workspace boundary; our addition): each tick the
    /// yaw goal is reduced by this gain x the hook's
    /// measured yaw (FK of the joint angles) minus the last commanded yaw (0 = none, within 0 ..
    /// 2). The compliant arm yields in yaw under the pull's force (J4: 2.5 Nm/rad), so on large
    /// doors the hook turned up to 11 deg past the door, pressed the panel and ended on the force
    /// threshold. Default 1 (89/100 unseen mechanisms, 88 with 0; the paper's ten unchanged).
    /// Not with the base fixed: there the yield is what lets the hook follow the door past the
    /// wrist's limit (fixed-base Right Door 1 lost the bar at 66 deg with it, 77 deg without).
    pub left_hook_yaw_deflection_gain: f64,
    /// A new JEP may differ from the previous one by at most this on any joint (rad); an IK
    /// solution beyond it is a branch jump and is refused. Default 0.25.
    pub max_jep_step_rad: f64,
    /// Success without a goal: a rotary mechanism opened past this (rad). Default 1.047
    /// (60 deg, the paper's sec. IX criterion).
    pub success_angle_rad: f64,
    /// Success without a goal: a prismatic mechanism opened past this (m). Default 0.30.
    pub success_distance_m: f64,
    /// Seeded random restarts of the IK from the seed table's posture, tried only after the
    /// previous JEP and the table seed both fail (a solution must still stay within
    /// `max_jep_step_rad`). Default 20: without them the seeded solver missed reachable CEPs
    /// (Right Door 3 stopped at 27 deg, 10 cm inside the workspace map; with 20 it opened 81
    /// deg). Deterministic: the restarts are seeded.
    pub ik_restarts_from_table: u32,
    /// Grid step of the IK seed table (m). Default 0.05.
    pub seed_table_step_m: f64,
    /// x range of the seed table in `torso_link` (m). Default [0.0, 0.85].
    pub seed_table_x_m: [f64; 2],
    /// y range of the seed table in `torso_link` (m). Default [-0.85, 0.45].
    pub seed_table_y_m: [f64; 2],
    /// IK solver settings (tolerances 0.1 mm / 1 mrad by default).
    pub ik: IkConfig,
    /// Coordination with the base, eq. (13) (only when the pull has a workspace boundary, i.e.
    /// the base moves): x_close nearer the boundary than this freezes the CEP's motion m
    /// (only h acts) so the base carries it back inside (m). Default 0.03 (paper sec. VII).
    pub freeze_distance_m: f64,
    /// ... and nearer than this while m points outward (the released code's
    /// `compliant_trajectories.py` rule) (m). Default 0.04.
    pub freeze_outward_distance_m: f64,
    /// "Points outward": the angle between m and the inward direction at the boundary is more
    /// than this (rad). Default 1.745 (100 deg, released code).
    pub freeze_outward_angle_rad: f64,
    /// With no goal angle, the pull ends (STOP_GOAL_REACHED) once the rotary estimate's opening
    /// exceeds this on `max_opening_ticks` consecutive ticks (rad; 0 = never): the released
    /// code's end of a door pull (`compliant_trajectories.py`: 90 deg for 3 ticks), which
    /// spares a door its hard stop. Default 1.571 (90 deg).
    pub max_opening_rad: f64,
    /// See `max_opening_rad`. Default 3.
    pub max_opening_ticks: u32,
    /// The hook's own track must agree before `max_opening_rad` ends a pull (our addition): the
    /// turn of its tangent by the chord rule ([`crate::controller::chord_turn_rad`], exact for a
    /// circle through the start tangent to -x_w) at least `max_opening_rad` less this (rad).
    /// A radius estimated short inflates the estimate's opening: in the generated set four pulls
    /// ended at 90-93 deg estimated with the door 45-59 deg open. A hook sliding along a bar
    /// turns less than the door, so its pull goes on to the force threshold instead.
    /// Default 0.349 (20 deg); pi = the estimate alone, as in the released code.
    pub max_opening_track_tolerance_rad: f64,
    /// Without a rotary estimate, v_tan is the horizontal direction the hook tip moved over its
    /// last this much of path, when within 90 deg of the previous v_tan (m; our addition, after
    /// Niemeyer and Slotine, ICRA 1997): the compliant arm lets the handle carry the hook along
    /// the mechanism's own path, which an Up hook sliding along a horizontal bar hides from the
    /// estimator. 0 = -x_w or the prismatic estimate's direction, as in the paper. Default 0.05.
    pub follow_motion_m: f64,
    /// Consecutive frozen ticks after which the pull stops: the base cannot move the CEP away
    /// from the boundary (STOP_LEFT_WORKSPACE). Default 20 (released code).
    pub frozen_tick_limit: u32,
}

impl Default for CepConfig {
    fn default() -> Self {
        Self {
            step_m: 0.01,
            radial_force_target_n: 5.0,
            radial_gain_push_m_per_n: 0.001,
            radial_gain_slack_m_per_n: 0.002,
            max_radial_step_m: 0.03,
            lift_force_target_n: 2.0,
            lift_gain_m_per_n: 0.002,
            max_lift_m: 0.03,
            max_force_n: 80.0,
            force_margin_n: 30.0,
            moved_distance_m: 0.10,
            force_threshold_ticks: 1,
            force_stop_release: 0.5,
            slip_force_n: 1.0,
            slip_duration_s: 1.0,
            ik_fail_limit: 3,
            branch_wait_tick_limit: 20,
            sensor_timeout_s: 0.5,
            tick_period_s: 0.1,
            wrench_window_s: 0.1,
            min_estimate_points: 10,
            max_hook_yaw_rad: 20f64.to_radians(),
            max_hook_yaw_step_rad: 5f64.to_radians(),
            max_yaw_lead_rad: 10f64.to_radians(),
            left_hook_yaw_deflection_gain: 1.0,
            max_jep_step_rad: 0.25,
            success_angle_rad: 60f64.to_radians(),
            success_distance_m: 0.30,
            ik_restarts_from_table: 20,
            seed_table_step_m: 0.05,
            seed_table_x_m: [0.0, 0.85],
            seed_table_y_m: [-0.85, 0.45],
            ik: IkConfig::default(),
            max_opening_rad: 90f64.to_radians(),
            max_opening_ticks: 3,
            max_opening_track_tolerance_rad: 20f64.to_radians(),
            follow_motion_m: 0.05,
            freeze_distance_m: 0.03,
            freeze_outward_distance_m: 0.04,
            freeze_outward_angle_rad: 100f64.to_radians(),
            frozen_tick_limit: 20,
        }
    }
}

impl CepConfig {
    /// Check every value; the error names the first bad field and says why.
    pub fn validate(&self) -> Result<(), CepError> {
        let bad = |name: &str, value: f64, reason: &str| {
            Err(CepError::InvalidConfig {
                name: name.to_string(),
                value: value.to_string(),
                reason: reason.to_string(),
            })
        };
        let positive = [
            ("step_m", self.step_m),
            ("radial_gain_push_m_per_n", self.radial_gain_push_m_per_n),
            ("radial_gain_slack_m_per_n", self.radial_gain_slack_m_per_n),
            ("max_radial_step_m", self.max_radial_step_m),
            ("max_force_n", self.max_force_n),
            ("moved_distance_m", self.moved_distance_m),
            ("slip_duration_s", self.slip_duration_s),
            ("sensor_timeout_s", self.sensor_timeout_s),
            ("tick_period_s", self.tick_period_s),
            ("max_hook_yaw_step_rad", self.max_hook_yaw_step_rad),
            ("max_jep_step_rad", self.max_jep_step_rad),
            ("success_angle_rad", self.success_angle_rad),
            ("success_distance_m", self.success_distance_m),
            ("seed_table_step_m", self.seed_table_step_m),
        ];
        for (name, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return bad(name, v, "must be finite and > 0");
            }
        }
        let non_negative = [
            ("radial_force_target_n", self.radial_force_target_n),
            ("lift_force_target_n", self.lift_force_target_n),
            ("lift_gain_m_per_n", self.lift_gain_m_per_n),
            ("max_lift_m", self.max_lift_m),
            ("force_margin_n", self.force_margin_n),
            ("slip_force_n", self.slip_force_n),
            ("max_hook_yaw_rad", self.max_hook_yaw_rad),
            ("max_yaw_lead_rad", self.max_yaw_lead_rad),
            ("freeze_distance_m", self.freeze_distance_m),
            ("max_opening_rad", self.max_opening_rad),
            ("max_opening_track_tolerance_rad", self.max_opening_track_tolerance_rad),
            ("follow_motion_m", self.follow_motion_m),
            ("freeze_outward_distance_m", self.freeze_outward_distance_m),
            ("freeze_outward_angle_rad", self.freeze_outward_angle_rad),
        ];
        for (name, v) in non_negative {
            if !(v.is_finite() && v >= 0.0) {
                return bad(name, v, "must be finite and >= 0");
            }
        }
        if !(self.left_hook_yaw_deflection_gain.is_finite()
            && (0.0..=2.0).contains(&self.left_hook_yaw_deflection_gain))
        {
            return bad("left_hook_yaw_deflection_gain", self.left_hook_yaw_deflection_gain, "must be within 0 .. 2");
        }
        if self.step_m > 0.05 {
            return bad("step_m", self.step_m, "must be <= 0.05 (5 cm per tick)");
        }
        if self.max_hook_yaw_rad > std::f64::consts::PI {
            return bad("max_hook_yaw_rad", self.max_hook_yaw_rad, "must be <= pi");
        }
        if self.freeze_outward_angle_rad > std::f64::consts::PI {
            return bad("freeze_outward_angle_rad", self.freeze_outward_angle_rad, "must be <= pi");
        }
        if !(self.wrench_window_s.is_finite() && (0.0..=2.0).contains(&self.wrench_window_s)) {
            return bad("wrench_window_s", self.wrench_window_s, "must be within 0 .. 2 s");
        }
        if self.frozen_tick_limit == 0 {
            return bad("frozen_tick_limit", 0.0, "must be >= 1");
        }
        if self.slip_force_n >= self.max_force_n {
            return bad("slip_force_n", self.slip_force_n, "must be below max_force_n");
        }
        if !(1..=10).contains(&self.force_threshold_ticks) {
            return bad("force_threshold_ticks", self.force_threshold_ticks as f64, "must be within 1 .. 10");
        }
        if !(self.force_stop_release.is_finite() && (0.0..=1.0).contains(&self.force_stop_release)) {
            return bad("force_stop_release", self.force_stop_release, "must be within 0 .. 1");
        }
        if self.ik_fail_limit == 0 {
            return bad("ik_fail_limit", 0.0, "must be >= 1");
        }
        if !(self.ik_fail_limit..=100).contains(&self.branch_wait_tick_limit) {
            return bad(
                "branch_wait_tick_limit",
                self.branch_wait_tick_limit as f64,
                "must be within ik_fail_limit .. 100",
            );
        }
        if self.min_estimate_points < 3 {
            return bad(
                "min_estimate_points",
                self.min_estimate_points as f64,
                "must be >= 3 (a circle needs 3 points)",
            );
        }
        for (name, r) in [("seed_table_x_m", self.seed_table_x_m), ("seed_table_y_m", self.seed_table_y_m)] {
            if !(r[0].is_finite() && r[1].is_finite() && r[0] < r[1]) {
                return bad(name, r[1], "must be finite with [0] < [1]");
            }
        }
        self.ik.validate().map_err(|e| CepError::InvalidConfig {
            name: "ik".to_string(),
            value: String::new(),
            reason: e.to_string(),
        })
    }
}
