//! The hook tip in `odom` from the joint values and the base pose (issue 4 contract, "The hook
//! tip in odom"):
//!
//!   p_odom = T_odom_base(o) * T_base_torso(torso_lift_joint) * FK_torso->hook_tip(q)
//!
//! with T_base_torso from the URDF chain `base_link` -> `torso_link` (one prismatic joint,
//! `torso_lift_joint`, metres) and FK from the arm chain `torso_link` -> `hook_tip`
//! (`robot_model::epc_arm_chain`, seven MEKA angles in radians). This is the x_ee and o of the
//! paper's estimator (sec. V-B): forward kinematics plus the base pose. Pure: no ROS.

use anyhow::Context as _;
use nalgebra::{Isometry3, Point3, Vector3};
use robot_model::{epc_arm_chain, frames, RobotModel, SerialChain};

/// The two chains the hook tip needs, and their joint names.
#[derive(Debug, Clone)]
pub struct HookTipModel {
    /// `base_link` -> `torso_link` (one joint).
    torso: SerialChain,
    /// `torso_link` -> `hook_tip` (seven joints).
    arm: SerialChain,
}

impl HookTipModel {
    /// Cuts both chains from `model`; fails if the torso chain does not have exactly one joint.
    pub fn new(model: &RobotModel) -> anyhow::Result<Self> {
        let torso = model.chain(frames::BASE, frames::TORSO).context("chain base_link -> torso_link")?;
        anyhow::ensure!(
            torso.dof() == 1,
            "chain base_link -> torso_link has {} movable joints; expected 1 (the torso lift)",
            torso.dof()
        );
        let arm = epc_arm_chain(model).context("chain torso_link -> hook_tip")?;
        Ok(Self { torso, arm })
    }

    /// The torso lift's joint name (`torso_lift_joint` in the repository's URDF).
    pub fn torso_joint(&self) -> &str {
        &self.torso.joints()[0].name
    }

    /// The arm's joint names, in chain order (`arm_j0` .. `arm_j6`).
    pub fn arm_joints(&self) -> Vec<&str> {
        self.arm.joint_names()
    }

    /// `base_from_hook_tip` for torso lift `torso_m` [m] and arm angles `q_rad` (chain order).
    pub fn base_from_hook_tip(&self, torso_m: f64, q_rad: &[f64]) -> anyhow::Result<Isometry3<f64>> {
        let base_from_torso = self.torso.fk(&[torso_m]).context("torso lift FK")?;
        let torso_from_tip = self.arm.fk(q_rad).context("arm FK")?;
        Ok(base_from_torso * torso_from_tip)
    }

    /// The hook tip's position [m] in `odom`, given `odom_from_base` (the base pose o).
    pub fn hook_tip_in_odom(
        &self,
        odom_from_base: &Isometry3<f64>,
        torso_m: f64,
        q_rad: &[f64],
    ) -> anyhow::Result<Vector3<f64>> {
        let base_from_tip = self.base_from_hook_tip(torso_m, q_rad)?;
        Ok((odom_from_base * base_from_tip * Point3::origin()).coords)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Translation3, UnitQuaternion};

    fn model() -> RobotModel {
        RobotModel::epc_robot().unwrap()
    }

    #[test]
    fn chains_are_the_torso_lift_and_the_seven_arm_joints() {
        let h = HookTipModel::new(&model()).unwrap();
        assert_eq!(h.torso_joint(), "torso_lift_joint");
        assert_eq!(h.arm_joints(), frames::ARM_JOINTS.to_vec());
    }

    #[test]
    fn hook_tip_in_odom_equals_the_kinematics_crate_base_to_hook_chain_moved_by_the_base_pose() {
        let m = model();
        let h = HookTipModel::new(&m).unwrap();
        // The kinematics crate's own single chain base_link -> hook_tip: torso lift, then J0..J6.
        let full = m.chain(frames::BASE, frames::HOOK_TIP).unwrap();
        assert_eq!(full.joint_names()[0], "torso_lift_joint");
        let odom_from_base =
            Isometry3::from_parts(Translation3::new(1.2, -0.4, 0.0), UnitQuaternion::from_euler_angles(0.0, 0.0, 0.7));
        for (torso, q) in [
            (0.0, [0.0; 7]),
            (0.4, [0.35, 0.15, 0.0, 1.3, 0.0, 0.0, 0.0]),
            (0.73, [-0.3, 1.1, -0.9, 2.0, 0.8, -0.5, 0.6]),
        ] {
            let mut all = vec![torso];
            all.extend_from_slice(&q);
            let expected = odom_from_base * full.fk(&all).unwrap() * Point3::origin();
            let got = h.hook_tip_in_odom(&odom_from_base, torso, &q).unwrap();
            assert!((got - expected.coords).norm() < 1e-12, "torso {torso} q {q:?}: {got:?} vs {expected:?}");
        }
    }

    #[test]
    fn torso_lift_raises_the_hook_tip_by_the_same_amount() {
        let h = HookTipModel::new(&model()).unwrap();
        let q = [0.35, 0.15, 0.0, 1.3, 0.0, 0.0, 0.0];
        let a = h.hook_tip_in_odom(&Isometry3::identity(), 0.1, &q).unwrap();
        let b = h.hook_tip_in_odom(&Isometry3::identity(), 0.35, &q).unwrap();
        assert!((b - a - Vector3::new(0.0, 0.0, 0.25)).norm() < 1e-12);
    }

    #[test]
    fn wrong_joint_count_or_non_finite_values_are_errors_not_panics() {
        let h = HookTipModel::new(&model()).unwrap();
        assert!(h.hook_tip_in_odom(&Isometry3::identity(), 0.1, &[0.0; 6]).is_err());
        assert!(h.hook_tip_in_odom(&Isometry3::identity(), f64::NAN, &[0.0; 7]).is_err());
    }
}
