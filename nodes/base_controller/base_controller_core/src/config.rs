//! [`BaseControllerConfig`] and [`MoveToConfig`]: every constant of the base controller, each with
//! unit, default and source: the paper (Jain & Kemp ICRA 2010, sec. VI eqs. (9)-(12)) or the
//! authors' released code (gt-ros-pkg/hrl, `code_publications/2010_icra_epc_pull`:
//! `segway_motion_calc.py` `segway_motion_repulse`, `compliant_trajectories.py`
//! `segway_motion_local` and `reposition_robot`). Where the two disagree the field says which
//! one is the default and why.

use serde::{Deserialize, Serialize};

use crate::error::BaseControllerError;

/// Settings of [`crate::BaseController`] (read once at construction).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct BaseControllerConfig {
    /// The base moves only while x_close is at most this far inside the boundary (m).
    /// Default 0.05. Source: paper eq. (12) ("if x_close is greater than 5 cm from Bndry,
    /// v_base = 0"); released `segway_motion_repulse` (`bndry_dist > 0.05` -> no motion).
    pub activation_distance_m: f64,
    /// Boundary points nearer to x_close than this are left out of the resultant (m).
    /// Default 0.002. Source: released `segway_motion_repulse`
    /// (`pts_within_dist(p, bndry, 0.002, 0.07)`); a guard against dividing by ~0, which never
    /// binds outside the fallback band below (a point 1 cm or more from the boundary is 1 cm or
    /// more from every boundary point).
    pub repulsion_min_distance_m: f64,
    /// The set C of eq. (11): boundary points nearer to x_close than this (m). Default 0.10.
    /// Source: paper eq. (11) (10 cm). The released code used 0.07 m, measured from boundary
    /// cell centres half a cell inside our boundary points. The paper's value is kept: the arm's
    /// slices are >= 0.4 m across (docs/robot_model.md, Fig. 7), so a 10 cm neighbourhood of a
    /// point within the 5 cm activation distance never reaches the far side; it sees +-8.7 cm of
    /// boundary at the activation distance instead of +-4.9 cm, so a convex corner turns the
    /// direction earlier; on a 45 deg staircase boundary (1 cm cells) the direction error
    /// measured at 1-5 cm from it is <= 1.5 deg with 10 cm and <= 2.2 deg with 7 cm.
    pub repulsion_radius_m: f64,
    /// Base speed of eq. (12) along -r/|r| (m/s). Default 0.075. Source: released
    /// `segway_motion_local` (`sp = 0.075`). The paper states 15 cm/s; the released value is
    /// what ran with the pull's 0.1 m/s base limit (`max_speed_m_per_s`), which 15 cm/s would
    /// exceed on every tick, making the limit, not eq. (12), set the speed.
    pub base_speed_m_per_s: f64,
    /// Within this distance of the boundary (either side) the resultant's direction is not
    /// trusted and the base carries x_close towards the workspace mean instead (m).
    /// Default 0.01. Source: released `segway_motion_repulse` (`abs(bndry_dist) < 0.01`).
    pub fallback_distance_m: f64,
    /// A resultant |r| below this is degenerate (boundary points on opposite sides cancel; or
    /// none within `repulsion_radius_m`, far outside) and the base heads for the workspace mean
    /// (1/m: r sums (x - p)/|x - p|^2). Default 0.01. Source: released `segway_motion_repulse`
    /// (`res_norm < 0.01`).
    pub fallback_min_resultant_per_m: f64,
    /// Add the translation that cancels the CEP motion caused by the yaw-hold rotation: the
    /// base turns about the CEP instead of its own origin (bool). Default true. Source:
    /// released `segway_motion_local` (`svel_rot_x = avel * eq_mec[1]`,
    /// `svel_rot_y = -avel * eq_mec[0]`).
    pub compensate_rotation: bool,
    /// Yaw rate per rad of yaw away from the yaw held since enabling, w_z = gain * yaw_error
    /// (1/s, i.e. rad/s per rad). Default -0.05. Source: released `segway_motion_local`
    /// (`avel = -sa * 0.05`, "maintaining the orientation of the segway"). Must be <= 0.
    pub yaw_hold_gain_per_s: f64,
    /// Turn the base with the hook (our addition, not in the paper): while the CEP's hook is
    /// yawed by psi about z in the torso frame l (its approach axis away from +x of l),
    /// w_z = gain * psi, clamped to `max_follow_yaw_rate_rad_per_s`, in place of the yaw hold
    /// (1/s). The wrist's +-45 deg limits keep the hook within ~20 deg of the torso's heading
    /// (`cep_controller`'s `max_hook_yaw_rad`), so with the paper's yaw hold the hook lags a door
    /// past ~45 deg of opening, the handle bar slides out of the crook and the hook-tip track (and
    /// the radius estimated from it) bends inwards; a base that turns with the hook lets it stay
    /// square to the door. Default 4.0 (chosen on the paper's ten: 1.0 let the hook lag the door
    /// by 20-60 deg); 0 = the paper's yaw hold only. Must be >= 0.
    pub follow_hook_yaw_gain_per_s: f64,
    /// Largest yaw rate while following the hook (rad/s). Default 0.349 (20 deg/s: a door pulled
    /// at the CEP's 10 cm/s turns 16 deg/s at 0.35 m radius). The omni base's own limit is 1 rad/s
    /// (mock_hardware).
    pub max_follow_yaw_rate_rad_per_s: f64,
    /// Follow an Up hook's yaw too (bool). Default false: an Up hook holds a horizontal bar,
    /// which slides along the hook when the yaws differ instead of leaving it, and the early
    /// estimates of such a pull are off by up to 8 cm (the bar slides 4 cm before the hook finds
    /// the bar's post), so a base turning after the hook's estimate-driven yaw overturned
    /// Right Door 4 into the workspace boundary (51 deg; 73 deg with the yaw held).
    pub follow_up_hooks: bool,
    /// Never translate towards the mechanism: the command's +x (forward in `base_link`) is
    /// clamped to 0 (bool). Default true. Source: released `segway_motion_local`
    /// (`st[0,0] = min(st[0,0], 0.)`, "disallowing +ve translation"): the robot faces the
    /// mechanism during a pull, and driving into a door it is pulling open would hit it.
    pub forbid_motion_towards_mechanism: bool,
    /// Largest translation speed during a pull (m/s); a faster command is scaled down, keeping
    /// its direction. Default 0.1. Source: the released code's base limit during a pull
    /// (SPEC.md, "Released-code details").
    pub max_speed_m_per_s: f64,
    /// Largest yaw rate during a pull (rad/s). Default 0.0436 (2.5 deg/s). Source: the
    /// released code's base limit during a pull (SPEC.md).
    pub max_yaw_rate_rad_per_s: f64,
    /// The CEP (`cep`, 10 Hz) is stale when older than this (s). Default 0.3: three missed
    /// CEP ticks. The base must not keep repelling from a CEP the CEP controller no longer
    /// publishes (it has stopped or died while the hook is still on the handle).
    pub cep_timeout_s: f64,
    /// `/joint_states` (100 Hz; the hook tip x_ee by forward kinematics) is stale when older than
    /// this (s). Default 0.1: ten missed samples.
    pub joints_timeout_s: f64,
    /// `odom` (visual odometry, 10 Hz) is stale when older than this (s). Default 0.3: three
    /// missed VO frames; without the base pose neither the yaw hold nor the move-to can act.
    pub odom_timeout_s: f64,
    /// Door clearance (our addition, [`crate::door`]): the base moves away from a rotary
    /// estimate's panel swept ahead that comes within this of its footprint (m); 0 = off.
    /// Default 0.05.
    pub door_clearance_m: f64,
    /// The panel reaches this far beyond the handle (m). Default 0.06 (the generated doors'
    /// panels end 5 cm beyond the bar).
    pub door_panel_margin_m: f64,
    /// How far ahead of its current angle the panel is swept (rad). Default 0.262 (15 deg: at
    /// the CEP's 1 cm per tick, 0.4-1.5 s of a 0.25-0.85 m door).
    pub door_lookahead_rad: f64,
    /// The base's footprint in `base_link`, [x_min, x_max, y_min, y_max] (m). Default [-0.35,
    /// 0.35, -0.25, 0.25]: the URDF's body box (0.6 x 0.36 m) and its wheels (R 0.15 m at x +-0.2,
    /// y +-0.215, 7 cm wide).
    pub footprint_m: [f64; 4],
    /// A mechanism estimate older than this (s) gives no door clearance. Default 1.0 (5 Hz).
    pub mechanism_timeout_s: f64,
    /// Standoff (our addition; not in the paper, whose base moves only at the workspace
    /// boundary): while the hook tip is more than `standoff_slack_m` closer to the base (along
    /// `base_link` x) than at the pull's first tick, the base backs away at this gain times the
    /// excess (1/s; within `max_speed_m_per_s`), so a door's panel or a drawer's front, which
    /// come towards the robot with the handle, keep the distance they had from the base. It acts
    /// before any estimate: the door clearance needs a rotary one, which an Up hook sliding along
    /// a horizontal bar may never give (in the generated set, 12 of the 23 force-threshold stops
    /// were such a door striking the base or a front wheel). 0 = off. Default 2.0.
    pub standoff_gain_per_s: f64,
    /// The hook tip may come this much closer than at the pull's start before the base backs
    /// away (m). Default 0.02.
    pub standoff_slack_m: f64,
    /// The move-to-pose controller (`~/move_to`).
    pub move_to: MoveToConfig,
}

impl Default for BaseControllerConfig {
    fn default() -> Self {
        Self {
            activation_distance_m: 0.05,
            repulsion_min_distance_m: 0.002,
            repulsion_radius_m: 0.10,
            base_speed_m_per_s: 0.075,
            fallback_distance_m: 0.01,
            fallback_min_resultant_per_m: 0.01,
            compensate_rotation: true,
            yaw_hold_gain_per_s: -0.05,
            follow_hook_yaw_gain_per_s: 4.0,
            max_follow_yaw_rate_rad_per_s: 20f64.to_radians(),
            follow_up_hooks: false,
            forbid_motion_towards_mechanism: true,
            max_speed_m_per_s: 0.1,
            max_yaw_rate_rad_per_s: 2.5f64.to_radians(),
            cep_timeout_s: 0.3,
            joints_timeout_s: 0.1,
            odom_timeout_s: 0.3,
            door_clearance_m: 0.05,
            door_panel_margin_m: 0.06,
            door_lookahead_rad: 15f64.to_radians(),
            footprint_m: [-0.35, 0.35, -0.25, 0.25],
            mechanism_timeout_s: 1.0,
            standoff_gain_per_s: 2.0,
            standoff_slack_m: 0.02,
            move_to: MoveToConfig::default(),
        }
    }
}

/// Settings of [`crate::MoveTo`]: drive `base_link` to a pose in `odom` on visual odometry.
///
/// Limits: the released base driver (gt-ros-pkg/hrl `hrl_segway_omni/segway.py`, the RMP 50
/// Omni pair of the paper's robot) refuses wheel commands above 1176 counts, i.e. 11.8 rad/s of
/// wheel speed (39 counts/s per count, 24372/(2 pi) counts per rad), 1.2 m/s at its 0.1016 m
/// wheel radius. The defaults stay at a quarter of that: indoors, next to furniture, with a
/// floor camera whose frames must overlap (0.3 m/s at 20 Hz is 1.5 cm per frame).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MoveToConfig {
    /// Proportional gain on the position error (1/s: m/s per m). Default 0.8 (a 1/e time of
    /// 1.25 s once below the speed and braking limits).
    pub position_gain_per_s: f64,
    /// Proportional gain on the yaw error (1/s: rad/s per rad). Default 0.8.
    pub yaw_gain_per_s: f64,
    /// Largest translation speed (m/s). Default 0.3 (a quarter of the wheels' 1.2 m/s, above).
    pub max_speed_m_per_s: f64,
    /// Largest yaw rate (rad/s). Default 0.35 (20 deg/s).
    pub max_yaw_rate_rad_per_s: f64,
    /// Largest change of the commanded translation velocity (m/s^2). Default 0.3: a
    /// 0.3 m/s cruise is reached in 1 s, and the braking profile v = sqrt(2 a d) uses it too.
    pub max_accel_m_per_s2: f64,
    /// Largest change of the commanded yaw rate (rad/s^2). Default 0.5.
    pub max_yaw_accel_rad_per_s2: f64,
    /// Smallest translation speed commanded while the position is outside tolerance (m/s), so
    /// the proportional law does not crawl. Default 0.02.
    pub min_speed_m_per_s: f64,
    /// Smallest yaw rate commanded while the yaw is outside tolerance (rad/s). Default 0.0175
    /// (1 deg/s).
    pub min_yaw_rate_rad_per_s: f64,
    /// Success: |error| along each axis of the goal pose at most this (m). Default 0.03.
    /// Source: released `reposition_robot` (`wait_for_tolerance_pos(0.03, 0.03, ...)`).
    pub tolerance_xy_m: f64,
    /// Success: |yaw error| at most this (rad). Default 0.0698 (4 deg). Source: released
    /// `reposition_robot` (`math.radians(4)`).
    pub tolerance_yaw_rad: f64,
    /// A goal not reached within this (s) fails. Default 30 (a 1 m approach takes ~5 s).
    pub timeout_s: f64,
    /// A goal fails when the remaining distance (m, plus yaw error x `yaw_weight_m_per_rad`) has
    /// not shrunk by `progress_min_m` within this window (s): the base is stuck (wheel slip,
    /// an obstacle). Default 5.
    pub progress_window_s: f64,
    /// See `progress_window_s` (m). Default 0.01.
    pub progress_min_m: f64,
    /// Weight of the yaw error in the progress measure (m per rad). Default 0.3 (the base's
    /// half length: a yaw error moves its corners about that much per rad).
    pub yaw_weight_m_per_rad: f64,
    /// Longest time between ticks used for the acceleration limit (s); a longer gap (a pause, a
    /// first tick) restarts from rest. Default 0.5.
    pub max_tick_gap_s: f64,
}

impl Default for MoveToConfig {
    fn default() -> Self {
        Self {
            position_gain_per_s: 0.8,
            yaw_gain_per_s: 0.8,
            max_speed_m_per_s: 0.3,
            max_yaw_rate_rad_per_s: 20f64.to_radians(),
            max_accel_m_per_s2: 0.3,
            max_yaw_accel_rad_per_s2: 0.5,
            min_speed_m_per_s: 0.02,
            min_yaw_rate_rad_per_s: 1f64.to_radians(),
            tolerance_xy_m: 0.03,
            tolerance_yaw_rad: 4f64.to_radians(),
            timeout_s: 30.0,
            progress_window_s: 5.0,
            progress_min_m: 0.01,
            yaw_weight_m_per_rad: 0.3,
            max_tick_gap_s: 0.5,
        }
    }
}

fn bad(name: &str, value: impl ToString, reason: &str) -> BaseControllerError {
    BaseControllerError::InvalidConfig { name: name.to_string(), value: value.to_string(), reason: reason.to_string() }
}

fn check_positive(fields: &[(&str, f64)]) -> Result<(), BaseControllerError> {
    match fields.iter().find(|(_, v)| !(v.is_finite() && *v > 0.0)) {
        Some((name, v)) => Err(bad(name, v, "must be finite and > 0")),
        None => Ok(()),
    }
}

fn check_non_negative(fields: &[(&str, f64)]) -> Result<(), BaseControllerError> {
    match fields.iter().find(|(_, v)| !(v.is_finite() && *v >= 0.0)) {
        Some((name, v)) => Err(bad(name, v, "must be finite and >= 0")),
        None => Ok(()),
    }
}

impl BaseControllerConfig {
    /// Check every value; the error names the first bad field and says why.
    pub fn validate(&self) -> Result<(), BaseControllerError> {
        check_positive(&[
            ("activation_distance_m", self.activation_distance_m),
            ("repulsion_radius_m", self.repulsion_radius_m),
            ("base_speed_m_per_s", self.base_speed_m_per_s),
            ("max_speed_m_per_s", self.max_speed_m_per_s),
            ("max_yaw_rate_rad_per_s", self.max_yaw_rate_rad_per_s),
            ("max_follow_yaw_rate_rad_per_s", self.max_follow_yaw_rate_rad_per_s),
            ("cep_timeout_s", self.cep_timeout_s),
            ("joints_timeout_s", self.joints_timeout_s),
            ("odom_timeout_s", self.odom_timeout_s),
            ("door_lookahead_rad", self.door_lookahead_rad),
            ("mechanism_timeout_s", self.mechanism_timeout_s),
        ])?;
        check_non_negative(&[
            ("door_clearance_m", self.door_clearance_m),
            ("door_panel_margin_m", self.door_panel_margin_m),
            ("repulsion_min_distance_m", self.repulsion_min_distance_m),
            ("fallback_distance_m", self.fallback_distance_m),
            ("fallback_min_resultant_per_m", self.fallback_min_resultant_per_m),
            ("follow_hook_yaw_gain_per_s", self.follow_hook_yaw_gain_per_s),
            ("standoff_gain_per_s", self.standoff_gain_per_s),
            ("standoff_slack_m", self.standoff_slack_m),
        ])?;
        if self.repulsion_min_distance_m >= self.repulsion_radius_m {
            return Err(bad(
                "repulsion_min_distance_m",
                self.repulsion_min_distance_m,
                "must be below repulsion_radius_m",
            ));
        }
        if !(self.yaw_hold_gain_per_s.is_finite() && self.yaw_hold_gain_per_s <= 0.0) {
            return Err(bad(
                "yaw_hold_gain_per_s",
                self.yaw_hold_gain_per_s,
                "must be finite and <= 0 (a positive gain turns the base away from the held yaw)",
            ));
        }
        if self.fallback_distance_m >= self.activation_distance_m {
            return Err(bad(
                "fallback_distance_m",
                self.fallback_distance_m,
                "must be below activation_distance_m (else eq. (12) is never used)",
            ));
        }
        let f = self.footprint_m;
        if !(f.iter().all(|v| v.is_finite()) && f[0] < f[1] && f[2] < f[3]) {
            return Err(bad("footprint_m", f[1], "must be finite with x_min < x_max and y_min < y_max"));
        }
        self.move_to.validate()
    }
}

impl MoveToConfig {
    /// Check every value; the error names the first bad field (as `move_to.<field>`).
    pub fn validate(&self) -> Result<(), BaseControllerError> {
        let prefixed = |e: BaseControllerError| match e {
            BaseControllerError::InvalidConfig { name, value, reason } => {
                BaseControllerError::InvalidConfig { name: format!("move_to.{name}"), value, reason }
            }
            other => other,
        };
        check_positive(&[
            ("position_gain_per_s", self.position_gain_per_s),
            ("yaw_gain_per_s", self.yaw_gain_per_s),
            ("max_speed_m_per_s", self.max_speed_m_per_s),
            ("max_yaw_rate_rad_per_s", self.max_yaw_rate_rad_per_s),
            ("max_accel_m_per_s2", self.max_accel_m_per_s2),
            ("max_yaw_accel_rad_per_s2", self.max_yaw_accel_rad_per_s2),
            ("tolerance_xy_m", self.tolerance_xy_m),
            ("tolerance_yaw_rad", self.tolerance_yaw_rad),
            ("timeout_s", self.timeout_s),
            ("progress_window_s", self.progress_window_s),
            ("max_tick_gap_s", self.max_tick_gap_s),
        ])
        .map_err(prefixed)?;
        check_non_negative(&[
            ("min_speed_m_per_s", self.min_speed_m_per_s),
            ("min_yaw_rate_rad_per_s", self.min_yaw_rate_rad_per_s),
            ("progress_min_m", self.progress_min_m),
            ("yaw_weight_m_per_rad", self.yaw_weight_m_per_rad),
        ])
        .map_err(prefixed)?;
        if self.min_speed_m_per_s > self.max_speed_m_per_s {
            return Err(bad("move_to.min_speed_m_per_s", self.min_speed_m_per_s, "must be <= max_speed_m_per_s"));
        }
        if self.min_yaw_rate_rad_per_s > self.max_yaw_rate_rad_per_s {
            return Err(bad(
                "move_to.min_yaw_rate_rad_per_s",
                self.min_yaw_rate_rad_per_s,
                "must be <= max_yaw_rate_rad_per_s",
            ));
        }
        Ok(())
    }
}
