//! geometry_msgs poses, points and vectors <-> nalgebra. A pose's orientation must be a unit
//! quaternion: its norm within [`QUATERNION_NORM_TOLERANCE`] of 1 (a normalised quaternion drifts
//! by ~1e-7 after float32 round trips; a zero or garbage quaternion is an error, not a rotation);
//! it is then renormalised.

use epc_msgs::geometry_msgs::msg::{Point, Pose, Quaternion, Vector3 as Vector3Msg};
use nalgebra::{Isometry3, Point3, Quaternion as NaQuaternion, Translation3, UnitQuaternion, Vector3};

use crate::finite::all_finite_at;
use crate::InputError;

/// Largest |norm - 1| of an accepted orientation quaternion.
pub const QUATERNION_NORM_TOLERANCE: f64 = 1e-3;

/// `pose` as an isometry; `field` is the pose's path in its message (for the errors).
pub fn isometry_from_pose(pose: &Pose, field: &str) -> Result<Isometry3<f64>, InputError> {
    all_finite_at(pose, field)?;
    let (p, o) = (&pose.position, &pose.orientation);
    let q = NaQuaternion::new(o.w, o.x, o.y, o.z);
    let norm = q.norm();
    if (norm - 1.0).abs() > QUATERNION_NORM_TOLERANCE {
        return Err(InputError::NotUnitQuaternion { field: format!("{field}.orientation"), norm });
    }
    Ok(Isometry3::from_parts(Translation3::new(p.x, p.y, p.z), UnitQuaternion::from_quaternion(q)))
}

/// An isometry as a pose.
pub fn pose_from_isometry(t: &Isometry3<f64>) -> Pose {
    let q = t.rotation.quaternion();
    Pose {
        position: Point { x: t.translation.x, y: t.translation.y, z: t.translation.z },
        orientation: Quaternion { x: q.i, y: q.j, z: q.k, w: q.w },
    }
}

/// A point as geometry_msgs/Point.
pub fn point_msg(p: &Point3<f64>) -> Point {
    Point { x: p.x, y: p.y, z: p.z }
}

/// A vector as geometry_msgs/Vector3.
pub fn vector_msg(v: &Vector3<f64>) -> Vector3Msg {
    Vector3Msg { x: v.x, y: v.y, z: v.z }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pose(x: f64, q: [f64; 4]) -> Pose {
        Pose { position: Point { x, y: 2.0, z: 0.0 }, orientation: Quaternion { x: q[0], y: q[1], z: q[2], w: q[3] } }
    }

    #[test]
    fn a_pose_round_trips_and_a_bad_one_is_refused_naming_the_field() {
        let s = std::f64::consts::FRAC_1_SQRT_2;
        let t = isometry_from_pose(&pose(1.0, [0.0, 0.0, s, s]), "pose").unwrap();
        let p = t * Point3::new(1.0, 0.0, 0.0);
        assert!((p.coords - Vector3::new(1.0, 3.0, 0.0)).norm() < 1e-12, "yaw 90 deg: {p:?}");
        assert_eq!(pose_from_isometry(&t).position, Point { x: 1.0, y: 2.0, z: 0.0 });
        let e = isometry_from_pose(&pose(f64::NAN, [0.0, 0.0, 0.0, 1.0]), "pose.pose").unwrap_err();
        assert_eq!(e.to_string(), "field `pose.pose.position.x` is NaN (not finite)");
        let e = isometry_from_pose(&pose(0.0, [0.0; 4]), "pose").unwrap_err();
        assert!(e.to_string().contains("not a unit quaternion"), "{e}");
        assert!(isometry_from_pose(&pose(0.0, [0.0, 0.0, 0.0, 1.0005]), "pose").is_ok(), "within 1e-3");
        assert!(
            isometry_from_pose(&pose(0.0, [0.0, 0.0, 0.0, 0.95]), "pose").is_err(),
            "the old 0.9..1.1 rule is gone"
        );
    }
}
