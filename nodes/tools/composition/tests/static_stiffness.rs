//! Static stiffness (paper sec. IV: the arm is a set of virtual joint springs
//! Kp about the JEP): a constant external force at the hook tip deflects J0..J4 by
//! tau_ext / Kp within 10 % once settled, tau_ext = J(q_settled)^T F.
//!
//! Frames: the force is given in the world frame (`Simulation::apply_external_wrench`). The base
//! is fixed at the world origin with zero yaw, and the torso lift is a prismatic joint along z,
//! so `torso_link` is translated but not rotated from the world (checked below): the force has
//! the same components in the torso frame, the root frame of the torso_link -> hook_tip
//! Jacobian. The Jacobian's linear rows are the hook tip's velocity in that frame, and the force
//! acts at the hook tip's origin, so tau_ext_i = J_lin(q)[:, i] . F.

mod common;

use arm_impedance_core::{NOMINAL_POSTURE_DEG, PAPER_STIFFNESS_NM_PER_RAD};
use composition::ArmLoop;
use mock_hardware_core::SimConfig;
use nalgebra::Vector3;
use robot_model::{epc_arm_chain, frames, RobotModel};

#[test]
fn hook_tip_force_deflects_j0_to_j4_by_tau_ext_over_kp_within_10_percent() {
    // The nominal pulling posture, hook pulled back, left and down, as by a stiff handle.
    let q_eq = common::rad(NOMINAL_POSTURE_DEG);
    let force_world_n = Vector3::new(-3.0, 4.0, -6.0);
    let cfg = SimConfig { initial_position_rad: q_eq, ..SimConfig::default() };
    let mut arm = ArmLoop::new(cfg, Default::default()).expect("arm loop");
    arm.set_jep_position(q_eq).expect("finite JEP");
    arm.run_for(0.5).expect("valid duration");
    let torso = arm.ground_truth().world_from_torso_link;
    assert!(torso.rotation.angle() < 1e-9, "torso frame rotated from the world by {} rad", torso.rotation.angle());

    arm.sim_mut()
        .apply_external_wrench(frames::HOOK_TIP, force_world_n, Vector3::zeros(), 0.0)
        .expect("hook_tip exists");
    arm.run_for(3.5).expect("valid duration");
    // Average the true joint angles over the last 0.5 s (settled; averages out the residual
    // motion driven by sensor noise).
    let mut q_settled = [0.0; 7];
    let n = arm.steps_for(0.5).expect("valid duration");
    arm.run_for_with(0.5, |a| {
        let q = a.ground_truth().position_rad;
        for i in 0..7 {
            q_settled[i] += q[i] / n as f64;
        }
    })
    .expect("valid duration");

    let model = RobotModel::epc_robot().expect("robot model");
    let chain = epc_arm_chain(&model).expect("arm chain");
    let jacobian = chain.jacobian(&q_settled).expect("7 joint values");
    for i in 0..5 {
        let tau_ext_nm = jacobian.column(i).fixed_rows::<3>(0).dot(&force_world_n);
        let predicted_rad = tau_ext_nm / PAPER_STIFFNESS_NM_PER_RAD[i];
        let measured_rad = q_settled[i] - q_eq[i];
        eprintln!(
            "J{i}: tau_ext {tau_ext_nm:+.3} Nm, predicted {:+.3} deg, measured {:+.3} deg, ratio {:.3}",
            predicted_rad.to_degrees(),
            measured_rad.to_degrees(),
            measured_rad / predicted_rad
        );
        assert!(predicted_rad.abs() > 0.5f64.to_radians(), "J{i}: the test force must deflect every joint noticeably");
        assert!(
            (measured_rad - predicted_rad).abs() <= 0.1 * predicted_rad.abs(),
            "J{i}: deflection {measured_rad} rad vs predicted {predicted_rad} rad"
        );
    }
    let (lower, upper) = (chain.lower_limits(), chain.upper_limits());
    for i in 0..7 {
        let margin = (q_settled[i] - lower[i]).min(upper[i] - q_settled[i]);
        assert!(margin > 2f64.to_radians(), "J{i} settled within 2 deg of a joint limit: the limit would carry load");
    }
}
