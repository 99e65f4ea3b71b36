//! The arm's own messages (epc_msgs) and the goal's hook orientation:
//! - epc_msgs/ArmState (hardware -> impedance, 1 kHz): every float finite -> [`ArmStateSample`];
//! - epc_msgs/ArmCommand (impedance -> hardware): `mode` EFFORT or HOLD, every float finite ->
//!   [`ArmCommandRequest`];
//! - epc_msgs/JointEquilibriumPoint (CEP controller -> impedance, 10 Hz): `position` as long as
//!   `name`, `stiffness_scale` empty or as long, every float finite -> [`JepRequest`] (which names
//!   and values the arm accepts is the impedance core's rule: its joints, its limits);
//! - std_msgs/Float64 on `torso/command` (m): finite;
//! - OpenMechanism's `hook_orientation`: HOOK_UP or HOOK_LEFT.

use epc_msgs::epc_msgs::action::OpenMechanismGoal;
use epc_msgs::epc_msgs::msg::{ArmCommand, ArmState, JointEquilibriumPoint};
use epc_msgs::std_msgs::msg::Float64;
use robot_model::{frames, HookOrientation, ARM_DOF, TORQUE_DOF};

use crate::error::name_length_mismatch;
use crate::finite::all_finite;
use crate::time::{header, TimeNs};
use crate::InputError;

/// One arm state as the impedance law reads it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ArmStateSample {
    /// The hardware step it reports (the command answering it carries the same number).
    pub step: u64,
    /// Joint angles J0..J6 (rad).
    pub position_rad: [f64; ARM_DOF],
    /// Joint velocities J0..J6 (rad/s).
    pub velocity_rad_per_s: [f64; ARM_DOF],
}

impl ArmStateSample {
    /// The sample of `msg`, if every float in it is finite.
    pub fn from_msg(msg: &ArmState) -> Result<Self, InputError> {
        all_finite(msg)?;
        Ok(Self { step: msg.step, position_rad: msg.position, velocity_rad_per_s: msg.velocity })
    }
}

/// The ArmState of one hardware step.
pub fn arm_state_msg(
    stamp_ns: TimeNs,
    step: u64,
    q_rad: &[f64; ARM_DOF],
    qd_rad_per_s: &[f64; ARM_DOF],
    tau_nm: &[f64; ARM_DOF],
    torso_m: f64,
) -> ArmState {
    ArmState {
        header: header(stamp_ns, ""),
        step,
        position: *q_rad,
        velocity: *qd_rad_per_s,
        effort: *tau_nm,
        torso_position: torso_m,
    }
}

/// What an ArmCommand asks the hardware to do.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ArmCommandRequest {
    /// Torques J0..J4 (Nm) and positions J5, J6 (rad).
    Effort {
        /// Torques J0..J4 (Nm).
        effort_nm: [f64; TORQUE_DOF],
        /// Positions J5, J6 (rad).
        position_rad: [f64; 2],
    },
    /// Every motor holds (the safe state).
    Hold,
}

impl ArmCommandRequest {
    /// The request of `msg` (its `step` aside).
    pub fn from_msg(msg: &ArmCommand) -> Result<Self, InputError> {
        all_finite(msg)?;
        match msg.mode {
            ArmCommand::MODE_EFFORT => Ok(Self::Effort { effort_nm: msg.effort, position_rad: msg.position }),
            ArmCommand::MODE_HOLD => Ok(Self::Hold),
            other => Err(InputError::UnknownValue {
                field: "mode".into(),
                value: other.into(),
                expected: "MODE_EFFORT (0), MODE_HOLD (1)".into(),
            }),
        }
    }
}

/// The ArmCommand answering the state of `step`: `Some((efforts, positions))` is MODE_EFFORT,
/// `None` MODE_HOLD.
pub fn arm_command_msg(stamp_ns: TimeNs, step: u64, command: Option<([f64; TORQUE_DOF], [f64; 2])>) -> ArmCommand {
    let (mode, effort, position) = match command {
        Some((e, p)) => (ArmCommand::MODE_EFFORT, e, p),
        None => (ArmCommand::MODE_HOLD, [0.0; TORQUE_DOF], [0.0; 2]),
    };
    ArmCommand { header: header(stamp_ns, ""), step, mode, effort, position }
}

/// A joint equilibrium point as sent: named joints (any order, a subset allowed), their angles
/// (rad) and optional stiffness scales (empty = 1).
#[derive(Debug, Clone, PartialEq)]
pub struct JepRequest {
    /// Joint names.
    pub names: Vec<String>,
    /// Angles (rad), one per name.
    pub positions_rad: Vec<f64>,
    /// Stiffness multipliers, one per name or none.
    pub stiffness_scale: Vec<f64>,
}

impl JepRequest {
    /// The request of `msg` (see the module docs for the rule).
    pub fn from_msg(msg: &JointEquilibriumPoint) -> Result<Self, InputError> {
        all_finite(msg)?;
        let n = msg.name.len();
        if msg.position.len() != n {
            return Err(name_length_mismatch("position", msg.position.len(), n));
        }
        if !(msg.stiffness_scale.is_empty() || msg.stiffness_scale.len() == n) {
            return Err(name_length_mismatch("stiffness_scale", msg.stiffness_scale.len(), n));
        }
        Ok(Self {
            names: msg.name.clone(),
            positions_rad: msg.position.clone(),
            stiffness_scale: msg.stiffness_scale.clone(),
        })
    }
}

/// The JEP of all seven arm joints (`arm_j0..6`, unit stiffness), stamped `stamp_ns`.
pub fn jep_msg(stamp_ns: TimeNs, q_rad: &[f64; ARM_DOF]) -> JointEquilibriumPoint {
    JointEquilibriumPoint {
        header: header(stamp_ns, ""),
        name: frames::ARM_JOINTS.iter().map(|s| s.to_string()).collect(),
        position: q_rad.to_vec(),
        stiffness_scale: vec![],
    }
}

/// The torso lift target (m) of a `torso/command` message (its range is the simulation's rule).
pub fn torso_command_m(msg: &Float64) -> Result<f64, InputError> {
    crate::error::finite(|| "data".into(), msg.data)
}

/// The hook orientation an OpenMechanism goal asks for.
pub fn hook_orientation(goal: &OpenMechanismGoal) -> Result<HookOrientation, InputError> {
    match goal.hook_orientation {
        OpenMechanismGoal::HOOK_UP => Ok(HookOrientation::Up),
        OpenMechanismGoal::HOOK_LEFT => Ok(HookOrientation::Left),
        other => Err(InputError::UnknownValue {
            field: "hook_orientation".into(),
            value: other.into(),
            expected: "HOOK_UP (0), HOOK_LEFT (1)".into(),
        }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_jep_needs_one_position_per_name_and_finite_values() {
        let mut m = jep_msg(0, &[0.1; 7]);
        assert_eq!(JepRequest::from_msg(&m).unwrap().names.len(), 7);
        m.position.pop();
        assert_eq!(
            JepRequest::from_msg(&m).unwrap_err().to_string(),
            "field `position` has 6 values but `name` has 7 (lengths must match)"
        );
        let mut m = jep_msg(0, &[0.1; 7]);
        m.stiffness_scale = vec![1.0; 3];
        assert!(JepRequest::from_msg(&m).unwrap_err().to_string().contains("stiffness_scale"));
        let mut m = jep_msg(0, &[0.1; 7]);
        m.position[2] = f64::NAN;
        assert_eq!(JepRequest::from_msg(&m).unwrap_err().to_string(), "field `position[2]` is NaN (not finite)");
    }

    #[test]
    fn commands_are_effort_or_hold_and_anything_else_is_refused() {
        let c = arm_command_msg(1, 9, Some(([1.0; 5], [0.2, 0.3])));
        assert_eq!(
            ArmCommandRequest::from_msg(&c).unwrap(),
            ArmCommandRequest::Effort { effort_nm: [1.0; 5], position_rad: [0.2, 0.3] }
        );
        assert_eq!(ArmCommandRequest::from_msg(&arm_command_msg(1, 9, None)).unwrap(), ArmCommandRequest::Hold);
        let mut c = arm_command_msg(1, 9, None);
        c.mode = 5;
        assert!(ArmCommandRequest::from_msg(&c).unwrap_err().to_string().contains("mode"));
        let mut c = arm_command_msg(1, 9, Some(([1.0; 5], [0.0; 2])));
        c.effort[2] = f64::NAN;
        assert!(ArmCommandRequest::from_msg(&c).unwrap_err().to_string().contains("effort[2]"));
    }

    #[test]
    fn hook_orientations_are_up_or_left() {
        let goal = |h| OpenMechanismGoal { hook_orientation: h, ..Default::default() };
        assert_eq!(hook_orientation(&goal(0)).unwrap(), HookOrientation::Up);
        assert_eq!(hook_orientation(&goal(1)).unwrap(), HookOrientation::Left);
        assert!(hook_orientation(&goal(7)).unwrap_err().to_string().contains("hook_orientation` = 7"));
    }
}
