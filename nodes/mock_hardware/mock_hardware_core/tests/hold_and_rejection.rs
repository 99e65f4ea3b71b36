//! Hold: every motor holds its angle, the arm rests on its springs (only spring compliance
//! moves it); a non-finite command is executed as Hold and counted.

mod common;

use mock_hardware_core::{ArmCommand, ArmCommandMode, SimConfig, Simulation};

#[test]
fn hold_keeps_the_arm_within_spring_compliance_for_3_s() {
    let q0 = [0.6, 0.3, 0.2, 1.1, 0.3, 0.2, -0.2];
    let mut sim = Simulation::new(SimConfig { initial_position_rad: q0, ..SimConfig::default() }).unwrap();
    let mut worst: f64 = 0.0;
    for _ in 0..3000 {
        sim.step(&ArmCommand::hold());
        worst = worst.max(common::max_abs_diff(&sim.ground_truth().position_rad, &q0));
    }
    let gt = sim.ground_truth();
    eprintln!(
        "hold: worst deviation {:.4} deg, final |qd| max {:.2e}",
        worst.to_degrees(),
        gt.velocity_rad_per_s.iter().fold(0.0f64, |a, v| a.max(v.abs()))
    );
    // Reset starts in the gravity-holding deflection, so Hold moves the arm only by the small
    // servo transient; 0.5 deg is far below the ~6 deg the springs allow at rated torque.
    assert!(worst.to_degrees() < 0.5, "hold moved the arm {} deg", worst.to_degrees());
    assert!(gt.velocity_rad_per_s.iter().all(|v| v.abs() < 1e-3));
    assert_eq!(gt.applied_mode, ArmCommandMode::Hold);
}

#[test]
fn hold_yields_only_by_spring_deflection_under_an_external_force() {
    let q0 = [0.6, 0.3, 0.2, 1.1, 0.3, 0.2, -0.2];
    let mut sim = Simulation::new(SimConfig { initial_position_rad: q0, ..SimConfig::default() }).unwrap();
    sim.apply_external_wrench("hook_tip", nalgebra::Vector3::new(0.0, 0.0, -20.0), nalgebra::Vector3::zeros(), 0.0)
        .unwrap();
    for _ in 0..3000 {
        sim.step(&ArmCommand::hold());
    }
    let gt = sim.ground_truth();
    for i in 0..7 {
        // The motor did not move from where Hold latched it: the whole deflection is the spring's.
        let k = sim.config().sea[i].spring_stiffness_nm_per_rad;
        let deflection = gt.motor_position_rad[i] - gt.position_rad[i];
        assert!((gt.spring_torque_nm[i] - k * deflection).abs() < 1e-9);
    }
    let moved = common::max_abs_diff(&gt.position_rad, &q0);
    eprintln!("hold under 20 N: max joint deflection {:.3} deg", moved.to_degrees());
    assert!(moved > 1e-3 && moved.to_degrees() < 10.0);
}

#[test]
fn nan_command_is_executed_as_hold_and_counted() {
    let mut sim = Simulation::new(SimConfig::default()).unwrap();
    let q0 = sim.ground_truth().position_rad;
    let mut s = sim.state();
    for _ in 0..200 {
        s = sim.step(&common::gravity_comp_command(&sim, &s, [q0[5], q0[6]]));
    }
    let mut bad = common::gravity_comp_command(&sim, &s, [q0[5], q0[6]]);
    bad.effort_nm[2] = f64::NAN;
    let mut inf = bad;
    inf.effort_nm[2] = 0.0;
    inf.position_rad[1] = f64::INFINITY;
    for k in 0..1000 {
        sim.step(if k % 2 == 0 { &bad } else { &inf });
        assert_eq!(sim.ground_truth().applied_mode, ArmCommandMode::Hold);
    }
    assert_eq!(sim.rejected_commands(), 1000);
    let gt = sim.ground_truth();
    assert!(gt.position_rad.iter().chain(gt.motor_position_rad.iter()).all(|v| v.is_finite()));
    assert!(common::max_abs_diff(&gt.position_rad, &q0).to_degrees() < 0.5);
    sim.reset(&q0, 0.4).unwrap();
    assert_eq!(sim.rejected_commands(), 0);
}
