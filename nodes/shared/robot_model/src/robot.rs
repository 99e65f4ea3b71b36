//! The robot's kinematic tree from the floor to the hook, in the frames every block shares:
//! the base pose o (`base_link` in `odom`), the torso lift (`base_link -> torso_link`, the
//! paper's frame l) and the arm (`torso_link -> hook_tip`, seven MEKA angles). The one place
//! where the hook tip in `odom` is computed (paper sec. V-B: "forward kinematics and visual
//! odometry"):
//!
//!   p_odom = T_odom_base(o) T_base_torso(torso_lift_joint) FK_torso->hook_tip(q)
//!
//! used by the mechanism kinematics estimator (the hook-tip track), the CEP controller (eq. (3):
//! T_lw from o and the torso height) and the in-process composition. Metres and radians.

use nalgebra::{Isometry3, Point3};

use crate::chain::SerialChain;
use crate::error::{KinematicsError, Result};
use crate::model::{frames, RobotModel};

/// Number of arm joints (J0..J6).
pub const ARM_DOF: usize = 7;
/// Number of torque-controlled arm joints (J0..J4, the impedance law of sec. IV); J5, J6 are
/// position-controlled.
pub const TORQUE_DOF: usize = 5;

/// The torso lift and arm chains of the robot (see the module docs).
#[derive(Debug, Clone)]
pub struct RobotKinematics {
    /// `base_link` -> `torso_link`: one prismatic joint, `torso_lift_joint` (m).
    lift: SerialChain,
    /// `torso_link` -> `hook_tip`: `arm_j0` .. `arm_j6` (rad).
    arm: SerialChain,
}

impl RobotKinematics {
    /// Cuts both chains from `model`; fails unless the lift has exactly one joint and the arm the
    /// seven joints of [`frames::ARM_JOINTS`], in that order.
    pub fn new(model: &RobotModel) -> Result<Self> {
        let lift = model.chain(frames::BASE, frames::TORSO)?;
        if lift.dof() != 1 {
            return Err(KinematicsError::InvalidModel {
                reason: format!("chain base_link -> torso_link has {} movable joints; expected 1", lift.dof()),
            });
        }
        let arm = model.chain(frames::TORSO, frames::HOOK_TIP)?;
        if arm.joint_names() != frames::ARM_JOINTS {
            return Err(KinematicsError::InvalidModel {
                reason: format!("arm chain joints {:?}; expected {:?}", arm.joint_names(), frames::ARM_JOINTS),
            });
        }
        Ok(Self { lift, arm })
    }

    /// The arm chain `torso_link` -> `hook_tip`.
    pub fn arm(&self) -> &SerialChain {
        &self.arm
    }

    /// The torso lift's joint name (`torso_lift_joint`).
    pub fn torso_joint(&self) -> &str {
        &self.lift.joints()[0].name
    }

    /// The arm's joint names in chain order (`arm_j0` .. `arm_j6`).
    pub fn arm_joints(&self) -> Vec<&str> {
        self.arm.joint_names()
    }

    /// `base_from_torso` at torso lift `torso_m` (m).
    pub fn base_from_torso(&self, torso_m: f64) -> Result<Isometry3<f64>> {
        self.lift.fk(&[torso_m])
    }

    /// `odom_from_torso` (the inverse of T_lw's odom part, eq. (3)) for base pose `odom_from_base`
    /// and torso lift `torso_m`.
    pub fn odom_from_torso(&self, odom_from_base: &Isometry3<f64>, torso_m: f64) -> Result<Isometry3<f64>> {
        Ok(odom_from_base * self.base_from_torso(torso_m)?)
    }

    /// The hook tip's position (m) in `odom`: T_odom_base(o) T_base_torso(torso_m) FK(q_arm).
    pub fn hook_tip_in_odom(
        &self,
        odom_from_base: &Isometry3<f64>,
        torso_m: f64,
        q_arm: &[f64],
    ) -> Result<Point3<f64>> {
        let tip_in_torso = Point3::from(self.arm.fk(q_arm)?.translation.vector);
        Ok(self.odom_from_torso(odom_from_base, torso_m)? * tip_in_torso)
    }
}
