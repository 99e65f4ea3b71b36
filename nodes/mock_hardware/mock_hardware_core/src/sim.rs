//! The simulation: rapier multibody + SEA models + sensors, stepped at `dt_s` (paper sec. IV:
//! the compliant arm the 1 kHz impedance controller drives).
//!
//! Each [`Simulation::step`]:
//! 1. a non-finite command becomes `Hold` (and is counted);
//! 2. per joint, the actuator controller computes the motor torque from the state at the start
//!    of the step (torque loop for J0..J4 in `Effort`; gravity-offset position servo for J5,
//!    J6; a servo holding the latched motor angles for all joints in `Hold`), and the motor is
//!    integrated (see [`crate::sea`]);
//! 3. the new motor angles become the rest angles of rapier's implicit joint springs
//!    (stiffness `k_s`), so the joint sees `tau_s = k_s (theta_m - q)` integrated implicitly
//!    (stable on the light wrist links); the torso's kinematic DoF gets its profile velocity;
//!    user forces are cleared and the active external wrenches re-applied; with the omni base,
//!    its drive, slip process and wheel-floor contacts put their forces on the base body
//!    ([`crate::omni_base`]);
//! 4. rapier steps; the sensors are sampled (seeded Gaussian noise) into [`ArmState`].

// Per-joint state lives in parallel fixed-size arrays indexed by joint number.
#![allow(clippy::needless_range_loop)]

use nalgebra::{Isometry3, Unit, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rapier3d_f64::prelude::*;
use robot_model::{epc_arm_chain, frames, RobotModel, SerialChain, GRAVITY_Z_UP_M_PER_S2};

use crate::config::{BaseMode, SimConfig, ARM_DOF, TORQUE_DOF};
use crate::error::{Result, SimError};
use crate::mechanism::{self, MechanismBodies, MechanismKind, PlacedMechanism};
use crate::omni_base::{ContactKinematics, OmniBase, PlanarPose, PlanarTwist, WheelGeometry, WHEELS, WHEEL_JOINTS};
use crate::perception::scene::{FloorPattern, Scene, SurfaceKind, VisualModel, PANEL_ALBEDO, ROBOT_ALBEDO};
use crate::sea::{self, MotorState, TorqueLoopGains};
use crate::world::{to_glam, to_isometry, to_na, RobotWorld};

/// How far beyond its limits a torso target is clamped rather than refused (m).
pub const TORSO_LIMIT_MARGIN_M: f64 = 0.01;

/// What the arm command asks of the actuators.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ArmCommandMode {
    /// J0..J4 track `effort_nm` (torque loop), J5, J6 go to `position_rad`.
    Effort,
    /// Every motor holds its angle from the moment Hold began (the safe state): the arm rests
    /// on its springs.
    #[default]
    Hold,
}

/// One command to the arm's actuators.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ArmCommand {
    /// Effort or Hold.
    pub mode: ArmCommandMode,
    /// Joint torques J0..J4 (Nm), clamped to the URDF joint effort limits.
    pub effort_nm: [f64; TORQUE_DOF],
    /// Joint positions J5, J6 (rad), clamped to the joint limits.
    pub position_rad: [f64; 2],
}

impl ArmCommand {
    /// Hold.
    pub fn hold() -> Self {
        Self::default()
    }

    /// Effort command.
    pub fn effort(effort_nm: [f64; TORQUE_DOF], position_rad: [f64; 2]) -> Self {
        Self { mode: ArmCommandMode::Effort, effort_nm, position_rad }
    }

    fn is_finite(&self) -> bool {
        self.effort_nm.iter().chain(self.position_rad.iter()).all(|v| v.is_finite())
    }
}

/// The measured arm state (what the hardware reports each step; sensor noise included).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ArmState {
    /// Steps since reset.
    pub step: u64,
    /// Simulated time since reset (s) = step * dt.
    pub time_s: f64,
    /// Joint angles J0..J6 (rad, MEKA angles), encoder noise included.
    pub position_rad: [f64; ARM_DOF],
    /// Joint velocities (rad/s), noise included.
    pub velocity_rad_per_s: [f64; ARM_DOF],
    /// Measured joint torques = spring deflection torques (Nm), noise included.
    pub effort_nm: [f64; ARM_DOF],
    /// Torso lift position (m), noise included.
    pub torso_position_m: f64,
    /// Wrist F/T sensor: force the environment exerts on the hook, in `ft_sensor_link` (N),
    /// tared ([`Simulation::tare_ft`]), bias and noise included.
    pub ft_force_n: [f64; 3],
    /// Wrist F/T torque on the hook about the sensor origin, in `ft_sensor_link` (Nm), tared.
    pub ft_torque_nm: [f64; 3],
}

/// Ground truth of the mechanism in the world.
#[derive(Debug, Clone, PartialEq)]
pub struct MechanismTruth {
    /// Mechanism (URDF robot) name.
    pub name: String,
    /// Rotary or prismatic.
    pub kind: MechanismKind,
    /// Name of its joint.
    pub joint: String,
    /// Opening (rad or m; 0 = closed).
    pub opening: f64,
    /// Opening rate (rad/s or m/s).
    pub opening_rate: f64,
    /// A point on the joint axis (rotary: the hinge) in the world (m).
    pub axis_point_world_m: Vector3<f64>,
    /// Unit joint axis in the world (rotary: positive = opening; prismatic: opening direction).
    pub axis_world: Vector3<f64>,
    /// Pose of the grasp point (handle bar centre) in the world.
    pub world_from_grasp: Isometry3<f64>,
}

/// Everything true about the simulated robot (for tests and tools, never for controllers).
#[derive(Debug, Clone, PartialEq)]
pub struct GroundTruth {
    /// Steps since reset.
    pub step: u64,
    /// Simulated time (s).
    pub time_s: f64,
    /// True joint angles (rad).
    pub position_rad: [f64; ARM_DOF],
    /// True joint velocities (rad/s).
    pub velocity_rad_per_s: [f64; ARM_DOF],
    /// True spring torques k_s (theta_m - q) (Nm).
    pub spring_torque_nm: [f64; ARM_DOF],
    /// Motor angles, joint side (rad).
    pub motor_position_rad: [f64; ARM_DOF],
    /// Motor velocities, joint side (rad/s).
    pub motor_velocity_rad_per_s: [f64; ARM_DOF],
    /// Motor torques of the last step, after saturation (Nm).
    pub motor_torque_nm: [f64; ARM_DOF],
    /// True torso lift position (m).
    pub torso_position_m: f64,
    /// Torso lift velocity (m/s).
    pub torso_velocity_m_per_s: f64,
    /// Torso lift target (m), clamped to its limits.
    pub torso_target_m: f64,
    /// Pose of `base_link` in the world.
    pub world_from_base_link: Isometry3<f64>,
    /// Velocity of the `base_link` origin (world, m/s).
    pub base_linear_velocity_world_m_per_s: Vector3<f64>,
    /// Angular velocity of the base (world, rad/s).
    pub base_angular_velocity_world_rad_per_s: Vector3<f64>,
    /// Pose of `torso_link` (the paper's frame l) in the world.
    pub world_from_torso_link: Isometry3<f64>,
    /// Pose of `ft_sensor_link` in the world.
    pub world_from_ft_sensor_link: Isometry3<f64>,
    /// Pose of `hook_tip` in the world.
    pub world_from_hook_tip: Isometry3<f64>,
    /// True while at least one external wrench is applied.
    pub external_wrench_active: bool,
    /// Sum of the active external forces (world frame, N).
    pub external_force_world_n: Vector3<f64>,
    /// Sum of the active external torques (world frame, Nm), each wrench about its link origin.
    pub external_torque_world_nm: Vector3<f64>,
    /// The mode the actuators were in during the last step (`Hold` after a rejected command).
    pub applied_mode: ArmCommandMode,
    /// Contact force on the hook's colliders in the last step, world frame (N).
    pub hook_contact_force_world_n: Vector3<f64>,
    /// Contact torque on the hook about the F/T sensor origin, world frame (Nm).
    pub hook_contact_torque_world_nm: Vector3<f64>,
    /// Contact points on the hook in the last step.
    pub hook_contact_points: usize,
    /// The mechanism, if one is loaded.
    pub mechanism: Option<MechanismTruth>,
}

#[derive(Debug, Clone)]
struct ExternalWrench {
    link: String,
    force_world_n: Vector3<f64>,
    torque_world_nm: Vector3<f64>,
    /// Last simulated time (s) at which it acts; infinity = until reset.
    until_s: f64,
}

/// The simulated compliant arm on its torso lift on the base.
pub struct Simulation {
    cfg: SimConfig,
    model: RobotModel,
    urdf: urdf_rs::Robot,
    chain: SerialChain,
    world: RobotWorld,
    gains: [TorqueLoopGains; TORQUE_DOF],
    limits: [(f64, f64); ARM_DOF],
    effort_limits: [f64; ARM_DOF],
    torso_limits: (f64, f64),
    motors: [MotorState; ARM_DOF],
    motor_torque: [f64; ARM_DOF],
    hold_latch: Option<[f64; ARM_DOF]>,
    applied_mode: ArmCommandMode,
    torso_target_m: f64,
    torso_velocity_m_per_s: f64,
    torso_profile_m: f64,
    wrenches: Vec<ExternalWrench>,
    mechanism: Option<(PlacedMechanism, f64)>,
    mech_bodies: Option<MechanismBodies>,
    /// What the perception sensors see of the robot (its URDF visuals, sensor housings left out).
    robot_visuals: VisualModel,
    /// ... and of the mechanism.
    mech_visuals: Option<VisualModel>,
    /// The omni base (`BaseMode::Omni`), `None` with the base fixed.
    base: Option<OmniBase>,
    /// Hook contact wrench of the last step (world force, world torque about the sensor), points.
    hook_contact: (Vector3<f64>, Vector3<f64>, usize),
    /// F/T bias (force, torque) in the sensor frame, drawn at reset.
    ft_bias: [f64; 6],
    /// F/T tare offset subtracted from the raw reading.
    ft_tare: [f64; 6],
    hook_mass_kg: f64,
    /// Hook centre of mass in `ft_sensor_link` (m).
    hook_com_sensor_m: Vector3<f64>,
    rng: ChaCha8Rng,
    /// Generator of the F/T bias drift only (`ft_force_bias_drift_n_per_sqrt_s`), so the drift
    /// leaves `rng`'s fixed draw order alone.
    drift_rng: ChaCha8Rng,
    step: u64,
    rejected: u64,
    measured: ArmState,
}

/// The configured start posture within the joint limits, errors naming the field.
fn check_initial_posture(
    q0: &[f64; ARM_DOF],
    t0: f64,
    limits: &[(f64, f64); ARM_DOF],
    torso_limits: (f64, f64),
) -> Result<()> {
    if let Some(i) = (0..ARM_DOF).find(|&i| q0[i] < limits[i].0 || q0[i] > limits[i].1) {
        let (lo, hi) = limits[i];
        return Err(SimError::InvalidConfig {
            field: format!("initial_position_rad[{i}]"),
            reason: format!("{} outside the limits [{lo}, {hi}] of {}", q0[i], frames::ARM_JOINTS[i]),
        });
    }
    if t0 < torso_limits.0 || t0 > torso_limits.1 {
        return Err(SimError::InvalidConfig {
            field: "initial_torso_position_m".into(),
            reason: format!("{t0} outside [{}, {}]", torso_limits.0, torso_limits.1),
        });
    }
    Ok(())
}

fn gaussian(rng: &mut ChaCha8Rng) -> f64 {
    // Box-Muller (one of the pair); u1 in (0, 1].
    let u1: f64 = 1.0 - rng.random::<f64>();
    let u2: f64 = rng.random::<f64>();
    (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
}

impl Simulation {
    /// Names of J0..J6 in the URDF.
    pub fn arm_joint_names() -> [&'static str; ARM_DOF] {
        frames::ARM_JOINTS
    }

    /// Build the simulation at `cfg.initial_position_rad`, `cfg.initial_torso_position_m`
    /// (at rest, gravity held by the springs, see [`Self::reset`]).
    pub fn new(cfg: SimConfig) -> Result<Self> {
        cfg.validate()?;
        let text = match (&cfg.urdf_path, &cfg.urdf_text) {
            (Some(p), _) => {
                std::fs::read_to_string(p).map_err(|source| SimError::UrdfIo { path: p.clone(), source })?
            }
            (None, Some(t)) => t.clone(),
            (None, None) => robot_model::EPC_ROBOT_URDF.to_string(),
        };
        let model = RobotModel::from_urdf_str(&text)?;
        let urdf = urdf_rs::read_from_string(&text).map_err(|e| SimError::InvalidModel { reason: e.to_string() })?;
        let chain = epc_arm_chain(&model)?;
        if chain.joint_names() != frames::ARM_JOINTS {
            return Err(SimError::InvalidModel { reason: format!("arm chain joints {:?}", chain.joint_names()) });
        }
        let limits: [(f64, f64); ARM_DOF] = std::array::from_fn(|i| (chain.joints()[i].lower, chain.joints()[i].upper));
        let effort_limits = std::array::from_fn(|i| {
            let e = chain.joints()[i].effort;
            if e > 0.0 {
                e
            } else {
                f64::INFINITY
            }
        });
        let tj = model.joint(frames::TORSO_LIFT_JOINT)?;
        let torso_limits = (tj.lower, tj.upper);
        let (q0, t0) = (cfg.initial_position_rad, cfg.initial_torso_position_m);
        check_initial_posture(&q0, t0, &limits, torso_limits)?;
        let world = RobotWorld::build(&model, &urdf, &cfg, &q0, t0)?;
        let base = match cfg.base_mode {
            BaseMode::Fixed => None,
            BaseMode::Omni => {
                Some(OmniBase::new(cfg.base, wheel_geometry(&model)?, base_seed(cfg.seed), start_pose(&cfg))?)
            }
        };
        // The tool the F/T sensor carries: the hook (its mass and centre in the sensor frame).
        let hook = &model.links[model.link_id(frames::HOOK)?];
        let sensor_from_hook = model.chain(frames::FT_SENSOR, frames::HOOK)?.fk(&[])?;
        let robot_visuals = VisualModel::from_urdf(
            &urdf,
            SurfaceKind::Robot,
            ROBOT_ALBEDO,
            &[frames::LASER, frames::FRONT_CAMERA, frames::FLOOR_CAMERA],
        );
        let mut sim = Self {
            gains: std::array::from_fn(|i| TorqueLoopGains::new(&cfg.sea[i], cfg.torque_loop_damping_ratio)),
            rng: ChaCha8Rng::seed_from_u64(cfg.seed),
            drift_rng: ChaCha8Rng::seed_from_u64(drift_seed(cfg.seed)),
            hook_mass_kg: hook.inertial.mass_kg,
            hook_com_sensor_m: (sensor_from_hook * hook.inertial.com_link_m).coords,
            cfg,
            model,
            urdf,
            chain,
            world,
            limits,
            effort_limits,
            torso_limits,
            motors: [MotorState::default(); ARM_DOF],
            motor_torque: [0.0; ARM_DOF],
            hold_latch: None,
            applied_mode: ArmCommandMode::Hold,
            torso_target_m: t0,
            torso_velocity_m_per_s: 0.0,
            torso_profile_m: t0,
            wrenches: Vec::new(),
            mechanism: None,
            mech_bodies: None,
            robot_visuals,
            mech_visuals: None,
            base,
            hook_contact: (Vector3::zeros(), Vector3::zeros(), 0),
            ft_bias: [0.0; 6],
            ft_tare: [0.0; 6],
            step: 0,
            rejected: 0,
            measured: ArmState::default(),
        };
        sim.reset(&q0, t0)?;
        Ok(sim)
    }

    /// The configuration in use.
    pub fn config(&self) -> &SimConfig {
        &self.cfg
    }

    /// Joint limits of J0..J6 (rad): (lower, upper).
    pub fn joint_limits_rad(&self) -> [(f64, f64); ARM_DOF] {
        self.limits
    }

    /// Commanded-effort limits of J0..J6 (Nm): the URDF effort limits.
    pub fn effort_limits_nm(&self) -> [f64; ARM_DOF] {
        self.effort_limits
    }

    /// Torso lift limits (m): (lower, upper).
    pub fn torso_limits_m(&self) -> (f64, f64) {
        self.torso_limits
    }

    /// The robot model the simulation was built from.
    pub fn model(&self) -> &RobotModel {
        &self.model
    }

    /// Gravity torques g(q) of the arm chain (torques gravity exerts; -g compensates) at the
    /// true torso orientation (Nm).
    pub fn gravity_torques_nm(&self, position_rad: &[f64; ARM_DOF]) -> [f64; ARM_DOF] {
        let g_torso = self.world_from_link_unchecked(frames::TORSO).rotation.inverse() * GRAVITY_Z_UP_M_PER_S2;
        match self.chain.gravity_torques(position_rad, &g_torso) {
            Ok(g) => std::array::from_fn(|i| g[i]),
            Err(_) => [0.0; ARM_DOF],
        }
    }

    /// Put the robot at rest at `position_rad` and `torso_position_m`, each motor at its joint
    /// angle plus the spring deflection that holds gravity (theta_m = q - g_i(q) / k_s), so a
    /// gravity-compensating controller starts in equilibrium. Clears wrenches, the hold latch,
    /// step counter, time and the rejected-command count; re-seeds the noise generator.
    pub fn reset(&mut self, position_rad: &[f64; ARM_DOF], torso_position_m: f64) -> Result<()> {
        for i in 0..ARM_DOF {
            let v = position_rad[i];
            if !v.is_finite() {
                return Err(SimError::NonFinite { what: format!("position_rad[{i}]") });
            }
            let (lo, hi) = self.limits[i];
            if v < lo || v > hi {
                return Err(SimError::OutOfLimit {
                    joint: frames::ARM_JOINTS[i].to_string(),
                    value: v,
                    min: lo,
                    max: hi,
                });
            }
        }
        if !torso_position_m.is_finite() {
            return Err(SimError::NonFinite { what: "torso_position_m".into() });
        }
        let (lo, hi) = self.torso_limits;
        if torso_position_m < lo || torso_position_m > hi {
            return Err(SimError::OutOfLimit {
                joint: frames::TORSO_LIFT_JOINT.to_string(),
                value: torso_position_m,
                min: lo,
                max: hi,
            });
        }
        self.world = RobotWorld::build(&self.model, &self.urdf, &self.cfg, position_rad, torso_position_m)?;
        self.mech_bodies = match &self.mechanism {
            Some((placed, q)) => {
                self.world.physics.integration_parameters.num_solver_iterations = self.cfg.contact_solver_iterations;
                self.world.physics.integration_parameters.num_internal_pgs_iterations = self.cfg.contact_pgs_iterations;
                Some(mechanism::build(&mut self.world.physics, placed, *q)?)
            }
            None => None,
        };
        let g = self.gravity_torques_nm(position_rad);
        for i in 0..ARM_DOF {
            let k = self.cfg.sea[i].spring_stiffness_nm_per_rad;
            self.motors[i] = MotorState { theta_rad: position_rad[i] - g[i] / k, omega_rad_per_s: 0.0 };
            self.motor_torque[i] = -g[i];
        }
        self.set_springs();
        self.hold_latch = None;
        self.applied_mode = ArmCommandMode::Hold;
        self.torso_target_m = torso_position_m;
        self.torso_velocity_m_per_s = 0.0;
        self.torso_profile_m = torso_position_m;
        self.wrenches.clear();
        self.rng = ChaCha8Rng::seed_from_u64(self.cfg.seed);
        self.drift_rng = ChaCha8Rng::seed_from_u64(drift_seed(self.cfg.seed));
        self.hook_contact = (Vector3::zeros(), Vector3::zeros(), 0);
        for i in 0..6 {
            let sd = if i < 3 { self.cfg.ft_force_bias_std_n } else { self.cfg.ft_torque_bias_std_nm };
            self.ft_bias[i] = sd * gaussian(&mut self.rng);
        }
        self.ft_tare = [0.0; 6];
        self.tare_ft();
        let (seed, start) = (base_seed(self.cfg.seed), start_pose(&self.cfg));
        if let Some(b) = self.base.as_mut() {
            b.reset(seed, start);
        }
        self.step = 0;
        self.rejected = 0;
        self.measured = self.sample_sensors();
        Ok(())
    }

    /// Load (or with `None` remove) the mechanism, at `opening` (rad or m, clamped to its
    /// travel), and reset the robot at its current true configuration (see [`Self::reset`]).
    pub fn set_mechanism(&mut self, mechanism: Option<PlacedMechanism>, opening: f64) -> Result<()> {
        if !opening.is_finite() {
            return Err(SimError::NonFinite { what: "mechanism opening".into() });
        }
        self.mech_visuals =
            mechanism.as_ref().map(|m| VisualModel::from_urdf(&m.spec.urdf, SurfaceKind::Mechanism, PANEL_ALBEDO, &[]));
        self.mechanism = mechanism.map(|m| (m, opening));
        let (q, _) = self.joint_q_qd();
        let (torso, _) = self.torso_q_qd();
        let q = std::array::from_fn(|i| q[i].clamp(self.limits[i].0, self.limits[i].1));
        self.reset(&q, torso.clamp(self.torso_limits.0, self.torso_limits.1))
    }

    /// The loaded mechanism and the opening it is reset to.
    pub fn mechanism(&self) -> Option<&PlacedMechanism> {
        self.mechanism.as_ref().map(|(m, _)| m)
    }

    /// The raw F/T reading (sensor frame: force N, torque Nm) without noise: the hook's load
    /// on the sensor (contact wrench + the hook's weight; its inertial load is neglected: the
    /// hook is 0.12 kg and pulls accelerate it by < 0.5 m/s^2, < 0.06 N) plus the bias.
    fn ft_raw(&self) -> [f64; 6] {
        let world_from_sensor = self.world_from_link_unchecked(frames::FT_SENSOR);
        let r_inv = world_from_sensor.rotation.inverse();
        let weight = r_inv * (GRAVITY_Z_UP_M_PER_S2 * self.hook_mass_kg);
        let (f_w, t_w, _) = self.hook_contact;
        let f = r_inv * f_w + weight;
        let t = r_inv * t_w + self.hook_com_sensor_m.cross(&weight);
        [
            f.x + self.ft_bias[0],
            f.y + self.ft_bias[1],
            f.z + self.ft_bias[2],
            t.x + self.ft_bias[3],
            t.y + self.ft_bias[4],
            t.z + self.ft_bias[5],
        ]
    }

    /// Tare the F/T sensor, as its driver does with the tool hanging free: the current reading
    /// (bias + the hook's weight in the current orientation + any contact load) becomes zero.
    /// The offset includes the noise of a 100-sample average (sigma / 10), drawn from the
    /// simulation's generator. Reset tares once, with the robot at rest.
    pub fn tare_ft(&mut self) {
        let raw = self.ft_raw();
        for i in 0..6 {
            let sd = if i < 3 { self.cfg.ft_force_noise_std_n } else { self.cfg.ft_torque_noise_std_nm };
            self.ft_tare[i] = raw[i] + sd / 10.0 * gaussian(&mut self.rng);
        }
    }

    /// Sum the contact impulses on the hook's colliders of the last step: force on the hook
    /// (world, N) and torque about the F/T sensor origin (world, Nm), and the contact count.
    /// rapier reports per contact point the normal impulse of the step (all solver substeps)
    /// along the manifold normal (from collider 1 to 2, acting on collider 1 as `-impulse *
    /// normal`) and the friction impulse (see below; on collider 1 with the same convention).
    fn hook_contact_wrench(&self) -> (Vector3<f64>, Vector3<f64>, usize) {
        let Some(hook_colliders) = self.world.link_colliders.get(frames::HOOK) else {
            return (Vector3::zeros(), Vector3::zeros(), 0);
        };
        let physics = &self.world.physics;
        let origin = self.world_from_link_unchecked(frames::FT_SENSOR).translation.vector;
        let dt = self.cfg.dt_s;
        let mut f = Vector3::zeros();
        let mut t = Vector3::zeros();
        let mut n = 0;
        for &ch in hook_colliders {
            for pair in physics.narrow_phase.contact_pairs_with(ch) {
                // Impulses act on collider 1 as stored; on collider 2 with the opposite sign.
                let sign = if pair.collider1 == ch { 1.0 } else { -1.0 };
                let Some(c1) = physics.colliders.get(pair.collider1) else {
                    continue;
                };
                let pose1 = to_isometry(c1.position());
                for m in pair.solver_manifolds() {
                    let normal = to_na(m.data.normal);
                    for p in &m.points {
                        if p.data.impulse == 0.0 && p.data.warmstart_tangent_world == Vector::ZERO {
                            continue;
                        }
                        // Friction: rapier keeps the step's total only in the constraint's
                        // tangent basis (`tangent_impulse`) and the last substep's impulse as a
                        // world vector; the total is that direction with the total's magnitude
                        // (exact while the friction direction holds within the step).
                        let last = to_na(p.data.warmstart_tangent_world);
                        let last_norm = p.data.warmstart_tangent_impulse.norm();
                        let friction = if last_norm > 0.0 {
                            last * (p.data.tangent_impulse.norm() / last_norm)
                        } else {
                            Vector3::zeros()
                        };
                        let imp = -(normal * p.data.impulse) + friction * CONTACT_TANGENT_SIGN;
                        let force = sign * imp / dt;
                        let point = pose1 * nalgebra::Point3::from(to_na(p.local_p1));
                        f += force;
                        t += (point.coords - origin).cross(&force);
                        n += 1;
                    }
                }
            }
        }
        (f, t, n)
    }

    /// Set the torso lift target (m). Within [`TORSO_LIMIT_MARGIN_M`] of the joint limits it is
    /// clamped to them; further out (or non-finite) it is refused and the previous target kept,
    /// as a lift controller refuses a target it cannot reach. The torso moves towards it at most
    /// at `torso_speed_limit_m_per_s` and then holds.
    pub fn set_torso_target(&mut self, position_m: f64) -> Result<()> {
        if !position_m.is_finite() {
            return Err(SimError::NonFinite { what: "torso target".into() });
        }
        let (lo, hi) = self.torso_limits;
        if position_m < lo - TORSO_LIMIT_MARGIN_M || position_m > hi + TORSO_LIMIT_MARGIN_M {
            let joint = frames::TORSO_LIFT_JOINT.to_string();
            return Err(SimError::OutOfLimit { joint, value: position_m, min: lo, max: hi });
        }
        self.torso_target_m = position_m.clamp(lo, hi);
        Ok(())
    }

    /// Apply `force_world_n` at the origin of `link` and `torque_world_nm` (both in the world
    /// frame) for `duration_s` of simulated time, starting with the next step; 0 = until reset.
    /// Several wrenches add up.
    pub fn apply_external_wrench(
        &mut self,
        link: &str,
        force_world_n: Vector3<f64>,
        torque_world_nm: Vector3<f64>,
        duration_s: f64,
    ) -> Result<()> {
        if !self.world.link_bodies.contains_key(link) {
            return Err(SimError::UnknownLink { name: link.to_string() });
        }
        if !force_world_n.iter().chain(torque_world_nm.iter()).all(|v| v.is_finite()) {
            return Err(SimError::NonFinite { what: "wrench".into() });
        }
        if !(duration_s.is_finite() && duration_s >= 0.0) {
            return Err(SimError::InvalidArgument {
                what: "duration_s".into(),
                reason: format!("{duration_s} must be >= 0"),
            });
        }
        let until_s = if duration_s == 0.0 { f64::INFINITY } else { self.time_s() + duration_s };
        self.wrenches.push(ExternalWrench { link: link.to_string(), force_world_n, torque_world_nm, until_s });
        Ok(())
    }

    /// Simulated time since reset (s).
    pub fn time_s(&self) -> f64 {
        self.step as f64 * self.cfg.dt_s
    }

    /// Steps since reset.
    pub fn step_count(&self) -> u64 {
        self.step
    }

    /// Non-finite commands since reset (each was executed as Hold).
    pub fn rejected_commands(&self) -> u64 {
        self.rejected
    }

    /// The measured state of the last step (the same sample `step` returned).
    pub fn state(&self) -> ArmState {
        self.measured
    }

    fn multibody(&self) -> &Multibody {
        &self.world.physics.multibody_joints[self.world.multibody]
    }

    fn joint_q_qd(&self) -> ([f64; ARM_DOF], [f64; ARM_DOF]) {
        let mb = self.multibody();
        let mut q = [0.0; ARM_DOF];
        let mut qd = [0.0; ARM_DOF];
        let v = mb.generalized_velocity();
        for i in 0..ARM_DOF {
            if let Some(l) = mb.link(self.world.arm_link_ids[i]) {
                q[i] = l.joint().coords()[3];
                qd[i] = v[l.assembly_id()];
            }
        }
        (q, qd)
    }

    fn torso_q_qd(&self) -> (f64, f64) {
        let mb = self.multibody();
        match mb.link(self.world.torso_link_id) {
            Some(l) => (l.joint().coords()[0], mb.generalized_velocity()[l.assembly_id()]),
            None => (0.0, 0.0),
        }
    }

    fn set_springs(&mut self) {
        let ids = self.world.arm_link_ids;
        let Some(mb) = self.world.physics.multibody_joints.get_multibody_mut(self.world.multibody) else {
            return;
        };
        for i in 0..ARM_DOF {
            if let Some(l) = mb.link_mut(ids[i]) {
                l.joint.set_spring(3, self.cfg.sea[i].spring_stiffness_nm_per_rad, self.motors[i].theta_rad);
            }
        }
    }

    fn world_from_link_unchecked(&self, link: &str) -> Isometry3<f64> {
        match self.world.link_bodies.get(link) {
            Some((h, body_from_link)) => to_isometry(self.world.physics.bodies[*h].position()) * body_from_link,
            None => Isometry3::identity(),
        }
    }

    /// What the perception sensors see now: the robot's and the mechanism's URDF visuals at
    /// their true poses and the floor ([`crate::perception::scene`]).
    pub fn scene(&self, floor: FloorPattern) -> Scene {
        let mut scene = Scene::new(Some(floor));
        self.robot_visuals.pose_into(&mut scene, |link| {
            self.world
                .link_bodies
                .get(link)
                .map(|(h, body_from_link)| to_isometry(self.world.physics.bodies[*h].position()) * body_from_link)
        });
        if let (Some(visuals), Some(bodies)) = (&self.mech_visuals, &self.mech_bodies) {
            visuals.pose_into(&mut scene, |link| mechanism::world_from_link(&self.world.physics, bodies, link));
        }
        scene
    }

    /// The tilting laser's joint frame in the world (the torso's pose times the joint origin) and
    /// its axis (`laser_tilt_joint`): `laser_link` = that frame rotated by the tilt about the axis.
    pub fn world_from_laser_joint(&self) -> Result<(Isometry3<f64>, Unit<Vector3<f64>>)> {
        let j = self.model.joint(frames::LASER_TILT_JOINT)?;
        let parent = &self.model.links[j.parent].name;
        Ok((self.world_from_link(parent)? * j.parent_from_joint, j.axis))
    }

    /// The tilting laser's joint limits (rad).
    pub fn laser_tilt_limits_rad(&self) -> Result<(f64, f64)> {
        let j = self.model.joint(frames::LASER_TILT_JOINT)?;
        Ok((j.lower, j.upper))
    }

    /// Pose of any URDF link in the world frame.
    pub fn world_from_link(&self, link: &str) -> Result<Isometry3<f64>> {
        if !self.world.link_bodies.contains_key(link) {
            return Err(SimError::UnknownLink { name: link.to_string() });
        }
        Ok(self.world_from_link_unchecked(link))
    }

    /// Advance one step of `dt_s` under `cmd` and return the measured state. A non-finite
    /// command is executed as Hold and counted ([`Self::rejected_commands`]).
    pub fn step(&mut self, cmd: &ArmCommand) -> ArmState {
        let dt = self.cfg.dt_s;
        let mode = if cmd.is_finite() {
            cmd.mode
        } else {
            self.rejected += 1;
            ArmCommandMode::Hold
        };
        let (q, qd) = self.joint_q_qd();
        let bw = self.cfg.position_servo_bandwidth_hz;
        let zp = self.cfg.position_servo_damping_ratio;
        match mode {
            ArmCommandMode::Effort => {
                self.hold_latch = None;
                for i in 0..TORQUE_DOF {
                    let p = &self.cfg.sea[i];
                    let tau_d = cmd.effort_nm[i].clamp(-self.effort_limits[i], self.effort_limits[i]);
                    self.motor_torque[i] = sea::torque_loop_nm(p, &self.gains[i], &self.motors[i], q[i], qd[i], tau_d);
                }
                // J5, J6: stiff position servo; the set point includes the spring deflection
                // that holds the wrist's own gravity load, so only external loads deflect it.
                let g = self.gravity_torques_nm(&q);
                for i in TORQUE_DOF..ARM_DOF {
                    let p = &self.cfg.sea[i];
                    let (lo, hi) = self.limits[i];
                    let target = cmd.position_rad[i - TORQUE_DOF].clamp(lo, hi) - g[i] / p.spring_stiffness_nm_per_rad;
                    self.motor_torque[i] = sea::position_servo_nm(p, &self.motors[i], q[i], target, bw, zp);
                }
            }
            ArmCommandMode::Hold => {
                let latch = *self.hold_latch.get_or_insert(std::array::from_fn(|i| self.motors[i].theta_rad));
                for i in 0..ARM_DOF {
                    let p = &self.cfg.sea[i];
                    self.motor_torque[i] = sea::position_servo_nm(p, &self.motors[i], q[i], latch[i], bw, zp);
                }
            }
        }
        self.applied_mode = mode;
        for i in 0..ARM_DOF {
            sea::integrate_motor(&self.cfg.sea[i], &mut self.motors[i], q[i], self.motor_torque[i], dt);
        }
        self.set_springs();
        self.drive_torso(dt);
        self.apply_wrenches();
        self.drive_base(dt);
        self.world.physics.step();
        self.hook_contact = self.hook_contact_wrench();
        self.step += 1;
        self.measured = self.sample_sensors();
        self.measured
    }

    /// Torso set-point profile: towards the target at most at the speed limit, with bounded
    /// acceleration; the implicit torso servo spring follows it (rest = profile + c/k * v).
    fn drive_torso(&mut self, dt: f64) {
        let err = self.torso_target_m - self.torso_profile_m;
        let vmax = self.cfg.torso_speed_limit_m_per_s;
        let amax = self.cfg.torso_accel_limit_m_per_s2;
        // Speed that can still stop at the target, the speed limit, and the step that lands on it.
        let v_brake = (2.0 * amax * err.abs()).sqrt();
        let v_lim = vmax.min(v_brake.max(amax * dt));
        let v_des = (err / dt).clamp(-v_lim, v_lim);
        let v_prev = self.torso_velocity_m_per_s;
        let v = v_des.clamp(v_prev - amax * dt, v_prev + amax * dt).clamp(-vmax, vmax);
        self.torso_velocity_m_per_s = v;
        self.torso_profile_m += v * dt;
        let k = self.cfg.torso_servo_stiffness_n_per_m;
        let rest = self.torso_profile_m + self.cfg.torso_servo_damping_ns_per_m / k * v;
        let id = self.world.torso_link_id;
        let Some(mb) = self.world.physics.multibody_joints.get_multibody_mut(self.world.multibody) else {
            return;
        };
        if let Some(l) = mb.link_mut(id) {
            l.joint.set_spring(0, k, rest);
        }
    }

    /// The omni base's wheel-floor forces for this step, applied to the base body at the
    /// contact points (after [`Self::apply_wrenches`] cleared the previous step's forces).
    fn drive_base(&mut self, dt: f64) {
        let now = self.time_s();
        let Some(base) = self.base.as_mut() else {
            return;
        };
        let Some(rb) = self.world.physics.bodies.get(self.world.base) else {
            return;
        };
        let world_from_base = to_isometry(rb.position());
        let g = *base.geometry();
        let point =
            |i: usize| world_from_base * nalgebra::Point3::new(g.contact_base_m[i][0], g.contact_base_m[i][1], 0.0);
        let points: [Vector3<f64>; WHEELS] = std::array::from_fn(|i| point(i).coords);
        let kin = ContactKinematics {
            point_world_m: points,
            velocity_world_m_per_s: std::array::from_fn(|i| to_na(rb.velocity_at_point(to_glam(&points[i])))),
            base_x_world: world_from_base.rotation * Vector3::x(),
            base_y_world: world_from_base.rotation * Vector3::y(),
        };
        let contacts = base.step(now, dt, &kin);
        if let Some(rb) = self.world.physics.bodies.get_mut(self.world.base) {
            for (c, p) in contacts.iter().zip(points.iter()) {
                rb.add_force_at_point(to_glam(&c.force_world_n), to_glam(p), true);
            }
        }
    }

    /// A `cmd_vel` (planar twist in `base_link`) for the omni base, clamped to its speed limits
    /// (the clamped twist is returned). Errors with the base fixed, or for a non-finite twist
    /// (refused and counted; the base keeps the previous command until it times out).
    pub fn command_base(&mut self, twist: PlanarTwist) -> Result<PlanarTwist> {
        let now = self.time_s();
        match self.base.as_mut() {
            Some(b) => b.command(twist, now),
            None => Err(SimError::InvalidArgument {
                what: "cmd_vel".into(),
                reason: "the base is fixed (base_mode: fixed)".into(),
            }),
        }
    }

    /// The omni base's drive, contacts and wheel odometry; `None` with the base fixed.
    pub fn omni_base(&self) -> Option<&OmniBase> {
        self.base.as_ref()
    }

    fn apply_wrenches(&mut self) {
        let now = self.time_s();
        self.wrenches.retain(|w| now < w.until_s - 1e-12);
        for &h in &self.world.bodies {
            if let Some(rb) = self.world.physics.bodies.get_mut(h) {
                rb.reset_forces(false);
                rb.reset_torques(false);
            }
        }
        for w in &self.wrenches {
            let Some(&(h, _)) = self.world.link_bodies.get(&w.link) else {
                continue;
            };
            let origin = self.world_from_link_unchecked(&w.link).translation.vector;
            if let Some(rb) = self.world.physics.bodies.get_mut(h) {
                rb.add_force_at_point(to_glam(&w.force_world_n), to_glam(&origin), true);
                rb.add_torque(to_glam(&w.torque_world_nm), true);
            }
        }
    }

    fn sample_sensors(&mut self) -> ArmState {
        let (q, qd) = self.joint_q_qd();
        let (torso, _) = self.torso_q_qd();
        let mut s = ArmState { step: self.step, time_s: self.time_s(), torso_position_m: torso, ..Default::default() };
        // Fixed draw order and count per step, whatever the standard deviations.
        for i in 0..ARM_DOF {
            let tau_s = sea::spring_torque_nm(&self.cfg.sea[i], &self.motors[i], q[i]);
            s.position_rad[i] = q[i] + self.cfg.position_noise_std_rad * gaussian(&mut self.rng);
            s.velocity_rad_per_s[i] = qd[i] + self.cfg.velocity_noise_std_rad_per_s * gaussian(&mut self.rng);
            s.effort_nm[i] = tau_s + self.cfg.effort_noise_std_nm * gaussian(&mut self.rng);
        }
        s.torso_position_m += self.cfg.torso_noise_std_m * gaussian(&mut self.rng);
        let drift = self.cfg.ft_force_bias_drift_n_per_sqrt_s;
        if drift > 0.0 {
            // A random walk: sigma^2 grows by rate^2 * dt per step.
            let sd = drift * self.cfg.dt_s.sqrt();
            for b in &mut self.ft_bias[..3] {
                *b += sd * gaussian(&mut self.drift_rng);
            }
        }
        let raw = self.ft_raw();
        for i in 0..6 {
            let sd = if i < 3 { self.cfg.ft_force_noise_std_n } else { self.cfg.ft_torque_noise_std_nm };
            let v = raw[i] - self.ft_tare[i] + sd * gaussian(&mut self.rng);
            if i < 3 {
                s.ft_force_n[i] = v;
            } else {
                s.ft_torque_nm[i - 3] = v;
            }
        }
        s
    }

    fn mechanism_truth(&self) -> Option<MechanismTruth> {
        let (placed, _) = self.mechanism.as_ref()?;
        let bodies = self.mech_bodies.as_ref()?;
        let spec = &placed.spec;
        let (opening, opening_rate) = mechanism::opening(&self.world.physics, bodies, spec.kind);
        let (p, a) = spec.axis_in_root();
        Some(MechanismTruth {
            name: spec.name.clone(),
            kind: spec.kind,
            joint: spec.joint.clone(),
            opening,
            opening_rate,
            axis_point_world_m: (placed.world_from_root * p).coords,
            axis_world: placed.world_from_root.rotation * a.into_inner(),
            world_from_grasp: mechanism::world_from_link(&self.world.physics, bodies, &spec.grasp_link)
                .unwrap_or_else(Isometry3::identity),
        })
    }

    /// The true state (tests and tools).
    pub fn ground_truth(&self) -> GroundTruth {
        let (q, qd) = self.joint_q_qd();
        let (torso, torso_v) = self.torso_q_qd();
        let mut f = Vector3::zeros();
        let mut t = Vector3::zeros();
        let now = self.time_s();
        let (base_v, base_w) = match self.world.physics.bodies.get(self.world.base) {
            Some(rb) => {
                let origin = rb.position().translation;
                (to_na(rb.velocity_at_point(origin)), to_na(rb.angvel()))
            }
            None => (Vector3::zeros(), Vector3::zeros()),
        };
        let mut active = false;
        for w in self.wrenches.iter().filter(|w| now < w.until_s - 1e-12) {
            active = true;
            f += w.force_world_n;
            t += w.torque_world_nm;
        }
        GroundTruth {
            step: self.step,
            time_s: now,
            position_rad: q,
            velocity_rad_per_s: qd,
            spring_torque_nm: std::array::from_fn(|i| sea::spring_torque_nm(&self.cfg.sea[i], &self.motors[i], q[i])),
            motor_position_rad: std::array::from_fn(|i| self.motors[i].theta_rad),
            motor_velocity_rad_per_s: std::array::from_fn(|i| self.motors[i].omega_rad_per_s),
            motor_torque_nm: self.motor_torque,
            torso_position_m: torso,
            torso_velocity_m_per_s: torso_v,
            torso_target_m: self.torso_target_m,
            world_from_base_link: self.world_from_link_unchecked(frames::BASE),
            base_linear_velocity_world_m_per_s: base_v,
            base_angular_velocity_world_rad_per_s: base_w,
            world_from_torso_link: self.world_from_link_unchecked(frames::TORSO),
            world_from_ft_sensor_link: self.world_from_link_unchecked(frames::FT_SENSOR),
            world_from_hook_tip: self.world_from_link_unchecked(frames::HOOK_TIP),
            external_wrench_active: active,
            external_force_world_n: f,
            external_torque_world_nm: t,
            applied_mode: self.applied_mode,
            hook_contact_force_world_n: self.hook_contact.0,
            hook_contact_torque_world_nm: self.hook_contact.1,
            hook_contact_points: self.hook_contact.2,
            mechanism: self.mechanism_truth(),
        }
    }
}

/// Sign of rapier's world-frame friction impulse relative to the force on collider 1 (checked
/// by `tests/hook_contact.rs` against a known applied load).
const CONTACT_TANGENT_SIGN: f64 = 1.0;

/// The omni base's slip stream: its own generator, so the arm's noise draws (and every fixed-base
/// result) do not depend on whether the base moves.
fn base_seed(seed: u64) -> u64 {
    seed ^ 0x0b5e_ba5e_0000_0001
}

/// The F/T bias drift's seed (its own stream).
fn drift_seed(seed: u64) -> u64 {
    seed ^ 0x00f7_d21f_7000_0002
}

/// The base's configured start pose (the odometry's origin: `odom` = the world at reset).
fn start_pose(cfg: &SimConfig) -> PlanarPose {
    let [x_m, y_m, yaw_rad] = cfg.base_pose_world;
    PlanarPose { x_m, y_m, yaw_rad }
}

/// The wheels' contact points and radius from the URDF wheel joints (children of `base_link`; a
/// wheel's centre height above the floor is its radius).
fn wheel_geometry(model: &RobotModel) -> Result<WheelGeometry> {
    let mut contact_base_m = [[0.0; 2]; WHEELS];
    let mut radius_m = 0.0;
    for (i, name) in WHEEL_JOINTS.iter().enumerate() {
        let j = model.joint(name)?;
        if j.parent != model.root {
            return Err(SimError::InvalidModel {
                reason: format!("`{name}` must be a child joint of `{}`", frames::BASE),
            });
        }
        let t = j.parent_from_joint.translation.vector;
        contact_base_m[i] = [t.x, t.y];
        radius_m += t.z / WHEELS as f64;
    }
    Ok(WheelGeometry { radius_m, contact_base_m })
}
