//! The approach's goal (`cep_controller_core::approach_goal`, sec. III, IX) agrees with the trial
//! set-up it must reproduce: for each of the ten mechanisms, from the true handle and the
//! mechanism's front normal, target position 2 gives the base pose and torso lift of
//! `mock_hardware_core::hooked_start` at the same handle position in the torso frame (which places the mechanism so that the hook, at target 2,
//! holds the handle) within the hook's crook offset (the grasp point sits 0.9 cm behind and 1.7 cm along the finger
//! from the hook tip, which is what hooked_start puts at target 2; measured: base within 1.9 cm,
//! yaw 0, torso within 1.7 cm).

use cep_controller_core::{approach_goal, TARGET_2_HANDLE_IN_TORSO_M};
use mock_hardware_core::{hooked_start, load_mechanism, SimConfig, TargetPosition};
use nalgebra::{Point3, Unit, Vector3};
use robot_model::{frames, RobotModel};

use composition::PAPER_MECHANISMS as MECHANISMS;

#[test]
fn target_2_of_the_approach_is_the_hooked_start_of_every_mechanism() {
    let model = RobotModel::epc_robot().unwrap();
    let lift = model.chain(frames::BASE, frames::TORSO).unwrap();
    let torso0 = lift.fk(&[0.0]).unwrap();
    let limits = (lift.joints()[0].lower, lift.joints()[0].upper);
    for name in MECHANISMS {
        let spec = load_mechanism(name).unwrap();
        let hook = spec.hook;
        let [hx, hy, hz] = TARGET_2_HANDLE_IN_TORSO_M;
        let target =
            TargetPosition { handle_xy_in_torso_m: [hx, hy], handle_z_in_torso_m: hz, ..TargetPosition::TARGET_2 };
        let start = hooked_start(&model, &SimConfig::default(), spec, hook, &target).unwrap();
        let p = &start.placed;
        let world_from_grasp = p.world_from_root * p.spec.root_from_link(&p.spec.grasp_link, 0.0).unwrap();
        let handle = Point3::from(world_from_grasp.translation.vector);
        let normal = Unit::new_normalize(world_from_grasp.rotation * -Vector3::x());
        let goal = approach_goal(&handle, &normal, 2, &torso0, limits).unwrap();
        let base = goal.odom_from_base.translation.vector;
        let yaw = goal.odom_from_base.rotation.euler_angles().2;
        println!(
            "{name}: base ({:+.3}, {:+.3}) m, yaw {:+.2} deg, torso {:.3} m (hooked start: origin, 0 deg, {:.3} m)",
            base.x,
            base.y,
            yaw.to_degrees(),
            goal.torso_m,
            start.torso_m
        );
        // The base at the origin facing +x (SimConfig's default), within the crook offset.
        assert!(base.xy().norm() < 0.03, "{name}: base {base:?}");
        assert!(yaw.abs() < 2f64.to_radians(), "{name}: yaw {yaw}");
        assert!((goal.torso_m - start.torso_m).abs() < 0.03, "{name}: torso {} vs {}", goal.torso_m, start.torso_m);
    }
}
