//! tf2_msgs/TFMessage: transforms as `/tf` and `/tf_static` carry them (REP-105: `odom ->
//! base_link` from an odometry, the robot's mounts from mock_hardware).
//!
//! The rule, TransformStamped -> transform ([`transform_from_msg`]): `header.frame_id` and
//! `child_frame_id` non-empty and different; translation finite; rotation finite with its norm
//! within [`crate::QUATERNION_NORM_TOLERANCE`] of 1 (then normalised); the stamp as given (zero
//! allowed: a `/tf_static` transform needs none; a `/tf` one stamped zero fails any age check). `click_ui` reads `/tf` and `/tf_static` this way.

use epc_msgs::geometry_msgs::msg::{Quaternion, Transform, TransformStamped, Vector3 as Vector3Msg};
use epc_msgs::tf2_msgs::msg::TFMessage;
use nalgebra::Isometry3;

use crate::time::{header, TimeNs};
use crate::InputError;

/// The transform `parent -> child` (the pose of `child` in `parent`), stamped `stamp_ns`.
pub fn transform_stamped_msg(
    stamp_ns: TimeNs,
    parent: &str,
    child: &str,
    parent_from_child: &Isometry3<f64>,
) -> TransformStamped {
    let (t, q) = (&parent_from_child.translation, parent_from_child.rotation.quaternion());
    TransformStamped {
        header: header(stamp_ns, parent),
        child_frame_id: child.into(),
        transform: Transform {
            translation: Vector3Msg { x: t.x, y: t.y, z: t.z },
            rotation: Quaternion { x: q.i, y: q.j, z: q.k, w: q.w },
        },
    }
}

/// One transform read by the rule in the module docs.
#[derive(Debug, Clone, PartialEq)]
pub struct StampedTransform {
    /// The parent frame.
    pub parent: String,
    /// The child frame.
    pub child: String,
    /// The child's pose in the parent.
    pub parent_from_child: Isometry3<f64>,
    /// The stamp (ns).
    pub stamp_ns: TimeNs,
}

/// A transform of a TFMessage, by the rule in the module docs.
pub fn transform_from_msg(t: &TransformStamped) -> Result<StampedTransform, InputError> {
    let wrong = |field: &str, got: String, expected: &str| InputError::WrongValue {
        field: field.into(),
        got,
        expected: expected.into(),
    };
    if t.header.frame_id.is_empty() || t.child_frame_id.is_empty() {
        return Err(wrong(
            "header.frame_id, child_frame_id",
            format!("`{}`, `{}`", t.header.frame_id, t.child_frame_id),
            "two frame names",
        ));
    }
    if t.header.frame_id == t.child_frame_id {
        return Err(wrong("child_frame_id", format!("`{}`", t.child_frame_id), "a frame other than header.frame_id"));
    }
    let stamp_ns = crate::time::time_to_ns(&t.header.stamp);
    let (v, q) = (&t.transform.translation, &t.transform.rotation);
    let pose = epc_msgs::geometry_msgs::msg::Pose {
        position: epc_msgs::geometry_msgs::msg::Point { x: v.x, y: v.y, z: v.z },
        orientation: q.clone(),
    };
    let parent_from_child = crate::isometry_from_pose(&pose, "transform")?;
    Ok(StampedTransform {
        parent: t.header.frame_id.clone(),
        child: t.child_frame_id.clone(),
        parent_from_child,
        stamp_ns,
    })
}

/// A TFMessage with one transform.
pub fn tf_message(transform: TransformStamped) -> TFMessage {
    TFMessage { transforms: vec![transform] }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Translation3, UnitQuaternion};

    #[test]
    fn transforms_read_back_and_bad_ones_are_refused_by_field() {
        let pose =
            Isometry3::from_parts(Translation3::new(0.06, 0.0, 0.3), UnitQuaternion::from_euler_angles(0.0, 0.35, 0.0));
        let msg = transform_stamped_msg(42, "torso_link", "front_camera_link", &pose);
        let t = transform_from_msg(&msg).unwrap();
        assert_eq!((t.parent.as_str(), t.child.as_str(), t.stamp_ns), ("torso_link", "front_camera_link", 42));
        assert!((t.parent_from_child.to_homogeneous() - pose.to_homogeneous()).abs().max() < 1e-12);
        let mut m = msg.clone();
        m.child_frame_id = "torso_link".into();
        assert!(transform_from_msg(&m).unwrap_err().to_string().contains("child_frame_id"));
        let mut m = msg.clone();
        m.transform.rotation.w = 3.0;
        assert!(transform_from_msg(&m).is_err());
        let mut m = msg;
        m.transform.translation.x = f64::NAN;
        assert!(transform_from_msg(&m).is_err());
    }

    #[test]
    fn a_transform_carries_the_child_pose_in_the_parent() {
        let pose =
            Isometry3::from_parts(Translation3::new(1.0, -2.0, 0.0), UnitQuaternion::from_euler_angles(0.0, 0.0, 0.5));
        let m = tf_message(transform_stamped_msg(1_500_000_000, "odom", "base_link", &pose));
        let t = &m.transforms[0];
        assert_eq!((t.header.frame_id.as_str(), t.child_frame_id.as_str()), ("odom", "base_link"));
        assert_eq!((t.header.stamp.sec, t.header.stamp.nanosec), (1, 500_000_000));
        assert_eq!((t.transform.translation.x, t.transform.translation.y), (1.0, -2.0));
        assert!((t.transform.rotation.z - 0.25f64.sin()).abs() < 1e-12);
        assert!((t.transform.rotation.w - 0.25f64.cos()).abs() < 1e-12);
    }
}
