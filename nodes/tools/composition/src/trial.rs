//! One fixed-base pulling trial in one process (paper sec. IX, the authors' earlier fixed-base
//! set-up): the simulated robot starts hooked on a mechanism's handle at target position 2
//! ([`mock_hardware_core::scenario`]) and pulls it open with the CEP controller
//! ([`cep_controller_core`], sec. V, VII) while the mechanism kinematics estimator
//! ([`kinematics_estimator_core`], sec. V-B) fits the hook-tip track, on the simulated clock,
//! with the nodes' own code and rates:
//!
//! | part | rate | the node's code it runs |
//! |---|---|---|
//! | [`ArmLoop`]: simulation + arm impedance | 1 kHz | `mock_hardware` + `arm_impedance` (lock step) |
//! | [`Tracker::push_joints`]: the hook tip into the track | 100 Hz | `kinematics_estimator` on `/joint_states` |
//! | [`FtAverager`]: the mean of the last 10 ms of F/T samples | 100 Hz | `mock_hardware` `ft/wrench` |
//! | [`WrenchWindow`]: the slip stop's wrench, the mean of those of the last 0.1 s | 10 Hz | `cep_controller` on `ft/wrench` |
//! | [`track_estimate`] | 5 Hz | `kinematics_estimator` `mechanism/kinematics` |
//! | [`CepController::tick`] -> JEP | 10 Hz | `cep_controller` `arm/jep` |
//!
//! What the nodes add is transport and their input policy (stale streams, the estimator's
//! `min_publish_travel_m`).
//!
//! The base is fixed ([`BaseSetup::Fixed`]: the base pose input is the simulation's true
//! `base_link` pose, the `ground_truth/odom` the nodes are wired to), or it moves
//! ([`BaseSetup::Moving`]): the omni base of the simulation, the base controller
//! ([`base_controller_core`], sec. VI, eqs. (9)-(12)) at 10 Hz after each CEP tick, and the CEP
//! controller's coordination (sec. VII, eq. (13)) against the arm's planar workspace boundary at
//! the pull's height; the base pose input is then the odometry named by [`OdometrySource`].
//! Everything is deterministic for a seed.
//!
//! Ground truth for the table: the opening is the mechanism joint's true coordinate at the stop;
//! the true radius is the horizontal distance from the hinge axis to the hook tip at the start
//! (the circle the estimator fits is the hook tip's, which sits ~1 cm off the bar centre).

use arm_impedance_core::{ImpedanceController, ImpedanceGains};
use base_controller_core::{BaseController, BaseControllerConfig, BaseInputs, Measurements, Stamped};
use cep_controller_core::{CepConfig, CepController, CepMode, Inputs, PullGoal, StopReason, TickOutput};
use kinematics_estimator_core::{estimate, track_estimate, EstimatorConfig, Tracker};
use mock_hardware_core::floor_camera::{base_from_floor_camera, FloorCamera, FloorCameraConfig};
use mock_hardware_core::mechanism::MechanismSpec;
use mock_hardware_core::{
    hooked_simulation, BaseMode, FtAverager, MechanismTruth, PlanarTwist, SimConfig, TargetPosition,
};
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use robot_model::workspace::{compute_slice, WorkspaceBoundary, WorkspaceParams};
use robot_model::{
    HookOrientation, IkSolver, MechanismEstimate, MechanismKind, RobotKinematics, RobotModel, Wrench, WrenchWindow,
};
use visual_odometry_core::{CameraIntrinsics, Frame, VisualOdometry, VoConfig};

use crate::{ArmLoop, CompositionError, Result};

/// Where the pulling stack's base pose o comes from with the moving base.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OdometrySource {
    /// The simulation's true `base_link` pose (`ground_truth/odom`): an upper bound.
    GroundTruth,
    /// The base's wheel odometry (`wheel_odom`, drifting with the slip).
    Wheel,
    /// Visual odometry: the floor camera rendered at its rate from the true camera pose, the VO
    /// core on every frame (`visual_odometry`'s `odom`).
    Visual,
}

/// Whether the base moves.
#[derive(Debug, Clone, PartialEq)]
pub enum BaseSetup {
    /// Fixed to the world (the authors' earlier fixed-base set-up).
    Fixed,
    /// The omni base with the base controller and eq. (13).
    Moving {
        /// The base pose input of the CEP controller, the tracker and the base controller.
        odometry: OdometrySource,
        /// The base controller's constants.
        controller: Box<BaseControllerConfig>,
    },
}

impl BaseSetup {
    /// The moving base with its default controller, on `odometry`.
    pub fn moving(odometry: OdometrySource) -> Self {
        BaseSetup::Moving { odometry, controller: Box::default() }
    }
}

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
    /// After the stop the simulation runs on this long, the controller holding and the base
    /// off, and the force peaks include it (s): the arm settles onto the JEP of the stop tick,
    /// and a blocked mechanism feels what it holds. The opening and the other figures are
    /// those at the stop. Default 1.
    pub hold_after_stop_s: f64,
    /// Fixed or moving base.
    pub base: BaseSetup,
    /// The floor camera the visual odometry sees (`OdometrySource::Visual`; its floor's
    /// `plain_tile_fraction` makes texture-poor patches).
    pub floor_camera: FloorCameraConfig,
    /// Probability that a floor-camera frame is lost before the VO sees it (a fault to inject:
    /// a USB hiccup, a dropped DDS image; 0..1). Which frames: seeded by `sim.seed`. Default 0.
    pub vo_frame_drop_probability: f64,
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
            hold_after_stop_s: 1.0,
            settle_s: 0.5,
            base: BaseSetup::Fixed,
            floor_camera: FloorCameraConfig::default(),
            vo_frame_drop_probability: 0.0,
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
    /// The hook yaw the CEP controller commanded about z_w from its start orientation (rad). Not
    /// in the digest.
    pub hook_yaw_cmd_rad: f64,
    /// Contact points between the hook and anything in the last step (0: the hook is free).
    pub hook_contact_points: usize,
    /// True base pose in the world: x, y (m), yaw (rad).
    pub base_true: [f64; 3],
    /// The base pose the stack used (the odometry): x, y (m), yaw (rad).
    pub base_odom: [f64; 3],
    /// x_close's signed distance to the workspace boundary (m; moving base only).
    pub boundary_distance_m: Option<f64>,
    /// The CEP's motion was frozen this tick (eq. 13).
    pub cep_frozen: bool,
    /// The base command of this tick (`base_link`: vx, vy m/s, wz rad/s).
    pub base_cmd: [f64; 3],
    /// The hook tip the estimator tracks: forward kinematics of the measured joints with the base
    /// pose input (the odometry) (m). Not in the digest.
    pub hook_tip_measured_m: Point3<f64>,
    /// True pose of the hook tip in the world. Not in the digest.
    pub world_from_hook_tip_true: Isometry3<f64>,
    /// True pose of the handle's grasp point (bar centre; rotary: it turns with the door) in the
    /// world. Not in the digest.
    pub world_from_grasp_true: Option<Isometry3<f64>>,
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
    /// What the estimator concluded at the end (`None`: UNKNOWN).
    pub estimated_kind: Option<MechanismKind>,
    /// Estimated radius (m; rotary estimates).
    pub radius_estimated_m: f64,
    /// True radius (m; rotary mechanisms): hinge axis to the hook tip at the start.
    pub radius_true_m: f64,
    /// The paper's success criterion met by the true opening (`CepConfig::success_angle_rad`,
    /// `success_distance_m`: 60 deg, 0.30 m).
    pub success: bool,
    /// What the robot itself concluded, as the `open_mechanism` action's `success` says it
    /// ([`CepController::opened_enough`]: the controller's last usable estimate past the goal or
    /// `success_angle_rad` / `success_distance_m`). It needs a right estimate: an UNKNOWN, a
    /// drawer read as a wide circle or a radius read long gives `false` with the mechanism open.
    pub reported_success: bool,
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
    /// Control periods in which the impedance controller's JEP slew limit held a joint back
    /// (0: every JEP the CEP controller sent was applied in the period it arrived).
    pub jep_slew_limited_periods: u64,
    /// Final estimated centre (world, m; rotary).
    pub center_estimated_m: Option<Point3<f64>>,
    /// True hinge axis point (world, m; rotary).
    pub hinge_true_m: Option<Point3<f64>>,
    /// The base moved (the omni base with the base controller).
    pub base_moving: bool,
    /// Distance the base travelled, truth (m).
    pub base_distance_m: f64,
    /// |odometry - truth| of the base position at the stop (m; 0 with the base fixed or on
    /// ground truth).
    pub odom_drift_m: f64,
    /// Largest |F| - F_th over the pull and `TrialConfig::hold_after_stop_s` after its stop, at
    /// the controller's 10 Hz ticks (the newest F/T sample, as eq. (7) sees it) (N; > 0: the force
    /// passed its threshold).
    pub peak_force_over_threshold_n: f64,
    /// Largest |F| over the same ticks (N).
    pub peak_force_n: f64,
    /// |F| and F_th at the last tick of `TrialConfig::hold_after_stop_s` (N): what the arm
    /// rests pressing with after the stop (`None` without a stop or a hold).
    pub held_force_n: Option<(f64, f64)>,
    /// The estimator's fitted track at the stop (world XY, m, trajectory order).
    pub track_xy_m: Vec<nalgebra::Vector2<f64>>,
    /// Wall time of each floor-camera render (us; visual odometry only).
    pub render_us: Vec<f64>,
    /// Wall time of each VO frame (us; visual odometry only).
    pub vo_us: Vec<f64>,
    /// Frames the VO skipped (visual odometry only).
    pub vo_skipped: u64,
    /// Floor-camera frames lost before the VO (`vo_frame_drop_probability`), the whole trial.
    pub vo_frames_dropped: u64,
}

impl TrialResult {
    /// A 64-bit FNV-1a digest of the trial's trajectory (the bits of every number of every
    /// sample, then the results): equal digests mean bit-identical runs, so a change that must not
    /// alter behaviour can be checked to the last bit.
    pub fn digest(&self) -> u64 {
        let mut h: u64 = 0xcbf2_9ce4_8422_2325;
        let mut eat = |v: f64| {
            for b in v.to_bits().to_le_bytes() {
                h ^= b as u64;
                h = h.wrapping_mul(0x0000_0100_0000_01b3);
            }
        };
        for s in &self.samples {
            let p = [s.hook_tip_m, s.cep_m];
            for v in [s.t_s, p[0].x, p[0].y, p[0].z, p[1].x, p[1].y, p[1].z, s.force_n, s.force_threshold_n] {
                eat(v);
            }
            for v in [s.force_radial_n, s.opening_true, s.radius_estimated_m, s.hook_yaw_true_rad] {
                eat(v);
            }
            eat(s.hook_contact_points as f64);
            s.jep_rad.iter().for_each(|v| eat(*v));
        }
        for v in
            [self.opening_true, self.opening_estimated, self.radius_estimated_m, self.radius_true_m, self.duration_s]
        {
            eat(v);
        }
        h
    }

    /// Opening in display units: deg for doors, m for drawers.
    pub fn opening_display(&self) -> (f64, &'static str) {
        match self.kind {
            MechanismKind::Rotary => (self.opening_true.to_degrees(), "deg"),
            MechanismKind::Prismatic => (self.opening_true, "m"),
        }
    }
}

/// Simulation steps (1 ms) between the events of a trial: F/T mean and hook-tip sample (100 Hz),
/// estimate (5 Hz), CEP tick (10 Hz).
const SAMPLE_EVERY: u64 = 10;
const ESTIMATE_EVERY: u64 = 200;
const TICK_EVERY: u64 = 100;

/// A trial in progress: the parts of the stack and what they last produced.
pub(crate) struct Trial {
    pub(crate) arm_loop: ArmLoop,
    pub(crate) robot: RobotKinematics,
    pub(crate) tracker: Tracker,
    pub(crate) ft: FtAverager,
    pub(crate) cep: CepController,
    pub(crate) estimator: EstimatorConfig,
    pub(crate) wrench: Wrench,
    /// The 100 Hz F/T means, for the tick mean the controller reads (`CepConfig::wrench_window_s`).
    pub(crate) wrench_window: WrenchWindow,
    pub(crate) estimate: Option<MechanismEstimate>,
    /// Pull start (s, simulated).
    pub(crate) t0: f64,
    /// The hook tip's true pose at the start.
    pub(crate) world_from_tip0: Isometry3<f64>,
    pub(crate) mech0: MechanismTruth,
    /// The moving base's controller during the pull.
    pub(crate) base: Option<BaseController>,
    /// Where the base pose input comes from.
    pub(crate) odometry: OdometrySource,
    /// Last base command (`base_link`).
    pub(crate) base_cmd: [f64; 3],
    /// The floor camera and the visual odometry (`OdometrySource::Visual`).
    pub(crate) camera: Option<CameraLoop>,
}

/// The floor camera rendered at its rate (exposure from the true camera pose at its start to the
/// one at its end) and the VO on every frame; `odom` = the world at the first frame.
pub(crate) struct CameraLoop {
    camera: FloorCamera,
    vo: VisualOdometry,
    base_from_camera: Isometry3<f64>,
    period_steps: u64,
    exposure_steps: u64,
    world_from_camera_at_start: Option<Isometry3<f64>>,
    /// `base_link` at the first frame (the VO's origin) in the world.
    origin: Option<Isometry3<f64>>,
    odom_from_base: Isometry3<f64>,
    render_us: Vec<f64>,
    vo_us: Vec<f64>,
    skipped: u64,
    /// `TrialConfig::vo_frame_drop_probability` and its generator; frames lost so far.
    drop_probability: f64,
    drops: ChaCha8Rng,
    pub(crate) dropped: u64,
    /// Stamp (s) of the last frame the node would have published `odom` for: tracked, skipped
    /// or held, but not in a gap (the `visual_odometry` node publishes none in a gap).
    odom_stamp_s: Option<f64>,
}

impl CameraLoop {
    pub(crate) fn new(model: &RobotModel, dt_s: f64, trial: &TrialConfig) -> Result<Self> {
        let component = |e: &dyn std::fmt::Display| CompositionError::Component(e.to_string());
        let p = trial.vo_frame_drop_probability;
        if !(0.0..=1.0).contains(&p) {
            return Err(component(&format!("vo_frame_drop_probability {p} not in [0, 1]")));
        }
        let cfg = trial.floor_camera.clone();
        let info = cfg.camera_info();
        let intrinsics =
            CameraIntrinsics::from_camera_info(info.width, info.height, &info.k).map_err(|e| component(&e))?;
        let base_from_camera = base_from_floor_camera(model).map_err(|e| component(&e))?;
        let vo = VisualOdometry::new(VoConfig::default(), intrinsics, base_from_camera).map_err(|e| component(&e))?;
        let period_steps = (cfg.period_s() / dt_s).round().max(1.0) as u64;
        let exposure_steps = ((cfg.exposure_s / dt_s).round() as u64).clamp(1, period_steps - 1);
        let camera = FloorCamera::new(cfg).map_err(|e| component(&e))?;
        Ok(Self {
            camera,
            vo,
            base_from_camera,
            period_steps,
            exposure_steps,
            world_from_camera_at_start: None,
            origin: None,
            odom_from_base: Isometry3::identity(),
            render_us: Vec::new(),
            vo_us: Vec::new(),
            skipped: 0,
            drop_probability: p,
            drops: ChaCha8Rng::seed_from_u64(trial.sim.seed ^ 0x0d20_9f4a_3e00_0003),
            dropped: 0,
            odom_stamp_s: None,
        })
    }

    /// After physics step `k` at `now_s` with the base at `world_from_base`: open the shutter,
    /// or close it, render and run the VO.
    pub(crate) fn after_step(&mut self, k: u64, now_s: f64, world_from_base: &Isometry3<f64>) -> Result<()> {
        let phase = k % self.period_steps;
        let world_from_camera = world_from_base * self.base_from_camera;
        if phase == 0 {
            self.world_from_camera_at_start = Some(world_from_camera);
            return Ok(());
        }
        let Some(start) = self.world_from_camera_at_start.filter(|_| phase == self.exposure_steps) else {
            return Ok(());
        };
        if self.drop_probability > 0.0 && self.drops.random::<f64>() < self.drop_probability {
            self.dropped += 1;
            return Ok(());
        }
        let exposure_s = self.camera.config().exposure_s;
        let t = std::time::Instant::now();
        let image = self
            .camera
            .render(&start, &world_from_camera, now_s - exposure_s)
            .map_err(|e| CompositionError::Component(e.to_string()))?;
        self.render_us.push(t.elapsed().as_secs_f64() * 1e6);
        let t = std::time::Instant::now();
        let out = self.vo.process(&Frame::mono8(image.width, image.height, &image.data), now_s - 0.5 * exposure_s);
        self.vo_us.push(t.elapsed().as_secs_f64() * 1e6);
        self.skipped = out.skipped.total();
        if !out.in_gap {
            self.odom_stamp_s = Some(out.stamp_s);
        }
        let origin = *self.origin.get_or_insert_with(|| planar_iso(world_from_base));
        let o = out.odom_from_base;
        self.odom_from_base = origin
            * Isometry3::from_parts(
                Translation3::new(o.translation.x, o.translation.y, 0.0),
                UnitQuaternion::from_axis_angle(&Vector3::z_axis(), o.rotation.angle()),
            );
        Ok(())
    }
}

/// The planar part (x, y, yaw) of a pose.
fn planar_iso(p: &Isometry3<f64>) -> Isometry3<f64> {
    let [x, y, yaw] = planar(p);
    Isometry3::from_parts(Translation3::new(x, y, 0.0), UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw))
}

impl Trial {
    /// Hooked at `cfg.target`, settled, frame w defined: the pull starts.
    fn start(spec: MechanismSpec, hook: HookOrientation, cfg: &TrialConfig) -> Result<Self> {
        let model = RobotModel::epc_robot().map_err(|e| CompositionError::Sim(e.into()))?;
        let mut sim_cfg = cfg.sim.clone();
        let odometry = match &cfg.base {
            BaseSetup::Moving { odometry, .. } => {
                sim_cfg.base_mode = BaseMode::Omni;
                *odometry
            }
            BaseSetup::Fixed => OdometrySource::GroundTruth,
        };
        let (sim, start) = hooked_simulation(&model, &sim_cfg, spec, hook, &cfg.target)?;
        let controller = ImpedanceController::new(sim.model(), ImpedanceGains::default())?;
        let mut arm_loop = ArmLoop::from_parts(sim, controller);
        arm_loop.set_jep_position(start.q_arm)?;
        arm_loop.run_for(cfg.settle_s)?;
        let mut trial = Self::from_loop(arm_loop, &model, cfg, odometry, None)?;
        trial.begin_pull(&model, hook, cfg)?;
        Ok(trial)
    }

    /// The stack around a running simulation (not pulling yet), with the base pose input from
    /// `odometry` and, for visual odometry, `camera` (a new one when `None`).
    pub(crate) fn from_loop(
        arm_loop: ArmLoop,
        model: &RobotModel,
        cfg: &TrialConfig,
        odometry: OdometrySource,
        camera: Option<CameraLoop>,
    ) -> Result<Self> {
        let component = |e: &dyn std::fmt::Display| CompositionError::Component(e.to_string());
        let robot = RobotKinematics::new(model).map_err(|e| CompositionError::Sim(e.into()))?;
        let tracker = Tracker::new(cfg.estimator.clone()).map_err(|e| component(&e))?;
        let cep = CepController::new(model, cfg.cep.clone()).map_err(|e| component(&e))?;
        let truth0 = arm_loop.ground_truth();
        let mech0 = truth0.mechanism.clone().ok_or_else(|| CompositionError::Component("no mechanism".into()))?;
        let camera = match (odometry, camera) {
            (OdometrySource::Visual, None) => Some(CameraLoop::new(model, arm_loop.sim().config().dt_s, cfg)?),
            (OdometrySource::Visual, c) => c,
            _ => None,
        };
        Ok(Self {
            arm_loop,
            robot,
            tracker,
            ft: FtAverager::default(),
            cep,
            estimator: cfg.estimator.clone(),
            wrench: Wrench::zero(),
            wrench_window: WrenchWindow::new(),
            estimate: None,
            t0: 0.0,
            world_from_tip0: truth0.world_from_hook_tip,
            mech0,
            base: None,
            odometry,
            base_cmd: [0.0; 3],
            camera,
        })
    }

    /// Start the pull from the current posture (the hook on the handle): frame w, the tracker's
    /// origin, and with the moving base the base controller and eq. (13)'s boundary.
    pub(crate) fn begin_pull(&mut self, model: &RobotModel, hook: HookOrientation, cfg: &TrialConfig) -> Result<()> {
        let component = |e: &dyn std::fmt::Display| CompositionError::Component(e.to_string());
        self.tracker = Tracker::new(cfg.estimator.clone()).map_err(|e| component(&e))?;
        self.estimate = None;
        let truth0 = self.arm_loop.ground_truth();
        self.world_from_tip0 = truth0.world_from_hook_tip;
        self.mech0 = truth0.mechanism.ok_or_else(|| CompositionError::Component("no mechanism".into()))?;
        let goal = PullGoal { hook, goal_angle_rad: cfg.goal_angle_rad, goal_distance_m: cfg.goal_distance_m };
        self.t0 = self.arm_loop.time_s();
        let inputs = self.inputs(self.t0);
        match &cfg.base {
            BaseSetup::Fixed => self.cep.start(goal, &inputs).map_err(|e| component(&e))?,
            BaseSetup::Moving { controller, .. } => {
                let z = self.robot.arm().fk(&inputs.q_arm).map_err(|e| component(&e))?.translation.z;
                let boundary = workspace_boundary(&self.robot, hook, z)?;
                let mut base =
                    BaseController::new((**controller).clone(), vec![boundary.clone()]).map_err(|e| component(&e))?;
                base.enable_pull(None);
                self.base = Some(base);
                if self.odometry == OdometrySource::Visual && self.camera.is_none() {
                    self.camera = Some(CameraLoop::new(model, self.arm_loop.sim().config().dt_s, cfg)?);
                }
                let inputs = self.inputs(self.t0);
                self.cep.start_coordinated(goal, &inputs, Some(boundary)).map_err(|e| component(&e))?;
            }
        }
        Ok(())
    }

    /// The odometry as the base controller receives it at `now_s`: stamped with the last frame
    /// the VO node would have published (its `odom_timeout_s` then stops the base in a VO gap);
    /// `now_s` for the other sources and before the first frame.
    pub(crate) fn odom_stamped(&self, now_s: f64) -> Stamped<Isometry3<f64>> {
        let stamp = match self.odometry {
            OdometrySource::Visual => self.camera.as_ref().and_then(|c| c.odom_stamp_s).unwrap_or(now_s),
            _ => now_s,
        };
        Stamped::new(self.odom_from_base(), stamp)
    }

    /// The base pose o the stack uses: the truth with the base fixed or on ground truth, else
    /// the wheel odometry.
    pub(crate) fn odom_from_base(&self) -> Isometry3<f64> {
        let truth = self.arm_loop.ground_truth().world_from_base_link;
        match (self.odometry, self.arm_loop.sim().omni_base()) {
            (OdometrySource::Visual, _) => self.camera.as_ref().map_or(truth, |c| c.odom_from_base),
            (OdometrySource::Wheel, Some(b)) => {
                let p = b.odometry().pose;
                Isometry3::from_parts(
                    Translation3::new(p.x_m, p.y_m, 0.0),
                    UnitQuaternion::from_axis_angle(&Vector3::z_axis(), p.yaw_rad),
                )
            }
            _ => truth,
        }
    }

    /// The base controller's tick after the CEP tick `out` (10 Hz): its twist goes to the omni
    /// base; after a stop the base is disabled (zero twist).
    pub(crate) fn drive_base(&mut self, out: &TickOutput, now_s: f64) -> Result<()> {
        let s = self.arm_loop.state();
        let odom_stamped = self.odom_stamped(now_s);
        let Some(base) = self.base.as_mut() else {
            return Ok(());
        };
        // As the base_controller node does: pull coordination off on a tick that holds the CEP
        // (MODE_HOLD: a force hold, an IK failure, a stop), on again (with a fresh standoff) when
        // the CEP moves again.
        if out.stop.is_some() || out.mode == CepMode::Hold {
            base.disable();
        } else if !base.is_enabled() {
            base.enable_pull(None);
        }
        let m = Measurements {
            joints: Some(Stamped::new((s.position_rad, s.torso_position_m), now_s)),
            odom_from_base: Some(odom_stamped),
            cep_odom_m: Some(Stamped::new(Point3::from(out.cep_odom.translation.vector), now_s)),
            cep_odom_rotation: Some(out.cep_odom.rotation),
            rotary_estimate: self.estimate.filter(|e| e.kind == Some(MechanismKind::Rotary) && e.radius_m > 0.0).map(
                |e| {
                    Stamped::new(
                        base_controller_core::RotaryEstimate {
                            center_odom_m: e.center_odom_m,
                            axis_odom: e.axis_odom,
                            radius_m: e.radius_m,
                        },
                        e.stamp_s(),
                    )
                },
            ),
        };
        let inputs =
            BaseInputs::from_measurements(&self.robot, &m).map_err(|e| CompositionError::Component(e.to_string()))?;
        let t = base.tick(now_s, &inputs).twist;
        self.base_cmd = [t.vx_m_per_s, t.vy_m_per_s, t.wz_rad_per_s];
        let twist = PlanarTwist { vx_m_per_s: t.vx_m_per_s, vy_m_per_s: t.vy_m_per_s, wz_rad_per_s: t.wz_rad_per_s };
        self.arm_loop.sim_mut().command_base(twist)?;
        Ok(())
    }

    /// The controller's inputs now: the measured joints, the true base pose (the fixed base's
    /// `ground_truth/odom`), the last F/T mean and the mean of those of the last
    /// `wrench_window_s` (the node's input policy), the last estimate.
    pub(crate) fn inputs(&self, time_s: f64) -> Inputs {
        let s = self.arm_loop.state();
        Inputs {
            time_s,
            q_arm: s.position_rad,
            torso_m: s.torso_position_m,
            odom_from_base: self.odom_from_base(),
            wrench_ft: self.wrench,
            wrench_mean_ft: self
                .wrench_window
                .mean(to_ns(time_s), (self.cep.config().wrench_window_s * 1e9) as i64)
                .unwrap_or(self.wrench),
            estimate: self.estimate,
        }
    }

    /// The 100 Hz events: the F/T mean of the last 10 ms, one hook-tip sample into the track.
    pub(crate) fn sample(&mut self, now_s: f64) {
        self.sample_wrench(now_s);
        let s = self.arm_loop.state();
        let base = self.odom_from_base();
        self.tracker.push_joints(&self.robot, &base, s.torso_position_m, &s.position_rad, to_ns(now_s));
    }

    /// The F/T part of [`Self::sample`]: the mean of the samples since the last call.
    fn sample_wrench(&mut self, now_s: f64) {
        if let Some(w) = self.ft.take_mean() {
            self.wrench = w;
            self.wrench_window.push(to_ns(now_s), w);
        }
    }

    /// The hook tip the tracker sees now (forward kinematics of the measured joints, with the
    /// base pose input).
    fn measured_hook_tip(&self) -> Option<Point3<f64>> {
        let s = self.arm_loop.state();
        let base = self.odom_from_base();
        self.robot.hook_tip_in_odom(&base, s.torso_position_m, &s.position_rad).ok()
    }

    /// The 5 Hz estimate, as the estimator node publishes it; returns its wall time (us).
    pub(crate) fn estimate(&mut self, now_s: f64) -> f64 {
        let started = std::time::Instant::now();
        let track = self.tracker.snapshot();
        let e = estimate(&track.points_xy_m, &self.estimator);
        let wall_us = started.elapsed().as_secs_f64() * 1e6;
        self.estimate = Some(track_estimate(&track, Some(&e), to_ns(now_s)));
        wall_us
    }

    /// The 10 Hz CEP tick; the JEP goes to the impedance controller. Returns the output and the
    /// tick's wall time (us).
    pub(crate) fn tick(&mut self, now_s: f64) -> Result<(TickOutput, f64)> {
        let started = std::time::Instant::now();
        // As the cep_controller node does with a stream older than `sensor_timeout_s`: here the
        // VO's odom, which the node withholds in a gap.
        let age_s = now_s - self.odom_stamped(now_s).stamp_s;
        if age_s > self.cep.config().sensor_timeout_s {
            self.cep.halt(StopReason::SensorTimeout, format!("odom: none for {age_s:.2} s (> sensor_timeout_s)"));
        }
        let out = self.cep.tick(&self.inputs(now_s)).map_err(|e| CompositionError::Component(e.to_string()))?;
        let wall_us = started.elapsed().as_secs_f64() * 1e6;
        self.arm_loop.set_jep_position(out.jep)?;
        Ok((out, wall_us))
    }

    /// The 10 Hz record of the tick that produced `out`.
    pub(crate) fn record(&self, out: &TickOutput, now_s: f64) -> TrialSample {
        let truth = self.arm_loop.ground_truth();
        let x = truth.world_from_hook_tip.rotation * Vector3::x();
        let x0 = self.world_from_tip0.rotation * Vector3::x();
        TrialSample {
            t_s: now_s - self.t0,
            hook_tip_m: Point3::from(truth.world_from_hook_tip.translation.vector),
            cep_m: Point3::from(out.cep_odom.translation.vector),
            force_n: out.force_magnitude_n,
            force_threshold_n: out.force_threshold_n,
            force_radial_n: out.force_radial_n,
            opening_true: truth.mechanism.as_ref().map_or(0.0, |m| m.opening),
            jep_rad: out.jep,
            radius_estimated_m: self
                .estimate
                .filter(|e| e.kind == Some(MechanismKind::Rotary))
                .map_or(0.0, |e| e.radius_m),
            hook_contact_points: truth.hook_contact_points,
            hook_yaw_true_rad: (x0.x * x.y - x0.y * x.x).atan2(x0.x * x.x + x0.y * x.y),
            hook_yaw_cmd_rad: out.hook_yaw_rad,
            base_true: planar(&truth.world_from_base_link),
            base_odom: planar(&self.odom_from_base()),
            boundary_distance_m: out.boundary.map(|b| b.distance_m),
            cep_frozen: out.boundary.is_some_and(|b| b.frozen),
            base_cmd: self.base_cmd,
            hook_tip_measured_m: self.measured_hook_tip().unwrap_or(Point3::origin()),
            world_from_hook_tip_true: truth.world_from_hook_tip,
            world_from_grasp_true: truth.mechanism.as_ref().map(|m| m.world_from_grasp),
        }
    }
}

/// x, y (m), yaw (rad) of a pose.
pub(crate) fn planar(p: &Isometry3<f64>) -> [f64; 3] {
    [p.translation.x, p.translation.y, p.rotation.euler_angles().2]
}

/// The arm's planar workspace boundary for `hook` at height `z_m` in the torso frame (the
/// paper's 1 cm grid, the workspace map's defaults), computed once per (hook, 1 cm of height) and
/// kept for the process.
pub(crate) fn workspace_boundary(
    robot: &RobotKinematics,
    hook: HookOrientation,
    z_m: f64,
) -> Result<WorkspaceBoundary> {
    use std::collections::HashMap;
    use std::sync::{Mutex, OnceLock};
    static CACHE: OnceLock<Mutex<HashMap<(HookOrientation, i64), WorkspaceBoundary>>> = OnceLock::new();
    let key = (hook, (z_m * 100.0).round() as i64);
    let cache = CACHE.get_or_init(|| Mutex::new(HashMap::new()));
    if let Some(b) = cache.lock().ok().and_then(|c| c.get(&key).cloned()) {
        return Ok(b);
    }
    let params = WorkspaceParams::default();
    let component = |e: &dyn std::fmt::Display| CompositionError::Component(e.to_string());
    let solver = IkSolver::new(robot.arm().clone(), params.ik).map_err(|e| component(&e))?;
    let slice = compute_slice(&solver, hook, key.1 as f64 / 100.0, &params);
    let boundary = WorkspaceBoundary::new(&slice).map_err(|e| component(&e))?;
    if let Ok(mut c) = cache.lock() {
        c.insert(key, boundary.clone());
    }
    Ok(boundary)
}

/// Simulated seconds as the nanosecond stamps the nodes use.
pub(crate) fn to_ns(time_s: f64) -> i64 {
    (time_s * 1e9).round() as i64
}

/// What the pull loop gathered.
#[derive(Default)]
pub(crate) struct Record {
    samples: Vec<TrialSample>,
    last: Option<TickOutput>,
    cep_tick_us: Vec<f64>,
    estimate_us: Vec<f64>,
}

/// Run one trial of `spec` (see the module docs).
pub fn run_trial(spec: MechanismSpec, cfg: &TrialConfig) -> Result<TrialResult> {
    let hook = cfg.hook.unwrap_or(spec.hook);
    let (name, paper_name, kind) = (spec.name.clone(), spec.paper_name.clone(), spec.kind);
    let mut trial = Trial::start(spec, hook, cfg)?;
    let rec = pull_loop(&mut trial, cfg, 0)?;
    Ok(finish(trial, rec, name, paper_name, kind, hook, cfg))
}

/// The pull at the nodes' rates until a stop or `cfg.max_duration_s` (module docs); `k0` is the
/// number of steps the camera loop has seen before (its frame phase).
pub(crate) fn pull_loop(trial: &mut Trial, cfg: &TrialConfig, k0: u64) -> Result<Record> {
    let mut rec = Record::default();
    let steps = trial.arm_loop.steps_for(cfg.max_duration_s)?;
    for k in 1..=steps {
        let s = trial.arm_loop.step();
        trial.ft.push(&s);
        let now = trial.arm_loop.time_s();
        if let Some(c) = trial.camera.as_mut() {
            c.after_step(k0 + k, now, &trial.arm_loop.ground_truth().world_from_base_link)?;
        }
        if k % SAMPLE_EVERY == 0 {
            trial.sample(now);
        }
        if k % ESTIMATE_EVERY == 0 {
            rec.estimate_us.push(trial.estimate(now));
        }
        if k % TICK_EVERY == 0 {
            let (out, wall_us) = trial.tick(now)?;
            trial.drive_base(&out, now)?;
            rec.cep_tick_us.push(wall_us);
            rec.samples.push(trial.record(&out, now));
            let stopped = out.stop.is_some();
            rec.last = Some(out);
            if stopped {
                break;
            }
        }
    }
    Ok(rec)
}

/// The trial's result against the simulation's ground truth.
pub(crate) fn finish(
    trial: Trial,
    rec: Record,
    name: String,
    paper_name: String,
    kind: MechanismKind,
    hook: HookOrientation,
    cfg: &TrialConfig,
) -> TrialResult {
    let mut trial = trial;
    let truth = trial.arm_loop.ground_truth();
    let opening_true = truth.mechanism.as_ref().map_or(0.0, |m| m.opening);
    let hooked_at_stop = truth.hook_contact_points > 0;
    let odom_drift_m = {
        let o = planar(&trial.odom_from_base());
        let t = planar(&truth.world_from_base_link);
        (o[0] - t[0]).hypot(o[1] - t[1])
    };
    let duration_s = trial.arm_loop.time_s() - trial.t0;
    let jep_slew_limited_periods = trial.arm_loop.controller().slew_limited_periods();
    let held = hold_after_stop(&mut trial, &rec, cfg.hold_after_stop_s);
    let track = trial.tracker.snapshot();
    // What the estimator would publish for the whole track (radius and centre only if rotary).
    let final_est = track_estimate(&track, Some(&estimate(&track.points_xy_m, &cfg.estimator)), 0);
    let stop = rec.last.as_ref().and_then(|o| o.stop.clone());
    let tip0 = trial.world_from_tip0.translation.vector;
    let (radius_true_m, success) = match kind {
        MechanismKind::Rotary => {
            ((tip0 - trial.mech0.axis_point_world_m).xy().norm(), opening_true > cfg.cep.success_angle_rad)
        }
        MechanismKind::Prismatic => (0.0, opening_true > cfg.cep.success_distance_m),
    };
    TrialResult {
        name,
        paper_name,
        kind,
        hook,
        stop: stop.as_ref().map(|s| s.reason),
        message: stop.map(|s| s.message).unwrap_or_else(|| format!("no stop within {} s", cfg.max_duration_s)),
        opening_true,
        opening_estimated: final_est.opening,
        estimated_kind: final_est.kind,
        radius_estimated_m: final_est.radius_m,
        radius_true_m,
        success,
        reported_success: trial.cep.opened_enough(),
        hooked_at_stop,
        duration_s,
        cep_tick_us: rec.cep_tick_us,
        estimate_us: rec.estimate_us,
        jep_slew_limited_periods,
        center_estimated_m: (final_est.kind == Some(MechanismKind::Rotary)).then_some(final_est.center_odom_m),
        hinge_true_m: (kind == MechanismKind::Rotary).then(|| Point3::from(trial.mech0.axis_point_world_m)),
        base_moving: trial.base.is_some(),
        base_distance_m: base_path_m(&rec.samples),
        odom_drift_m,
        peak_force_over_threshold_n: rec
            .samples
            .iter()
            .map(|s| (s.force_n, s.force_threshold_n))
            .chain(held.iter().copied())
            .map(|(f, th)| f - th)
            .fold(f64::NEG_INFINITY, f64::max),
        peak_force_n: rec.samples.iter().map(|s| s.force_n).chain(held.iter().map(|h| h.0)).fold(0.0, f64::max),
        held_force_n: held.last().copied(),
        render_us: trial.camera.as_ref().map_or_else(Vec::new, |c| c.render_us.clone()),
        vo_us: trial.camera.as_ref().map_or_else(Vec::new, |c| c.vo_us.clone()),
        vo_skipped: trial.camera.as_ref().map_or(0, |c| c.skipped),
        vo_frames_dropped: trial.camera.as_ref().map_or(0, |c| c.dropped),
        samples: rec.samples,
        track_xy_m: track.points_xy_m,
    }
}

/// After a stop: `duration_s` more of simulation, the controller ticking (it holds) and the
/// base off; |F| and F_th of each tick (N). Nothing after a pull that ran out of time or a
/// tick that failed.
fn hold_after_stop(trial: &mut Trial, rec: &Record, duration_s: f64) -> Vec<(f64, f64)> {
    let mut held = Vec::new();
    if rec.last.as_ref().is_none_or(|o| o.stop.is_none()) {
        return held;
    }
    if trial.base.is_some() && trial.arm_loop.sim_mut().command_base(PlanarTwist::default()).is_err() {
        return held;
    }
    let Ok(steps) = trial.arm_loop.steps_for(duration_s) else { return held };
    for k in 1..=steps {
        let s = trial.arm_loop.step();
        trial.ft.push(&s);
        if k % SAMPLE_EVERY == 0 {
            trial.sample_wrench(trial.arm_loop.time_s());
        }
        if k % TICK_EVERY == 0 {
            let Ok((out, _)) = trial.tick(trial.arm_loop.time_s()) else { break };
            held.push((out.force_magnitude_n, out.force_threshold_n));
        }
    }
    held
}

/// The length of the true base path over the 10 Hz samples (m).
fn base_path_m(samples: &[TrialSample]) -> f64 {
    samples
        .windows(2)
        .map(|w| (w[1].base_true[0] - w[0].base_true[0]).hypot(w[1].base_true[1] - w[0].base_true[1]))
        .sum()
}
