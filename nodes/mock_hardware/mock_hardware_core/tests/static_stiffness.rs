//! Static stiffness through the SEAs: a joint PD with gravity compensation, computed in the
//! test (tau = -g(q) - Kp (q - q0) - Kd qd, the paper's Kp), and an external wrench at the hook
//! tip. Settled, J0..J4 deflect by J^T W / Kp (the static stiffness of sec. IV), with the Jacobian
//! at the settled configuration (exact statics; at q0 it differs by the geometry change).

mod common;

use mock_hardware_core::{ArmCommand, SimConfig, Simulation, TORQUE_DOF};
use nalgebra::{DVector, Vector3};
use robot_model::{epc_arm_chain, RobotModel};

const KP: [f64; TORQUE_DOF] = [20.0, 50.0, 15.0, 25.0, 2.5];
const KD: [f64; TORQUE_DOF] = [3.0, 4.0, 2.0, 2.0, 0.05];

#[test]
fn hook_tip_force_deflects_j0_to_j4_by_jt_f_over_kp_within_10_percent() {
    let q0 = [0.5, 0.3, 0.3, 1.2, 0.4, 0.5, 0.3];
    let model = RobotModel::epc_robot().unwrap();
    let chain = epc_arm_chain(&model).unwrap();
    // The minimum-norm hook-tip wrench whose joint torques at q0 deflect J0..J4 by `wanted`.
    let wanted = [0.04, -0.02, 0.05, 0.03, 0.06];
    let jac0 = chain.jacobian(&q0).unwrap();
    let jt = jac0.columns(0, TORQUE_DOF).transpose(); // 5 x 6
    let tau = DVector::from_iterator(TORQUE_DOF, (0..TORQUE_DOF).map(|i| KP[i] * wanted[i]));
    let wrench = jt.pseudo_inverse(1e-9).unwrap() * tau;
    let force = Vector3::new(wrench[0], wrench[1], wrench[2]);
    let torque = Vector3::new(wrench[3], wrench[4], wrench[5]);
    eprintln!("wrench at hook_tip: F {force:?} N, M {torque:?} Nm");
    let mut sim = Simulation::new(SimConfig { initial_position_rad: q0, ..SimConfig::default() }).unwrap();
    sim.apply_external_wrench("hook_tip", force, torque, 0.0).unwrap();
    let mut s = sim.state();
    let mut sum = [0.0; 7];
    let n_avg = 500;
    for k in 0..4000 {
        let g = sim.gravity_torques_nm(&s.position_rad);
        let mut e = [0.0; TORQUE_DOF];
        for i in 0..TORQUE_DOF {
            e[i] = -g[i] - KP[i] * (s.position_rad[i] - q0[i]) - KD[i] * s.velocity_rad_per_s[i];
        }
        s = sim.step(&ArmCommand::effort(e, [q0[5], q0[6]]));
        if k >= 4000 - n_avg {
            let q = sim.ground_truth().position_rad;
            for i in 0..7 {
                sum[i] += q[i] / n_avg as f64;
            }
        }
    }
    let q_settled = sum;
    // Statics at the settled configuration (torso frame = world orientation, base fixed).
    let jac = chain.jacobian(&q_settled).unwrap();
    let ext = |j: &nalgebra::Matrix6xX<f64>, i: usize| {
        j.column(i).fixed_rows::<3>(0).dot(&force) + j.column(i).fixed_rows::<3>(3).dot(&torque)
    };
    for i in 0..TORQUE_DOF {
        let tau_ext = ext(&jac, i);
        let tau_ext0 = ext(&jac0, i);
        let predicted = tau_ext / KP[i];
        let got = q_settled[i] - q0[i];
        eprintln!(
            "J{i}: tau_ext {tau_ext:.3} Nm (at q0 {tau_ext0:.3}), predicted {predicted:.4} rad, got {got:.4} rad, ratio {:.3}",
            got / predicted
        );
        assert!((got - predicted).abs() <= 0.1 * predicted.abs(), "J{i}: deflection {got} vs predicted {predicted}");
    }
    eprintln!("wrist J5, J6 spring deflection: {:.4} {:.4} rad", q_settled[5] - q0[5], q_settled[6] - q0[6]);
}
