//! Messages <-> math types, in one place (STYLE.md rule 5): joint values out of
//! sensor_msgs/JointState (by name, any order), the base pose out of nav_msgs/Odometry, and the
//! estimate into epc_msgs/MechanismKinematics. Every rejection names the field.

use epc_msgs::epc_msgs::msg::MechanismKinematics;
use epc_msgs::geometry_msgs::msg::{Point, Vector3 as Vector3Msg};
use epc_msgs::nav_msgs::msg::Odometry;
use epc_msgs::sensor_msgs::msg::JointState;
use epc_msgs::std_msgs::msg::Header;
use epc_ros::clock::{ns_to_time, time_to_ns};
use epc_ros::guard::{first_non_finite, InputError};
use kinematics_estimator_core::{Estimate, Kind};
use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion, Vector3};

use crate::track::Track;

/// A quaternion whose norm is further than this from 1 is rejected (a normalised one drifts by
/// ~1e-7 after float32 round trips; a zero or garbage quaternion is an error, not a rotation).
pub const QUATERNION_NORM_TOLERANCE: f64 = 1e-3;

/// The joint values the hook tip needs, out of one JointState.
#[derive(Debug, Clone, PartialEq)]
pub struct JointSample {
    /// [m] Torso lift.
    pub torso_m: f64,
    /// [rad] Arm joints in chain order.
    pub arm_rad: Vec<f64>,
}

fn malformed(topic: &str, reason: String) -> InputError {
    InputError::Malformed { topic: topic.into(), reason }
}

/// Reads `arm_joints` and `torso_joint` by name from `msg` (names in any order, other joints
/// ignored). Rejected: `position` (or a non-empty `velocity` / `effort`) not as long as `name`,
/// a joint named twice or missing, a non-finite position of a joint used. Non-finite values of
/// joints not used, and velocities and efforts (not used), do not reject the sample.
pub fn joint_sample(
    topic: &str,
    msg: &JointState,
    arm_joints: &[&str],
    torso_joint: &str,
) -> Result<JointSample, InputError> {
    let n = msg.name.len();
    if msg.position.len() != n {
        return Err(malformed(topic, format!("field `position` has {} values but `name` has {n}", msg.position.len())));
    }
    for (field, len) in [("velocity", msg.velocity.len()), ("effort", msg.effort.len())] {
        if len != 0 && len != n {
            return Err(malformed(
                topic,
                format!("field `{field}` has {len} values but `name` has {n} (must be 0 or {n})"),
            ));
        }
    }
    let value = |joint: &str| -> Result<f64, InputError> {
        let mut found = msg.name.iter().enumerate().filter(|(_, name)| name.as_str() == joint);
        let Some((i, _)) = found.next() else {
            return Err(malformed(topic, format!("joint `{joint}` is missing from field `name`")));
        };
        if found.next().is_some() {
            return Err(malformed(topic, format!("joint `{joint}` appears more than once in field `name`")));
        }
        let v = msg.position[i];
        if !v.is_finite() {
            return Err(InputError::NonFinite {
                topic: topic.into(),
                field: format!("position[{i}] ({joint})"),
                value: v,
            });
        }
        Ok(v)
    };
    let arm_rad = arm_joints.iter().map(|j| value(j)).collect::<Result<Vec<_>, _>>()?;
    Ok(JointSample { torso_m: value(torso_joint)?, arm_rad })
}

/// `odom_from_base` out of an Odometry whose `header.frame_id` is `odom_frame` and
/// `child_frame_id` is `base_frame`. The orientation must be a unit quaternion (within
/// [`QUATERNION_NORM_TOLERANCE`]; it is renormalised). Twist and covariances are not used.
pub fn odom_from_base(
    topic: &str,
    msg: &Odometry,
    odom_frame: &str,
    base_frame: &str,
) -> Result<Isometry3<f64>, InputError> {
    if let Some((field, value)) = first_non_finite(&msg.pose.pose) {
        return Err(InputError::NonFinite { topic: topic.into(), field: format!("pose.pose.{field}"), value });
    }
    if msg.header.frame_id != odom_frame {
        return Err(malformed(
            topic,
            format!("field `header.frame_id` is `{}`; expected `{odom_frame}`", msg.header.frame_id),
        ));
    }
    if msg.child_frame_id != base_frame {
        return Err(malformed(
            topic,
            format!("field `child_frame_id` is `{}`; expected `{base_frame}`", msg.child_frame_id),
        ));
    }
    let (p, o) = (&msg.pose.pose.position, &msg.pose.pose.orientation);
    let q = Quaternion::new(o.w, o.x, o.y, o.z);
    let norm = q.norm();
    if (norm - 1.0).abs() > QUATERNION_NORM_TOLERANCE {
        return Err(malformed(topic, format!("field `pose.pose.orientation` has norm {norm}: not a unit quaternion")));
    }
    Ok(Isometry3::from_parts(Translation3::new(p.x, p.y, p.z), UnitQuaternion::from_quaternion(q)))
}

/// The header stamp in ns, or None when it is zero (not stamped).
pub fn stamp_ns(header: &Header) -> Option<i64> {
    let ns = time_to_ns(&header.stamp);
    (ns != 0).then_some(ns)
}

/// The MechanismKinematics for `track`, fitted as `estimate` (None: UNKNOWN whatever the fit,
/// e.g. an input is missing or stale, or the hook has not travelled `min_publish_travel_m`).
///
/// - header: `frame_id` = `frame_id` (odom); stamp = the newest sample's, else `now_ns`.
/// - ROTARY: `rotation_center` = the fitted centre at the track's mean height; `axis` = +-z,
///   right-handed with the sense of opening; `radius`; `opening` = angle swept from the first
///   point about the centre [rad, >= 0].
/// - PRISMATIC: `rotation_center` = the first point; `axis` = unit direction of motion (first
///   towards last point); `radius` 0; `opening` = distance along the axis [m].
/// - UNKNOWN: `rotation_center` = the first point (zero without points); `axis`, `radius`,
///   `opening` zero.
///
/// "The first point" is the first fitted point (the mean of the first bin of samples) at the
/// first sample's height. `fit_residual` is the library's RMS residual of the chosen model (of
/// the line for an UNKNOWN fit, 0 without a fit); `num_points` = fitted points in the track.
pub fn kinematics_msg(track: &Track, estimate: Option<&Estimate>, frame_id: &str, now_ns: i64) -> MechanismKinematics {
    let stamp = ns_to_time(track.newest_stamp_ns.unwrap_or(now_ns));
    let header = Header { stamp, frame_id: frame_id.into() };
    let first = match (track.points_xy_m.first(), track.first_m) {
        (Some(xy), Some(p)) => Point { x: xy.x, y: xy.y, z: p.z },
        _ => Point { x: 0.0, y: 0.0, z: 0.0 },
    };
    let zero = Vector3Msg { x: 0.0, y: 0.0, z: 0.0 };
    let vec = |v: &Vector3<f64>| Vector3Msg { x: v.x, y: v.y, z: v.z };
    let mut msg = MechanismKinematics {
        header,
        kind: MechanismKinematics::KIND_UNKNOWN,
        rotation_center: first,
        axis: zero,
        radius: 0.0,
        fit_residual: 0.0,
        num_points: track.points_xy_m.len().min(u32::MAX as usize) as u32,
        opening: 0.0,
    };
    let Some(e) = estimate else {
        return msg;
    };
    msg.fit_residual = if e.rms_residual_m.is_finite() { e.rms_residual_m } else { 0.0 };
    match e.kind {
        Kind::Unknown => {}
        Kind::Rotary => {
            msg.kind = MechanismKinematics::KIND_ROTARY;
            msg.rotation_center = Point { x: e.center_m.x, y: e.center_m.y, z: track.mean_z_m };
            msg.axis = vec(&e.axis);
            msg.radius = e.radius_m;
            msg.opening = e.opening;
        }
        Kind::Prismatic => {
            msg.kind = MechanismKinematics::KIND_PRISMATIC;
            msg.axis = vec(&e.axis);
            msg.opening = e.opening;
        }
    }
    msg
}

#[cfg(test)]
mod tests {
    use super::*;
    use epc_msgs::geometry_msgs::msg::{Pose, PoseWithCovariance, Quaternion as QuaternionMsg};
    use kinematics_estimator_core::{estimate, EstimatorConfig};
    use nalgebra::Vector2;

    const ARM: [&str; 7] = ["arm_j0", "arm_j1", "arm_j2", "arm_j3", "arm_j4", "arm_j5", "arm_j6"];
    const TOPIC: &str = "/joint_states";

    fn state(names: &[&str], positions: &[f64]) -> JointState {
        JointState {
            name: names.iter().map(|s| s.to_string()).collect(),
            position: positions.to_vec(),
            ..Default::default()
        }
    }

    #[test]
    fn joints_are_read_by_name_in_any_order_and_others_ignored() {
        let names = ["torso_lift_joint", "arm_j6", "other", "arm_j5", "arm_j4", "arm_j3", "arm_j2", "arm_j1", "arm_j0"];
        let pos = [0.4, 6.0, f64::NAN, 5.0, 4.0, 3.0, 2.0, 1.0, 0.5];
        let s = joint_sample(TOPIC, &state(&names, &pos), &ARM, "torso_lift_joint").unwrap();
        assert_eq!(s, JointSample { torso_m: 0.4, arm_rad: vec![0.5, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0] });
    }

    #[test]
    fn malformed_joint_states_are_rejected_naming_the_field() {
        let mut names: Vec<&str> = ARM.to_vec();
        names.push("torso_lift_joint");
        let ok = [0.1; 8];
        let reason = |m: &JointState| joint_sample(TOPIC, m, &ARM, "torso_lift_joint").unwrap_err().to_string();
        assert!(reason(&state(&names, &ok[..7])).contains("field `position` has 7 values but `name` has 8"));
        let mut m = state(&names, &ok);
        m.velocity = vec![0.0; 3];
        assert!(reason(&m).contains("field `velocity` has 3 values"));
        assert!(reason(&state(&names[..7], &ok[..7])).contains("joint `torso_lift_joint` is missing"));
        let mut twice = names.clone();
        twice[1] = "arm_j0";
        assert!(reason(&state(&twice, &ok)).contains("joint `arm_j0` appears more than once"));
        let mut bad = ok;
        bad[3] = f64::NAN;
        let r = reason(&state(&names, &bad));
        assert!(r.contains("position[3] (arm_j3)") && r.contains("not finite"), "{r}");
        assert!(r.starts_with(TOPIC), "{r}");
    }

    fn odometry(x: f64, q: [f64; 4]) -> Odometry {
        let mut m = Odometry { child_frame_id: "base_link".into(), ..Default::default() };
        m.header.frame_id = "odom".into();
        m.pose = PoseWithCovariance {
            pose: Pose {
                position: Point { x, y: 2.0, z: 0.0 },
                orientation: QuaternionMsg { x: q[0], y: q[1], z: q[2], w: q[3] },
            },
            covariance: [0.0; 36],
        };
        m
    }

    #[test]
    fn odometry_gives_the_base_pose_and_bad_ones_are_rejected_naming_the_field() {
        let s = std::f64::consts::FRAC_1_SQRT_2;
        let t = odom_from_base("odom", &odometry(1.0, [0.0, 0.0, s, s]), "odom", "base_link").unwrap();
        let p = t * nalgebra::Point3::new(1.0, 0.0, 0.0);
        assert!((p.coords - Vector3::new(1.0, 3.0, 0.0)).norm() < 1e-12, "yaw 90 deg: {p:?}");
        let reason = |m: &Odometry| odom_from_base("odom", m, "odom", "base_link").unwrap_err().to_string();
        assert!(reason(&odometry(f64::NAN, [0.0, 0.0, 0.0, 1.0])).contains("pose.pose.position.x"));
        assert!(reason(&odometry(0.0, [0.0, 0.0, 0.0, 0.0])).contains("not a unit quaternion"));
        let mut m = odometry(0.0, [0.0, 0.0, 0.0, 1.0]);
        m.header.frame_id = "map".into();
        assert!(reason(&m).contains("header.frame_id"));
        let mut m = odometry(0.0, [0.0, 0.0, 0.0, 1.0]);
        m.child_frame_id = "torso_link".into();
        assert!(reason(&m).contains("child_frame_id"));
        // A non-finite covariance is not used: accepted.
        let mut m = odometry(0.0, [0.0, 0.0, 0.0, 1.0]);
        m.pose.covariance[0] = f64::NAN;
        assert!(odom_from_base("odom", &m, "odom", "base_link").is_ok());
    }

    fn track(points: Vec<Vector2<f64>>, z: f64) -> Track {
        Track {
            first_m: points.first().map(|p| Vector3::new(p.x, p.y, z)),
            travel_m: points.iter().map(|p| (p - points[0]).norm()).fold(0.0, f64::max),
            points_xy_m: points,
            mean_z_m: z,
            newest_stamp_ns: Some(12_500_000_000),
            samples: 0,
        }
    }

    fn arc(center: Vector2<f64>, r: f64, a0: f64, a1: f64, n: usize) -> Vec<Vector2<f64>> {
        (0..n)
            .map(|i| {
                let a = a0 + (a1 - a0) * i as f64 / (n - 1) as f64;
                center + r * Vector2::new(a.cos(), a.sin())
            })
            .collect()
    }

    #[test]
    fn rotary_message_has_the_centre_at_mean_height_and_the_axis_with_the_opening() {
        let c = Vector2::new(0.6, 0.5);
        for (a1, axis_z) in [(-1.0, -1.0), (1.0, 1.0)] {
            let t = track(arc(c, 0.5, 0.0, a1, 300), 0.95);
            let e = estimate(&t.points_xy_m, &EstimatorConfig::default());
            let m = kinematics_msg(&t, Some(&e), "odom", 1);
            assert_eq!(m.kind, MechanismKinematics::KIND_ROTARY);
            assert_eq!(
                (m.header.frame_id.as_str(), m.header.stamp.sec, m.header.stamp.nanosec),
                ("odom", 12, 500_000_000)
            );
            assert!(
                (m.rotation_center.x - c.x).abs() < 1e-6
                    && (m.rotation_center.y - c.y).abs() < 1e-6
                    && m.rotation_center.z == 0.95
            );
            assert_eq!((m.axis.x, m.axis.y, m.axis.z), (0.0, 0.0, axis_z));
            assert!((m.radius - 0.5).abs() < 1e-6 && (m.opening - 1.0).abs() < 1e-6 && m.fit_residual < 1e-6);
            assert_eq!(m.num_points, 300);
        }
    }

    #[test]
    fn prismatic_message_has_the_first_point_and_the_direction_of_motion() {
        let d = Vector2::new(-0.8, 0.6);
        let pts: Vec<_> = (0..150).map(|i| Vector2::new(0.7, -0.2) + d * (0.3 * i as f64 / 149.0)).collect();
        let t = track(pts, 0.9);
        let e = estimate(&t.points_xy_m, &EstimatorConfig::default());
        let m = kinematics_msg(&t, Some(&e), "odom", 1);
        assert_eq!(m.kind, MechanismKinematics::KIND_PRISMATIC);
        assert_eq!((m.rotation_center.x, m.rotation_center.y, m.rotation_center.z), (0.7, -0.2, 0.9));
        assert!((m.axis.x - d.x).abs() < 1e-9 && (m.axis.y - d.y).abs() < 1e-9 && m.axis.z == 0.0);
        assert!((m.opening - 0.3).abs() < 1e-9 && m.radius == 0.0);
    }

    #[test]
    fn unknown_and_forced_unknown_messages_carry_only_the_first_point_and_the_count() {
        let t = track(arc(Vector2::new(0.6, 0.5), 0.5, 0.0, 1.0, 300), 0.95);
        let m = kinematics_msg(&t, None, "odom", 7);
        assert_eq!(m.kind, MechanismKinematics::KIND_UNKNOWN);
        assert_eq!(
            (m.rotation_center.x, m.rotation_center.y, m.rotation_center.z),
            (t.points_xy_m[0].x, t.points_xy_m[0].y, 0.95)
        );
        assert_eq!((m.axis.x, m.axis.y, m.axis.z, m.radius, m.opening, m.fit_residual), (0.0, 0.0, 0.0, 0.0, 0.0, 0.0));
        assert_eq!(m.num_points, 300);
        let empty = Track {
            points_xy_m: vec![],
            mean_z_m: 0.0,
            first_m: None,
            travel_m: 0.0,
            newest_stamp_ns: None,
            samples: 0,
        };
        let e = estimate(&empty.points_xy_m, &EstimatorConfig::default());
        let m = kinematics_msg(&empty, Some(&e), "odom", 3_000_000_001);
        assert_eq!((m.kind, m.num_points, m.header.stamp.sec, m.header.stamp.nanosec), (0, 0, 3, 1));
        assert_eq!((m.rotation_center.x, m.rotation_center.y, m.rotation_center.z), (0.0, 0.0, 0.0));
    }
}
