//! Helpers shared by the behaviour tests.
#![allow(dead_code)]

use mock_hardware_core::{ArmCommand, ArmState, Simulation, TORQUE_DOF};

/// Effort = -g(q) at the measured q (J0..J4), J5, J6 at `wrist_rad`.
pub fn gravity_comp_command(sim: &Simulation, s: &ArmState, wrist_rad: [f64; 2]) -> ArmCommand {
    let g = sim.gravity_torques_nm(&s.position_rad);
    let mut e = [0.0; TORQUE_DOF];
    for i in 0..TORQUE_DOF {
        e[i] = -g[i];
    }
    ArmCommand::effort(e, wrist_rad)
}

pub fn max_abs_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max)
}
