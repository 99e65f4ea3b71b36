//! tf2_msgs/TFMessage: transforms as `/tf` carries them (REP-105: `odom -> base_link` from an
//! odometry). Output only: no node reads `/tf`.

use epc_msgs::geometry_msgs::msg::{Quaternion, Transform, TransformStamped, Vector3 as Vector3Msg};
use epc_msgs::tf2_msgs::msg::TFMessage;
use nalgebra::Isometry3;

use crate::time::{header, TimeNs};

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

/// A TFMessage with one transform.
pub fn tf_message(transform: TransformStamped) -> TFMessage {
    TFMessage { transforms: vec![transform] }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Translation3, UnitQuaternion};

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
