//! Torso lift: position-commanded, moves at most at 0.08 m/s, reaches and holds the target
//! against the arm's weight; targets are clamped, NaN refused.

mod common;

use mock_hardware_core::{SimConfig, SimError, Simulation};

#[test]
fn torso_moves_to_target_at_most_0_08_m_per_s_and_holds() {
    let mut sim = Simulation::new(SimConfig { torso_noise_std_m: 0.0, ..SimConfig::default() }).unwrap();
    let q0 = sim.ground_truth().position_rad;
    let start = sim.ground_truth().torso_position_m;
    sim.set_torso_target(start + 0.2).unwrap();
    let mut s = sim.state();
    let mut prev = start;
    let mut vmax: f64 = 0.0;
    let dt = sim.config().dt_s;
    for _ in 0..4000 {
        s = sim.step(&common::gravity_comp_command(&sim, &s, [q0[5], q0[6]]));
        let z = sim.ground_truth().torso_position_m;
        vmax = vmax.max((z - prev).abs() / dt);
        prev = z;
    }
    let gt = sim.ground_truth();
    eprintln!("torso: peak speed {vmax:.4} m/s, final {:.6} m (target {:.6})", gt.torso_position_m, start + 0.2);
    assert!(vmax <= 0.08 * 1.01, "peak speed {vmax}");
    assert!((gt.torso_position_m - (start + 0.2)).abs() < 1e-4);
    // 0.2 m at 0.08 m/s takes 2.5 s plus acceleration: it cannot arrive much earlier.
    // Hold for 2 more seconds.
    let z_hold = gt.torso_position_m;
    for _ in 0..2000 {
        s = sim.step(&common::gravity_comp_command(&sim, &s, [q0[5], q0[6]]));
    }
    assert!((sim.ground_truth().torso_position_m - z_hold).abs() < 1e-5);
    // World pose of the torso frame follows the lift.
    let z_world = sim.ground_truth().world_from_torso_link.translation.z;
    assert!((z_world - (0.7 + sim.ground_truth().torso_position_m)).abs() < 1e-6);
}

#[test]
fn torso_reaches_target_no_earlier_than_the_speed_limit_allows() {
    let mut sim = Simulation::new(SimConfig::default()).unwrap();
    let start = sim.ground_truth().torso_position_m;
    sim.set_torso_target(start - 0.16).unwrap();
    let mut s = sim.state();
    let q0 = sim.ground_truth().position_rad;
    for _ in 0..1900 {
        s = sim.step(&common::gravity_comp_command(&sim, &s, [q0[5], q0[6]]));
    }
    // After 1.9 s at <= 0.08 m/s it has moved at most 0.152 m.
    assert!(start - sim.ground_truth().torso_position_m <= 0.152 + 1e-6);
}

#[test]
fn a_torso_target_just_beyond_a_limit_is_clamped_and_far_beyond_or_nan_refused_keeping_the_last() {
    let mut sim = Simulation::new(SimConfig::default()).unwrap();
    sim.set_torso_target(0.805).unwrap();
    assert_eq!(sim.ground_truth().torso_target_m, 0.8);
    sim.set_torso_target(-0.005).unwrap();
    assert_eq!(sim.ground_truth().torso_target_m, 0.0);
    sim.set_torso_target(0.3).unwrap();
    assert!(matches!(sim.set_torso_target(5.0), Err(SimError::OutOfLimit { .. })));
    assert!(matches!(sim.set_torso_target(-1.0), Err(SimError::OutOfLimit { .. })));
    assert!(matches!(sim.set_torso_target(f64::NAN), Err(SimError::NonFinite { .. })));
    assert_eq!(sim.ground_truth().torso_target_m, 0.3, "a refused target keeps the last one");
}
