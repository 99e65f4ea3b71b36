//! One fixed-base pulling trial in one process (paper sec. IX, the authors' earlier fixed-base
//! set-up): the simulated robot starts hooked on a mechanism's handle at target position 2
//! ([`mock_hardware_core::scenario`]) and pulls it open with the CEP controller ([`cep_controller_core`], sec. V, VII)
//! while the mechanism kinematics estimator ([`kinematics_estimator_core`], sec. V-B) fits the hook-tip
//! track, on the simulated clock, with the same code and rates as the nodes over DDS:
//!
//! | part | rate | node over DDS |
//! |---|---|---|
//! | [`ArmLoop`]: simulation + arm impedance | 1 kHz | `mock_hardware` + `arm_impedance` (lock step) |
//! | hook tip (FK of the measured joints + base pose) into the estimator | 100 Hz | `kinematics_estimator` on `/joint_states` |
//! | F/T: mean of the 1 kHz samples of the last 10 ms | 100 Hz | `mock_hardware` `ft/wrench` |
//! | estimate | 5 Hz | `kinematics_estimator` `mechanism/kinematics` |
//! | CEP tick -> JEP | 10 Hz | `cep_controller` `arm/jep` |
//!
//! The base is fixed: the base pose input is the simulation's true `base_link` pose (the
//! `ground_truth/odom` the nodes are wired to). Everything is deterministic for a seed.
//!
//! Ground truth for the table: the opening is the mechanism joint's true coordinate at the stop;
//! the true radius is the horizontal distance from the hinge axis to the hook tip at the start
//! (the circle the estimator fits is the hook tip's, which sits ~1 cm off the bar centre).

use arm_impedance_core::ImpedanceGains;
use cep_controller_core::{
    CepConfig, CepController, Inputs, MechanismEstimate, PullGoal, StopReason, TickOutput, Wrench,
};
use kinematics_estimator_core::{Estimator, EstimatorConfig, Kind};
use mock_hardware_core::mechanism::MechanismSpec;
use mock_hardware_core::{hooked_start, MechanismKind, SimConfig, TargetPosition};
use nalgebra::{Point3, Vector3};
use robot_model::{epc_arm_chain, frames, HookOrientation, RobotModel, SerialChain};

use crate::{ArmLoop, CompositionError, Result};

/// A trial's set-up.
#[derive(Debug, Clone)]
pub struct TrialConfig {
    /// Simulation (seed, noise, ...); its initial posture is replaced by the hooked start.
    pub sim: SimConfig,
    /// CEP controller constants.
    pub cep: CepConfig,
    /// Estimator constants.
    pub estimator: EstimatorConfig,
    /// Where the handle is put.
    pub target: TargetPosition,
    /// Hook orientation; `None` = the one the mechanism file names.
    pub hook: Option<HookOrientation>,
    /// Goal opening (rad; 0 = none, pull until a stop condition).
    pub goal_angle_rad: f64,
    /// Goal opening (m; 0 = none).
    pub goal_distance_m: f64,
    /// Give up after this much simulated pulling (s).
    pub max_duration_s: f64,
    /// Settling time before the pull starts (s).
    pub settle_s: f64,
}

impl Default for TrialConfig {
    fn default() -> Self {
        Self {
            sim: SimConfig::default(),
            cep: CepConfig::default(),
            estimator: EstimatorConfig::default(),
            target: TargetPosition::TARGET_2,
            hook: None,
            goal_angle_rad: 0.0,
            goal_distance_m: 0.0,
            max_duration_s: 120.0,
            settle_s: 0.5,
        }
    }
}

/// One 10 Hz sample of a trial (for plots).
#[derive(Debug, Clone, PartialEq)]
pub struct TrialSample {
    /// Time since the pull started (s).
    pub t_s: f64,
    /// Measured hook tip in the world (odom) (m).
    pub hook_tip_m: Point3<f64>,
    /// CEP in the world (m).
    pub cep_m: Point3<f64>,
    /// |F| (N).
    pub force_n: f64,
    /// F_th (N).
    pub force_threshold_n: f64,
    /// F_rad (N).
    pub force_radial_n: f64,
    /// True opening (rad or m).
    pub opening_true: f64,
    /// The JEP sent (rad).
    pub jep_rad: [f64; 7],
    /// The latest estimate's radius (m; 0 unless rotary).
    pub radius_estimated_m: f64,
    /// True hook yaw about z from its start orientation (rad), from the simulation.
    pub hook_yaw_true_rad: f64,
    /// Contact points between the hook and anything in the last step (0: the hook is free).
    pub hook_contact_points: usize,
}

/// What a trial did.
#[derive(Debug, Clone)]
pub struct TrialResult {
    /// Mechanism (file) name.
    pub name: String,
    /// Paper's name.
    pub paper_name: String,
    /// Rotary or prismatic (truth).
    pub kind: MechanismKind,
    /// Hook orientation used.
    pub hook: HookOrientation,
    /// Why the pull stopped (`None`: `max_duration_s` ran out).
    pub stop: Option<StopReason>,
    /// The stop's message.
    pub message: String,
    /// True opening at the stop (rad or m).
    pub opening_true: f64,
    /// Estimated opening at the stop (rad or m; 0 without an estimate).
    pub opening_estimated: f64,
    /// What the estimator concluded at the end.
    pub estimated_kind: Kind,
    /// Estimated radius (m; rotary estimates).
    pub radius_estimated_m: f64,
    /// True radius (m; rotary mechanisms): hinge axis to the hook tip at the start.
    pub radius_true_m: f64,
    /// The paper's success criterion met by the true opening (`CepConfig::success_angle_rad`,
    /// `success_distance_m`: 60 deg, 0.30 m).
    pub success: bool,
    /// The hook was touching the handle when the pull stopped.
    pub hooked_at_stop: bool,
    /// Simulated pulling time (s).
    pub duration_s: f64,
    /// The 10 Hz record.
    pub samples: Vec<TrialSample>,
    /// Wall time of each CEP tick (IK included) (us).
    pub cep_tick_us: Vec<f64>,
    /// Wall time of each estimate (the fit over the whole track) (us).
    pub estimate_us: Vec<f64>,
    /// Final estimated centre (world, m; rotary).
    pub center_estimated_m: Option<Point3<f64>>,
    /// True hinge axis point (world, m; rotary).
    pub hinge_true_m: Option<Point3<f64>>,
}

impl TrialResult {
    /// Opening in display units: deg for doors, m for drawers.
    pub fn opening_display(&self) -> (f64, &'static str) {
        match self.kind {
            MechanismKind::Rotary => (self.opening_true.to_degrees(), "deg"),
            MechanismKind::Prismatic => (self.opening_true, "m"),
        }
    }
}

/// The estimator's result as the controller's input (the same mapping as the
/// `kinematics_estimator` node's MechanismKinematics message: centre at the track's mean height).
pub fn to_mechanism_estimate(
    e: &kinematics_estimator_core::Estimate,
    mean_z_m: f64,
    stamp_s: f64,
) -> MechanismEstimate {
    let mut m = MechanismEstimate::unknown(stamp_s);
    m.kind = e.kind;
    m.num_points = e.num_points.min(u32::MAX as usize) as u32;
    m.fit_residual_m = if e.rms_residual_m.is_finite() { e.rms_residual_m } else { 0.0 };
    match e.kind {
        Kind::Rotary => {
            m.center_odom_m = Point3::new(e.center_m.x, e.center_m.y, mean_z_m);
            m.axis_odom = e.axis;
            m.radius_m = e.radius_m;
            m.opening = e.opening;
        }
        Kind::Prismatic => {
            m.axis_odom = e.axis;
            m.opening = e.opening;
        }
        Kind::Unknown => {}
    }
    m
}

fn hook_tip_world(arm: &SerialChain, lift: &SerialChain, loop_: &ArmLoop) -> Result<Vector3<f64>> {
    let s = loop_.state();
    let base = loop_.ground_truth().world_from_base_link;
    let torso = lift.fk(&[s.torso_position_m]).map_err(|e| CompositionError::Sim(e.into()))?;
    let tip = arm.fk(&s.position_rad).map_err(|e| CompositionError::Sim(e.into()))?;
    Ok((base * torso * tip).translation.vector)
}

/// Run one trial of `spec` (see the module docs).
pub fn run_trial(spec: MechanismSpec, cfg: &TrialConfig) -> Result<TrialResult> {
    let model = RobotModel::epc_robot().map_err(|e| CompositionError::Sim(e.into()))?;
    let hook = cfg.hook.unwrap_or(spec.hook);
    let (name, paper_name, kind) = (spec.name.clone(), spec.paper_name.clone(), spec.kind);
    let start = hooked_start(&model, &cfg.sim, spec, hook, &cfg.target)?;
    let placed = start.placed.clone();
    let mut arm_loop = ArmLoop::new(start.sim_config(&cfg.sim), ImpedanceGains::default())?;
    arm_loop.sim_mut().set_mechanism(Some(placed), 0.0)?;
    arm_loop.set_jep_position(start.q_arm)?;
    arm_loop.run_for(cfg.settle_s)?;

    let arm = epc_arm_chain(&model).map_err(|e| CompositionError::Sim(e.into()))?;
    let lift = model.chain(frames::BASE, frames::TORSO).map_err(|e| CompositionError::Sim(e.into()))?;
    let mut estimator =
        Estimator::new(cfg.estimator.clone()).map_err(|e| CompositionError::Component(e.to_string()))?;
    let mut cep =
        CepController::new(&model, cfg.cep.clone()).map_err(|e| CompositionError::Component(e.to_string()))?;
    let truth0 = arm_loop.ground_truth();
    let mech0 = truth0.mechanism.clone().ok_or_else(|| CompositionError::Component("no mechanism".into()))?;
    let tip0 = truth0.world_from_hook_tip.translation.vector;
    let radius_true_m = match kind {
        MechanismKind::Rotary => (tip0 - mech0.axis_point_world_m).xy().norm(),
        MechanismKind::Prismatic => 0.0,
    };

    let ft_window = 10usize;
    let mut ft_sum = [0.0; 6];
    let mut ft_n = 0usize;
    let mut wrench = Wrench::zero();
    let mut estimate: Option<MechanismEstimate> = None;
    let inputs = |loop_: &ArmLoop, time_s: f64, wrench: Wrench, estimate: Option<MechanismEstimate>| {
        let s = loop_.state();
        Inputs {
            time_s,
            q_arm: s.position_rad,
            torso_m: s.torso_position_m,
            odom_from_base: loop_.ground_truth().world_from_base_link,
            wrench_ft: wrench,
            estimate,
        }
    };
    let t0 = arm_loop.time_s();
    let goal = PullGoal { hook, goal_angle_rad: cfg.goal_angle_rad, goal_distance_m: cfg.goal_distance_m };
    cep.start(goal, &inputs(&arm_loop, t0, wrench, None)).map_err(|e| CompositionError::Component(e.to_string()))?;
    let mut samples = Vec::new();
    let mut last: Option<TickOutput> = None;
    let (mut cep_tick_us, mut estimate_us) = (Vec::new(), Vec::new());
    let steps = arm_loop.steps_for(cfg.max_duration_s)?;
    for k in 1..=steps {
        let s = arm_loop.step();
        for i in 0..3 {
            ft_sum[i] += s.ft_force_n[i];
            ft_sum[i + 3] += s.ft_torque_nm[i];
        }
        ft_n += 1;
        let now = arm_loop.time_s();
        if k % ft_window as u64 == 0 {
            let m = |i: usize| ft_sum[i] / ft_n as f64;
            wrench = Wrench { force_n: Vector3::new(m(0), m(1), m(2)), torque_nm: Vector3::new(m(3), m(4), m(5)) };
            ft_sum = [0.0; 6];
            ft_n = 0;
            estimator.push_world(&hook_tip_world(&arm, &lift, &arm_loop)?);
        }
        if k % 200 == 0 {
            let started = std::time::Instant::now();
            let e = estimator.estimate();
            estimate_us.push(started.elapsed().as_secs_f64() * 1e6);
            estimate = Some(to_mechanism_estimate(&e, estimator.mean_z_m(), now));
        }
        if k % 100 == 0 {
            let started = std::time::Instant::now();
            let out = cep
                .tick(&inputs(&arm_loop, now, wrench, estimate))
                .map_err(|e| CompositionError::Component(e.to_string()))?;
            cep_tick_us.push(started.elapsed().as_secs_f64() * 1e6);
            arm_loop.set_jep_position(out.jep)?;
            let truth = arm_loop.ground_truth();
            samples.push(TrialSample {
                t_s: now - t0,
                hook_tip_m: Point3::from(truth.world_from_hook_tip.translation.vector),
                cep_m: Point3::from(out.cep_odom.translation.vector),
                force_n: out.force_magnitude_n,
                force_threshold_n: out.force_threshold_n,
                force_radial_n: out.force_radial_n,
                opening_true: truth.mechanism.as_ref().map_or(0.0, |m| m.opening),
                jep_rad: out.jep,
                radius_estimated_m: estimate.filter(|e| e.kind == Kind::Rotary).map_or(0.0, |e| e.radius_m),
                hook_contact_points: truth.hook_contact_points,
                hook_yaw_true_rad: {
                    let x = truth.world_from_hook_tip.rotation * Vector3::x();
                    let x0 = truth0.world_from_hook_tip.rotation * Vector3::x();
                    (x0.x * x.y - x0.y * x.x).atan2(x0.x * x.x + x0.y * x.y)
                },
            });
            let stopped = out.stop.is_some();
            last = Some(out);
            if stopped {
                break;
            }
        }
    }
    let truth = arm_loop.ground_truth();
    let opening_true = truth.mechanism.as_ref().map_or(0.0, |m| m.opening);
    let final_est = estimator.estimate();
    let stop = last.as_ref().and_then(|o| o.stop.clone());
    let success = match kind {
        MechanismKind::Rotary => opening_true > cfg.cep.success_angle_rad,
        MechanismKind::Prismatic => opening_true > cfg.cep.success_distance_m,
    };
    Ok(TrialResult {
        name,
        paper_name,
        kind,
        hook,
        stop: stop.as_ref().map(|s| s.reason),
        message: stop.map(|s| s.message).unwrap_or_else(|| format!("no stop within {} s", cfg.max_duration_s)),
        opening_true,
        opening_estimated: final_est.opening,
        estimated_kind: final_est.kind,
        radius_estimated_m: if final_est.kind == Kind::Rotary { final_est.radius_m } else { 0.0 },
        radius_true_m,
        success,
        hooked_at_stop: truth.hook_contact_points > 0,
        duration_s: arm_loop.time_s() - t0,
        samples,
        cep_tick_us,
        estimate_us,
        center_estimated_m: (final_est.kind == Kind::Rotary)
            .then(|| Point3::new(final_est.center_m.x, final_est.center_m.y, estimator.mean_z_m())),
        hinge_true_m: (kind == MechanismKind::Rotary).then(|| Point3::from(mech0.axis_point_world_m)),
    })
}
