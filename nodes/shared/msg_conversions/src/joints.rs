//! sensor_msgs/JointState -> the arm's seven joint angles and the torso lift, by name; and the
//! JointState `mock_hardware` publishes. The rule: joints are read by name in any order (other
//! joints ignored); `position` as long as `name`, `velocity` and `effort` empty or as long; each
//! used joint named exactly once; a used position finite (unused fields and joints are not
//! checked: a NaN velocity does not lose the sample).

use epc_msgs::sensor_msgs::msg::JointState;
use robot_model::{frames, ARM_DOF};

use crate::error::{finite, name_length_mismatch};
use crate::time::{header, TimeNs};
use crate::InputError;

/// The joint values the arm's blocks use, out of one JointState.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ArmJoints {
    /// J0..J6 (rad, MEKA angles).
    pub arm_rad: [f64; ARM_DOF],
    /// `torso_lift_joint` (m).
    pub torso_m: f64,
}

impl ArmJoints {
    /// Reads `arm_j0..6` and `torso_lift_joint` from `msg` (see the module docs for the rule).
    pub fn from_msg(msg: &JointState) -> Result<Self, InputError> {
        let n = msg.name.len();
        if msg.position.len() != n {
            return Err(name_length_mismatch("position", msg.position.len(), n));
        }
        for (field, len) in [("velocity", msg.velocity.len()), ("effort", msg.effort.len())] {
            if len != 0 && len != n {
                return Err(name_length_mismatch(field, len, n));
            }
        }
        let mut arm_rad = [0.0; ARM_DOF];
        for (v, joint) in arm_rad.iter_mut().zip(frames::ARM_JOINTS) {
            *v = position(msg, joint)?;
        }
        Ok(Self { arm_rad, torso_m: position(msg, frames::TORSO_LIFT_JOINT)? })
    }
}

/// The position of `joint` in `msg` (named exactly once, finite).
fn position(msg: &JointState, joint: &str) -> Result<f64, InputError> {
    let mut found = msg.name.iter().enumerate().filter(|(_, name)| name.as_str() == joint);
    let Some((i, _)) = found.next() else {
        return Err(InputError::MissingJoint { joint: joint.into() });
    };
    if found.next().is_some() {
        return Err(InputError::DuplicateJoint { joint: joint.into() });
    }
    finite(|| format!("position[{i}] ({joint})"), msg.position[i])
}

/// The arm's JointState: `arm_j0..6` then `torso_lift_joint`, stamped `stamp_ns` (the torso's
/// velocity and effort are reported as 0).
pub fn joint_state_msg(
    stamp_ns: TimeNs,
    q_rad: &[f64; ARM_DOF],
    qd_rad_per_s: &[f64; ARM_DOF],
    tau_nm: &[f64; ARM_DOF],
    torso_m: f64,
) -> JointState {
    let mut name: Vec<String> = frames::ARM_JOINTS.iter().map(|s| s.to_string()).collect();
    name.push(frames::TORSO_LIFT_JOINT.into());
    let with = |v: &[f64; ARM_DOF], last: f64| v.iter().copied().chain(std::iter::once(last)).collect();
    JointState {
        header: header(stamp_ns, ""),
        name,
        position: with(q_rad, torso_m),
        velocity: with(qd_rad_per_s, 0.0),
        effort: with(tau_nm, 0.0),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
        let s = ArmJoints::from_msg(&state(&names, &pos)).unwrap();
        assert_eq!(s, ArmJoints { torso_m: 0.4, arm_rad: [0.5, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0] });
        let mut m = state(&names, &pos);
        m.velocity = vec![f64::NAN; 9];
        assert!(ArmJoints::from_msg(&m).is_ok(), "velocities are not used");
    }

    #[test]
    fn malformed_joint_states_are_rejected_naming_the_field() {
        let mut names: Vec<&str> = frames::ARM_JOINTS.to_vec();
        names.push("torso_lift_joint");
        let ok = [0.1; 8];
        let reason = |m: &JointState| ArmJoints::from_msg(m).unwrap_err().to_string();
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
    }

    #[test]
    fn the_published_joint_state_reads_back_as_the_same_joints() {
        let q = [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7];
        let m = joint_state_msg(5, &q, &[0.0; 7], &[1.0; 7], 0.42);
        assert_eq!(ArmJoints::from_msg(&m).unwrap(), ArmJoints { arm_rad: q, torso_m: 0.42 });
        assert_eq!((m.velocity.len(), m.effort[7]), (8, 0.0));
    }
}
