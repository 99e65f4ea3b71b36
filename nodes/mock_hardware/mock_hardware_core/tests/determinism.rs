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

/// The wrist force readings of 3000 held steps.
fn held_forces(cfg: SimConfig) -> Vec<[f64; 3]> {
    let mut sim = Simulation::new(cfg).unwrap();
    (0..3000).map(|_| sim.step(&ArmCommand::hold()).ft_force_n).collect()
}

#[test]
fn the_ft_bias_drift_walks_the_tared_force_and_leaves_every_other_draw_alone() {
    let still = held_forces(SimConfig::default());
    let drifting = held_forces(SimConfig { ft_force_bias_drift_n_per_sqrt_s: 2.0, ..SimConfig::default() });
    // The first step already differs by one step's walk (2 N x sqrt(1 ms) = 63 mN sigma), the
    // rest of the reading (noise, contact, weight) is the same draw for draw.
    let off = |k: usize| Vector3::from(drifting[k]) - Vector3::from(still[k]);
    assert!(off(0).norm() < 0.5, "one step of drift: {:.3} N", off(0).norm());
    // After 3 s: N(0, 2^2 x 3) per axis, |off| ~ 6 N; 1 N would be a 0.1 % draw (seeded: fixed).
    let late: f64 = (2900..3000).map(|k| off(k).norm()).sum::<f64>() / 100.0;
    assert!(late > 1.0, "after 3 s the tare is off by only {late:.2} N");
    // A walk, not noise: consecutive offsets differ by one step's increment only.
    let step_change = (1..3000).map(|k| (off(k) - off(k - 1)).norm()).fold(0.0f64, f64::max);
    assert!(step_change < 0.5, "the offset jumped {step_change:.3} N in one step");
    // Drift 0 is the default: the same readings bit for bit as before the field existed, and
    // the joint readings do not depend on the drift at all.
    let mut a = Simulation::new(SimConfig::default()).unwrap();
    let mut b = Simulation::new(SimConfig { ft_force_bias_drift_n_per_sqrt_s: 2.0, ..SimConfig::default() }).unwrap();
    for _ in 0..500 {
        let (sa, sb) = (a.step(&ArmCommand::hold()), b.step(&ArmCommand::hold()));
        assert_eq!(sa.position_rad.map(f64::to_bits), sb.position_rad.map(f64::to_bits));
        assert_eq!(sa.effort_nm.map(f64::to_bits), sb.effort_nm.map(f64::to_bits));
    }
}
