//! Message <-> math-type conversions of the `cep_controller` node, in one place (STYLE 5).

use cep_controller_core::{MechanismEstimate, MechanismKind, Wrench};
use epc_msgs::epc_msgs::msg::MechanismKinematics;
use epc_msgs::geometry_msgs::msg::{Point, Pose, Quaternion, Vector3 as Vector3Msg};
use epc_msgs::nav_msgs::msg::Odometry;
use epc_msgs::sensor_msgs::msg::JointState;
use epc_msgs::std_msgs::msg::Header;
use nalgebra::{Isometry3, Point3, Quaternion as NaQuaternion, Translation3, UnitQuaternion, Vector3};
use robot_model::frames;

/// The frame the node expects `odom` and `mechanism/kinematics` in, and publishes `cep` in.
pub const ODOM_FRAME: &str = "odom";

/// ROS time (sec, nanosec) in seconds.
pub fn stamp_s(header: &Header) -> f64 {
    header.stamp.sec as f64 + header.stamp.nanosec as f64 * 1e-9
}

/// Measured arm joints J0..J6 (rad) and torso lift (m) from a JointState, by name (any order;
/// other joints ignored). Err names what is missing.
pub fn arm_from_joint_state(msg: &JointState) -> Result<([f64; 7], f64), String> {
    if msg.name.len() != msg.position.len() {
        return Err(format!("{} names but {} positions", msg.name.len(), msg.position.len()));
    }
    let find = |name: &str| {
        msg.name
            .iter()
            .position(|n| n == name)
            .map(|i| msg.position[i])
            .ok_or_else(|| format!("joint `{name}` missing"))
    };
    let mut q = [0.0; 7];
    for (v, name) in q.iter_mut().zip(frames::ARM_JOINTS) {
        *v = find(name)?;
    }
    Ok((q, find(frames::TORSO_LIFT_JOINT)?))
}

/// Base pose o (`base_link` in `odom`) from an Odometry message.
pub fn base_from_odometry(msg: &Odometry) -> Result<Isometry3<f64>, String> {
    if msg.header.frame_id != ODOM_FRAME {
        return Err(format!("frame_id `{}`: expected `{ODOM_FRAME}`", msg.header.frame_id));
    }
    if !(msg.child_frame_id.is_empty() || msg.child_frame_id == frames::BASE) {
        return Err(format!("child_frame_id `{}`: expected `{}`", msg.child_frame_id, frames::BASE));
    }
    isometry_from_pose(&msg.pose.pose)
}

/// A Pose as an isometry; the quaternion must have a norm near 1 (it is then normalised).
pub fn isometry_from_pose(p: &Pose) -> Result<Isometry3<f64>, String> {
    let q = NaQuaternion::new(p.orientation.w, p.orientation.x, p.orientation.y, p.orientation.z);
    let n = q.norm();
    if !(0.9..=1.1).contains(&n) {
        return Err(format!("orientation quaternion has norm {n:.3}; expected 1"));
    }
    Ok(Isometry3::from_parts(
        Translation3::new(p.position.x, p.position.y, p.position.z),
        UnitQuaternion::from_quaternion(q),
    ))
}

/// An isometry as a Pose.
pub fn pose_from_isometry(t: &Isometry3<f64>) -> Pose {
    let q = t.rotation.quaternion();
    Pose {
        position: Point { x: t.translation.x, y: t.translation.y, z: t.translation.z },
        orientation: Quaternion { x: q.i, y: q.j, z: q.k, w: q.w },
    }
}

/// Wrench on the hook in `ft_sensor_link`.
pub fn wrench_from_msg(frame_id: &str, w: &epc_msgs::geometry_msgs::msg::Wrench) -> Result<Wrench, String> {
    if frame_id != frames::FT_SENSOR {
        return Err(format!("frame_id `{frame_id}`: expected `{}`", frames::FT_SENSOR));
    }
    Ok(Wrench {
        force_n: Vector3::new(w.force.x, w.force.y, w.force.z),
        torque_nm: Vector3::new(w.torque.x, w.torque.y, w.torque.z),
    })
}

/// MechanismKinematics (frame `odom`) as the controller's estimate.
pub fn estimate_from_msg(msg: &MechanismKinematics) -> Result<MechanismEstimate, String> {
    if !(msg.header.frame_id == ODOM_FRAME || msg.header.frame_id.is_empty()) {
        return Err(format!("frame_id `{}`: expected `{ODOM_FRAME}`", msg.header.frame_id));
    }
    let kind = match msg.kind {
        MechanismKinematics::KIND_UNKNOWN => MechanismKind::Unknown,
        MechanismKinematics::KIND_ROTARY => MechanismKind::Rotary,
        MechanismKinematics::KIND_PRISMATIC => MechanismKind::Prismatic,
        k => return Err(format!("kind {k} is not a known kind")),
    };
    let c = &msg.rotation_center;
    let a = &msg.axis;
    Ok(MechanismEstimate {
        stamp_s: stamp_s(&msg.header),
        kind,
        center_odom_m: Point3::new(c.x, c.y, c.z),
        axis_odom: Vector3::new(a.x, a.y, a.z),
        radius_m: msg.radius,
        fit_residual_m: msg.fit_residual,
        num_points: msg.num_points,
        opening: msg.opening,
    })
}

/// The controller's estimate back as MechanismKinematics (frame `odom`); `None` = UNKNOWN.
pub fn estimate_to_msg(e: Option<&MechanismEstimate>) -> MechanismKinematics {
    let mut msg = MechanismKinematics {
        header: Header { stamp: Default::default(), frame_id: ODOM_FRAME.into() },
        kind: MechanismKinematics::KIND_UNKNOWN,
        rotation_center: Point::default(),
        axis: Vector3Msg::default(),
        radius: 0.0,
        fit_residual: 0.0,
        num_points: 0,
        opening: 0.0,
    };
    if let Some(e) = e {
        let s = e.stamp_s.max(0.0);
        msg.header.stamp.sec = s.floor() as i32;
        msg.header.stamp.nanosec = ((s - s.floor()) * 1e9).min(999_999_999.0) as u32;
        msg.kind = match e.kind {
            MechanismKind::Unknown => MechanismKinematics::KIND_UNKNOWN,
            MechanismKind::Rotary => MechanismKinematics::KIND_ROTARY,
            MechanismKind::Prismatic => MechanismKinematics::KIND_PRISMATIC,
        };
        msg.rotation_center = Point { x: e.center_odom_m.x, y: e.center_odom_m.y, z: e.center_odom_m.z };
        msg.axis = Vector3Msg { x: e.axis_odom.x, y: e.axis_odom.y, z: e.axis_odom.z };
        msg.radius = e.radius_m;
        msg.fit_residual = e.fit_residual_m;
        msg.num_points = e.num_points;
        msg.opening = e.opening;
    }
    msg
}
