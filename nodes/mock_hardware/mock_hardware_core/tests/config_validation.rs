//! Config validation names the bad field; YAML with unknown fields is refused; errors of the
//! run-time API carry their context.

use mock_hardware_core::{SimConfig, SimError, Simulation};
use nalgebra::Vector3;

fn field_of(cfg: SimConfig) -> String {
    match cfg.validate().and_then(|_| Simulation::new(cfg).map(|_| ())) {
        Err(SimError::InvalidConfig { field, .. }) => field,
        other => panic!("expected InvalidConfig, got {other:?}"),
    }
}

#[test]
fn bad_config_fields_are_rejected_by_name() {
    let d = SimConfig::default;
    assert_eq!(field_of(SimConfig { dt_s: 0.0, ..d() }), "dt_s");
    assert_eq!(field_of(SimConfig { dt_s: f64::NAN, ..d() }), "dt_s");
    let mut c = d();
    c.sea[2].spring_stiffness_nm_per_rad = -1.0;
    assert_eq!(field_of(c), "sea[2].spring_stiffness_nm_per_rad");
    let mut c = d();
    c.sea[4].torque_bandwidth_hz = 0.5;
    assert_eq!(field_of(c), "sea[4].torque_bandwidth_hz");
    let mut c = d();
    c.sea[0].torque_bandwidth_hz = 500.0;
    assert_eq!(field_of(c), "sea[0].torque_bandwidth_hz");
    let mut c = d();
    c.sea[6].motor_inertia_kg_m2 = 0.0;
    assert_eq!(field_of(c), "sea[6].motor_inertia_kg_m2");
    assert_eq!(field_of(SimConfig { solver_iterations: 0, ..d() }), "solver_iterations");
    assert_eq!(field_of(SimConfig { torso_speed_limit_m_per_s: -0.1, ..d() }), "torso_speed_limit_m_per_s");
    assert_eq!(field_of(SimConfig { effort_noise_std_nm: -1.0, ..d() }), "effort_noise_std_nm");
    let mut c = d();
    c.joint_damping_nms_per_rad[3] = f64::INFINITY;
    assert_eq!(field_of(c), "joint_damping_nms_per_rad[3]");
    let mut c = d();
    c.initial_position_rad[3] = -0.5; // elbow limit is [0, 144] deg
    assert_eq!(field_of(c), "initial_position_rad[3]");
    assert_eq!(field_of(SimConfig { initial_torso_position_m: 2.0, ..d() }), "initial_torso_position_m");
    assert_eq!(
        field_of(SimConfig { urdf_path: Some("x.urdf".into()), urdf_text: Some(String::new()), ..d() }),
        "urdf_text"
    );
    assert!(SimConfig::default().validate().is_ok());
}

#[test]
fn yaml_config_with_unknown_field_is_refused_and_partial_yaml_keeps_defaults() {
    let err = serde_yaml::from_str::<SimConfig>("dt_s: 0.001\nstifness: 3\n").unwrap_err();
    assert!(err.to_string().contains("stifness"), "{err}");
    let cfg: SimConfig = serde_yaml::from_str("seed: 42\nsolver_iterations: 2\n").unwrap();
    assert_eq!(cfg.seed, 42);
    assert_eq!(cfg.dt_s, 0.001);
    assert!(serde_yaml::from_str::<SimConfig>("sea:\n  - {spring_stiffness_nm_per_rad: 1}\n").is_err());
}

#[test]
fn run_time_errors_carry_their_context() {
    let mut sim = Simulation::new(SimConfig::default()).unwrap();
    assert!(matches!(
        sim.apply_external_wrench("no_such_link", Vector3::zeros(), Vector3::zeros(), 1.0),
        Err(SimError::UnknownLink { .. })
    ));
    assert!(matches!(
        sim.apply_external_wrench("hook_tip", Vector3::new(f64::NAN, 0.0, 0.0), Vector3::zeros(), 1.0),
        Err(SimError::NonFinite { .. })
    ));
    assert!(matches!(
        sim.apply_external_wrench("hook_tip", Vector3::zeros(), Vector3::zeros(), -1.0),
        Err(SimError::InvalidArgument { .. })
    ));
    let mut q = SimConfig::default().initial_position_rad;
    q[0] = 3.0;
    match sim.reset(&q, 0.4) {
        Err(SimError::OutOfLimit { joint, .. }) => assert_eq!(joint, "arm_j0"),
        other => panic!("{other:?}"),
    }
    q[0] = f64::NAN;
    assert!(matches!(sim.reset(&q, 0.4), Err(SimError::NonFinite { .. })));
    assert!(matches!(sim.reset(&SimConfig::default().initial_position_rad, 0.9), Err(SimError::OutOfLimit { .. })));
}
