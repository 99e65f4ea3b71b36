//! JEP step response (paper sec. IV): a JEP step moves the simulated compliant arm to the JEP; every joint is
//! within 0.5 deg of it inside 2 s of simulated time, and stays there.

mod common;

use composition::ArmLoop;

#[test]
fn jep_step_settles_every_joint_within_0_5_deg_inside_2_s_and_stays() {
    let mut arm = ArmLoop::with_defaults().expect("default arm loop");
    let q0 = arm.ground_truth().position_rad;
    // Step every joint: J0..J4 through the impedance law, J5, J6 through the position servo.
    let step_deg: [f64; 7] = [15.0, 15.0, 15.0, -15.0, 20.0, 10.0, -10.0];
    let jep: [f64; 7] = std::array::from_fn(|i| q0[i] + step_deg[i].to_radians());
    let report = arm.set_jep_position(jep).expect("finite JEP");
    assert!(report.clamped.is_empty(), "the test JEP is inside the limits: {:?}", report.clamped);
    // Record the last time any joint was outside the 0.5 deg band, over 3 s.
    let mut last_outside_s = 0.0;
    let mut worst_after_2s_deg: f64 = 0.0;
    arm.run_for_with(3.0, |a| {
        let t = a.ground_truth();
        let err_deg = common::max_abs_diff_deg(&t.position_rad, &jep);
        if err_deg > 0.5 {
            last_outside_s = t.time_s;
        }
        if t.time_s >= 2.0 {
            worst_after_2s_deg = worst_after_2s_deg.max(err_deg);
        }
    })
    .expect("valid duration");
    eprintln!(
        "inside the 0.5 deg band from t = {last_outside_s:.3} s; worst error after 2 s {worst_after_2s_deg:.4} deg"
    );
    assert!(last_outside_s < 2.0, "some joint was outside the 0.5 deg band at t = {last_outside_s} s");
    assert!(worst_after_2s_deg < 0.5);
    assert_eq!(arm.hold_commands(), 0);
}
