//! The base controller's messages (paper sec. VI, eqs. (9)-(12); sec. III, the approach):
//!
//! - epc_msgs/CartesianEquilibriumPoint (`cep`, from the CEP controller) -> [`CepSample`]: the
//!   CEP x_eq in the expected frame (`odom`), the CEP controller's mode, and the hook
//!   orientation read from the pose. The rule: `header.frame_id` exactly the expected frame; the
//!   pose finite with a unit quaternion; `mode` one of MODE_HOLD .. MODE_HOOKING; in a pull mode
//!   (MODE_STRAIGHT_PULL, MODE_PULL, MODE_BOUNDARY) the hook's finger (the pose's z axis,
//!   `robot_model::hook`) must point up (within 45 deg: HOOK_UP) or lie within 45 deg of the
//!   horizontal (HOOK_LEFT, whatever its yaw: the CEP controller turns the hook about z_w to
//!   follow the task frame); a finger pointing down is neither.
//! - epc_msgs/MoveBase goal -> [`MoveBaseTarget`]: `target.header.frame_id` exactly the expected
//!   frame; the pose finite with a unit quaternion whose roll and pitch are within
//!   [`MAX_GOAL_TILT_RAD`] (the base moves on the floor); tolerances finite and >= 0 (0 = the
//!   node's default).
//! - the other way: [`base_controller_state_msg`], [`move_base_feedback`], [`move_base_result`].

use base_controller_core::{BaseCommand, BaseStatus, ClosePoint, MoveToProgress, MoveToState, RepulsionRule};
use epc_msgs::epc_msgs::action::{MoveBaseFeedback, MoveBaseGoal, MoveBaseResult};
use epc_msgs::epc_msgs::msg::{BaseControllerState, CartesianEquilibriumPoint};
use epc_msgs::geometry_msgs::msg::Point;
use nalgebra::{Isometry3, Vector3};
use robot_model::HookOrientation;

use crate::error::expect_frame;
use crate::geometry::isometry_from_pose;
use crate::time::{header, TimeNs};
use crate::twist::twist_msg;
use crate::InputError;

/// Largest roll or pitch of a `~/move_to` goal orientation (rad): the base's pose is planar.
pub const MAX_GOAL_TILT_RAD: f64 = 0.1;

/// cos 45 deg: the finger is "up" above it, "horizontal" within +-45 deg of the floor.
const COS_45: f64 = std::f64::consts::FRAC_1_SQRT_2;

/// The CEP controller's mode, as `cep` reports it (CartesianEquilibriumPoint.MODE_*).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum CepMode {
    /// MODE_HOLD: not moving the CEP (idle, cancelled, stopped).
    Hold,
    /// MODE_STRAIGHT_PULL: pulling straight towards the robot (no estimate yet).
    StraightPull,
    /// MODE_PULL: eq. (2) along the estimated task frame.
    Pull,
    /// MODE_BOUNDARY: eq. (13), the CEP frozen near the boundary while the base moves.
    Boundary,
    /// MODE_HOOKING: the hooking behaviour (sec. VIII-C).
    Hooking,
}

impl CepMode {
    /// True for the modes of a pull, during which the base controller coordinates the base
    /// (STRAIGHT_PULL, PULL, BOUNDARY).
    pub fn is_pull(&self) -> bool {
        matches!(self, CepMode::StraightPull | CepMode::Pull | CepMode::Boundary)
    }

    /// The message constant's name.
    pub fn as_str(&self) -> &'static str {
        match self {
            CepMode::Hold => "MODE_HOLD",
            CepMode::StraightPull => "MODE_STRAIGHT_PULL",
            CepMode::Pull => "MODE_PULL",
            CepMode::Boundary => "MODE_BOUNDARY",
            CepMode::Hooking => "MODE_HOOKING",
        }
    }
}

/// An accepted `cep` message.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CepSample {
    /// The CEP pose (hook-tip equilibrium pose) in the expected frame (`odom`).
    pub frame_from_cep: Isometry3<f64>,
    /// The CEP controller's mode.
    pub mode: CepMode,
    /// The hook orientation of the pose (always `Some` in a pull mode; `None` otherwise when
    /// the finger points down).
    pub hook: Option<HookOrientation>,
}

/// The hook orientation whose finger direction (the hook pose's z axis, in a frame whose z is
/// up) `finger` is: within 45 deg of up is [`HookOrientation::Up`], within 45 deg of the
/// horizontal [`HookOrientation::Left`] (any yaw), below that (pointing down) none.
pub fn hook_orientation_of_finger(finger: &Vector3<f64>) -> Option<HookOrientation> {
    let n = finger.norm();
    if !(n.is_finite() && n > 0.0) {
        return None;
    }
    let up = finger.z / n;
    if up >= COS_45 {
        Some(HookOrientation::Up)
    } else if up >= -COS_45 {
        Some(HookOrientation::Left)
    } else {
        None
    }
}

/// The CEP of a `cep` message expressed in `frame` (module docs for the rule).
pub fn cep_sample(msg: &CartesianEquilibriumPoint, frame: &str) -> Result<CepSample, InputError> {
    let frame_from_cep = isometry_from_pose(&msg.pose, "pose")?;
    expect_frame("header.frame_id", &msg.header.frame_id, frame)?;
    let mode = match msg.mode {
        CartesianEquilibriumPoint::MODE_HOLD => CepMode::Hold,
        CartesianEquilibriumPoint::MODE_STRAIGHT_PULL => CepMode::StraightPull,
        CartesianEquilibriumPoint::MODE_PULL => CepMode::Pull,
        CartesianEquilibriumPoint::MODE_BOUNDARY => CepMode::Boundary,
        CartesianEquilibriumPoint::MODE_HOOKING => CepMode::Hooking,
        other => {
            return Err(InputError::UnknownValue {
                field: "mode".into(),
                value: other.into(),
                expected: "MODE_HOLD (0), MODE_STRAIGHT_PULL (1), MODE_PULL (2), MODE_BOUNDARY (3), MODE_HOOKING (4)"
                    .into(),
            })
        }
    };
    let finger = frame_from_cep.rotation * Vector3::z();
    let hook = hook_orientation_of_finger(&finger);
    if hook.is_none() && mode.is_pull() {
        return Err(InputError::Invalid {
            field: "pose.orientation".into(),
            reason: format!(
                "the hook finger (z axis) points down ({:.2}, {:.2}, {:.2}) in a pull mode: neither hook up nor hook left",
                finger.x, finger.y, finger.z
            ),
        });
    }
    Ok(CepSample { frame_from_cep, mode, hook })
}

/// An accepted `~/move_to` goal.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MoveBaseTarget {
    /// The goal pose of `base_link` in the expected frame (`odom`).
    pub frame_from_base: Isometry3<f64>,
    /// Position tolerance (m); `None` = the node's default.
    pub tolerance_xy_m: Option<f64>,
    /// Yaw tolerance (rad); `None` = the node's default.
    pub tolerance_yaw_rad: Option<f64>,
}

/// The target of a MoveBase goal in `frame` (module docs for the rule).
pub fn move_base_target(goal: &MoveBaseGoal, frame: &str) -> Result<MoveBaseTarget, InputError> {
    let frame_from_base = isometry_from_pose(&goal.target.pose, "target.pose")?;
    expect_frame("target.header.frame_id", &goal.target.header.frame_id, frame)?;
    let (roll, pitch, _) = frame_from_base.rotation.euler_angles();
    for (what, angle) in [("roll", roll), ("pitch", pitch)] {
        if angle.abs() > MAX_GOAL_TILT_RAD {
            return Err(InputError::Invalid {
                field: "target.pose.orientation".into(),
                reason: format!(
                    "{what} {angle:.3} rad exceeds {MAX_GOAL_TILT_RAD} rad: a base pose is planar (yaw about z only)"
                ),
            });
        }
    }
    let tolerance = |field: &str, v: f64| -> Result<Option<f64>, InputError> {
        if !v.is_finite() {
            return Err(InputError::NonFinite { field: field.into(), value: v });
        }
        if v < 0.0 {
            return Err(InputError::OutOfRange { field: field.into(), value: v, min: 0.0, max: f64::INFINITY });
        }
        Ok((v > 0.0).then_some(v))
    };
    Ok(MoveBaseTarget {
        frame_from_base,
        tolerance_xy_m: tolerance("tolerance_xy", goal.tolerance_xy)?,
        tolerance_yaw_rad: tolerance("tolerance_yaw", goal.tolerance_yaw)?,
    })
}

/// The feedback of a move-to goal.
pub fn move_base_feedback(p: &MoveToProgress) -> MoveBaseFeedback {
    MoveBaseFeedback {
        error_x: p.error_goal_x_m,
        error_y: p.error_goal_y_m,
        error_yaw: p.yaw_error_rad,
        distance: p.distance_m,
        elapsed: p.elapsed_s,
    }
}

/// The result of a move-to goal: `reason` a MoveBaseResult REASON_* constant, the final errors
/// from `p` (0 when no pose was ever seen).
pub fn move_base_result(reason: u8, message: String, p: Option<&MoveToProgress>) -> MoveBaseResult {
    MoveBaseResult {
        success: reason == MoveBaseResult::REASON_SUCCEEDED,
        reason,
        message,
        error_x: p.map_or(0.0, |p| p.error_goal_x_m),
        error_y: p.map_or(0.0, |p| p.error_goal_y_m),
        error_yaw: p.map_or(0.0, |p| p.yaw_error_rad),
    }
}

/// The BaseControllerState of one tick: `cmd` as the controller returned it (its twist is what
/// `cmd_vel` carries), the hook orientation whose slices are used, stamped `stamp_ns` in
/// `torso_frame`.
pub fn base_controller_state_msg(
    stamp_ns: TimeNs,
    torso_frame: &str,
    hook: HookOrientation,
    cmd: &BaseCommand,
) -> BaseControllerState {
    let status = match cmd.status {
        BaseStatus::Disabled => BaseControllerState::STATUS_DISABLED,
        BaseStatus::InputMissing { .. } => BaseControllerState::STATUS_INPUT_MISSING,
        BaseStatus::InputStale { .. } => BaseControllerState::STATUS_INPUT_STALE,
        BaseStatus::InputNonFinite { .. } => BaseControllerState::STATUS_INPUT_NON_FINITE,
        BaseStatus::Pull(RepulsionRule::Inactive) => BaseControllerState::STATUS_PULL_INACTIVE,
        BaseStatus::Pull(RepulsionRule::Repel) => BaseControllerState::STATUS_PULL_REPEL,
        BaseStatus::Pull(RepulsionRule::TowardsMean) => BaseControllerState::STATUS_PULL_TOWARDS_MEAN,
        BaseStatus::Pull(RepulsionRule::Degenerate) => BaseControllerState::STATUS_PULL_DEGENERATE,
        BaseStatus::MoveTo(MoveToState::Running(_)) => BaseControllerState::STATUS_MOVE_TO,
        BaseStatus::MoveTo(_) => BaseControllerState::STATUS_MOVE_TO_DONE,
    };
    let mut msg = BaseControllerState {
        header: header(stamp_ns, torso_frame),
        status,
        status_text: cmd.status.describe(),
        hook_orientation: match hook {
            HookOrientation::Up => BaseControllerState::HOOK_UP,
            HookOrientation::Left => BaseControllerState::HOOK_LEFT,
        },
        close_point: BaseControllerState::CLOSE_POINT_NONE,
        cmd_vel: twist_msg(cmd.twist.vx_m_per_s, cmd.twist.vy_m_per_s, cmd.twist.wz_rad_per_s),
        ..Default::default()
    };
    if let Some(r) = &cmd.pull {
        msg.close_point = match r.which {
            ClosePoint::Cep => BaseControllerState::CLOSE_POINT_CEP,
            ClosePoint::HookTip => BaseControllerState::CLOSE_POINT_HOOK_TIP,
        };
        msg.x_close = Point { x: r.x_close_l_m.x, y: r.x_close_l_m.y, z: r.slice_z_m };
        msg.signed_distance = r.signed_distance_m;
        msg.slice_height = r.slice_z_m;
        msg.yaw_error = r.yaw_error_rad;
        msg.points_in_c = u32::try_from(r.points_in_c).unwrap_or(u32::MAX);
    }
    msg
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::pose_from_isometry;
    use base_controller_core::PlanarTwist;
    use epc_msgs::geometry_msgs::msg::PoseStamped;
    use nalgebra::{Translation3, UnitQuaternion};

    fn cep(mode: u8, rotation: UnitQuaternion<f64>) -> CartesianEquilibriumPoint {
        let pose = Isometry3::from_parts(Translation3::new(0.5, -0.3, 0.9), rotation);
        CartesianEquilibriumPoint { header: header(7, "odom"), pose: pose_from_isometry(&pose), mode }
    }

    #[test]
    fn a_cep_gives_its_point_mode_and_hook_orientation() {
        let up = cep(CartesianEquilibriumPoint::MODE_PULL, UnitQuaternion::from_euler_angles(0.0, 0.0, 0.4));
        let s = cep_sample(&up, "odom").unwrap();
        assert!((s.frame_from_cep.translation.vector - Vector3::new(0.5, -0.3, 0.9)).norm() < 1e-12);
        assert_eq!((s.mode, s.hook), (CepMode::Pull, Some(HookOrientation::Up)));
        assert!(s.mode.is_pull());
        // HookOrientation::Left's rotation (-90 deg about x), turned 50 deg about z (a hook yaw).
        let left = UnitQuaternion::from_euler_angles(0.0, 0.0, 50f64.to_radians())
            * HookOrientation::Left.target_rotation_in_torso();
        let s = cep_sample(&cep(CartesianEquilibriumPoint::MODE_BOUNDARY, left), "odom").unwrap();
        assert_eq!((s.mode, s.hook), (CepMode::Boundary, Some(HookOrientation::Left)));
        let hold = cep_sample(&cep(CartesianEquilibriumPoint::MODE_HOLD, UnitQuaternion::identity()), "odom").unwrap();
        assert!(!hold.mode.is_pull());
        assert!(!CepMode::Hooking.is_pull());
    }

    #[test]
    fn a_bad_cep_is_refused_naming_the_field() {
        let reason = |m: &CartesianEquilibriumPoint| cep_sample(m, "odom").unwrap_err().to_string();
        let mut m = cep(CartesianEquilibriumPoint::MODE_PULL, UnitQuaternion::identity());
        m.pose.position.y = f64::NAN;
        assert_eq!(reason(&m), "field `pose.position.y` is NaN (not finite)");
        let mut m = cep(CartesianEquilibriumPoint::MODE_PULL, UnitQuaternion::identity());
        m.header.frame_id = "torso_link".into();
        assert_eq!(reason(&m), "field `header.frame_id` is `torso_link`; expected `odom`");
        let m = cep(9, UnitQuaternion::identity());
        assert!(reason(&m).starts_with("field `mode` = 9 is not one of"), "{}", reason(&m));
        let down = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI);
        assert!(reason(&cep(CartesianEquilibriumPoint::MODE_PULL, down)).contains("`pose.orientation`"));
        assert_eq!(cep_sample(&cep(CartesianEquilibriumPoint::MODE_HOLD, down), "odom").unwrap().hook, None);
    }

    fn goal(x: f64, rotation: UnitQuaternion<f64>, frame: &str) -> MoveBaseGoal {
        let pose = Isometry3::from_parts(Translation3::new(x, 0.2, 0.0), rotation);
        MoveBaseGoal {
            target: PoseStamped { header: header(0, frame), pose: pose_from_isometry(&pose) },
            tolerance_xy: 0.0,
            tolerance_yaw: 0.05,
        }
    }

    #[test]
    fn a_move_to_goal_gives_the_pose_and_tolerances_and_bad_goals_name_the_field() {
        let t = move_base_target(&goal(0.5, UnitQuaternion::from_euler_angles(0.0, 0.0, 0.3), "odom"), "odom").unwrap();
        assert!((t.frame_from_base.translation.x - 0.5).abs() < 1e-12);
        assert_eq!((t.tolerance_xy_m, t.tolerance_yaw_rad), (None, Some(0.05)));
        let reason = |g: &MoveBaseGoal| move_base_target(g, "odom").unwrap_err().to_string();
        assert_eq!(
            reason(&goal(0.5, UnitQuaternion::identity(), "map")),
            "field `target.header.frame_id` is `map`; expected `odom`"
        );
        assert!(reason(&goal(f64::INFINITY, UnitQuaternion::identity(), "odom")).contains("`target.pose.position.x`"));
        let tilted = UnitQuaternion::from_euler_angles(0.3, 0.0, 0.0);
        assert!(reason(&goal(0.5, tilted, "odom")).contains("`target.pose.orientation`"));
        let mut g = goal(0.5, UnitQuaternion::identity(), "odom");
        g.tolerance_xy = -0.01;
        assert!(reason(&g).contains("`tolerance_xy`"));
        g.tolerance_xy = f64::NAN;
        assert!(reason(&g).contains("`tolerance_xy`"));
    }

    #[test]
    fn the_state_message_carries_the_pull_diagnostics_and_the_twist() {
        let cmd = BaseCommand {
            twist: PlanarTwist { vx_m_per_s: -0.075, vy_m_per_s: 0.0, wz_rad_per_s: 0.01 },
            status: BaseStatus::Disabled,
            pull: None,
        };
        let m = base_controller_state_msg(5, "torso_link", HookOrientation::Left, &cmd);
        assert_eq!((m.status, m.close_point, m.hook_orientation), (0, 0, BaseControllerState::HOOK_LEFT));
        assert_eq!((m.cmd_vel.linear.x, m.cmd_vel.angular.z), (-0.075, 0.01));
        assert_eq!(m.header.frame_id, "torso_link");
        let r = move_base_result(MoveBaseResult::REASON_SUCCEEDED, "ok".into(), None);
        assert!(r.success && r.error_x == 0.0);
        assert!(!move_base_result(MoveBaseResult::REASON_TIMEOUT, "late".into(), None).success);
    }
}
