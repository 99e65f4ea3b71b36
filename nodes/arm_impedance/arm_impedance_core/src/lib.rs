//! `arm_impedance_core`: the arm's virtual visco-elastic joint springs with gravity compensation,
//! paper section IV ("Arm impedance"):
//!
//! ```text
//! tau_i = -g_i(q) - s_i Kp_i (q_i - q_eq_i) - Kd_i qdot_i      for J0..J4 (torque through the SEAs)
//! J5, J6: position targets q_eq_5, q_eq_6 (stiff position control)
//! ```
//!
//! with g(q) the joint torques due to gravity from the URDF (`robot_model`, so `-g`
//! compensates), Kp = diag(20, 50, 15, 25, 2.5) Nm/rad (the paper's values; the released code
//! used 20 for J2), s_i an optional per-joint stiffness scale from the JEP, and Kd chosen for
//! critical damping of each joint about the nominal pulling posture:
//! `Kd_i = 2 zeta sqrt(Kp_i M_ii(q_nom))`, zeta = 1, M the joint-space inertia of the arm at
//! q_nom = [-1.7, 29.6, -9.6, 113.2, 29.8, -13.8, 19.8] deg (hook up at (0.38, -0.26, -0.16) m
//! in the torso frame, mid-workspace), giving Kd = [4.21, 6.03, 2.49, 3.33, 0.074] Nms/rad. A
//! critically damped spring settles onto each new JEP (every 0.1 s from the CEP controller)
//! without overshoot; the closed-loop joint frequencies (1.5-11 Hz) stay below the SEA torque
//! bandwidth, so the damping torque is delivered.
//!
//! Units: rad, rad/s, Nm, Nm/rad, Nms/rad. Joint order: arm_j0 .. arm_j6. Frames: g(q) is
//! computed in `torso_link` with gravity (0, 0, -9.81) (the torso is upright on a level base).
//!
//! Safety (the controller never panics on input): a JEP with a non-finite value, unknown joint
//! or bad stiffness scale is rejected and the previous JEP kept; the JEP input policy of [`jep`]
//! applies (beyond a joint limit by more than a small margin: rejected; within it: clamped and
//! reported; the applied JEP slew-limited); with no JEP yet the controller holds the current
//! position with gravity compensation; efforts are saturated at the torque limits.

// Product code: no bare unwrap() (an error carries its context); tests may unwrap.
#![cfg_attr(not(test), warn(clippy::unwrap_used))]

pub mod jep;

use robot_model::frames::ARM_JOINTS;
use robot_model::{RobotModel, SerialChain, GRAVITY_Z_UP_M_PER_S2, TORQUE_DOF};
use serde::Deserialize;

pub use jep::{JepPolicy, JepSlew};

/// Torque-controlled joints J0..J4.
const IMPEDANCE_JOINTS: usize = TORQUE_DOF;

/// The paper's joint stiffness, J0..J4 (Nm/rad).
pub const PAPER_STIFFNESS_NM_PER_RAD: [f64; 5] = [20.0, 50.0, 15.0, 25.0, 2.5];
/// Nominal pulling posture used to choose the damping (rad).
pub const NOMINAL_POSTURE_DEG: [f64; 7] = [-1.7, 29.6, -9.6, 113.2, 29.8, -13.8, 19.8];
/// Damping ratio of the default damping.
pub const DEFAULT_DAMPING_RATIO: f64 = 1.0;
/// Default damping, J0..J4 (Nms/rad): 2 zeta sqrt(Kp M_ii(q_nom)), see the module docs.
pub const DEFAULT_DAMPING_NMS_PER_RAD: [f64; 5] = [4.21, 6.03, 2.49, 3.33, 0.074];
/// Default torque limits, J0..J4 (Nm): the URDF effort limits.
pub const DEFAULT_TORQUE_LIMIT_NM: [f64; 5] = [40.0, 40.0, 20.0, 20.0, 5.0];

/// What the controller refused, with the values involved.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ImpedanceError {
    #[error("{field}[{joint}] = {value}: {reason}")]
    BadGain { field: &'static str, joint: usize, value: f64, reason: &'static str },
    #[error("JEP policy: {field} = {value} must be finite and > 0 (the margin >= 0)")]
    BadPolicy { field: &'static str, value: f64 },
    #[error("JEP {joint}: {value} is not finite")]
    NonFinite { joint: String, value: f64 },
    #[error(
        "JEP {joint}: {value:.4} rad is beyond the joint limits [{lower:.4}, {upper:.4}] rad by more than {margin} rad"
    )]
    BeyondLimit { joint: String, value: f64, lower: f64, upper: f64, margin: f64 },
    #[error("JEP: unknown joint `{name}` (expected {expected:?})")]
    UnknownJoint { name: String, expected: &'static [&'static str] },
    #[error("JEP: {names} names but {positions} positions")]
    LengthMismatch { names: usize, positions: usize },
    #[error("JEP: stiffness_scale has {got} entries; expected 0 or one per named joint ({expected})")]
    ScaleLength { got: usize, expected: usize },
    #[error("JEP: stiffness_scale of {joint} = {value} is outside [0, 2]")]
    BadScale { joint: String, value: f64 },
    #[error("kinematics: {0}")]
    Kinematics(#[from] robot_model::KinematicsError),
}

/// Gains and limits of J0..J4.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ImpedanceGains {
    /// Kp (Nm/rad), >= 0. Default: the paper's [20, 50, 15, 25, 2.5].
    pub stiffness_nm_per_rad: [f64; 5],
    /// Kd (Nms/rad), >= 0. Default: critical damping at the nominal posture.
    pub damping_nms_per_rad: [f64; 5],
    /// |tau| limit (Nm), > 0. Default: the URDF effort limits [40, 40, 20, 20, 5].
    pub torque_limit_nm: [f64; 5],
}

impl Default for ImpedanceGains {
    fn default() -> Self {
        Self {
            stiffness_nm_per_rad: PAPER_STIFFNESS_NM_PER_RAD,
            damping_nms_per_rad: DEFAULT_DAMPING_NMS_PER_RAD,
            torque_limit_nm: DEFAULT_TORQUE_LIMIT_NM,
        }
    }
}

impl ImpedanceGains {
    /// Every value finite; stiffness in [0, 500], damping in [0, 50], limits in (0, 200].
    pub fn validate(&self) -> Result<(), ImpedanceError> {
        let check = |field: &'static str, values: &[f64; 5], lo: f64, hi: f64, strict: bool| {
            for (joint, &value) in values.iter().enumerate() {
                let ok = value.is_finite() && value <= hi && if strict { value > lo } else { value >= lo };
                if !ok {
                    return Err(ImpedanceError::BadGain { field, joint, value, reason: "out of range or not finite" });
                }
            }
            Ok(())
        };
        check("stiffness_nm_per_rad", &self.stiffness_nm_per_rad, 0.0, 500.0, false)?;
        check("damping_nms_per_rad", &self.damping_nms_per_rad, 0.0, 50.0, false)?;
        check("torque_limit_nm", &self.torque_limit_nm, 0.0, 200.0, true)
    }
}

/// Kd_i = 2 zeta sqrt(Kp_i M_ii(q)) for J0..J4 of `arm` (torso_link -> hook_tip).
pub fn critical_damping(
    arm: &SerialChain,
    q: &[f64; 7],
    stiffness: &[f64; 5],
    zeta: f64,
) -> Result<[f64; 5], ImpedanceError> {
    let m = arm.mass_matrix(q)?;
    Ok(std::array::from_fn(|i| 2.0 * zeta * (stiffness[i] * m[(i, i)]).sqrt()))
}

/// A validated joint equilibrium point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointEquilibrium {
    /// q_eq (rad), J0..J6, within the joint limits.
    pub position_rad: [f64; 7],
    /// Stiffness multipliers for J0..J4, in [0, 2].
    pub stiffness_scale: [f64; 5],
}

/// What `set_jep` did.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct JepReport {
    /// (joint index, requested, applied) for each joint clamped to its limits (it was within the
    /// policy's margin of them).
    pub clamped: Vec<(usize, f64, f64)>,
}

/// The command for the hardware: efforts J0..J4, positions J5, J6.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImpedanceCommand {
    /// Torques J0..J4 (Nm), saturated at the torque limits.
    pub effort_nm: [f64; 5],
    /// Positions J5, J6 (rad): the applied JEP's.
    pub position_rad: [f64; 2],
    /// Which efforts hit their torque limit.
    pub saturated: [bool; 5],
    /// The gravity torques g(q) used (Nm), for logging.
    pub gravity_nm: [f64; 5],
}

/// The impedance controller of J0..J4 plus the J5/J6 position pass-through.
#[derive(Debug, Clone)]
pub struct ImpedanceController {
    arm: SerialChain,
    gains: ImpedanceGains,
    policy: JepPolicy,
    lower: [f64; 7],
    upper: [f64; 7],
    /// The requested JEP.
    jep: Option<JointEquilibrium>,
    /// The applied JEP chasing it (the policy's slew limit).
    slew: JepSlew,
}

impl ImpedanceController {
    /// `model` must contain the arm chain `torso_link` -> `hook_tip` with joints arm_j0..arm_j6;
    /// the JEP policy is [`JepPolicy::default`].
    pub fn new(model: &RobotModel, gains: ImpedanceGains) -> Result<Self, ImpedanceError> {
        Self::with_policy(model, gains, JepPolicy::default())
    }

    /// As [`ImpedanceController::new`], with the JEP input policy `policy`.
    pub fn with_policy(model: &RobotModel, gains: ImpedanceGains, policy: JepPolicy) -> Result<Self, ImpedanceError> {
        gains.validate()?;
        policy.validate()?;
        let arm = robot_model::epc_arm_chain(model)?;
        let names = arm.joint_names();
        if names != ARM_JOINTS {
            return Err(ImpedanceError::UnknownJoint { name: names.join(","), expected: &ARM_JOINTS });
        }
        let lower: [f64; 7] = std::array::from_fn(|i| arm.lower_limits()[i]);
        let upper: [f64; 7] = std::array::from_fn(|i| arm.upper_limits()[i]);
        Ok(Self { arm, gains, policy, lower, upper, jep: None, slew: JepSlew::new(&policy) })
    }

    /// Replace the JEP policy (validated first; on error the old one stays).
    pub fn set_policy(&mut self, policy: JepPolicy) -> Result<(), ImpedanceError> {
        policy.validate()?;
        self.policy = policy;
        Ok(())
    }

    pub fn arm(&self) -> &SerialChain {
        &self.arm
    }

    pub fn gains(&self) -> &ImpedanceGains {
        &self.gains
    }

    /// Replace the gains (validated first; on error the old gains stay).
    pub fn set_gains(&mut self, gains: ImpedanceGains) -> Result<(), ImpedanceError> {
        gains.validate()?;
        self.gains = gains;
        Ok(())
    }

    /// The requested JEP.
    pub fn jep(&self) -> Option<&JointEquilibrium> {
        self.jep.as_ref()
    }

    /// The applied JEP (rad): the requested one within the policy's slew limit (after the first
    /// command).
    pub fn applied_jep(&self) -> Option<&[f64; 7]> {
        self.slew.applied()
    }

    /// Control periods in which the slew limit held some joint back.
    pub fn slew_limited_periods(&self) -> u64 {
        self.slew.limited_periods()
    }

    /// Forget the JEP: the next `command` holds the position it is given.
    pub fn clear_jep(&mut self) {
        self.jep = None;
        self.slew.reset(&self.policy);
    }

    /// Set the JEP from named joints (any order, a subset allowed: unnamed joints keep the
    /// previous JEP, or the current position `q_now` if there is none). Rejects non-finite values,
    /// unknown joints, mismatched lengths and scales outside [0, 2]; then [`Self::set_jep`].
    pub fn set_jep_named(
        &mut self,
        names: &[String],
        positions: &[f64],
        stiffness_scale: &[f64],
        q_now: &[f64; 7],
    ) -> Result<JepReport, ImpedanceError> {
        if names.len() != positions.len() {
            return Err(ImpedanceError::LengthMismatch { names: names.len(), positions: positions.len() });
        }
        if !(stiffness_scale.is_empty() || stiffness_scale.len() == names.len()) {
            return Err(ImpedanceError::ScaleLength { got: stiffness_scale.len(), expected: names.len() });
        }
        let mut next = self.jep.unwrap_or(JointEquilibrium { position_rad: *q_now, stiffness_scale: [1.0; 5] });
        for (k, name) in names.iter().enumerate() {
            let i = ARM_JOINTS
                .iter()
                .position(|j| j == name)
                .ok_or_else(|| ImpedanceError::UnknownJoint { name: name.clone(), expected: &ARM_JOINTS })?;
            if !positions[k].is_finite() {
                return Err(ImpedanceError::NonFinite { joint: name.clone(), value: positions[k] });
            }
            next.position_rad[i] = positions[k];
            if let Some(&s) = stiffness_scale.get(k) {
                if !(0.0..=2.0).contains(&s) {
                    return Err(ImpedanceError::BadScale { joint: name.clone(), value: s });
                }
                if i < IMPEDANCE_JOINTS {
                    next.stiffness_scale[i] = s;
                }
            }
        }
        self.set_jep(next)
    }

    /// Set the JEP (all joints). Non-finite values and stiffness scales outside [0, 2] are
    /// rejected; an angle beyond its joint limit by more than the policy's margin is rejected,
    /// within the margin clamped and reported. A rejected JEP changes nothing.
    pub fn set_jep(&mut self, mut jep: JointEquilibrium) -> Result<JepReport, ImpedanceError> {
        for (i, &v) in jep.position_rad.iter().enumerate() {
            if !v.is_finite() {
                return Err(ImpedanceError::NonFinite { joint: ARM_JOINTS[i].into(), value: v });
            }
        }
        for (i, &s) in jep.stiffness_scale.iter().enumerate() {
            if !(0.0..=2.0).contains(&s) {
                return Err(ImpedanceError::BadScale { joint: ARM_JOINTS[i].into(), value: s });
            }
        }
        let margin = self.policy.limit_margin_rad;
        let mut report = JepReport::default();
        for (i, joint) in ARM_JOINTS.iter().enumerate() {
            let v = jep.position_rad[i];
            let (lower, upper) = (self.lower[i], self.upper[i]);
            if v < lower - margin || v > upper + margin {
                return Err(ImpedanceError::BeyondLimit { joint: (*joint).into(), value: v, lower, upper, margin });
            }
            let c = v.clamp(lower, upper);
            if c != v {
                report.clamped.push((i, v, c));
                jep.position_rad[i] = c;
            }
        }
        self.jep = Some(jep);
        Ok(report)
    }

    /// One control step (one control period) from the measured joint state. With no JEP yet, the
    /// current position becomes the JEP (hold with gravity compensation). The applied JEP moves
    /// towards the requested one within the policy's slew limit. Non-finite state -> `None` (the
    /// caller sends its safe command instead).
    pub fn command(&mut self, q: &[f64; 7], qd: &[f64; 7]) -> Option<ImpedanceCommand> {
        if q.iter().chain(qd).any(|v| !v.is_finite()) {
            return None;
        }
        let jep = *self.jep.get_or_insert(JointEquilibrium { position_rad: *q, stiffness_scale: [1.0; 5] });
        let q_eq = self.slew.step(&jep.position_rad, q, &self.policy);
        let g = self.arm.gravity_torques(q, &GRAVITY_Z_UP_M_PER_S2).ok()?;
        let mut cmd = ImpedanceCommand {
            effort_nm: [0.0; 5],
            position_rad: [q_eq[5], q_eq[6]],
            saturated: [false; 5],
            gravity_nm: [0.0; 5],
        };
        for i in 0..IMPEDANCE_JOINTS {
            let kp = self.gains.stiffness_nm_per_rad[i] * jep.stiffness_scale[i];
            let tau = -g[i] - kp * (q[i] - q_eq[i]) - self.gains.damping_nms_per_rad[i] * qd[i];
            let limit = self.gains.torque_limit_nm[i];
            cmd.effort_nm[i] = tau.clamp(-limit, limit);
            cmd.saturated[i] = tau.abs() > limit;
            cmd.gravity_nm[i] = g[i];
        }
        Some(cmd)
    }
}
