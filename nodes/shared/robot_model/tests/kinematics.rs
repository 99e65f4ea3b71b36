//! Behaviour of the URDF model, chains, FK, Jacobian, gravity torques and IK.

use std::f64::consts::FRAC_PI_2;

use nalgebra::{Isometry3, Translation3, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use robot_model::{
    epc_arm_chain, frames, HookOrientation, IkBudget, IkConfig, IkError, IkMode, IkSolver, KinematicsError, RobotModel,
    SerialChain, GRAVITY_Z_UP_M_PER_S2,
};

fn model() -> RobotModel {
    RobotModel::epc_robot().expect("repository URDF loads")
}

fn random_q(chain: &SerialChain, rng: &mut ChaCha8Rng) -> Vec<f64> {
    chain.joints().iter().map(|j| rng.random_range(j.lower..=j.upper)).collect()
}

fn assert_close(a: f64, b: f64, tol: f64, what: &str) {
    assert!((a - b).abs() <= tol, "{what}: {a} vs {b} (tol {tol})");
}

#[test]
fn urdf_loads_with_all_named_frames() {
    let m = model();
    let mut names = vec![
        frames::BASE,
        frames::TORSO,
        frames::FT_SENSOR,
        frames::HOOK,
        frames::HOOK_TIP,
        frames::FLOOR_CAMERA,
        frames::FLOOR_CAMERA_OPTICAL,
        frames::FRONT_CAMERA,
        frames::FRONT_CAMERA_OPTICAL,
        frames::LASER,
    ];
    names.extend(frames::WHEELS);
    names.extend(frames::ARM_LINKS);
    for n in names {
        assert!(m.has_link(n), "missing link {n}");
    }
    for j in frames::ARM_JOINTS
        .iter()
        .chain(&[frames::TORSO_LIFT_JOINT, frames::LASER_TILT_JOINT, "ft_sensor_joint"])
        .chain(&["wheel_fl_joint", "wheel_fr_joint", "wheel_rl_joint", "wheel_rr_joint"])
    {
        m.joint(j).unwrap_or_else(|e| panic!("{e}"));
    }
    assert_eq!(m.links[m.root].name, frames::BASE);
    // The same file on disk loads too.
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../../urdf/epc_robot.urdf");
    assert_eq!(RobotModel::from_urdf_file(path).expect("file loads").links.len(), m.links.len());
}

#[test]
fn arm_joint_limits_are_the_released_code_limits() {
    let chain = epc_arm_chain(&model()).unwrap();
    let max_deg = [120.0, 122.15, 77.5, 144.0, 122.0, 45.0, 45.0];
    let min_deg = [-47.61, -20.0, -77.5, 0.0, -80.0, -45.0, -45.0];
    assert_eq!(chain.dof(), 7);
    assert_eq!(chain.joint_names(), frames::ARM_JOINTS.to_vec());
    for (i, j) in chain.joints().iter().enumerate() {
        assert_close(j.upper.to_degrees(), max_deg[i], 1e-4, "upper");
        assert_close(j.lower.to_degrees(), min_deg[i], 1e-4, "lower");
    }
}

#[test]
fn zero_pose_hook_tip_hangs_below_the_shoulder_by_the_link_lengths() {
    let chain = epc_arm_chain(&model()).unwrap();
    let torso_from_hook_tip = chain.fk(&[0.0; 7]).unwrap();
    let p = torso_from_hook_tip.translation.vector;
    assert_close(p.x, 0.00635, 1e-9, "x");
    assert_close(p.y, -(0.18493 + 0.03175), 1e-9, "y");
    assert_close(p.z, -(0.27795 + 0.27853 + 0.12818), 1e-9, "z");
    // hook_tip x (approach) along the forearm = down; finger (z) forward.
    let r = torso_from_hook_tip.rotation;
    assert!((r * Vector3::x() - -Vector3::z()).norm() < 1e-9);
    assert!((r * Vector3::z() - Vector3::x()).norm() < 1e-9);
    // The wrist (arm_link6) is 0.12818 m above the tip.
    let wrist = chain.fk_link(&[0.0; 7], "arm_link6").unwrap().translation.vector;
    assert_close(p.z - wrist.z, -0.12818, 1e-9, "hook length");
}

#[test]
fn arm_straight_forward_holds_the_hook_up() {
    let chain = epc_arm_chain(&model()).unwrap();
    let mut q = [0.0; 7];
    q[0] = FRAC_PI_2;
    let t = chain.fk(&q).unwrap();
    assert!(t.rotation.angle_to(&HookOrientation::Up.target_rotation_in_torso()) < 1e-9);
    let p = t.translation.vector;
    assert_close(p.x, 0.68466, 1e-9, "x");
    assert_close(p.y, -0.21668, 1e-9, "y");
    assert_close(p.z, 0.00635, 1e-9, "z");
}

#[test]
fn hook_orientations_point_the_finger_up_and_left_and_approach_forward() {
    assert!((HookOrientation::Up.finger_direction_in_torso() - Vector3::z()).norm() < 1e-12);
    assert!((HookOrientation::Left.finger_direction_in_torso() - Vector3::y()).norm() < 1e-12);
    for o in HookOrientation::ALL {
        assert!((o.approach_direction_in_torso() - Vector3::x()).norm() < 1e-12);
    }
}

#[test]
fn positive_shoulder_roll_swings_the_right_arm_away_from_the_body() {
    let chain = epc_arm_chain(&model()).unwrap();
    let mut q = [0.0; 7];
    q[1] = 0.5;
    assert!(chain.fk(&q).unwrap().translation.y < -0.3);
    q[1] = 0.0;
    q[3] = 1.0; // elbow flexion lifts the forearm forward
    assert!(chain.fk(&q).unwrap().translation.x > 0.2);
}

#[test]
fn base_chain_includes_the_torso_lift() {
    let m = model();
    let chain = m.chain(frames::BASE, frames::HOOK_TIP).unwrap();
    assert_eq!(chain.dof(), 8);
    assert_eq!(chain.joint_names()[0], frames::TORSO_LIFT_JOINT);
    let mut q = vec![0.0; 8];
    let low = chain.fk(&q).unwrap();
    assert_close(low.translation.z, 0.70 - 0.68466, 1e-9, "tip above floor at lowest torso");
    q[0] = 0.5;
    let high = chain.fk(&q).unwrap();
    assert_close(high.translation.z - low.translation.z, 0.5, 1e-12, "lift");
    assert_close(chain.fk_link(&q, frames::TORSO).unwrap().translation.z, 1.2, 1e-12, "torso height");
    let lift = m.joint(frames::TORSO_LIFT_JOINT).unwrap();
    assert!(lift.velocity >= 0.05 && lift.velocity <= 0.1);
}

#[test]
fn optical_frames_look_along_z_with_x_right_and_y_down() {
    let m = model();
    let c = m.chain(frames::BASE, frames::FLOOR_CAMERA_OPTICAL).unwrap();
    let r = c.fk(&[]).unwrap().rotation;
    assert!((r * Vector3::z() - -Vector3::z()).norm() < 1e-9, "floor camera looks down");
    let c = m.chain(frames::TORSO, frames::FRONT_CAMERA_OPTICAL).unwrap();
    let r = c.fk(&[]).unwrap().rotation;
    let z = r * Vector3::z();
    assert!(z.x > 0.9 && z.z < 0.0, "front camera looks forward and slightly down: {z:?}");
    assert!((r * Vector3::x() - -Vector3::y()).norm() < 1e-9, "image x = robot right");
}

#[test]
fn unknown_frames_and_bad_joint_vectors_are_reported_with_their_values() {
    let m = model();
    match m.chain(frames::TORSO, "no_such_link") {
        Err(KinematicsError::UnknownLink { name }) => assert_eq!(name, "no_such_link"),
        other => panic!("{other:?}"),
    }
    assert!(matches!(m.chain(frames::HOOK_TIP, frames::TORSO), Err(KinematicsError::NoChain { .. })));
    let chain = epc_arm_chain(&m).unwrap();
    assert!(matches!(chain.fk(&[0.0; 6]), Err(KinematicsError::WrongJointCount { expected: 7, got: 6 })));
    let mut q = [0.0; 7];
    q[3] = -0.1;
    match chain.check_limits(&q) {
        Err(KinematicsError::OutOfLimit { joint, position, min, max }) => {
            assert_eq!(joint, "arm_j3");
            assert_eq!(position, -0.1);
            assert_eq!(min, 0.0);
            assert_close(max, 144f64.to_radians(), 1e-9, "max");
        }
        other => panic!("{other:?}"),
    }
}

fn check_jacobian(chain: &SerialChain, seed: u64) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let h = 1e-6;
    for _ in 0..50 {
        let q = random_q(chain, &mut rng);
        let jac = chain.jacobian(&q).unwrap();
        let t0 = chain.fk(&q).unwrap();
        for i in 0..chain.dof() {
            let mut qp = q.clone();
            qp[i] += h;
            let mut qm = q.clone();
            qm[i] -= h;
            let tp = chain.fk(&qp).unwrap();
            let tm = chain.fk(&qm).unwrap();
            let v = (tp.translation.vector - tm.translation.vector) / (2.0 * h);
            let w = (tp.rotation * tm.rotation.inverse()).scaled_axis() / (2.0 * h);
            for k in 0..3 {
                assert_close(jac[(k, i)], v[k], 1e-7, "linear column");
                assert_close(jac[(k + 3, i)], w[k], 1e-7, "angular column");
            }
        }
        assert!(t0.translation.vector.iter().all(|v| v.is_finite()));
    }
}

#[test]
fn jacobian_matches_finite_differences_of_fk_at_random_configurations() {
    let m = model();
    check_jacobian(&epc_arm_chain(&m).unwrap(), 1);
    check_jacobian(&m.chain(frames::BASE, frames::HOOK_TIP).unwrap(), 2);
}

#[test]
fn gravity_torques_are_the_negative_gradient_of_potential_energy() {
    let m = model();
    for (chain, seed) in [(epc_arm_chain(&m).unwrap(), 3), (m.chain(frames::BASE, frames::HOOK_TIP).unwrap(), 4)] {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let g = GRAVITY_Z_UP_M_PER_S2;
        let h = 1e-6;
        for _ in 0..50 {
            let q = random_q(&chain, &mut rng);
            let tau = chain.gravity_torques(&q, &g).unwrap();
            for i in 0..chain.dof() {
                let mut qp = q.clone();
                qp[i] += h;
                let mut qm = q.clone();
                qm[i] -= h;
                let dv = (chain.potential_energy_j(&qp, &g).unwrap() - chain.potential_energy_j(&qm, &g).unwrap())
                    / (2.0 * h);
                assert_close(tau[i], -dv, 1e-6, "g_i = -dV/dq_i");
            }
        }
    }
}

#[test]
fn gravity_pulls_a_forward_arm_down_and_the_lift_carries_the_whole_upper_body() {
    let m = model();
    let chain = epc_arm_chain(&m).unwrap();
    let mut q = [0.0; 7];
    q[0] = FRAC_PI_2;
    let tau = chain.gravity_torques(&q, &GRAVITY_Z_UP_M_PER_S2).unwrap();
    // J0 axis is -y: gravity on a forward arm rotates it about +y, i.e. negative J0 torque, of
    // the order of arm mass * g * lever (about 6 kg * 9.81 * 0.3 m).
    assert!(tau[0] < -10.0 && tau[0] > -30.0, "tau0 = {}", tau[0]);
    let base = m.chain(frames::BASE, frames::HOOK_TIP).unwrap();
    let tau = base.gravity_torques(&[0.0; 8], &GRAVITY_Z_UP_M_PER_S2).unwrap();
    assert_close(tau[0], -9.81 * base.moving_mass_kg(), 1e-9, "lift force");
    assert!(base.moving_mass_kg() > 10.0);
}

fn arm_solver() -> IkSolver {
    IkSolver::new(epc_arm_chain(&model()).unwrap(), IkConfig::default()).unwrap()
}

#[test]
fn ik_reaches_random_reachable_hook_poses_from_a_mid_range_seed() {
    let solver = arm_solver();
    let chain = solver.chain();
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let seed = chain.mid_range();
    let tol = solver.config().tolerance;
    for _ in 0..200 {
        let q_true = random_q(chain, &mut rng);
        let target = chain.fk(&q_true).unwrap();
        let sol = solver.solve(&target, &seed, IkMode::Pose, IkBudget::deterministic(200)).expect("solves");
        chain.check_limits(&sol.q).expect("solution within limits");
        let reached = chain.fk(&sol.q).unwrap();
        assert!((reached.translation.vector - target.translation.vector).norm() <= tol.position_m);
        assert!(reached.rotation.angle_to(&target.rotation) <= tol.rotation_rad);
    }
}

#[test]
fn ik_position_mode_ignores_orientation() {
    let solver = arm_solver();
    let target = Isometry3::from_parts(Translation3::new(0.45, -0.25, -0.25), Default::default());
    let sol =
        solver.solve(&target, &solver.chain().mid_range(), IkMode::Position, IkBudget::deterministic(50)).unwrap();
    let reached = solver.chain().fk(&sol.q).unwrap();
    assert!((reached.translation.vector - target.translation.vector).norm() <= 1e-4);
}

#[test]
fn ik_is_reproducible_without_a_time_budget() {
    let solver = arm_solver();
    let target =
        Isometry3::from_parts(Translation3::new(0.5, -0.2, -0.3), HookOrientation::Left.target_rotation_in_torso());
    let a = solver.solve(&target, &[0.0; 7], IkMode::Pose, IkBudget::deterministic(300)).unwrap();
    let b = solver.solve(&target, &[0.0; 7], IkMode::Pose, IkBudget::deterministic(300)).unwrap();
    assert_eq!(a, b);
}

#[test]
fn ik_reports_unreachable_targets_and_bad_seeds() {
    let solver = arm_solver();
    let far = Isometry3::translation(2.0, 0.0, 0.0);
    match solver.solve(&far, &[0.0; 7], IkMode::Position, IkBudget::deterministic(5)) {
        Err(IkError::NotConverged { restarts, best_position_error_m, best_q, .. }) => {
            assert_eq!(restarts, 5);
            assert!(best_position_error_m > 1.0);
            solver.chain().check_limits(&best_q).unwrap();
        }
        other => panic!("{other:?}"),
    }
    assert!(matches!(
        solver.solve(&far, &[0.0; 3], IkMode::Pose, IkBudget::default()),
        Err(IkError::WrongSeedLength { expected: 7, got: 3 })
    ));
    assert!(matches!(
        solver.solve(&Isometry3::translation(f64::NAN, 0.0, 0.0), &[0.0; 7], IkMode::Pose, IkBudget::default()),
        Err(IkError::NonFinite)
    ));
}

#[test]
fn ik_config_validation_names_the_bad_field() {
    let cfg = IkConfig { damping_bias_m2: -1.0, ..IkConfig::default() };
    match IkSolver::new(epc_arm_chain(&model()).unwrap(), cfg) {
        Err(KinematicsError::InvalidParameter { name, .. }) => assert_eq!(name, "damping_bias_m2"),
        other => panic!("{other:?}"),
    }
}

/// M(q) is symmetric positive definite, the torso lift carries the whole moving mass, and the
/// arm's kinetic energy 1/2 qd^T M qd equals the sum over its URDF links of 1/2 m |v_c|^2 +
/// 1/2 w^T I w, with v_c and w from central differences of forward kinematics.
#[test]
fn mass_matrix_is_spd_and_matches_kinetic_energy_from_finite_differences() {
    use nalgebra::{DVector, UnitQuaternion};
    let model = robot_model::RobotModel::epc_robot().unwrap();
    let with_torso = model.chain("base_link", "hook_tip").unwrap();
    let m = with_torso.mass_matrix(&[0.3, 0.4, 0.2, -0.3, 1.1, 0.5, 0.2, -0.1]).unwrap();
    assert!((&m - m.transpose()).abs().max() < 1e-12);
    assert!(m.clone().symmetric_eigen().eigenvalues.min() > 0.0);
    assert!((m[(0, 0)] - with_torso.moving_mass_kg()).abs() < 1e-9);

    let arm = model.chain("torso_link", "hook_tip").unwrap();
    let links: Vec<&str> = [
        "arm_link0",
        "arm_link1",
        "arm_link2",
        "arm_link3",
        "arm_link4",
        "arm_link5",
        "arm_link6",
        "ft_sensor_link",
        "hook_link",
        "hook_tip",
    ]
    .into_iter()
    .filter(|l| model.has_link(l))
    .collect();
    let q = DVector::from_vec(vec![0.4, 0.3, -0.2, 1.2, 0.5, -0.3, 0.2]);
    let qd = DVector::from_vec(vec![0.5, -0.4, 0.3, 0.2, -0.6, 0.7, 0.1]);
    let h = 1e-6;
    let (qp, qm) = (&q + &qd * h, &q - &qd * h);
    let mut t_fd = 0.0;
    for name in &links {
        let inertial = model.links[model.link_id(name).unwrap()].inertial;
        let (tp, tm, t0) = (
            arm.fk_link(qp.as_slice(), name).unwrap(),
            arm.fk_link(qm.as_slice(), name).unwrap(),
            arm.fk_link(q.as_slice(), name).unwrap(),
        );
        let v = ((tp * inertial.com_link_m) - (tm * inertial.com_link_m)) / (2.0 * h);
        let dr: UnitQuaternion<f64> = tp.rotation * tm.rotation.inverse();
        let w = dr.scaled_axis() / (2.0 * h);
        let r = t0.rotation.to_rotation_matrix();
        let i_world = r.matrix() * inertial.inertia_com_link_kg_m2 * r.matrix().transpose();
        t_fd += 0.5 * inertial.mass_kg * v.norm_squared() + 0.5 * w.dot(&(i_world * w));
    }
    let m_arm = arm.mass_matrix(q.as_slice()).unwrap();
    let t_m = 0.5 * qd.dot(&(&m_arm * &qd));
    assert!(t_fd > 1e-3, "{t_fd}");
    assert!((t_m - t_fd).abs() < 1e-6 * t_fd.max(1.0), "1/2 qd^T M qd = {t_m}, links = {t_fd}");
}
