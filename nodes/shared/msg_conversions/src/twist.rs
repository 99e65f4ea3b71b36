//! geometry_msgs/Twist (`cmd_vel`, REP-103: in `base_link`) <-> the planar base twist (vx, vy in
//! m/s, wz in rad/s). The rule: the three used fields finite; `linear.z`, `angular.x`,
//! `angular.y` are not used by a planar base (ignored, whatever their value). And nav_msgs/Odometry
//! with pose, twist and covariances (what `wheel_odom`, `ground_truth/odom` and the visual
//! odometry publish).

use epc_msgs::geometry_msgs::msg::{PoseWithCovariance, Twist, TwistWithCovariance, Vector3 as Vector3Msg};
use epc_msgs::nav_msgs::msg::Odometry;
use nalgebra::{Isometry3, Vector3};

use crate::error::finite;
use crate::geometry::{pose_from_isometry, vector_msg};
use crate::time::{header, TimeNs};
use crate::InputError;

/// (vx, vy, wz) of a `cmd_vel`.
pub fn planar_twist(msg: &Twist) -> Result<[f64; 3], InputError> {
    Ok([
        finite(|| "linear.x".into(), msg.linear.x)?,
        finite(|| "linear.y".into(), msg.linear.y)?,
        finite(|| "angular.z".into(), msg.angular.z)?,
    ])
}

/// A `cmd_vel` for the planar twist (vx, vy, wz).
pub fn twist_msg(vx_m_per_s: f64, vy_m_per_s: f64, wz_rad_per_s: f64) -> Twist {
    Twist {
        linear: Vector3Msg { x: vx_m_per_s, y: vy_m_per_s, z: 0.0 },
        angular: Vector3Msg { x: 0.0, y: 0.0, z: wz_rad_per_s },
    }
}

/// An odometry sample: the pose of the child frame and its twist in the child frame, with the
/// 6x6 row-major covariances of nav_msgs/Odometry (x, y, z, roll, pitch, yaw).
#[derive(Debug, Clone, PartialEq)]
pub struct OdometrySample {
    /// Pose of the child frame (`base_link`) in the frame (`odom`).
    pub frame_from_child: Isometry3<f64>,
    /// Linear velocity, in the child frame (m/s).
    pub linear_child_m_per_s: Vector3<f64>,
    /// Angular velocity, in the child frame (rad/s).
    pub angular_child_rad_per_s: Vector3<f64>,
    /// Pose covariance.
    pub pose_covariance: [f64; 36],
    /// Twist covariance.
    pub twist_covariance: [f64; 36],
}

impl OdometrySample {
    /// A planar sample: pose x, y, yaw; twist vx, vy, wz; position and yaw standard deviations
    /// on the diagonal (z, roll, pitch get 1e6: not estimated, as planar ROS odometries mark
    /// them), velocity ones likewise.
    pub fn planar(pose: [f64; 3], twist: [f64; 3], pose_std: [f64; 2], twist_std: [f64; 2]) -> Self {
        let [x, y, yaw] = pose;
        let frame_from_child = Isometry3::new(Vector3::new(x, y, 0.0), Vector3::z() * yaw);
        let diagonal = |xy: f64, rot: f64| {
            let mut c = [0.0; 36];
            for (i, v) in [xy * xy, xy * xy, 1e6, 1e6, 1e6, rot * rot].into_iter().enumerate() {
                c[i * 7] = v;
            }
            c
        };
        Self {
            frame_from_child,
            linear_child_m_per_s: Vector3::new(twist[0], twist[1], 0.0),
            angular_child_rad_per_s: Vector3::new(0.0, 0.0, twist[2]),
            pose_covariance: diagonal(pose_std[0], pose_std[1]),
            twist_covariance: diagonal(twist_std[0], twist_std[1]),
        }
    }
}

/// The Odometry of `sample`, `child_frame` in `frame`, stamped `stamp_ns`.
pub fn odometry_sample_msg(stamp_ns: TimeNs, frame: &str, child_frame: &str, sample: &OdometrySample) -> Odometry {
    Odometry {
        header: header(stamp_ns, frame),
        child_frame_id: child_frame.into(),
        pose: PoseWithCovariance {
            pose: pose_from_isometry(&sample.frame_from_child),
            covariance: sample.pose_covariance,
        },
        twist: TwistWithCovariance {
            twist: Twist {
                linear: vector_msg(&sample.linear_child_m_per_s),
                angular: vector_msg(&sample.angular_child_rad_per_s),
            },
            covariance: sample.twist_covariance,
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cmd_vel_gives_the_planar_twist_and_a_nan_is_refused_naming_the_field() {
        let mut m = twist_msg(0.1, -0.2, 0.3);
        m.linear.z = 5.0; // not used by a planar base
        assert_eq!(planar_twist(&m).unwrap(), [0.1, -0.2, 0.3]);
        m.angular.z = f64::NAN;
        assert!(planar_twist(&m).unwrap_err().to_string().contains("angular.z"));
        let m = Twist { linear: Vector3Msg { x: f64::INFINITY, y: 0.0, z: 0.0 }, ..twist_msg(0.0, 0.0, 0.0) };
        assert!(planar_twist(&m).unwrap_err().to_string().contains("linear.x"));
    }

    #[test]
    fn planar_odometry_carries_pose_twist_and_diagonal_covariances() {
        let s = OdometrySample::planar([1.0, 2.0, 0.5], [0.1, 0.2, 0.3], [0.01, 0.02], [0.001, 0.002]);
        let m = odometry_sample_msg(5, "odom", "base_link", &s);
        assert_eq!(m.child_frame_id, "base_link");
        assert!((m.pose.pose.position.y - 2.0).abs() < 1e-12);
        assert!((2.0 * m.pose.pose.orientation.z.atan2(m.pose.pose.orientation.w) - 0.5).abs() < 1e-12);
        assert_eq!(m.twist.twist.angular.z, 0.3);
        assert!((m.pose.covariance[0] - 1e-4).abs() < 1e-15 && (m.pose.covariance[35] - 4e-4).abs() < 1e-15);
        assert_eq!(m.pose.covariance[14], 1e6);
        assert_eq!(m.pose.covariance[1], 0.0);
    }
}
