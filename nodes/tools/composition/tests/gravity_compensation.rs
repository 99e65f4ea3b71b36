//! Gravity compensation (paper sec. IV: tau = -g(q) - Kp (q - q_eq) - Kd qdot):
//! with the JEP at the arm's position the arm stays within 0.1 deg for 10 s of simulated time;
//! with zero stiffness (gravity compensation and damping alone) too.

mod common;

use arm_impedance_core::JointEquilibrium;
use composition::ArmLoop;
use mock_hardware_core::SimConfig;

fn worst_deviation_deg(q0: [f64; 7], stiffness_scale: [f64; 5]) -> f64 {
    let cfg = SimConfig { initial_position_rad: q0, ..SimConfig::default() };
    let mut arm = ArmLoop::new(cfg, Default::default()).expect("arm loop");
    arm.set_jep(JointEquilibrium { position_rad: q0, stiffness_scale }).expect("valid JEP");
    let mut worst: f64 = 0.0;
    arm.run_for_with(10.0, |a| worst = worst.max(common::max_abs_diff_deg(&a.ground_truth().position_rad, &q0)))
        .expect("valid duration");
    worst
}

const POSTURES_DEG: [[f64; 7]; 3] = [
    [20.0, 8.6, 0.0, 74.5, 0.0, 0.0, 0.0],
    [-1.7, 29.6, -9.6, 113.2, 29.8, -13.8, 19.8],
    [68.8, 22.9, 28.6, 45.8, 34.4, 17.2, -17.2],
];

#[test]
fn arm_with_jep_at_its_position_stays_within_0_1_deg_for_10_s() {
    for q_deg in POSTURES_DEG {
        let worst = worst_deviation_deg(common::rad(q_deg), [1.0; 5]);
        eprintln!("posture {q_deg:?} deg: worst deviation {worst:.4} deg");
        assert!(worst < 0.1, "posture {q_deg:?}: drifted {worst} deg");
    }
}

#[test]
fn arm_with_zero_stiffness_held_by_gravity_compensation_alone_stays_within_0_1_deg_for_10_s() {
    for q_deg in POSTURES_DEG {
        let worst = worst_deviation_deg(common::rad(q_deg), [0.0; 5]);
        eprintln!("posture {q_deg:?} deg, stiffness 0: worst deviation {worst:.4} deg");
        assert!(worst < 0.1, "posture {q_deg:?}: drifted {worst} deg");
    }
}
