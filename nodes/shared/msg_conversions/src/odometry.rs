//! nav_msgs/Odometry <-> the base pose o (`base_link` in `odom`, REP-105). The rule:
//! `header.frame_id` and `child_frame_id` exactly the expected frames (an empty child frame is not
//! `base_link`); the pose finite with a unit quaternion ([`crate::isometry_from_pose`]); the twist
//! and the covariances are not used (a NaN covariance does not lose the pose).

use epc_msgs::geometry_msgs::msg::{PoseWithCovariance, TwistWithCovariance};
use epc_msgs::nav_msgs::msg::Odometry;
use nalgebra::Isometry3;

use crate::error::expect_frame;
use crate::geometry::{isometry_from_pose, pose_from_isometry};
use crate::time::{header, TimeNs};
use crate::InputError;

/// `odom_from_base` out of an Odometry in `odom_frame` with child `base_frame`.
pub fn odom_from_base(msg: &Odometry, odom_frame: &str, base_frame: &str) -> Result<Isometry3<f64>, InputError> {
    let pose = isometry_from_pose(&msg.pose.pose, "pose.pose")?;
    expect_frame("header.frame_id", &msg.header.frame_id, odom_frame)?;
    expect_frame("child_frame_id", &msg.child_frame_id, base_frame)?;
    Ok(pose)
}

/// An Odometry of `child_frame` in `frame`, stamped `stamp_ns`, with zero twist and covariances.
pub fn odometry_msg(stamp_ns: TimeNs, frame: &str, child_frame: &str, frame_from_child: &Isometry3<f64>) -> Odometry {
    Odometry {
        header: header(stamp_ns, frame),
        child_frame_id: child_frame.into(),
        pose: PoseWithCovariance { pose: pose_from_isometry(frame_from_child), covariance: [0.0; 36] },
        twist: TwistWithCovariance::default(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Translation3, UnitQuaternion, Vector3};

    fn odometry() -> Odometry {
        let pose =
            Isometry3::from_parts(Translation3::new(1.0, 2.0, 0.0), UnitQuaternion::from_euler_angles(0.0, 0.0, 0.3));
        odometry_msg(1, "odom", "base_link", &pose)
    }

    #[test]
    fn odometry_gives_the_base_pose_and_bad_frames_are_rejected_naming_the_field() {
        let t = odom_from_base(&odometry(), "odom", "base_link").unwrap();
        assert!((t.translation.vector - Vector3::new(1.0, 2.0, 0.0)).norm() < 1e-15);
        let reason = |m: &Odometry| odom_from_base(m, "odom", "base_link").unwrap_err().to_string();
        let mut m = odometry();
        m.header.frame_id = "map".into();
        assert_eq!(reason(&m), "field `header.frame_id` is `map`; expected `odom`");
        let mut m = odometry();
        m.child_frame_id = String::new();
        assert!(reason(&m).contains("child_frame_id"), "an empty child frame is refused too");
        let mut m = odometry();
        m.pose.pose.position.x = f64::NAN;
        assert!(reason(&m).contains("pose.pose.position.x"));
        let mut m = odometry();
        m.pose.covariance[0] = f64::NAN;
        m.twist.twist.linear.x = f64::INFINITY;
        assert!(odom_from_base(&m, "odom", "base_link").is_ok(), "covariance and twist are not used");
    }
}
