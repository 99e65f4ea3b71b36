//! SEA inner torque loop: with the joint pressed against its joint limit (output held), a small
//! step in commanded effort gives a spring-torque 10-90 % rise time consistent with the
//! documented bandwidth (0.35 / f_bw within a factor 1.5), unit DC gain, no sustained
//! oscillation; motor torque never exceeds its saturation.

mod common;

use mock_hardware_core::{ArmCommand, SimConfig, Simulation, TORQUE_DOF};

/// (joint, start q with that joint at its lower limit, preload into the limit, step) in Nm.
fn step_response(joint: usize, preload_nm: f64, step_nm: f64) -> (f64, f64, f64, f64) {
    let mut q0 = [0.3, 0.2, 0.0, 0.8, 0.0, 0.0, 0.0];
    let cfg = SimConfig { effort_noise_std_nm: 0.0, ..SimConfig::default() };
    let mut sim = Simulation::new(cfg.clone()).unwrap();
    q0[joint] = sim.joint_limits_rad()[joint].0;
    sim.reset(&q0, 0.4).unwrap();
    let mut s = sim.state();
    let dt = cfg.dt_s;
    let mut trace = Vec::new();
    let mut max_motor: f64 = 0.0;
    let step_at = 300;
    let mut target = 0.0;
    let mut tau_before = 0.0;
    for k in 0..800 {
        let mut cmd = common::gravity_comp_command(&sim, &s, [0.0, 0.0]);
        let e = &mut cmd.effort_nm;
        e[joint] -= preload_nm;
        if k >= step_at {
            e[joint] -= step_nm;
        }
        s = sim.step(&ArmCommand { ..cmd });
        let gt = sim.ground_truth();
        max_motor = max_motor.max(gt.motor_torque_nm[joint].abs() / cfg.sea[joint].motor_torque_limit_nm);
        if k == step_at - 1 {
            tau_before = gt.spring_torque_nm[joint];
        }
        if k >= step_at {
            trace.push(gt.spring_torque_nm[joint]);
            target = cmd.effort_nm[joint];
        }
    }
    assert!(max_motor <= 1.0 + 1e-12);
    let span = target - tau_before;
    let frac = |v: f64| (v - tau_before) / span;
    let t10 = trace.iter().position(|&v| frac(v) >= 0.1).unwrap() as f64 * dt;
    let t90 = trace.iter().position(|&v| frac(v) >= 0.9).unwrap() as f64 * dt;
    let tail = &trace[trace.len() - 200..];
    let mean = tail.iter().sum::<f64>() / tail.len() as f64;
    let ripple = tail.iter().map(|v| (v - mean).abs()).fold(0.0, f64::max);
    let overshoot = trace.iter().map(|&v| frac(v)).fold(0.0, f64::max) - 1.0;
    (t90 - t10, (mean - tau_before) / span, ripple / span.abs(), overshoot)
}

#[test]
fn torque_step_against_joint_limit_rises_in_0_35_over_bandwidth() {
    let cfg = SimConfig::default();
    // Small-signal steps (the motor stays below saturation); preload presses into the limit.
    for (joint, preload, step) in [(1usize, 3.0, 2.0), (3, 2.0, 1.0), (4, 0.3, 0.2)] {
        let (rise_s, dc_gain, ripple, overshoot) = step_response(joint, preload, step);
        let expected = 0.35 / cfg.sea[joint].torque_bandwidth_hz;
        eprintln!(
            "J{joint}: rise {:.1} ms (0.35/f_bw = {:.1} ms), DC gain {dc_gain:.4}, ripple {ripple:.2e}, overshoot {overshoot:.3}",
            rise_s * 1e3,
            expected * 1e3
        );
        assert!(rise_s > expected / 1.5 && rise_s < expected * 1.5, "J{joint}: rise {rise_s} s vs {expected} s");
        assert!((dc_gain - 1.0).abs() < 0.02, "J{joint}: DC gain {dc_gain}");
        assert!(ripple < 0.01, "J{joint}: sustained oscillation {ripple}");
        assert!(overshoot < 0.15, "J{joint}: overshoot {overshoot}");
    }
    let _ = TORQUE_DOF;
}
