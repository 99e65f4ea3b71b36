//! Determinism: the composition on the simulated clock is a pure function of
//! configuration, seed and JEP schedule, so two runs give bit-identical joint trajectories.

use composition::ArmLoop;
use nalgebra::Vector3;

/// 2 s with a JEP moved every 0.1 s (as the CEP controller does) and a 0.3 s push at the hook.
fn run() -> Vec<u64> {
    let mut arm = ArmLoop::with_defaults().expect("default arm loop");
    let q0 = arm.ground_truth().position_rad;
    let mut bits = Vec::new();
    for k in 0..20 {
        let t = k as f64 * 0.1;
        let jep: [f64; 7] = std::array::from_fn(|i| q0[i] + 0.2 * (1.5 * t + i as f64).sin());
        arm.set_jep_position(jep).expect("finite JEP");
        if k == 5 {
            arm.sim_mut()
                .apply_external_wrench("hook_tip", Vector3::new(3.0, -2.0, -4.0), Vector3::zeros(), 0.3)
                .expect("hook_tip");
        }
        arm.run_for_with(0.1, |a| {
            let (s, t) = (a.state(), a.ground_truth());
            bits.extend(s.position_rad.iter().chain(&s.velocity_rad_per_s).chain(&s.effort_nm).map(|v| v.to_bits()));
            bits.extend(t.position_rad.iter().chain(&t.velocity_rad_per_s).map(|v| v.to_bits()));
        })
        .expect("valid duration");
    }
    bits
}

#[test]
fn two_runs_with_the_same_jep_schedule_give_bit_identical_joint_trajectories() {
    let (a, b) = (run(), run());
    assert_eq!(a.len(), 2000 * 7 * 5);
    assert!(a == b, "the runs differ");
}
