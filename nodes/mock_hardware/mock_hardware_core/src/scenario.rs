//! Trial set-ups: the robot already hooked onto a mechanism's handle with its base held still
//! (paper sec. IX: each trial ends its approach at one of four target positions; target 2 puts
//! the handle in the middle of the arm's workspace).
//!
//! [`hooked_start`] chooses, for a mechanism and a hook orientation:
//! 1. the torso lift so the grasp point is `handle_z_in_torso_m` below the torso frame (the
//!    area-maximising height of sec. VIII-A; our Fig. 7 gives -0.16 m for both hooks);
//! 2. the hook-tip pose in the torso frame: `handle_xy_in_torso_m` with the hook orientation's
//!    rotation, solved by IK (eq. 4) for the initial arm posture;
//! 3. the mechanism placement: its grasp point (bar centre) in the crook of the hook: behind the
//!    finger's inner face (towards the robot) by the bar radius, above the shank by its
//!    half-thickness plus the bar radius, with `clearance_m` of air on both faces.
//!
//! The base is at `cfg.base_pose_world`, the mechanism's x axis along the base's x (the robot
//! faces the mechanism squarely).

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use robot_model::{epc_arm_chain, frames, HookOrientation, IkBudget, IkConfig, IkMode, IkSolver, RobotModel};

use crate::config::{SimConfig, ARM_DOF};
use crate::error::{Result, SimError};
use crate::mechanism::{MechanismSpec, PlacedMechanism, REPOSITORY_MECHANISM_DIR};
use crate::sim::Simulation;

/// Half-thickness of the hook's shank along the finger direction (m): the crook's corner is this
/// far from `hook_tip` along its z (urdf/epc_robot.urdf, `hook_link` collision `hook_shank`).
pub const SHANK_HALF_THICKNESS_M: f64 = 0.008;

/// Where the handle is put relative to the robot.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TargetPosition {
    /// Hook tip x, y in the torso frame (m).
    pub handle_xy_in_torso_m: [f64; 2],
    /// Grasp height relative to the torso frame (m).
    pub handle_z_in_torso_m: f64,
    /// Air between the bar and the hook on each face (m).
    pub clearance_m: f64,
}

impl TargetPosition {
    /// The paper's target position 2: the handle in the middle of the planar workspace at the
    /// best torso height (our Fig. 7 workspace at z = -0.16 m spans x 0.12..0.68 m, y
    /// +0.10..-0.65 m; the middle, moved 5 cm out so the pull has room towards the robot).
    pub const TARGET_2: TargetPosition =
        TargetPosition { handle_xy_in_torso_m: [0.56, -0.27], handle_z_in_torso_m: -0.16, clearance_m: 0.001 };
}

/// A trial's initial state.
#[derive(Debug, Clone)]
pub struct HookedStart {
    /// Arm posture (rad).
    pub q_arm: [f64; ARM_DOF],
    /// Torso lift (m).
    pub torso_m: f64,
    /// The mechanism where it must be.
    pub placed: PlacedMechanism,
    /// The hook tip the posture puts in the world.
    pub world_from_hook_tip: Isometry3<f64>,
    /// The hook orientation used.
    pub hook: HookOrientation,
}

impl HookedStart {
    /// A simulation configuration starting from this state (the other fields from `base`).
    pub fn sim_config(&self, base: &SimConfig) -> SimConfig {
        SimConfig { initial_position_rad: self.q_arm, initial_torso_position_m: self.torso_m, ..base.clone() }
    }
}

/// Set up `spec` hooked with `hook` at `target` (see the module docs).
pub fn hooked_start(
    model: &RobotModel,
    cfg: &SimConfig,
    spec: MechanismSpec,
    hook: HookOrientation,
    target: &TargetPosition,
) -> Result<HookedStart> {
    let [bx, by, byaw] = cfg.base_pose_world;
    let world_from_base = Isometry3::from_parts(
        Translation3::new(bx, by, 0.0),
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), byaw),
    );
    let lift = model.chain(frames::BASE, frames::TORSO)?;
    let torso_at_zero = lift.fk(&[0.0])?;
    let torso_world_z = spec.handle_height_m - target.handle_z_in_torso_m;
    let torso_m = torso_world_z - (world_from_base * torso_at_zero).translation.z;
    let j = lift.joints()[0].clone();
    if torso_m < j.lower || torso_m > j.upper {
        return Err(SimError::InvalidArgument {
            what: "handle height".into(),
            reason: format!(
                "{}: a grasp at {:.2} m needs the torso lift at {torso_m:.3} m, outside [{}, {}]",
                spec.name, spec.handle_height_m, j.lower, j.upper
            ),
        });
    }
    let world_from_torso = world_from_base * lift.fk(&[torso_m])?;
    let [x, y] = target.handle_xy_in_torso_m;
    let torso_from_tip =
        Isometry3::from_parts(Translation3::new(x, y, target.handle_z_in_torso_m), hook.target_rotation_in_torso());
    let solver = IkSolver::new(epc_arm_chain(model)?, IkConfig::default())?;
    let seed = [0.35, 0.15, 0.0, 1.3, 0.0, 0.0, 0.0];
    let sol = solver.solve(&torso_from_tip, &seed, IkMode::Pose, IkBudget::deterministic(200)).map_err(|e| {
        SimError::InvalidArgument {
            what: "target position".into(),
            reason: format!("no IK solution for the hook at {torso_from_tip}: {e}"),
        }
    })?;
    let q_arm: [f64; ARM_DOF] = std::array::from_fn(|i| sol.q[i]);
    let world_from_tip = world_from_torso * torso_from_tip;
    let x_tip = world_from_tip.rotation * Vector3::x();
    let z_tip = world_from_tip.rotation * Vector3::z();
    let r = spec.bar_radius_m + target.clearance_m;
    let bar_centre = world_from_tip.translation.vector - r * x_tip + (SHANK_HALF_THICKNESS_M + r) * z_tip;
    // Mechanism frame: x into the mechanism (the hook's approach, horizontal), z up.
    let yaw = x_tip.y.atan2(x_tip.x);
    let world_from_grasp =
        Isometry3::from_parts(Translation3::from(bar_centre), UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw));
    let placed = PlacedMechanism::with_grasp_at(spec, world_from_grasp)?;
    Ok(HookedStart { q_arm, torso_m, placed, world_from_hook_tip: world_from_tip, hook })
}

/// A mechanism by name, a file of the repository's `urdf/mechanisms` (e.g. `right_door_1`), or
/// by path (a name with a `/` or ending in `.urdf`).
pub fn load_mechanism(name_or_path: &str) -> Result<MechanismSpec> {
    if name_or_path.ends_with(".urdf") || name_or_path.contains('/') {
        MechanismSpec::from_file(name_or_path)
    } else {
        MechanismSpec::from_file(format!("{REPOSITORY_MECHANISM_DIR}/{name_or_path}.urdf"))
    }
}

/// The simulation started hooked on `spec` with `hook` at `target` ([`hooked_start`]): built
/// from `cfg` with the hooked posture, the mechanism placed and closed.
pub fn hooked_simulation(
    model: &RobotModel,
    cfg: &SimConfig,
    spec: MechanismSpec,
    hook: HookOrientation,
    target: &TargetPosition,
) -> Result<(Simulation, HookedStart)> {
    let start = hooked_start(model, cfg, spec, hook, target)?;
    let mut sim = Simulation::new(start.sim_config(cfg))?;
    sim.set_mechanism(Some(start.placed.clone()), 0.0)?;
    Ok((sim, start))
}

/// A simulation with the mechanism placed as for the hooked start at `target`, but the base
/// `back_m` further back along its heading and the arm in `cfg`'s initial posture: the robot
/// standing in front of the mechanism before the approach (paper sec. II-A, III: the user clicks
/// the handle from about 1 m away). Also returns the true grasp point (world) with the
/// mechanism closed.
pub fn standing_back_simulation(
    model: &RobotModel,
    cfg: &SimConfig,
    spec: MechanismSpec,
    hook: HookOrientation,
    target: &TargetPosition,
    back_m: f64,
) -> Result<(Simulation, Isometry3<f64>)> {
    if !(back_m.is_finite() && back_m >= 0.0) {
        return Err(SimError::InvalidArgument { what: "back_m".into(), reason: format!("{back_m} must be >= 0") });
    }
    let start = hooked_start(model, cfg, spec, hook, target)?;
    let world_from_grasp = start.placed.world_from_root
        * start.placed.spec.root_from_link(&start.placed.spec.grasp_link, start.placed.spec.limits.0.max(0.0))?;
    let [bx, by, byaw] = cfg.base_pose_world;
    let base_pose_world = [bx - back_m * byaw.cos(), by - back_m * byaw.sin(), byaw];
    let mut sim =
        Simulation::new(SimConfig { base_pose_world, initial_torso_position_m: start.torso_m, ..cfg.clone() })?;
    sim.set_mechanism(Some(start.placed), 0.0)?;
    Ok((sim, world_from_grasp))
}
