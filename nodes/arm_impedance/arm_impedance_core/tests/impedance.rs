//! The impedance law, its damping choice and its input handling.

use arm_impedance_core::*;
use robot_model::{RobotModel, GRAVITY_Z_UP_M_PER_S2};

fn controller() -> ImpedanceController {
    ImpedanceController::new(&RobotModel::epc_robot().unwrap(), ImpedanceGains::default()).unwrap()
}

fn deg(d: [f64; 7]) -> [f64; 7] {
    d.map(f64::to_radians)
}

#[test]
fn default_damping_is_critical_damping_at_the_nominal_posture() {
    let c = controller();
    let kd = critical_damping(c.arm(), &deg(NOMINAL_POSTURE_DEG), &PAPER_STIFFNESS_NM_PER_RAD, DEFAULT_DAMPING_RATIO)
        .unwrap();
    for i in 0..5 {
        assert!(
            (kd[i] - DEFAULT_DAMPING_NMS_PER_RAD[i]).abs() <= 0.01 * kd[i] + 1e-3,
            "J{i}: {} vs {}",
            kd[i],
            DEFAULT_DAMPING_NMS_PER_RAD[i]
        );
    }
}

#[test]
fn effort_is_the_paper_law_with_gravity_compensation() {
    let mut c = controller();
    let q = deg([10.0, 20.0, -5.0, 90.0, 10.0, 5.0, -5.0]);
    let qd = [0.1, -0.2, 0.05, 0.3, -0.4, 0.0, 0.0];
    let q_eq = deg([15.0, 25.0, 0.0, 80.0, 0.0, 10.0, -10.0]);
    c.set_jep(JointEquilibrium { position_rad: q_eq, stiffness_scale: [1.0, 0.5, 1.0, 1.0, 1.0] }).unwrap();
    let cmd = c.command(&q, &qd).unwrap();
    let g = c.arm().gravity_torques(&q, &GRAVITY_Z_UP_M_PER_S2).unwrap();
    let kp = PAPER_STIFFNESS_NM_PER_RAD;
    let kd = DEFAULT_DAMPING_NMS_PER_RAD;
    let scale = [1.0, 0.5, 1.0, 1.0, 1.0];
    for i in 0..5 {
        let expected = -g[i] - scale[i] * kp[i] * (q[i] - q_eq[i]) - kd[i] * qd[i];
        assert!((cmd.effort_nm[i] - expected).abs() < 1e-12, "J{i}");
    }
    assert_eq!(cmd.position_rad, [q_eq[5], q_eq[6]]);
}

#[test]
fn with_no_jep_the_controller_holds_the_current_position_with_gravity_compensation() {
    let mut c = controller();
    let q = deg([0.0, 10.0, 0.0, 60.0, 0.0, 0.0, 0.0]);
    let cmd = c.command(&q, &[0.0; 7]).unwrap();
    let g = c.arm().gravity_torques(&q, &GRAVITY_Z_UP_M_PER_S2).unwrap();
    for i in 0..5 {
        assert!((cmd.effort_nm[i] + g[i]).abs() < 1e-12);
    }
    assert_eq!(c.jep().unwrap().position_rad, q);
}

#[test]
fn a_jep_within_the_margin_of_a_limit_is_clamped_and_reported_beyond_it_rejected_as_is_non_finite() {
    let mut c = controller();
    // J0's upper limit is 120 deg, J3's lower 0 deg; the margin is 0.05 rad (2.9 deg).
    let report = c
        .set_jep(JointEquilibrium {
            position_rad: deg([121.0, 0.0, 0.0, -2.0, 0.0, 0.0, 0.0]),
            stiffness_scale: [1.0; 5],
        })
        .unwrap();
    let joints: Vec<usize> = report.clamped.iter().map(|c| c.0).collect();
    assert_eq!(joints, vec![0, 3]);
    assert!((c.jep().unwrap().position_rad[0] - 120f64.to_radians()).abs() < 1e-9);
    assert_eq!(c.jep().unwrap().position_rad[3], 0.0);
    let before = *c.jep().unwrap();
    for far in [deg([200.0, 0.0, 0.0, 10.0, 0.0, 0.0, 0.0]), [1e9, 0.0, 0.0, 0.5, 0.0, 0.0, 0.0]] {
        let e = c.set_jep(JointEquilibrium { position_rad: far, stiffness_scale: [1.0; 5] }).unwrap_err();
        assert!(matches!(e, ImpedanceError::BeyondLimit { .. }), "{e}");
        assert!(e.to_string().contains("arm_j0") && e.to_string().contains("beyond the joint limits"), "{e}");
    }
    let e = c
        .set_jep(JointEquilibrium { position_rad: [f64::NAN, 0.0, 0.0, 0.5, 0.0, 0.0, 0.0], stiffness_scale: [1.0; 5] })
        .unwrap_err();
    assert!(matches!(e, ImpedanceError::NonFinite { .. }), "{e}");
    assert_eq!(*c.jep().unwrap(), before, "a rejected JEP must not change the JEP");
}

#[test]
fn the_applied_jep_follows_a_far_jep_at_the_slew_limit_and_a_near_one_at_once() {
    let mut c = controller();
    let q = deg([0.0, 20.0, 0.0, 60.0, 0.0, 0.0, 0.0]);
    c.command(&q, &[0.0; 7]).unwrap();
    let mut near = q;
    near[1] += 0.2;
    c.set_jep(JointEquilibrium { position_rad: near, stiffness_scale: [1.0; 5] }).unwrap();
    c.command(&q, &[0.0; 7]).unwrap();
    assert_eq!(*c.applied_jep().unwrap(), near, "0.2 rad: applied in the period it arrives");
    let mut far = near;
    far[0] = 2.0;
    c.set_jep(JointEquilibrium { position_rad: far, stiffness_scale: [1.0; 5] }).unwrap();
    let cmd = c.command(&q, &[0.0; 7]).unwrap();
    let applied = c.applied_jep().unwrap()[0];
    assert!((applied - 0.3).abs() < 1e-12, "at most 0.3 rad at once: {applied}");
    let g = c.arm().gravity_torques(&q, &GRAVITY_Z_UP_M_PER_S2).unwrap();
    assert!(
        (cmd.effort_nm[0] - (-g[0] + PAPER_STIFFNESS_NM_PER_RAD[0] * 0.3)).abs() < 1e-9,
        "the law uses the applied JEP"
    );
    for _ in 0..100 {
        c.command(&q, &[0.0; 7]).unwrap();
    }
    assert!((c.applied_jep().unwrap()[0] - 0.6).abs() < 1e-9, "then 3 rad/s: {}", c.applied_jep().unwrap()[0]);
    assert!(c.slew_limited_periods() >= 100);
}

#[test]
fn named_jep_accepts_subsets_and_rejects_bad_input_with_reasons() {
    let mut c = controller();
    let q_now = deg([5.0, 10.0, 0.0, 45.0, 0.0, 0.0, 0.0]);
    let names: Vec<String> = vec!["arm_j3".into(), "arm_j1".into()];
    c.set_jep_named(&names, &[1.0, 0.2], &[], &q_now).unwrap();
    let jep = c.jep().unwrap().position_rad;
    assert_eq!((jep[0], jep[1], jep[3]), (q_now[0], 0.2, 1.0));
    assert!(matches!(
        c.set_jep_named(&["elbow".into()], &[1.0], &[], &q_now),
        Err(ImpedanceError::UnknownJoint { .. })
    ));
    assert!(matches!(c.set_jep_named(&names, &[1.0], &[], &q_now), Err(ImpedanceError::LengthMismatch { .. })));
    assert!(matches!(c.set_jep_named(&names, &[1.0, 0.1], &[1.0], &q_now), Err(ImpedanceError::ScaleLength { .. })));
    assert!(matches!(c.set_jep_named(&names, &[1.0, 0.1], &[1.0, 3.0], &q_now), Err(ImpedanceError::BadScale { .. })));
    assert!(matches!(
        c.set_jep_named(&names, &[f64::INFINITY, 0.1], &[], &q_now),
        Err(ImpedanceError::NonFinite { .. })
    ));
}

#[test]
fn efforts_saturate_at_the_torque_limits_and_bad_state_gives_no_command() {
    let mut c = controller();
    c.set_jep(JointEquilibrium {
        position_rad: deg([100.0, 100.0, 0.0, 0.0, 100.0, 0.0, 0.0]),
        stiffness_scale: [1.0; 5],
    })
    .unwrap();
    let q = deg([-40.0, -15.0, 0.0, 140.0, -70.0, 0.0, 0.0]);
    // The applied JEP reaches the far JEP at the slew limit (3 rad/s: under a second).
    for _ in 0..1000 {
        c.command(&q, &[0.0; 7]).unwrap();
    }
    let cmd = c.command(&q, &[0.0; 7]).unwrap();
    for (effort, limit) in cmd.effort_nm.iter().zip(DEFAULT_TORQUE_LIMIT_NM) {
        assert!(effort.abs() <= limit + 1e-12);
    }
    assert!(cmd.saturated[1], "{cmd:?}");
    assert!(c.command(&[f64::NAN; 7], &[0.0; 7]).is_none());
}

#[test]
fn gains_are_validated_and_a_bad_set_keeps_the_old_gains() {
    let mut c = controller();
    let mut bad = ImpedanceGains::default();
    bad.damping_nms_per_rad[2] = -1.0;
    let e = c.set_gains(bad).unwrap_err();
    assert!(e.to_string().contains("damping_nms_per_rad[2]"), "{e}");
    assert_eq!(*c.gains(), ImpedanceGains::default());
}
