//! Safety in the composition (the same checks as `arm_impedance`): a
//! non-finite JEP is rejected and the arm keeps its JEP; a non-finite state is answered with
//! Hold (`MODE_HOLD` in the node).

mod common;

use arm_impedance_core::ImpedanceError;
use composition::{to_arm_command, ArmLoop, CompositionError};
use mock_hardware_core::{ArmCommand, ArmCommandMode};

#[test]
fn non_finite_jep_is_rejected_and_the_arm_keeps_its_jep() {
    let mut arm = ArmLoop::with_defaults().expect("default arm loop");
    let q0 = arm.ground_truth().position_rad;
    let jep: [f64; 7] = std::array::from_fn(|i| q0[i] + 0.1);
    arm.set_jep_position(jep).expect("finite JEP");
    arm.run_for(2.0).expect("valid duration");
    for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        let mut q = jep;
        q[2] = bad;
        let err = arm.set_jep_position(q).expect_err("non-finite JEP must be rejected");
        assert!(
            matches!(&err, CompositionError::Impedance(e) if matches!(**e, ImpedanceError::NonFinite { .. })),
            "{err}"
        );
        let names = vec!["arm_j1".to_string()];
        assert!(arm.set_jep_named(&names, &[bad], &[]).is_err());
    }
    assert_eq!(arm.jep().map(|j| j.position_rad), Some(jep));
    arm.run_for(1.0).expect("valid duration");
    let err_deg = common::max_abs_diff_deg(&arm.ground_truth().position_rad, &jep);
    eprintln!("1 s after the rejected JEPs: {err_deg:.4} deg from the kept JEP");
    assert!(err_deg < 0.5);
    assert_eq!(arm.last_command().mode, ArmCommandMode::Effort);
}

#[test]
fn non_finite_state_is_answered_with_hold() {
    let mut arm = ArmLoop::with_defaults().expect("default arm loop");
    let mut q = arm.state().position_rad;
    q[3] = f64::NAN;
    let command = arm.controller_mut().command(&q, &[0.0; 7]);
    assert!(command.is_none());
    assert_eq!(to_arm_command(command.as_ref()), ArmCommand::hold());
    // A finite state gives the controller's efforts and wrist positions, unchanged.
    let s = arm.state();
    let c = arm.controller_mut().command(&s.position_rad, &s.velocity_rad_per_s).expect("finite state");
    assert_eq!(to_arm_command(Some(&c)), ArmCommand::effort(c.effort_nm, c.position_rad));
}
