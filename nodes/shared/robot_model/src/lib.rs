//! `robot_model`: the robot model and its kinematics, shared by every block (no ROS, no DDS), after
//! A. Jain and C. C. Kemp, "Pulling Open Doors and Drawers: Coordinating an Omni-directional Base
//! and a Compliant Arm with Equilibrium Point Control", ICRA 2010.
//!
//! - [`model`]: the URDF (`urdf/epc_robot.urdf`) as a tree of links and joints, frame names.
//! - [`chain`]: serial chains between any two frames; forward kinematics, geometric Jacobian,
//!   gravity torques g(q) for the impedance law of sec. IV.
//! - [`robot`]: [`RobotKinematics`], the torso lift and arm chains, and the one computation of
//!   the hook tip in `odom` (paper sec. V-B).
//! - [`hook`]: the two hook orientations (Up, Left) as target rotations in the torso frame.
//! - [`mechanism`]: [`MechanismKind`], rotary or prismatic (sec. V-B).
//! - [`wrench`]: [`Wrench`], the F/T sensor's force and torque on the hook; [`WrenchWindow`],
//!   its mean over a controller tick.
//! - [`ik`]: TRAC-IK-style damped least squares with random restarts (eq. 4).
//! - [`workspace`]: the planar workspace on a 1 cm grid per height and hook orientation, its
//!   boundary (used by the base controller, eqs. 9-12) and the area-maximising torso height
//!   (sec. VIII-A, Fig. 7), cached as JSON.
//!
//! Robot kinematics source: the Healthcare Robotics Lab's released code for the robot "Cody"
//! (gt-ros-pkg/hrl, `hrl_cody_arms/cody_arm_kinematics.py`): a KDL chain from the torso frame
//! RotY (0,-0.18493,0), RotX (0,-0.03175,0), RotZ (0.00635,0,-0.27795), RotY (0,0,-0.27853),
//! RotZ, RotY, RotX (0,0,-0.12818) with MEKA angle = -KDL angle. The URDF folds that sign into
//! the joint axes (-y, -x, -z, -y, -z, -y, -x) so URDF joint values are MEKA angles and the
//! released joint limits apply unchanged. The 0.12818 m end-effector length is the hook
//! (0.0715) plus the wrist linkage (0.0135) and the F/T sensor (0.04318), as in that code.

// Product code: no bare unwrap() (an error carries its context); tests may unwrap.
#![cfg_attr(not(test), warn(clippy::unwrap_used))]
#![warn(missing_docs)]

pub mod chain;
pub mod error;
pub mod hook;
pub mod ik;
pub mod mechanism;
pub mod model;
pub mod robot;
pub mod workspace;
pub mod wrench;

pub use chain::{ChainJoint, SerialChain};
pub use error::{KinematicsError, Result};
pub use hook::HookOrientation;
pub use ik::{IkBudget, IkConfig, IkError, IkMode, IkSolution, IkSolver, IkTolerance};
pub use mechanism::{MechanismEstimate, MechanismKind};
pub use model::{frames, JointKind, RobotModel, EPC_ROBOT_URDF};
pub use robot::{RobotKinematics, ARM_DOF, TORQUE_DOF};
pub use wrench::{Wrench, WrenchWindow};

/// Gravity in a z-up frame (m/s^2).
pub const GRAVITY_Z_UP_M_PER_S2: nalgebra::Vector3<f64> = nalgebra::Vector3::new(0.0, 0.0, -9.81);

/// The arm chain `torso_link` -> `hook_tip` (7 joints, MEKA angles) of the repository's URDF.
pub fn epc_arm_chain(model: &RobotModel) -> Result<SerialChain> {
    model.chain(frames::TORSO, frames::HOOK_TIP)
}
