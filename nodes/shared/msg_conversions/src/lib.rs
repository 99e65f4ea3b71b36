//! `msg_conversions`: every conversion between a ROS 2 message and the math types of the cores,
//! in one place (STYLE rule 5), with one rule per message type and one typed error:
//!
//! | message | into | rule (a violation is an [`InputError`] naming the field) |
//! |---|---|---|
//! | sensor_msgs/JointState | [`ArmJoints`] (J0..J6 rad, torso m) | joints by name in any order, others ignored; `position` as long as `name`, `velocity`/`effort` empty or as long; each used joint exactly once; used positions finite |
//! | nav_msgs/Odometry | `odom_from_base` | `header.frame_id` and `child_frame_id` exactly the expected frames; pose finite; orientation a unit quaternion within [`QUATERNION_NORM_TOLERANCE`] (renormalised); twist and covariances unused |
//! | geometry_msgs/WrenchStamped | [`robot_model::Wrench`] | `header.frame_id` = `ft_sensor_link`; force and torque finite |
//! | epc_msgs/MechanismKinematics | [`robot_model::MechanismEstimate`] | `header.frame_id` = the expected frame; `kind` a known constant; numbers finite |
//! | epc_msgs/JointEquilibriumPoint | [`JepRequest`] | `position` as long as `name`, `stiffness_scale` empty or as long; every float finite (names and limits: `arm_impedance_core`) |
//! | epc_msgs/ArmState | [`ArmStateSample`] | every float finite |
//! | epc_msgs/ArmCommand | [`ArmCommandRequest`] | `mode` EFFORT or HOLD; every float finite |
//! | std_msgs/Float64 (`torso/command`) | m | finite |
//! | geometry_msgs/Twist (`cmd_vel`) | `planar_twist` (vx, vy, wz) | `linear.x`, `linear.y`, `angular.z` finite; the other three unused by a planar base |
//! | epc_msgs/CartesianEquilibriumPoint (`cep`) | [`CepSample`] (pose, [`CepMode`], hook orientation) | `header.frame_id` = the expected frame (`odom`); pose finite, unit quaternion; `mode` a known constant; in a pull mode the finger (pose z) up (HOOK_UP) or within 45 deg of horizontal (HOOK_LEFT), not down |
//! | epc_msgs/MoveBase goal (`~/move_to`) | [`MoveBaseTarget`] | `target.header.frame_id` = the expected frame (`odom`); pose finite, unit quaternion, roll and pitch within 0.1 rad; tolerances finite and >= 0 (0 = default) |
//! | OpenMechanism goal's `hook_orientation` | [`robot_model::HookOrientation`] | HOOK_UP or HOOK_LEFT |
//! | sensor_msgs/Image (`floor_camera/image_raw`) | [`ImageView`] (borrowed pixels) | `encoding` `mono8`; `width` x `height` those of camera_info; `step` >= `width`; `data` exactly `step * height` bytes |
//! | sensor_msgs/CameraInfo | [`PinholeIntrinsics`] | `header.frame_id` the optical frame; size > 0; K finite, [fx 0 cx; 0 fy cy; 0 0 1], fx, fy > 0; D empty or zero; no binning, no ROI |
//!
//! and the other way for what the nodes publish. Nodes report a rejection through
//! `epc_ros::guard::InputGuard` and keep their last good value.

// Product code: no bare unwrap() (an error carries its context); tests may unwrap.
#![cfg_attr(not(test), warn(clippy::unwrap_used))]

mod arm;
mod base;
mod cloud;
mod error;
mod finite;
mod geometry;
mod image;
mod joints;
mod mechanism;
mod odometry;
mod tf;
pub mod time;
mod twist;
mod wrench;

pub use arm::{
    arm_command_msg, arm_state_msg, hook_orientation, jep_msg, torso_command_m, ArmCommandRequest, ArmStateSample,
    JepRequest,
};
pub use base::{
    base_controller_state_msg, cep_sample, hook_orientation_of_finger, move_base_feedback, move_base_result,
    move_base_target, CepMode, CepSample, MoveBaseTarget, MAX_GOAL_TILT_RAD,
};
pub use cloud::{point_cloud2_xyz_msg, xyz_points, XyzPoints};
pub use error::{check_range, InputError};
pub use finite::{all_finite, first_non_finite};
pub use geometry::{isometry_from_pose, point_msg, pose_from_isometry, vector_msg, QUATERNION_NORM_TOLERANCE};
pub use image::{
    camera_info_msg, image_view, mono8_image, mono8_image_msg, pinhole_intrinsics, rgb8_image_msg, ImageView,
    PinholeIntrinsics, MONO8, RGB8,
};
pub use joints::{joint_state_msg, ArmJoints};
pub use mechanism::{mechanism_estimate, mechanism_kinematics_msg};
pub use odometry::{odom_from_base, odometry_msg};
pub use tf::{tf_message, transform_from_msg, transform_stamped_msg, StampedTransform};
pub use twist::{odometry_sample_msg, planar_twist, twist_msg, OdometrySample};
pub use wrench::{wrench_from_msg, wrench_msg};
