//! Gravity compensation through the SEAs: effort = -g(q) from robot_model at the measured q.

mod common;

use mock_hardware_core::{SimConfig, Simulation};

fn hold_posture(q0: [f64; 7]) -> f64 {
    let cfg = SimConfig { initial_position_rad: q0, ..SimConfig::default() };
    let mut sim = Simulation::new(cfg).unwrap();
    let mut s = sim.state();
    let mut worst: f64 = 0.0;
    for _ in 0..10_000 {
        let cmd = common::gravity_comp_command(&sim, &s, [q0[5], q0[6]]);
        s = sim.step(&cmd);
        let gt = sim.ground_truth();
        worst = worst.max(common::max_abs_diff(&gt.position_rad, &q0));
    }
    worst.to_degrees()
}

#[test]
fn gravity_compensated_arm_stays_within_0_1_deg_for_10_s() {
    for q0 in [[0.35, 0.15, 0.0, 1.3, 0.0, 0.0, 0.0], [1.2, 0.4, 0.5, 0.8, 0.6, 0.3, -0.3]] {
        let worst_deg = hold_posture(q0);
        eprintln!("posture {q0:?}: worst deviation {worst_deg:.4} deg");
        assert!(worst_deg < 0.1, "posture {q0:?} drifted {worst_deg} deg");
    }
}
