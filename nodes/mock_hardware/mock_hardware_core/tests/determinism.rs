//! Determinism: the same config, seed and command sequence give bit-identical states; reset
//! restarts the same trajectory; another seed changes only the noise.

mod common;

use mock_hardware_core::{ArmCommand, ArmState, SimConfig, Simulation, TORQUE_DOF};
use nalgebra::Vector3;

fn scripted_run(sim: &mut Simulation) -> Vec<(ArmState, [f64; 7])> {
    let q0 = sim.ground_truth().position_rad;
    let mut s = sim.state();
    let mut out = Vec::with_capacity(2000);
    for k in 0..2000u64 {
        if k == 300 {
            sim.apply_external_wrench("hook_tip", Vector3::new(5.0, -3.0, 2.0), Vector3::zeros(), 0.4).unwrap();
            sim.set_torso_target(0.45).unwrap();
        }
        let cmd = if (900..1000).contains(&k) {
            ArmCommand::hold()
        } else {
            let g = sim.gravity_torques_nm(&s.position_rad);
            let t = k as f64 * 1e-3;
            let mut e = [0.0; TORQUE_DOF];
            for i in 0..TORQUE_DOF {
                e[i] =
                    -g[i] - 10.0 * (s.position_rad[i] - q0[i] - 0.1 * (3.0 * t).sin()) - 1.0 * s.velocity_rad_per_s[i];
            }
            ArmCommand::effort(e, [q0[5] + 0.1 * t.sin(), q0[6]])
        };
        s = sim.step(&cmd);
        out.push((s, sim.ground_truth().motor_position_rad));
    }
    out
}

fn bits(run: &[(ArmState, [f64; 7])]) -> Vec<u64> {
    run.iter()
        .flat_map(|(s, m)| {
            s.position_rad
                .iter()
                .chain(&s.velocity_rad_per_s)
                .chain(&s.effort_nm)
                .chain(m)
                .chain([&s.torso_position_m, &s.time_s])
                .map(|v| v.to_bits())
                .collect::<Vec<_>>()
        })
        .collect()
}

#[test]
fn two_runs_of_2000_scripted_steps_are_bit_identical() {
    let a = scripted_run(&mut Simulation::new(SimConfig::default()).unwrap());
    let b = scripted_run(&mut Simulation::new(SimConfig::default()).unwrap());
    assert_eq!(bits(&a), bits(&b));
    // After reset the same simulation repeats itself too.
    let mut sim = Simulation::new(SimConfig::default()).unwrap();
    let first = scripted_run(&mut sim);
    let q0 = SimConfig::default().initial_position_rad;
    sim.reset(&q0, SimConfig::default().initial_torso_position_m).unwrap();
    assert_eq!(sim.step_count(), 0);
    assert_eq!(sim.time_s(), 0.0);
    let second = scripted_run(&mut sim);
    assert_eq!(bits(&first), bits(&second));
    // A different seed changes the measured noise.
    let c = scripted_run(&mut Simulation::new(SimConfig { seed: 7, ..SimConfig::default() }).unwrap());
    assert_ne!(bits(&a), bits(&c));
}
