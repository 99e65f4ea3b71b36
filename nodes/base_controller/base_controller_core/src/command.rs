//! The per-tick base command of a pull, after the released `segway_motion_local`
//! (`compliant_trajectories.py`), in `base_link` (REP-103):
//!
//! 1. Yaw hold: w_z = `yaw_hold_gain_per_s` (-0.05 /s) x yaw_error, yaw_error = the base's yaw in
//!    `odom` minus the yaw held since the pull was enabled (wrapped to +-pi), then limited to
//!    +-`max_yaw_rate_rad_per_s` (2.5 deg/s). The limit is applied before step 4 so the
//!    compensation matches the rotation actually commanded (the released code computed it from
//!    the unlimited rate and limited the base elsewhere).
//!    Following the hook instead (our addition; `follow_hook_yaw_gain_per_s` > 0 and the CEP's
//!    hook yaw psi in l known): w_z = `follow_hook_yaw_gain_per_s` (4 /s) x psi, limited to
//!    +-`max_follow_yaw_rate_rad_per_s` (20 deg/s). The CEP controller turns the hook towards
//!    the door's tangent by at most 5 deg a tick and 20 deg from the torso's heading; the base
//!    turning after it keeps the hook square to the door (the handle stays in the hook's crook,
//!    so the hook-tip track is the handle's circle) with the wrist away from its limits.
//! 2. Translation of eq. (12): v = `base_speed_m_per_s` x the unit direction of
//!    [`crate::repulsion::base_direction`], rotated from l into `base_link` (identity rotation on
//!    this robot; `base_from_torso` is used, not assumed); then the caller's own terms (the
//!    controller's standoff and door clearance, in `base_link`).
//! 3. The speed limit |v| <= `max_speed_m_per_s` (0.1 m/s), scaling v (direction kept).
//! 4. Rotation compensation: turning at w_z about the `base_link` origin moves a point p fixed in
//!    the world, seen from the base, at -w_z z x p = (w_z p_y, -w_z p_x) minus the base's own
//!    translation. Adding v_rot = (w_z p_y, -w_z p_x), with p the CEP in `base_link`, cancels
//!    that: the base turns about the CEP, which the rotation then leaves where it is in l.
//!    **Then the twist as a whole within the speed limit** (ours): when |v + v_rot| exceeds
//!    `max_speed_m_per_s`, translation and yaw rate are scaled down by the same factor, so the
//!    base still turns about the CEP, only slower. The released code's 2.5 deg/s needs at most
//!    ~3 cm/s of compensation; following the hook at 20 deg/s with the CEP 0.6 m out needs
//!    21 cm/s. Scaling the translation alone (as before) cut the compensation but not the turn,
//!    and swung the arm's workspace about the base's centre into the CEP: the paper's Right
//!    Door 1 target 3 stopped at 47 deg on eq. (13) so (0.2 m/s of v_rot asked, 0.1 m/s
//!    allowed, the CEP carried into the workspace's back-right corner). Giving the turn only
//!    the speed the translation left instead opened it, but starved the Left doors' turns
//!    (their base translates at the full 0.1 m/s): 80-88 deg and radii 6-9 cm short.
//! 5. No motion towards the mechanism: v_x = min(v_x, 0) (the robot faces it during a pull).

use nalgebra::{Isometry3, Point3, Vector2, Vector3};

use crate::config::BaseControllerConfig;
use crate::types::PlanarTwist;

/// How the command was formed (for diagnostics and tests).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PullCommandDetail {
    /// The eq. (12) translation in `base_link` (m/s).
    pub v_repulsion_base_m_per_s: Vector2<f64>,
    /// The rotation-compensating translation in `base_link` (m/s).
    pub v_rotation_base_m_per_s: Vector2<f64>,
    /// True when step 5 removed a forward (towards the mechanism) component.
    pub forward_clamped: bool,
    /// True when step 1, 3 or 4 limited the command.
    pub limited: bool,
}

/// The pull command (module docs): `direction_l` from eq. (12) (unit, l; `None`: no
/// translation), the CEP in l (m), `base_from_torso`, the yaw error (rad), and the hook's yaw in
/// l (rad; `Some` with `follow_hook_yaw_gain_per_s` > 0: the base turns with the hook instead of
/// holding its yaw); `add_translation` turns the eq. (12) translation (m/s, `base_link`) into the
/// one wanted before the limits (step 2; `|v| v` for eq. (12) alone).
pub fn pull_command(
    direction_l: Option<Vector2<f64>>,
    cep_l_m: &Point3<f64>,
    base_from_torso: &Isometry3<f64>,
    yaw_error_rad: f64,
    hook_yaw_l_rad: Option<f64>,
    add_translation: impl FnOnce(Vector2<f64>) -> Vector2<f64>,
    cfg: &BaseControllerConfig,
) -> (PlanarTwist, PullCommandDetail) {
    let (wz_raw, max_rate) = match hook_yaw_l_rad.filter(|y| y.is_finite() && cfg.follow_hook_yaw_gain_per_s > 0.0) {
        Some(psi) => (cfg.follow_hook_yaw_gain_per_s * psi, cfg.max_follow_yaw_rate_rad_per_s),
        None => (cfg.yaw_hold_gain_per_s * yaw_error_rad, cfg.max_yaw_rate_rad_per_s),
    };
    let wz_target = wz_raw.clamp(-max_rate, max_rate);
    let v_repulsion = direction_l.map_or(Vector2::zeros(), |d| {
        let v = base_from_torso.rotation * Vector3::new(d.x, d.y, 0.0) * cfg.base_speed_m_per_s;
        Vector2::new(v.x, v.y)
    });
    let mut v = add_translation(v_repulsion);
    let speed = v.norm();
    let speed_limited = speed > cfg.max_speed_m_per_s;
    if speed_limited {
        v *= cfg.max_speed_m_per_s / speed;
    }
    let cep_base = base_from_torso * cep_l_m;
    let v_rot_per_rad = if cfg.compensate_rotation { Vector2::new(cep_base.y, -cep_base.x) } else { Vector2::zeros() };
    // The whole twist scaled alike keeps the turn about the CEP (step 4).
    let v_turning = v + v_rot_per_rad * wz_target;
    let k = (cfg.max_speed_m_per_s / v_turning.norm()).min(1.0);
    let wz = wz_target * k;
    let v_rotation = v_rot_per_rad * wz;
    let mut v = v_turning * k;
    let forward_clamped = cfg.forbid_motion_towards_mechanism && v.x > 0.0;
    if forward_clamped {
        v.x = 0.0;
    }
    let twist = PlanarTwist { vx_m_per_s: v.x, vy_m_per_s: v.y, wz_rad_per_s: wz };
    let detail = PullCommandDetail {
        v_repulsion_base_m_per_s: v_repulsion,
        v_rotation_base_m_per_s: v_rotation,
        forward_clamped,
        limited: speed_limited || wz != wz_raw,
    };
    (twist, detail)
}
