//! The approach's goal (paper sec. III: "the robot drives up using visual odometry and aligns
//! parallel to the surface"; sec. IX: each trial ends its approach at one of four target
//! positions, "varied by 20 cm parallel to the surface and 10 cm normal to it", target 2 putting
//! the handle in the middle of the arm's workspace): from the handle point and the surface's
//! normal (both in `odom`, the normal from the plane fit to the laser cloud around the handle,
//! pointing towards the robot), the `base_link` pose in `odom` (for `base_controller`'s
//! `~/move_to`) and the torso lift that put the handle at the target position in the torso frame.
//!
//! Frames: `odom` z up; the base faces the surface (its x axis = minus the horizontal part of the
//! normal), so it stands parallel to it. The target positions are handle positions in the torso
//! frame l: target 2 = [`TARGET_2_HANDLE_IN_TORSO_M`] at the best torso height of our Fig. 7; the
//! paper does not list the four, so ours (documented choice) are target 2 moved 10 cm along the
//! surface either way (targets 1 and 3: 20 cm of parallel variation) and 10 cm along the normal
//! towards the robot (target 4), [`TARGET_OFFSETS_M`].
//!
//! Target 2 is (0.50, -0.20) m, not the hooked start's (0.56, -0.27) of
//! `mock_hardware_core::TargetPosition::TARGET_2` (the pull tables' start, where the hook
//! already holds the handle): the hooking must also reach its start 8 cm beside the handle and
//! 10 cm out, and press into the surface 4.5 cm behind the bar. Measured with `evaluation`
//! (`plots`): at x = 0.56 the IK of the hooking's CEP failed in 35 of 40 trials (the arm's reach
//! with the hook's orientation ends near x = 0.59 in l); at x = 0.50, y = -0.27, target 3 (the
//! handle at y = -0.37, a left hook's start 8 cm further right) reached 5 of 10; the y of the
//! arm's shoulder line, -0.20, balances the two sides. A target 4 10 cm away from the robot
//! (x = 0.60) has the same reach problem, so ours lies 10 cm towards it.

use nalgebra::{Isometry3, Point3, Translation3, Unit, UnitQuaternion, Vector3};

use crate::error::CepError;

/// The handle in the torso frame at target position 2 (x forward, y left, z up; m).
pub const TARGET_2_HANDLE_IN_TORSO_M: [f64; 3] = [0.50, -0.20, -0.16];

/// The four target positions as offsets of the handle from target 2, in the torso frame:
/// (along x = normal to the surface, positive away from the robot; along y = parallel to it) (m).
pub const TARGET_OFFSETS_M: [[f64; 2]; 4] = [[0.0, 0.10], [0.0, 0.0], [0.0, -0.10], [-0.10, 0.0]];

/// Where the approach ends.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ApproachGoal {
    /// `base_link` in `odom` (its yaw faces the surface).
    pub odom_from_base: Isometry3<f64>,
    /// The torso lift (m) that puts the handle at the target height in the torso frame.
    pub torso_m: f64,
    /// The handle in the torso frame there (m).
    pub handle_in_torso_m: Vector3<f64>,
}

/// The goal for target position `target` (1..=4) given the handle (odom), the surface normal
/// (odom, towards the robot), `base_from_torso_at_zero` (the torso frame in `base_link` with the
/// lift at 0: the lift moves it along base z) and the lift's limits.
pub fn approach_goal(
    handle_odom: &Point3<f64>,
    normal_odom: &Unit<Vector3<f64>>,
    target: usize,
    base_from_torso_at_zero: &Isometry3<f64>,
    lift_limits_m: (f64, f64),
) -> Result<ApproachGoal, CepError> {
    let bad = |field: &str, reason: String| CepError::InvalidGoal { reason: format!("approach {field}: {reason}") };
    if !(1..=4).contains(&target) {
        return Err(bad("target", format!("{target}: the target positions are 1 to 4")));
    }
    if !handle_odom.iter().chain(normal_odom.iter()).all(|v| v.is_finite()) {
        return Err(bad("input", "a non-finite handle point or normal".into()));
    }
    let horizontal = Vector3::new(normal_odom.x, normal_odom.y, 0.0);
    if horizontal.norm() < 0.5 {
        return Err(bad(
            "normal",
            format!(
                "{:?} is {:.0} deg from vertical: not a door or drawer front",
                normal_odom.as_ref(),
                horizontal.norm().asin().to_degrees()
            ),
        ));
    }
    let facing = -horizontal / horizontal.norm(); // the base's x: into the surface
    let yaw = facing.y.atan2(facing.x);
    let rotation = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw);
    let [dx, dy] = TARGET_OFFSETS_M[target - 1];
    let [hx, hy, hz] = TARGET_2_HANDLE_IN_TORSO_M;
    let handle_in_torso = Vector3::new(hx + dx, hy + dy, hz);
    // The torso frame is the base's rotated only about z (the lift is prismatic along base z).
    let t0 = base_from_torso_at_zero.translation.vector;
    let handle_in_base_xy = Vector3::new(t0.x + handle_in_torso.x, t0.y + handle_in_torso.y, 0.0);
    let base_xy = Vector3::new(handle_odom.x, handle_odom.y, 0.0) - rotation * handle_in_base_xy;
    // Torso height: handle z (odom, the floor at z = 0 under the base) = t0.z + lift + hz.
    let torso_m = handle_odom.z - t0.z - handle_in_torso.z;
    let (lo, hi) = lift_limits_m;
    if torso_m < lo || torso_m > hi {
        return Err(bad(
            "height",
            format!("a handle at {:.2} m needs the torso lift at {torso_m:.3} m, outside [{lo}, {hi}]", handle_odom.z),
        ));
    }
    Ok(ApproachGoal {
        odom_from_base: Isometry3::from_parts(Translation3::from(base_xy), rotation),
        torso_m,
        handle_in_torso_m: handle_in_torso,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn torso0() -> Isometry3<f64> {
        Isometry3::translation(0.02, 0.0, 0.9)
    }

    #[test]
    fn the_handle_lands_at_each_target_with_the_base_facing_the_surface() {
        // A door front facing -x... rotated: its normal points towards (-cos 30, -sin 30).
        let n = Unit::new_normalize(Vector3::new(-(30f64.to_radians().cos()), -(30f64.to_radians().sin()), 0.0));
        let handle = Point3::new(2.0, 1.0, 0.95);
        for target in 1..=4 {
            let g = approach_goal(&handle, &n, target, &torso0(), (0.0, 0.8)).unwrap();
            let yaw = g.odom_from_base.rotation.euler_angles().2;
            assert!((yaw - 30f64.to_radians()).abs() < 1e-12, "faces the surface: {yaw}");
            // The handle in the torso frame at the goal, through the base pose and the lift.
            let odom_from_torso = g.odom_from_base * Isometry3::translation(0.0, 0.0, g.torso_m) * torso0();
            let h = odom_from_torso.inverse() * handle;
            assert!((h.coords - g.handle_in_torso_m).norm() < 1e-9, "target {target}: {h:?}");
            let [dx, dy] = TARGET_OFFSETS_M[target - 1];
            let [hx, hy, hz] = TARGET_2_HANDLE_IN_TORSO_M;
            let expect = Vector3::new(hx + dx, hy + dy, hz);
            assert!((h.coords - expect).norm() < 1e-9);
        }
        let g2 = approach_goal(&handle, &n, 2, &torso0(), (0.0, 0.8)).unwrap();
        assert!((g2.torso_m - (0.95 - 0.9 + 0.16)).abs() < 1e-12);
    }

    #[test]
    fn unusable_inputs_are_refused_with_the_reason() {
        let n = Vector3::x_axis();
        let h = Point3::new(1.0, 0.0, 0.9);
        let e = approach_goal(&h, &n, 5, &torso0(), (0.0, 0.8)).unwrap_err().to_string();
        assert!(e.contains("1 to 4"), "{e}");
        let up = Vector3::z_axis();
        assert!(approach_goal(&h, &up, 2, &torso0(), (0.0, 0.8)).unwrap_err().to_string().contains("vertical"));
        let low = Point3::new(1.0, 0.0, 0.2);
        assert!(approach_goal(&low, &n, 2, &torso0(), (0.0, 0.8)).unwrap_err().to_string().contains("outside"));
        let nan = Point3::new(f64::NAN, 0.0, 0.9);
        assert!(approach_goal(&nan, &n, 2, &torso0(), (0.0, 0.8)).is_err());
    }
}
