//! One autonomous trial of the paper's evaluation (sec. IX) in one process: the robot stands
//! about 1 m from a closed mechanism; it is given only the handle's pixel (a simulated click with
//! a documented error) and the hook orientation; it perceives, drives up, hooks the handle and
//! pulls it open, with the nodes' own code at their rates on the simulated clock:
//!
//! 1. **Perceive** (sec. II-A, `click_ui`): one sweep of the tilting laser from the standing
//!    robot, the front camera's pinhole; the click is the true grasp point's pixel plus Gaussian
//!    pixel noise (`click_sigma_px`); [`click_ui_core::pick`] turns it into a point,
//!    [`click_ui_core::fit_plane_around`] gives the surface and its normal,
//!    [`click_ui_core::snap_to_handle`] moves a pick that missed the bar onto it (ours), or,
//!    with no bar there, [`click_ui_core::snap_to_recess`] onto a recess's lip (ours), all into
//!    `odom` through the visual-odometry pose.
//! 2. **Approach** (sec. III, `cep_controller` + `base_controller` `~/move_to`):
//!    [`cep_controller_core::approach_goal`] for the target position, the arm first to
//!    [`cep_controller_core::ready_posture`] when its posture would press the hook into the
//!    surface at the goal, the torso lift set, the base driven by [`base_controller_core::BaseController`]'s move-to on visual odometry (the floor
//!    camera and the VO core running from the first step).
//! 3. **Hook** (sec. VIII-C, `cep_controller`): [`cep_controller_core::HookArm`]: the reach to
//!    the hooking's start, the F/T sensor tared there with the arm at rest (as `cep_controller`
//!    calls `mock_hardware`'s `~/tare_ft`), the move to the surface, the bang-bang slide until
//!    the handle is felt.
//! 4. **Pull**: the pull of [`crate::trial`] from there, the base fixed (not commanded) or moving
//!    (eqs. 9-13), the estimator's track started afresh.
//!
//! Perturbations, all seeded by `sim.seed` (with the simulation's own: F/T, joint and VO
//! noise, wheel slip, the omni base's contacts): the start pose (Gaussian, `start_sigma`), the
//! click (`click_sigma_px`), the laser's range noise and dropouts (its model). Success is the
//! paper's (60 deg, 0.30 m) on the true opening.
//!
//! Frames: `world` is the simulation's; the stack sees only `odom` (the VO's origin: `base_link`
//! at the first floor-camera frame) and `base_link`.

use arm_impedance_core::{ImpedanceController, ImpedanceGains};
use base_controller_core::{planar_pose, BaseController, BaseInputs, BaseStatus, MoveToState, Stamped};
use cep_controller_core::{approach_goal, ready_posture, HookArm, HookArmParams, HookArmPhase, Inputs, JointRamp};
use click_ui_core::{fit_plane_around, pick, snap, Intrinsics, PickParams, RecessParams, SnapParams, Snapped};
use mock_hardware_core::mechanism::MechanismSpec;
use mock_hardware_core::perception::{FloorPattern, FrontCameraConfig, TiltLaser, TiltLaserConfig};
use mock_hardware_core::{hooked_start, BaseMode, PlanarTwist, SimConfig, Simulation, TargetPosition};
use nalgebra::{Point3, Unit, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use robot_model::{frames, HookOrientation, MechanismKind, RobotModel};

use crate::trial::{finish, pull_loop, workspace_boundary, BaseSetup, OdometrySource, Trial, TrialConfig, TrialResult};
use crate::{ArmLoop, CompositionError, Result};

/// The phases of an autonomous trial.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Phase {
    /// The click, the laser sweep, the pick and the plane fit.
    Perceive,
    /// The drive to the target position and the torso lift.
    Approach,
    /// The reach and the hooking.
    Hook,
    /// The pull.
    Pull,
}

impl Phase {
    /// Name for tables.
    pub fn as_str(&self) -> &'static str {
        match self {
            Phase::Perceive => "perceive",
            Phase::Approach => "approach",
            Phase::Hook => "hook",
            Phase::Pull => "pull",
        }
    }
}

/// An autonomous trial's set-up.
#[derive(Debug, Clone)]
pub struct AutonomyConfig {
    /// The pull's set-up (simulation, CEP, estimator, fixed or moving base during the pull, the
    /// pull's time budget); its `target` and `base` odometry are not used: the target is
    /// `target_position`, the odometry is visual throughout.
    pub trial: TrialConfig,
    /// The paper's target position the approach ends at (1..=4,
    /// [`cep_controller_core::TARGET_OFFSETS_M`]).
    pub target_position: usize,
    /// Horizontal distance from `base_link` to the handle at the start, before the start error
    /// (m). Default 1.0 (sec. IX: "about 1 m").
    pub start_distance_m: f64,
    /// Standard deviation of the start pose error: x, y (m), yaw (rad), Gaussian. Default
    /// 0.05 m, 0.05 m, 3 deg.
    pub start_sigma: [f64; 3],
    /// Standard deviation of the click's pixel error per axis (px). Default 1.5 px (at 1.1 m with
    /// the front camera's 277 px focal length: 6 mm; a user clicking a 2 cm bar in a 320x240 image
    /// lands within a few pixels of its middle).
    pub click_sigma_px: f64,
    /// The pick's constants (the `click_ui` node's defaults).
    pub pick: PickParams,
    /// The plane fit's ring around the handle (m): inner, outer radius (`click_ui`'s defaults).
    pub plane_ring_m: (f64, f64),
    /// Move the pick onto the handle standing out of the surface near it
    /// ([`click_ui_core::snap_to_handle`]); `None`: the pick as it is (the paper).
    pub snap: Option<SnapParams>,
    /// With no bar near the pick, move it onto the lip of a recess there
    /// ([`click_ui_core::snap_to_recess`]); `None`: keep it.
    pub recess: Option<RecessParams>,
    /// The reach and the hooking.
    pub hook_arm: HookArmParams,
    /// The approach's `~/move_to` tolerances (MoveBase `tolerance_xy`, `tolerance_yaw`): m, rad.
    /// Default 0.015 m, 1.5 deg (ours; the released 3 cm / 4 deg leave the handle up to 6 cm
    /// off its target in the torso frame, 4 deg of yaw alone moving it 4 cm at the arm's reach).
    pub approach_tolerance: (f64, f64),
    /// Give up the approach after this (s).
    pub approach_timeout_s: f64,
    /// Give up the hooking after this (s).
    pub hook_timeout_s: f64,
}

impl Default for AutonomyConfig {
    fn default() -> Self {
        Self {
            trial: TrialConfig::default(),
            target_position: 2,
            start_distance_m: 1.0,
            start_sigma: [0.05, 0.05, 3f64.to_radians()],
            click_sigma_px: 1.5,
            pick: PickParams::default(),
            plane_ring_m: (0.06, 0.20),
            snap: Some(SnapParams::default()),
            recess: Some(RecessParams::default()),
            hook_arm: HookArmParams::default(),
            approach_tolerance: (0.015, 1.5f64.to_radians()),
            approach_timeout_s: 40.0,
            hook_timeout_s: 60.0,
        }
    }
}

/// What an autonomous trial did.
#[derive(Debug, Clone)]
pub struct AutonomyResult {
    /// Mechanism (file) name.
    pub name: String,
    /// The paper's name.
    pub paper_name: String,
    /// Rotary or prismatic (truth).
    pub kind: MechanismKind,
    /// The hook orientation.
    pub hook: HookOrientation,
    /// The target position (1..=4).
    pub target_position: usize,
    /// The phase that failed (`None`: all four ran; success is then the pull's).
    pub failed: Option<Phase>,
    /// Why it failed, or the pull's stop message.
    pub message: String,
    /// The paper's success criterion on the true opening.
    pub success: bool,
    /// Horizontal distance from `base_link` to the handle at the start (m).
    pub start_distance_m: f64,
    /// |the pick at the clicked ray - true grasp point| (m; NaN when the pick failed).
    pub pick_error_m: f64,
    /// The pick was moved onto a handle ([`AutonomyConfig::snap`]).
    pub snapped: bool,
    /// The pick was moved onto a recess's lip ([`AutonomyConfig::recess`]).
    pub recess_snapped: bool,
    /// |handle estimate (the pick, snapped) - true grasp point| (m; NaN without one).
    pub handle_error_m: f64,
    /// The picked handle's error along the true front normal (m; positive: in front of the grasp
    /// point, towards the robot) and along the surface: horizontal, vertical (m).
    pub handle_error_nhv_m: [f64; 3],
    /// Angle between the fitted and the true front normal (deg; NaN without a plane).
    pub normal_error_deg: f64,
    /// After the approach: |true handle in the torso frame - the target's| (m; NaN if not
    /// reached).
    pub approach_error_m: f64,
    /// Simulated time of the approach (s).
    pub approach_s: f64,
    /// Simulated time of the reach and the hooking (s).
    pub hook_s: f64,
    /// How far the hooking slid (m).
    pub hook_slid_m: f64,
    /// The hooking's largest |F| (N).
    pub hook_peak_force_n: f64,
    /// The hooking at 10 Hz: time since the hooking started (s), phase, and [CEP depth behind the
    /// estimated surface (m), slide (m), measured force along the true normal (N), the hook's
    /// contact points (truth), true distance from the hook tip to the grasp point (m)].
    pub hook_trace: Vec<(f64, &'static str, [f64; 5])>,
    /// The pull (`None` when an earlier phase failed).
    pub pull: Option<TrialResult>,
    /// True opening at the end (rad or m).
    pub opening_true: f64,
    /// Simulated time of the whole trial (s).
    pub total_s: f64,
}

/// The front camera's pinhole as the click-to-3D pick takes it (square pixels, no distortion).
pub fn front_camera_intrinsics(cfg: &FrontCameraConfig) -> Intrinsics {
    let p = cfg.pinhole();
    Intrinsics {
        width_px: p.width_px,
        height_px: p.height_px,
        fx_px: p.f_px,
        fy_px: p.f_px,
        cx_px: p.cx_px,
        cy_px: p.cy_px,
    }
}

/// A standard normal sample (Box-Muller).
fn gaussian(rng: &mut ChaCha8Rng) -> f64 {
    let u1: f64 = rng.random::<f64>().max(1e-300);
    let u2: f64 = rng.random();
    (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
}

/// The stack before the pull: the trial's parts with the camera loop's step counter.
struct Stack {
    trial: Trial,
    steps: u64,
    model: RobotModel,
}

impl Stack {
    /// One 1 kHz step: the arm, the F/T mean's samples, the floor camera and the VO.
    fn step(&mut self) -> Result<()> {
        let s = self.trial.arm_loop.step();
        self.trial.ft.push(&s);
        self.steps += 1;
        let now = self.trial.arm_loop.time_s();
        if let Some(c) = self.trial.camera.as_mut() {
            c.after_step(self.steps, now, &self.trial.arm_loop.ground_truth().world_from_base_link)?;
        }
        if self.steps.is_multiple_of(10) {
            if let Some(w) = self.trial.ft.take_mean() {
                self.trial.wrench = w;
            }
        }
        Ok(())
    }

    /// Run to the next 10 Hz tick.
    fn run_to_tick(&mut self) -> Result<f64> {
        loop {
            self.step()?;
            if self.steps.is_multiple_of(100) {
                return Ok(self.trial.arm_loop.time_s());
            }
        }
    }
}

/// Run one autonomous trial of `spec` (module docs).
pub fn run_autonomous_trial(spec: MechanismSpec, cfg: &AutonomyConfig) -> Result<AutonomyResult> {
    let component = |e: &dyn std::fmt::Display| CompositionError::Component(e.to_string());
    let model = RobotModel::epc_robot().map_err(|e| CompositionError::Sim(e.into()))?;
    let hook = cfg.trial.hook.unwrap_or(spec.hook);
    let (name, paper_name, kind) = (spec.name.clone(), spec.paper_name.clone(), spec.kind);
    let mut rng = ChaCha8Rng::seed_from_u64(cfg.trial.sim.seed ^ 0xa070_0000 ^ cfg.target_position as u64);
    // The mechanism where the hooked start at target 2 puts it; the robot back from there.
    let nominal = hooked_start(&model, &cfg.trial.sim, spec, hook, &TargetPosition::TARGET_2)?;
    let world_from_grasp =
        nominal.placed.world_from_root * nominal.placed.spec.root_from_link(&nominal.placed.spec.grasp_link, 0.0)?;
    let grasp_world = Point3::from(world_from_grasp.translation.vector);
    let normal_world = world_from_grasp.rotation * -Vector3::x();
    let [bx, by, byaw] = cfg.trial.sim.base_pose_world;
    let (c, s) = (byaw.cos(), byaw.sin());
    let (hx, hy) =
        (c * (grasp_world.x - bx) + s * (grasp_world.y - by), -s * (grasp_world.x - bx) + c * (grasp_world.y - by));
    let back = (cfg.start_distance_m.powi(2) - hy * hy).max(0.0).sqrt() - hx;
    let e: [f64; 3] = std::array::from_fn(|i| cfg.start_sigma[i] * gaussian(&mut rng));
    let start_pose = [bx - back * c + e[0], by - back * s + e[1], byaw + e[2]];
    let sim_cfg = SimConfig { base_mode: BaseMode::Omni, base_pose_world: start_pose, ..cfg.trial.sim.clone() };
    let mut sim = Simulation::new(sim_cfg)?;
    sim.set_mechanism(Some(nominal.placed.clone()), 0.0)?;
    let start_distance_m = (grasp_world.coords.xy() - nalgebra::Vector2::new(start_pose[0], start_pose[1])).norm();
    let controller = ImpedanceController::new(sim.model(), ImpedanceGains::default())?;
    let q_start = sim.config().initial_position_rad;
    let mut arm_loop = ArmLoop::from_parts(sim, controller);
    arm_loop.set_jep_position(q_start)?;
    let trial = Trial::from_loop(arm_loop, &model, &cfg.trial, OdometrySource::Visual, None)?;
    let mut st = Stack { trial, steps: 0, model };
    let mut out = AutonomyResult {
        name,
        paper_name,
        kind,
        hook,
        target_position: cfg.target_position,
        failed: None,
        message: String::new(),
        success: false,
        start_distance_m,
        pick_error_m: f64::NAN,
        snapped: false,
        recess_snapped: false,
        handle_error_m: f64::NAN,
        handle_error_nhv_m: [f64::NAN; 3],
        normal_error_deg: f64::NAN,
        approach_error_m: f64::NAN,
        approach_s: 0.0,
        hook_s: 0.0,
        hook_slid_m: 0.0,
        hook_peak_force_n: 0.0,
        hook_trace: Vec::new(),
        pull: None,
        opening_true: 0.0,
        total_s: 0.0,
    };
    let fail = |mut out: AutonomyResult, st: &Stack, phase: Phase, message: String| {
        out.failed = Some(phase);
        out.message = message;
        out.opening_true = st.trial.arm_loop.ground_truth().mechanism.map_or(0.0, |m| m.opening);
        out.total_s = st.trial.arm_loop.time_s();
        Ok(out)
    };
    // Settle 0.5 s standing (the VO's first frames).
    for _ in 0..5 {
        st.run_to_tick()?;
    }

    // 1. Perceive.
    let sim = st.trial.arm_loop.sim();
    let scene = sim.scene(FloorPattern::default());
    let (world_from_joint, axis) = sim.world_from_laser_joint()?;
    let world_from_base = sim.world_from_link(frames::BASE)?;
    let cloud = TiltLaser::new(TiltLaserConfig::default(), cfg.trial.sim.seed ^ 0x1a5e)
        .sweep(&scene, &world_from_joint, &axis, &world_from_base, sim.config().dt_s)
        .map_err(|e| component(&e))?;
    let k = front_camera_intrinsics(&FrontCameraConfig::default());
    let world_from_optical = sim.world_from_link(frames::FRONT_CAMERA_OPTICAL)?;
    let Some((u, v)) = k.project(&(world_from_optical.inverse() * grasp_world)) else {
        return fail(out, &st, Phase::Perceive, "the handle is behind the camera".into());
    };
    let (u, v) = (u + cfg.click_sigma_px * gaussian(&mut rng), v + cfg.click_sigma_px * gaussian(&mut rng));
    let base_from_optical = world_from_base.inverse() * world_from_optical;
    let picked = match pick(u.round(), v.round(), &k, &base_from_optical, &cloud.points, &cfg.pick) {
        Ok(p) => p,
        Err(e) => return fail(out, &st, Phase::Perceive, format!("the click at ({u:.0}, {v:.0}): {e}")),
    };
    out.pick_error_m = (world_from_base * picked.point - grasp_world).norm();
    let (inner, outer) = cfg.plane_ring_m;
    let plane = match fit_plane_around(&cloud.points, &picked.point, inner, outer, &Point3::origin()) {
        Ok(p) => p,
        Err(e) => return fail(out, &st, Phase::Perceive, format!("no surface around the handle: {e}")),
    };
    out.normal_error_deg = (world_from_base.rotation * plane.normal.as_ref()).angle(&normal_world).to_degrees();
    let finger_base =
        st.trial.robot.base_from_torso(0.0).map_err(|e| component(&e))?.rotation * hook.finger_direction_in_torso();
    let snapped = snap(&cloud.points, &picked.point, &plane, &finger_base, cfg.snap.as_ref(), cfg.recess.as_ref());
    out.snapped = matches!(snapped, Some(Snapped::Bar(_)));
    out.recess_snapped = matches!(snapped, Some(Snapped::Lip(_)));
    let handle_base = snapped.map_or(picked.point, |s| s.point());
    let err = world_from_base * handle_base - grasp_world;
    out.handle_error_m = err.norm();
    let horizontal = Vector3::z().cross(&normal_world).normalize();
    out.handle_error_nhv_m = [err.dot(&normal_world), err.dot(&horizontal), err.z];
    let odom_from_base = st.trial.odom_from_base();
    let handle_odom = odom_from_base * handle_base;
    let normal_odom = Unit::new_normalize(odom_from_base.rotation * plane.normal.as_ref());
    let surface_odom = odom_from_base * plane.centroid;

    // 2. Approach.
    let t_approach = st.trial.arm_loop.time_s();
    let base_from_torso0 = st.trial.robot.base_from_torso(0.0).map_err(|e| component(&e))?;
    let goal = match approach_goal(
        &handle_odom,
        &normal_odom,
        cfg.target_position,
        &base_from_torso0,
        st.trial.arm_loop.sim().torso_limits_m(),
    ) {
        Ok(g) => g,
        Err(e) => return fail(out, &st, Phase::Approach, e.to_string()),
    };
    st.trial.arm_loop.sim_mut().set_torso_target(goal.torso_m)?;
    // The arm to its approach posture first when its posture would press the hook into the
    // surface at the goal, as cep_controller does before base_controller/move_to.
    let q_now = st.trial.arm_loop.state().position_rad;
    // Without a posture (not needed, or no IK solution) the approach drives with the arm as it is.
    if let Ok(Some(q)) =
        ready_posture(&st.model, hook, &goal, &handle_odom, &surface_odom, &normal_odom, &cfg.hook_arm, &q_now)
    {
        let ramp = JointRamp::new(q_now, q, cfg.hook_arm.reach_joint_speed_rad_per_s, st.trial.arm_loop.time_s());
        loop {
            let now = st.run_to_tick()?;
            st.trial.arm_loop.set_jep_position(ramp.jep(now))?;
            if now >= ramp.end_s() {
                break;
            }
        }
    }
    let boundary = workspace_boundary(&st.trial.robot, hook, goal.handle_in_torso_m.z)?;
    let mut base_cfg = match &cfg.trial.base {
        BaseSetup::Moving { controller, .. } => (**controller).clone(),
        BaseSetup::Fixed => base_controller_core::BaseControllerConfig::default(),
    };
    (base_cfg.move_to.tolerance_xy_m, base_cfg.move_to.tolerance_yaw_rad) = cfg.approach_tolerance;
    let mut base = BaseController::new(base_cfg, vec![boundary]).map_err(|e| component(&e))?;
    base.start_move_to(st.trial.arm_loop.time_s(), planar_pose(&goal.odom_from_base)).map_err(|e| component(&e))?;
    let mut arrived = false;
    loop {
        let now = st.run_to_tick()?;
        let torso = st.trial.arm_loop.state().torso_position_m;
        if arrived {
            if (torso - goal.torso_m).abs() < 0.005 {
                break;
            }
        } else {
            let inputs = BaseInputs {
                cep_l_m: None,
                hook_tip_l_m: None,
                odom_from_base: Some({
                    let o = st.trial.odom_stamped(now);
                    Stamped::new(planar_pose(&o.value), o.stamp_s)
                }),
                base_from_torso: st.trial.robot.base_from_torso(torso).map_err(|e| component(&e))?,
                hook_yaw_l_rad: None,
                door_l: None,
            };
            let cmd = base.tick(now, &inputs);
            let t = cmd.twist;
            st.trial.arm_loop.sim_mut().command_base(PlanarTwist {
                vx_m_per_s: t.vx_m_per_s,
                vy_m_per_s: t.vy_m_per_s,
                wz_rad_per_s: t.wz_rad_per_s,
            })?;
            match cmd.status {
                BaseStatus::MoveTo(MoveToState::Succeeded(_)) => arrived = true,
                BaseStatus::MoveTo(MoveToState::Failed { reason, progress }) => {
                    let left = progress.map_or(String::new(), |p| {
                        format!(", {:.3} m and {:.1} deg from the goal", p.distance_m, p.yaw_error_rad.to_degrees())
                    });
                    return fail(out, &st, Phase::Approach, format!("move_to {}{left}", reason.as_str()));
                }
                _ => {}
            }
        }
        if now - t_approach > cfg.approach_timeout_s {
            return fail(out, &st, Phase::Approach, format!("not at the goal after {} s", cfg.approach_timeout_s));
        }
    }
    // Let the base come to rest (its command is zero since the goal succeeded).
    for _ in 0..5 {
        st.run_to_tick()?;
    }
    out.approach_s = st.trial.arm_loop.time_s() - t_approach;
    {
        let truth = st.trial.arm_loop.ground_truth();
        let h = truth.world_from_torso_link.inverse() * grasp_world;
        out.approach_error_m = (h.coords - goal.handle_in_torso_m).norm();
    }

    // 3. Hook: reach, tare with the arm at rest and free at the hooking's start, hook.
    let t_hook = st.trial.arm_loop.time_s();
    let inputs = |st: &Stack, now: f64| -> Inputs { st.trial.inputs(now) };
    let now = st.trial.arm_loop.time_s();
    let mut arm =
        match HookArm::new(&st.model, hook, &handle_odom, &surface_odom, &normal_odom, cfg.hook_arm, &inputs(&st, now))
        {
            Ok(a) => a,
            Err(e) => return fail(out, &st, Phase::Hook, e.to_string()),
        };
    let mut tared = false;
    loop {
        let now = st.run_to_tick()?;
        let tick = arm.tick(&inputs(&st, now));
        st.trial.arm_loop.set_jep_position(tick.jep)?;
        if tick.phase != HookArmPhase::Reach && !tared {
            // The reach is over: tare again with the hook free in its hooking orientation.
            st.trial.arm_loop.sim_mut().tare_ft();
            st.trial.wrench_window.clear(); // as cep_controller after mock_hardware/tare_ft
            tared = true;
        }
        out.hook_peak_force_n = out.hook_peak_force_n.max(tick.force_odom_n.norm());
        {
            let truth = st.trial.arm_loop.ground_truth();
            let f_world = truth.world_from_base_link.rotation
                * (st.trial.odom_from_base().rotation.inverse() * tick.force_odom_n);
            let tip = Point3::from(truth.world_from_hook_tip.translation.vector);
            let grasp = truth.mechanism.map_or(grasp_world, |m| Point3::from(m.world_from_grasp.translation.vector));
            out.hook_trace.push((
                now - t_hook,
                tick.phase.as_str(),
                [
                    arm.hooking().depth_m(),
                    arm.hooking().slid_m(),
                    f_world.dot(&normal_world),
                    truth.hook_contact_points as f64,
                    (tip - grasp).norm(),
                ],
            ));
        }
        out.hook_slid_m = arm.hooking().slid_m();
        match tick.phase.outcome() {
            Some(Ok(())) => break,
            Some(Err(reason)) => {
                out.hook_s = now - t_hook;
                return fail(out, &st, Phase::Hook, reason);
            }
            None => {}
        }
        if now - t_hook > cfg.hook_timeout_s {
            out.hook_s = now - t_hook;
            return fail(
                out,
                &st,
                Phase::Hook,
                format!("not hooked after {} s ({})", cfg.hook_timeout_s, tick.phase.as_str()),
            );
        }
    }
    out.hook_s = st.trial.arm_loop.time_s() - t_hook;

    // 4. Pull from the hooked posture.
    let Stack { mut trial, steps, model } = st;
    let mut pull_cfg = cfg.trial.clone();
    if let BaseSetup::Moving { controller, .. } = &cfg.trial.base {
        pull_cfg.base = BaseSetup::Moving { odometry: OdometrySource::Visual, controller: controller.clone() };
    }
    trial.begin_pull(&model, hook, &pull_cfg)?;
    let rec = pull_loop(&mut trial, &pull_cfg, steps)?;
    let total_s = trial.arm_loop.time_s();
    let result = finish(trial, rec, out.name.clone(), out.paper_name.clone(), kind, hook, &pull_cfg);
    out.success = result.success;
    out.opening_true = result.opening_true;
    out.message = result.message.clone();
    out.total_s = total_s;
    out.pull = Some(result);
    Ok(out)
}
