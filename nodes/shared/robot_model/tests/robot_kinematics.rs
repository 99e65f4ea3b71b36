//! The hook tip in `odom`: the one computation every block uses, against the model's own single
//! chain `base_link -> hook_tip`.

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use robot_model::{frames, RobotKinematics, RobotModel};

fn model() -> RobotModel {
    RobotModel::epc_robot().unwrap()
}

#[test]
fn chains_are_the_torso_lift_and_the_seven_arm_joints() {
    let h = RobotKinematics::new(&model()).unwrap();
    assert_eq!(h.torso_joint(), "torso_lift_joint");
    assert_eq!(h.arm_joints(), frames::ARM_JOINTS.to_vec());
}

#[test]
fn hook_tip_in_odom_equals_the_base_to_hook_chain_moved_by_the_base_pose() {
    let m = model();
    let h = RobotKinematics::new(&m).unwrap();
    // The model's own single chain base_link -> hook_tip: torso lift, then J0..J6.
    let full = m.chain(frames::BASE, frames::HOOK_TIP).unwrap();
    assert_eq!(full.joint_names()[0], "torso_lift_joint");
    let odom_from_base =
        Isometry3::from_parts(Translation3::new(1.2, -0.4, 0.0), UnitQuaternion::from_euler_angles(0.0, 0.0, 0.7));
    for (torso, q) in
        [(0.0, [0.0; 7]), (0.4, [0.35, 0.15, 0.0, 1.3, 0.0, 0.0, 0.0]), (0.73, [-0.3, 1.1, -0.9, 2.0, 0.8, -0.5, 0.6])]
    {
        let mut all = vec![torso];
        all.extend_from_slice(&q);
        let expected = odom_from_base * full.fk(&all).unwrap() * Point3::origin();
        let got = h.hook_tip_in_odom(&odom_from_base, torso, &q).unwrap();
        assert!((got - expected).norm() < 1e-12, "torso {torso} q {q:?}: {got:?} vs {expected:?}");
        let torso_frame = h.odom_from_torso(&odom_from_base, torso).unwrap();
        assert!((torso_frame * (h.arm().fk(&q).unwrap() * Point3::origin()) - got).norm() < 1e-12);
    }
}

#[test]
fn torso_lift_raises_the_hook_tip_by_the_same_amount() {
    let h = RobotKinematics::new(&model()).unwrap();
    let q = [0.35, 0.15, 0.0, 1.3, 0.0, 0.0, 0.0];
    let a = h.hook_tip_in_odom(&Isometry3::identity(), 0.1, &q).unwrap();
    let b = h.hook_tip_in_odom(&Isometry3::identity(), 0.35, &q).unwrap();
    assert!((b - a - Vector3::new(0.0, 0.0, 0.25)).norm() < 1e-12);
}

#[test]
fn wrong_joint_count_or_non_finite_values_are_errors_not_panics() {
    let h = RobotKinematics::new(&model()).unwrap();
    assert!(h.hook_tip_in_odom(&Isometry3::identity(), 0.1, &[0.0; 6]).is_err());
    assert!(h.hook_tip_in_odom(&Isometry3::identity(), f64::NAN, &[0.0; 7]).is_err());
}
