//! Mechanisms, hook-handle contact and the wrist F/T sensor.

use mock_hardware_core::mechanism::{load_directory, HandleKind, MechanismSpec};
use mock_hardware_core::{hooked_start, ArmCommand, MechanismKind, SimConfig, Simulation, TargetPosition};
use nalgebra::{DVector, Vector3};
use robot_model::epc_arm_chain;

const DIR: &str = mock_hardware_core::mechanism::REPOSITORY_MECHANISM_DIR;
/// The recessed-handle examples (urdf/mechanisms/recessed/, written by generate.py).
const RECESSED_DIR: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../../urdf/mechanisms/recessed");

fn spec(name: &str) -> MechanismSpec {
    MechanismSpec::from_file(format!("{DIR}/{name}.urdf")).unwrap()
}

/// A hooked simulation of `spec` at target position 2.
fn hooked(spec: MechanismSpec, cfg: SimConfig) -> Simulation {
    let model = robot_model::RobotModel::epc_robot().unwrap();
    let hook = spec.hook;
    let start = hooked_start(&model, &cfg, spec, hook, &TargetPosition::TARGET_2).unwrap();
    let mut sim = Simulation::new(start.sim_config(&cfg)).unwrap();
    sim.set_mechanism(Some(start.placed.clone()), 0.0).unwrap();
    sim
}

/// Effort J0..J4 = -g(q) + J^T f (a force `f_world` at the hook tip; torso frame = world axes
/// here), J5, J6 held at their current angles.
fn pull_command(sim: &Simulation, f_world: Vector3<f64>) -> ArmCommand {
    let chain = epc_arm_chain(sim.model()).unwrap();
    let q = sim.ground_truth().position_rad;
    let g = sim.gravity_torques_nm(&q);
    let jac = chain.jacobian(&q).unwrap();
    let wrench = DVector::from_vec(vec![f_world.x, f_world.y, f_world.z, 0.0, 0.0, 0.0]);
    let tau = jac.transpose() * wrench;
    ArmCommand::effort(std::array::from_fn(|i| -g[i] + tau[i]), [q[5], q[6]])
}

#[test]
fn the_ten_paper_mechanisms_load_and_start_hooked() {
    let all = load_directory(DIR).unwrap();
    assert_eq!(all.len(), 10, "{:?}", all.iter().map(|s| &s.name).collect::<Vec<_>>());
    let rotary = all.iter().filter(|s| s.kind == MechanismKind::Rotary).count();
    assert_eq!(rotary, 7);
    assert!(all.iter().all(|s| s.handle == HandleKind::Bar));
    let model = robot_model::RobotModel::epc_robot().unwrap();
    for s in all {
        let hook = s.hook;
        let name = s.name.clone();
        let start = hooked_start(&model, &SimConfig::default(), s, hook, &TargetPosition::TARGET_2)
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        // The grasp point sits in the crook, within 2 cm of the hook tip.
        let grasp = start.placed.world_from_root.translation.vector;
        let d = (grasp - start.world_from_hook_tip.translation.vector).norm();
        assert!(d < 0.02, "{name}: grasp {d} m from the hook tip");
    }
}

#[test]
fn bad_mechanism_files_are_refused_with_the_reason() {
    let text = std::fs::read_to_string(format!("{DIR}/right_door_1.urdf")).unwrap();
    let e = MechanismSpec::from_urdf_str(&text.replace("hook=\"left\"", "hook=\"down\"")).unwrap_err().to_string();
    assert!(e.contains("hook"), "{e}");
    let e = MechanismSpec::from_urdf_str(&text.replace("friction=\"0.4\"", "friction=\"-1\"")).unwrap_err().to_string();
    assert!(e.contains("friction"), "{e}");
    let e = MechanismSpec::from_urdf_str(&text.replace("<epc_mechanism", "<not_epc")).unwrap_err().to_string();
    assert!(e.contains("epc_mechanism"), "{e}");
    let e = MechanismSpec::from_urdf_str(&text.replace("hook=\"left\"", "hook=\"left\" handle=\"knob\""))
        .unwrap_err()
        .to_string();
    assert!(e.contains("handle = `knob`") && e.contains("recessed"), "{e}");
}

#[test]
fn the_recessed_handles_load_and_start_hooked_behind_the_lip() {
    let all = load_directory(RECESSED_DIR).unwrap();
    assert_eq!(all.len(), 3, "{:?}", all.iter().map(|s| &s.name).collect::<Vec<_>>());
    for s in all {
        assert_eq!(s.handle, HandleKind::Recessed, "{}", s.name);
        let name = s.name.clone();
        let mut sim = hooked(s.clone(), SimConfig::default());
        // At rest in the hooked posture: the finger sits in the pocket, touching nothing hard
        // (no interpenetration pushing the door open).
        for _ in 0..300 {
            let q = sim.ground_truth().position_rad;
            let g = sim.gravity_torques_nm(&q);
            sim.step(&ArmCommand::effort(std::array::from_fn(|i| -g[i]), [q[5], q[6]]));
        }
        let m = sim.ground_truth().mechanism.unwrap();
        assert!(m.opening.abs() < 0.01, "{name}: opened {} at rest", m.opening);
        // Pulled towards the robot, the lip takes the hook's pull and the mechanism opens.
        pull_opens_it(s);
    }
}

#[test]
fn ft_sensor_reads_the_contact_force_of_a_static_pull() {
    // Drawer 1 with a slide that cannot move under 20 N: the hook pulls the bar towards the
    // robot with 20 N and the bar holds it; the sensor (tared at reset) must read the handle
    // pushing the hook away from the robot with 20 N.
    let text = std::fs::read_to_string(format!("{DIR}/drawer_1.urdf")).unwrap();
    let stuck = MechanismSpec::from_urdf_str(&text.replace("friction=\"4\"", "friction=\"500\"")).unwrap();
    let mut sim = hooked(stuck, SimConfig::default());
    let pull = Vector3::new(-20.0, 0.0, 0.0);
    let mut f_world_mean = Vector3::zeros();
    let mut truth_mean = Vector3::zeros();
    let n = 500;
    for k in 0..2000 {
        let cmd = pull_command(&sim, pull);
        let s = sim.step(&cmd);
        if k >= 2000 - n {
            let gt = sim.ground_truth();
            let r = gt.world_from_ft_sensor_link.rotation;
            f_world_mean += r * Vector3::from(s.ft_force_n) / n as f64;
            truth_mean += gt.hook_contact_force_world_n / n as f64;
        }
    }
    let gt = sim.ground_truth();
    assert!(gt.hook_contact_points > 0, "hook lost contact");
    let opening = gt.mechanism.unwrap().opening;
    assert!(opening.abs() < 0.005, "stuck drawer moved {opening} m");
    for (what, f) in [("sensor", f_world_mean), ("contact truth", truth_mean)] {
        assert!((f.x - 20.0).abs() < 2.0 && f.y.abs() < 2.0 && f.z.abs() < 3.0, "{what}: {f:?}");
    }
}

#[test]
fn ft_sensor_reads_a_sideways_load_carried_by_friction() {
    // The same stuck drawer (a horizontal bar hooked from below): pulling 20 N towards the robot
    // and 6 N sideways, along the bar, where only friction (0.7 x 20 N) can hold the hook.
    let text = std::fs::read_to_string(format!("{DIR}/drawer_1.urdf")).unwrap();
    let stuck = MechanismSpec::from_urdf_str(&text.replace("friction=\"4\"", "friction=\"500\"")).unwrap();
    let mut sim = hooked(stuck, SimConfig::default());
    let pull = Vector3::new(-20.0, 6.0, 0.0);
    let mut f_world_mean = Vector3::zeros();
    let mut truth_mean = Vector3::zeros();
    let n = 500;
    for k in 0..2000 {
        let cmd = pull_command(&sim, pull);
        let s = sim.step(&cmd);
        if k >= 2000 - n {
            let gt = sim.ground_truth();
            f_world_mean += gt.world_from_ft_sensor_link.rotation * Vector3::from(s.ft_force_n) / n as f64;
            truth_mean += gt.hook_contact_force_world_n / n as f64;
        }
    }
    assert!(sim.ground_truth().hook_contact_points > 0, "hook lost contact");
    let f = f_world_mean;
    // The sensor reads the contact's friction load (the truth) to within its noise and the
    // hook's weight model...
    assert!((f - truth_mean).norm() < 0.5, "sensor {f:?}, contact truth {truth_mean:?}");
    // ...and that load is the sideways pull, carried by friction: J5, J6 are position-held, so
    // the wrist adds its own share to the Jacobian-transpose command (+-2 N).
    assert!((f.x - 20.0).abs() < 2.0 && (f.y + 6.0).abs() < 2.0 && f.z.abs() < 3.0, "sensor: {f:?}");
}

#[test]
fn pulling_the_hook_opens_a_door_and_a_drawer() {
    for name in ["right_door_1", "left_door_1", "drawer_1"] {
        pull_opens_it(spec(name));
    }
}

/// Hooked on `spec` at target 2, a 15 N pull towards the robot for 0.35 s opens it by more than
/// 2 cm (or rad) with the handle still in the hook: a constant force (not an equilibrium point)
/// accelerates the arm out of its workspace within ~0.6 s; 0.35 s stays inside it.
fn pull_opens_it(spec: MechanismSpec) {
    let name = spec.name.clone();
    let mut sim = hooked(spec, SimConfig::default());
    for _ in 0..350 {
        let cmd = pull_command(&sim, Vector3::new(-15.0, 0.0, 0.0));
        sim.step(&cmd);
    }
    let gt = sim.ground_truth();
    let m = gt.mechanism.unwrap();
    assert!(m.opening > 0.02, "{name}: opening {}", m.opening);
    assert!(gt.hook_contact_points > 0, "{name}: hook lost contact");
    let d = (m.world_from_grasp.translation.vector - gt.world_from_hook_tip.translation.vector).norm();
    assert!(d < 0.03, "{name}: handle {d} m from the hook tip");
}
