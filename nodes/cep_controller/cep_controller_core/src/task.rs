//! The task frame (v_tan, v_rad) of eqs. (5), (6) and the two CEP increments m and h, as free
//! functions in frame w (see the crate docs for the sign rules).

use nalgebra::{Point3, Vector3};
use robot_model::HookOrientation;

use crate::config::CepConfig;

/// Which evidence the task frame came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TaskFrameSource {
    /// No usable estimate: pull straight towards the robot (v_tan = -x_w).
    Straight,
    /// A rotary estimate (centre and axis).
    Rotary,
    /// A prismatic estimate (direction of motion).
    Prismatic,
}

/// Tangential and radial unit vectors in frame w (both horizontal).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TaskFrame {
    /// Unit direction of opening motion (eq. (5)).
    pub v_tan_w: Vector3<f64>,
    /// Unit radial direction (eq. (6)); `None` = no radial regulation (h = 0).
    pub v_rad_w: Option<Vector3<f64>>,
    /// Where the frame came from.
    pub source: TaskFrameSource,
}

/// The estimate's geometry, already expressed in frame w.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum EstimateGeometryW {
    /// Hinge centre and axis (unit, sign = right-handed with the sense of opening).
    Rotary {
        /// Centre of rotation in w (m).
        center_w: Point3<f64>,
        /// Axis in w.
        axis_w: Vector3<f64>,
    },
    /// Direction of motion in w.
    Prismatic {
        /// Unit direction of motion.
        direction_w: Vector3<f64>,
    },
}

fn horizontal_unit(v: &Vector3<f64>, min_norm: f64) -> Option<Vector3<f64>> {
    let h = Vector3::new(v.x, v.y, 0.0);
    let n = h.norm();
    (n.is_finite() && n >= min_norm).then(|| h / n)
}

/// Flip `v` so that it agrees with `reference` (v . reference >= 0).
fn along(v: Vector3<f64>, reference: &Vector3<f64>) -> Vector3<f64> {
    if v.dot(reference) < 0.0 {
        -v
    } else {
        v
    }
}

/// The task frame at the hook tip `p_w` (see the crate docs, "Task frame"):
/// - rotary: v_rad = horizontal unit vector from the hook tip towards the centre (for a Left
///   hook whose finger points towards the centre: away from it, see the crate docs); v_tan =
///   axis x (p - c) normalised when the axis is vertical enough (|axis.z| >= 0.5), else the
///   perpendicular of v_rad that continues `prev_tan_w` (which starts as -x_w);
/// - prismatic: v_tan = the horizontal direction of motion, signed to continue `prev_tan_w`;
/// - none (or degenerate geometry): v_tan = -x_w;
/// - without a rotary estimate, v_rad for [`HookOrientation::Left`] is minus the horizontal
///   finger direction (`finger_w`), made perpendicular to v_tan; for [`HookOrientation::Up`]
///   there is none (h = 0).
pub fn task_frame(
    geometry: Option<&EstimateGeometryW>,
    p_w: &Point3<f64>,
    prev_tan_w: &Vector3<f64>,
    hook: HookOrientation,
    finger_w: &Vector3<f64>,
) -> TaskFrame {
    let straight = -Vector3::x();
    match geometry {
        Some(EstimateGeometryW::Rotary { center_w, axis_w }) => {
            if let Some(outward) = horizontal_unit(&(p_w - center_w), 1e-3) {
                // The hook keeps the handle by pressing it away from the hinge (the paper),
                // except a Left hook whose finger points towards the hinge: its shank can only
                // press the handle towards the finger side, i.e. towards the hinge, which the
                // hinge takes. v_rad is the direction the handle pushes the hook (F_rad = +5 N).
                let v_rad = match hook {
                    HookOrientation::Left if finger_w.x * outward.x + finger_w.y * outward.y < 0.0 => outward,
                    _ => -outward,
                };
                let v_tan = if axis_w.z.abs() >= 0.5 {
                    (Vector3::z() * axis_w.z.signum()).cross(&outward)
                } else {
                    along(Vector3::z().cross(&outward), prev_tan_w)
                };
                return TaskFrame { v_tan_w: v_tan, v_rad_w: Some(v_rad), source: TaskFrameSource::Rotary };
            }
        }
        Some(EstimateGeometryW::Prismatic { direction_w }) => {
            if let Some(d) = horizontal_unit(direction_w, 0.5) {
                return task_frame_along(along(d, prev_tan_w), hook, finger_w, TaskFrameSource::Prismatic);
            }
        }
        None => {}
    }
    task_frame_along(straight, hook, finger_w, TaskFrameSource::Straight)
}

/// The task frame of a given tangent `v_tan` (unit, horizontal) without a rotary estimate: v_rad
/// as [`task_frame`] gives it for a straight or prismatic frame.
pub fn task_frame_along(
    v_tan: Vector3<f64>,
    hook: HookOrientation,
    finger_w: &Vector3<f64>,
    source: TaskFrameSource,
) -> TaskFrame {
    TaskFrame { v_tan_w: v_tan, v_rad_w: finger_radial(hook, finger_w, &v_tan), source }
}

/// v_rad without a rotary estimate: hook Left: -(horizontal finger direction), made
/// perpendicular to `v_tan` (the hook presses the handle towards its finger side, so the handle
/// pushes the hook along v_rad); hook Up: none.
fn finger_radial(hook: HookOrientation, finger_w: &Vector3<f64>, v_tan: &Vector3<f64>) -> Option<Vector3<f64>> {
    match hook {
        HookOrientation::Up => None,
        HookOrientation::Left => {
            let f = Vector3::new(finger_w.x, finger_w.y, 0.0);
            let perp = -(f - v_tan * f.dot(v_tan));
            let n = perp.norm();
            (n >= 0.5).then(|| perp / n)
        }
    }
}

/// m of eq. (5): `step_m` along v_tan.
pub fn tangential_step(frame: &TaskFrame, cfg: &CepConfig) -> Vector3<f64> {
    frame.v_tan_w * cfg.step_m
}

/// The signed length of h along v_rad, eq. (6) with the released code's asymmetric gains:
/// k (F_rad - F_target), k = `radial_gain_push_m_per_n` when positive, `..slack..` when
/// negative, capped at `max_radial_step_m`.
pub fn radial_step_length_m(f_rad_n: f64, cfg: &CepConfig) -> f64 {
    let e = f_rad_n - cfg.radial_force_target_n;
    let k = if e > 0.0 { cfg.radial_gain_push_m_per_n } else { cfg.radial_gain_slack_m_per_n };
    (k * e).clamp(-cfg.max_radial_step_m, cfg.max_radial_step_m)
}

/// h of eq. (6) (zero when the frame has no radial direction).
pub fn radial_step(frame: &TaskFrame, f_rad_n: f64, cfg: &CepConfig) -> Vector3<f64> {
    match frame.v_rad_w {
        Some(v) => v * radial_step_length_m(f_rad_n, cfg),
        None => Vector3::zeros(),
    }
}

/// The CEP's vertical step of the lift (hook UP only; our extension, see
/// [`CepConfig::lift_force_target_n`]): `lift_gain_m_per_n` x (target - the upward force the
/// hook presses the bar with), capped at `max_radial_step_m`; `force_w_z_n` is the z of the
/// force on the hook in w (the bar pressing down on it: negative). 0 for hook LEFT or a target
/// of 0.
pub fn lift_step_m(hook: HookOrientation, force_w_z_n: f64, cfg: &CepConfig) -> f64 {
    if hook != HookOrientation::Up || cfg.lift_force_target_n <= 0.0 {
        return 0.0;
    }
    let error_n = cfg.lift_force_target_n - (-force_w_z_n);
    (cfg.lift_gain_m_per_n * error_n).clamp(-cfg.max_radial_step_m, cfg.max_radial_step_m)
}

/// Yaw (about z_w, from x_w) that points the hook's approach axis along -v_tan.
pub fn approach_yaw_rad(frame: &TaskFrame) -> f64 {
    (-frame.v_tan_w.y).atan2(-frame.v_tan_w.x)
}

/// Wrap an angle into (-pi, pi].
pub fn wrap_angle(a: f64) -> f64 {
    let t = a.rem_euclid(std::f64::consts::TAU);
    if t > std::f64::consts::PI {
        t - std::f64::consts::TAU
    } else {
        t
    }
}

/// F_th of eq. (7): `max_force_n` until t_mv, then min(|F(t_mv)| + margin, max).
pub fn force_threshold_n(force_at_t_mv_n: Option<f64>, cfg: &CepConfig) -> f64 {
    match force_at_t_mv_n {
        None => cfg.max_force_n,
        Some(f) => (f + cfg.force_margin_n).min(cfg.max_force_n),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rotary(center_y: f64) -> EstimateGeometryW {
        EstimateGeometryW::Rotary {
            center_w: Point3::new(0.0, center_y, 0.0),
            axis_w: Vector3::z() * -center_y.signum(),
        }
    }

    #[test]
    fn a_left_hook_presses_towards_its_finger_on_either_door() {
        let p = Point3::origin();
        let prev = -Vector3::x();
        let left_finger = Vector3::y();
        // Hinge on the right (centre at -y): the finger (left) points away from it: v_rad inward.
        let f = task_frame(Some(&rotary(-0.4)), &p, &prev, HookOrientation::Left, &left_finger);
        assert!((f.v_rad_w.unwrap() - (-Vector3::y())).norm() < 1e-9, "{:?}", f.v_rad_w);
        // Hinge on the left (centre at +y): the finger points at it: v_rad outward (-y), so the
        // F_rad = +5 N set point has the hook pressing the handle towards the hinge.
        let f = task_frame(Some(&rotary(0.4)), &p, &prev, HookOrientation::Left, &left_finger);
        assert!((f.v_rad_w.unwrap() - (-Vector3::y())).norm() < 1e-9, "{:?}", f.v_rad_w);
        // Hook Up: always inward (the paper's rule).
        let f = task_frame(Some(&rotary(0.4)), &p, &prev, HookOrientation::Up, &Vector3::z());
        assert!((f.v_rad_w.unwrap() - Vector3::y()).norm() < 1e-9, "{:?}", f.v_rad_w);
    }
}
