//! The simulation-control services' requests (`~/reset`, `~/apply_wrench`), checked and carried
//! out on the simulation between two steps; each refusal says why and changes nothing.

use mock_hardware_core::{hooked_simulation, load_mechanism, standing_back_simulation, Simulation, TargetPosition};
use msg_conversions::first_non_finite;
use msg_conversions::time::duration_s;
use nalgebra::Vector3;
use robot_model::{frames, RobotModel};

use crate::Params;

/// The simulation hooked on `mechanism` (a name in `urdf/mechanisms` or a path) at target
/// position 2 with the hook its file names, or without a mechanism (empty).
pub fn build_sim(cfg: &mock_hardware_core::SimConfig, mechanism: &str, back_m: f64) -> Result<Simulation, String> {
    if mechanism.is_empty() {
        return Simulation::new(cfg.clone()).map_err(|e| e.to_string());
    }
    let spec = load_mechanism(mechanism).map_err(|e| e.to_string())?;
    let model = RobotModel::epc_robot().map_err(|e| e.to_string())?;
    let hook = spec.hook;
    if back_m > 0.0 {
        let (sim, _) = standing_back_simulation(&model, cfg, spec, hook, &TargetPosition::TARGET_2, back_m)
            .map_err(|e| e.to_string())?;
        return Ok(sim);
    }
    let (sim, _) = hooked_simulation(&model, cfg, spec, hook, &TargetPosition::TARGET_2).map_err(|e| e.to_string())?;
    Ok(sim)
}

/// `~/apply_wrench`: a force and torque (frame `world`) at a link's origin for a duration (0 = until
/// reset).
pub fn apply_wrench(sim: &mut Simulation, req: &epc_msgs::epc_msgs::srv::ApplyWrenchRequest) -> Result<String, String> {
    if let Some((field, value)) = first_non_finite(req) {
        return Err(format!("field `{field}` is {value}"));
    }
    if !(req.frame_id.is_empty() || req.frame_id == "world") {
        return Err(format!("frame_id `{}`: only `world` is supported", req.frame_id));
    }
    let d = duration_s(&req.duration);
    if d < 0.0 {
        return Err(format!("negative duration {d} s"));
    }
    let w = &req.wrench;
    sim.apply_external_wrench(
        &req.link_name,
        Vector3::new(w.force.x, w.force.y, w.force.z),
        Vector3::new(w.torque.x, w.torque.y, w.torque.z),
        d,
    )
    .map_err(|e| e.to_string())?;
    Ok(format!(
        "applying ({:.2}, {:.2}, {:.2}) N at {} for {}",
        w.force.x,
        w.force.y,
        w.force.z,
        req.link_name,
        if d == 0.0 { "until reset".to_string() } else { format!("{d} s") }
    ))
}

/// `~/reset`: named joints to positions (the others to the initial posture), or hooked on one
/// mechanism of `urdf/mechanisms` (a file name, not a path); a new seed rebuilds the simulation.
pub fn reset(
    sim: &mut Simulation,
    params: &Params,
    req: &epc_msgs::epc_msgs::srv::ResetSimulationRequest,
) -> Result<String, String> {
    if req.name.len() != req.position.len() {
        return Err(format!("{} names but {} positions", req.name.len(), req.position.len()));
    }
    if req.mechanisms.len() > 1 {
        return Err(format!("{} mechanisms: one at a time is simulated", req.mechanisms.len()));
    }
    if let Some(name) = req.mechanisms.first() {
        if name.contains('/') || name.ends_with(".urdf") {
            return Err(format!("mechanism `{name}`: a service request names a file of urdf/mechanisms, not a path"));
        }
        if !req.name.is_empty() {
            return Err("give either joint positions or a mechanism (it sets the hooked posture)".into());
        }
        let mut cfg = sim.config().clone();
        if req.seed != 0 {
            cfg.seed = req.seed;
        }
        *sim = build_sim(&cfg, name, params.start_back_m)?;
        return Ok(if params.start_back_m > 0.0 {
            format!(
                "standing {} m back from `{name}` (target position 2), seed {}",
                params.start_back_m,
                sim.config().seed
            )
        } else {
            format!("hooked on `{name}` at target position 2, seed {}", sim.config().seed)
        });
    }
    let mut q = params.sim.initial_position_rad;
    let mut torso = params.sim.initial_torso_position_m;
    let names = Simulation::arm_joint_names();
    for (n, &v) in req.name.iter().zip(&req.position) {
        if !v.is_finite() {
            return Err(format!("{n}: {v} is not finite"));
        }
        if n == frames::TORSO_LIFT_JOINT {
            torso = v;
        } else if let Some(i) = names.iter().position(|j| j == n) {
            q[i] = v;
        } else {
            return Err(format!("unknown joint `{n}`"));
        }
    }
    if req.seed != 0 && req.seed != sim.config().seed {
        let mut cfg = sim.config().clone();
        cfg.seed = req.seed;
        let mechanism = sim.mechanism().cloned();
        *sim = Simulation::new(cfg).map_err(|e| e.to_string())?;
        if mechanism.is_some() {
            sim.set_mechanism(mechanism, 0.0).map_err(|e| e.to_string())?;
        }
    }
    sim.reset(&q, torso).map_err(|e| e.to_string())?;
    Ok(format!(
        "reset to q = {:?} deg, torso {torso:.3} m, seed {}",
        q.map(|v| (v.to_degrees() * 10.0).round() / 10.0),
        sim.config().seed
    ))
}
