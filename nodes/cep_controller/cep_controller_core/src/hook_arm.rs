//! The arm side of hooking (paper sec. VIII-C) on measured inputs: from wherever the arm is
//! after the approach, reach the hooking's start beside the handle, then run [`Hooking`] on the
//! F/T force rotated into `odom`, each CEP turned into a JEP by IK with the hook orientation
//! held, until the handle is in the hook (the pull starts from there) or the hooking gives up
//! (STOP_HOOK_FAILED).
//!
//! - Reach: the JEP moves linearly in joint space from the measured posture to the IK solution
//!   of the start pose (the hook tip at [`Hooking::cep`]'s start, 10 cm out from the surface,
//!   with the hook orientation in the torso frame), at most `reach_joint_speed_rad_per_s` on any
//!   joint, then waits until the measured hook tip has been within `reach_tolerance_m` of the
//!   start for `reach_dwell_s`, or `reach_settle_s` has passed with the tip within
//!   `reach_blocked_m` (ours); further away than that the hook is held off its start by
//!   something and the hooking fails: a tare there zeroes the contact force, and the pull read
//!   the lost contact as a steady 8 N pull for 120 s (a hook lying on a low bar, generated doors
//!   of both evaluation sets, target 4; [`ready_posture`] keeps it off the bar now).
//!   At rest, so that the F/T sensor can be tared for the hooking (a tare while the arm still swings left a 2 N offset
//!   that read as contact 10 cm in front of a drawer, measured in `composition`'s autonomous
//!   trials). The released code moves the arm to its hooking
//!   start in joint space too (`move_arm` to a precomputed posture); the start is 10 cm out from
//!   the surface, so the straight joint path from the tucked posture beside the body does not
//!   reach the panel (checked by the composition's autonomous trials, which count contacts).
//! - Hooking: every tick the measured force F (the `ft/wrench` mean, sensor frame) is rotated
//!   into `odom` through the measured joints and the base pose input, [`Hooking::tick`] gives the
//!   next CEP, IK from the previous JEP gives the next JEP (an iterate within 3 mm and 1.1 deg
//!   of the target is used; a solution more than `max_jep_step_rad` away is approached at that
//!   rate). A CEP the IK cannot reach fails the hooking with the reason.
//!
//! Frames: `odom` (z up) for the handle, the surface and the force; the torso frame l for IK
//! targets. Time is an argument (s); no clock is read.

use nalgebra::{Isometry3, Point3, Translation3, Unit, Vector3};
use robot_model::{
    epc_arm_chain, HookOrientation, IkBudget, IkConfig, IkError, IkMode, IkSolver, RobotKinematics, RobotModel,
};

use crate::approach::ApproachGoal;
use crate::error::CepError;
use crate::hooking::{HookPhase, Hooking, HookingParams};
use crate::types::{Inputs, ARM_DOF};

/// The reach's and the IK's constants.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HookArmParams {
    /// The hooking's constants.
    pub hooking: HookingParams,
    /// Fastest joint of the reach's JEP (rad/s). Default 0.5 (the CEP controller's 0.1 s ticks
    /// move a joint at most 0.05 rad each).
    pub reach_joint_speed_rad_per_s: f64,
    /// The reach is done when the measured hook tip is this close to the start (m). Default 0.02.
    pub reach_tolerance_m: f64,
    /// ... and has stayed so since the JEP arrived for this long (s), so that the arm is at rest
    /// when the F/T sensor is tared for the hooking. Default 1.0.
    pub reach_dwell_s: f64,
    /// ... or, with the tip then within `reach_blocked_m` of the start, this long after the JEP
    /// arrived (s). Default 3.
    pub reach_settle_s: f64,
    /// [`ready_posture`]'s hook stands this much further out from the surface than the
    /// hooking's start (m; 0: no approach posture). Default 0.15.
    pub approach_clearance_m: f64,
    /// [`ready_posture`] is taken only when the posture the arm is in would hold its hook tip
    /// more than this far behind the surface once the base stands at the goal (m). Default
    /// 0.03: the compliant arm yields that much at a few newtons (2-4 N measured on recessed
    /// doors at targets 1-3, where the start posture's tip ends about at the surface).
    pub approach_max_press_m: f64,
    /// A reach that ended by `reach_settle_s` with the hook tip further than this from the start
    /// fails the hooking: the hook is held off by an obstacle (m). Default 0.05.
    pub reach_blocked_m: f64,
    /// Largest change of any joint of the JEP in one hooking tick (rad); a solution further
    /// away is approached at this rate. Default 0.15.
    pub max_jep_step_rad: f64,
    /// An IK iterate within this position error is used (m). Default 0.003.
    pub ik_accept_position_m: f64,
    /// ... and this rotation error (rad). Default 0.02 (1.1 deg).
    pub ik_accept_rotation_rad: f64,
}

impl Default for HookArmParams {
    fn default() -> Self {
        Self {
            hooking: HookingParams::default(),
            reach_joint_speed_rad_per_s: 0.5,
            reach_tolerance_m: 0.02,
            reach_dwell_s: 1.0,
            reach_settle_s: 3.0,
            approach_clearance_m: 0.15,
            approach_max_press_m: 0.03,
            reach_blocked_m: 0.05,
            max_jep_step_rad: 0.15,
            ik_accept_position_m: 0.003,
            ik_accept_rotation_rad: 0.02,
        }
    }
}

/// Where the arm side of hooking is.
#[derive(Debug, Clone, PartialEq)]
pub enum HookArmPhase {
    /// Moving the arm to the hooking's start.
    Reach,
    /// Hooking (to the surface, then the slide).
    Hooking(HookPhase),
}

impl HookArmPhase {
    /// `Some(Ok)` when hooked, `Some(Err(reason))` when given up, `None` while running.
    pub fn outcome(&self) -> Option<Result<(), String>> {
        match self {
            HookArmPhase::Hooking(HookPhase::Hooked) => Some(Ok(())),
            HookArmPhase::Hooking(HookPhase::Failed(r)) => Some(Err(r.clone())),
            _ => None,
        }
    }

    /// A short name for feedback and logs.
    pub fn as_str(&self) -> &'static str {
        match self {
            HookArmPhase::Reach => "reach",
            HookArmPhase::Hooking(HookPhase::ToSurface) => "to_surface",
            HookArmPhase::Hooking(HookPhase::Slide) => "slide",
            HookArmPhase::Hooking(HookPhase::Hooked) => "hooked",
            HookArmPhase::Hooking(HookPhase::Failed(_)) => "hook_failed",
        }
    }
}

/// What one tick produced.
#[derive(Debug, Clone, PartialEq)]
pub struct HookArmTick {
    /// The JEP to send (rad).
    pub jep: [f64; ARM_DOF],
    /// The phase after this tick.
    pub phase: HookArmPhase,
    /// The hooking's CEP (odom; the start during the reach).
    pub cep_odom: Point3<f64>,
    /// The measured force on the hook in `odom` (N).
    pub force_odom_n: Vector3<f64>,
    /// The measured hook tip (odom).
    pub hook_tip_odom: Point3<f64>,
}

/// The arm side of one goal's hooking (module docs).
pub struct HookArm {
    p: HookArmParams,
    hook: HookOrientation,
    robot: RobotKinematics,
    ik: IkSolver,
    hooking: Hooking,
    /// The reach: from the posture at its start to the start JEP, over `[t0, t0 + duration]`.
    reach: Option<JointRamp>,
    jep: [f64; ARM_DOF],
    last_time_s: Option<f64>,
    /// Since when the hook tip has been at the start with the reach's JEP arrived (s).
    arrived_since: Option<f64>,
}

/// A JEP path straight in joint space from `from` to `to` from `t0_s`, taking
/// `max |dq| / joint_speed` (at least 0.5 s): the reach, and the move to [`ready_posture`].
#[derive(Debug, Clone)]
pub struct JointRamp {
    from: [f64; ARM_DOF],
    to: [f64; ARM_DOF],
    t0_s: f64,
    duration_s: f64,
}

impl JointRamp {
    /// The ramp from `from` (the posture at `t0_s`) to `to` at `joint_speed` (rad/s).
    pub fn new(from: [f64; ARM_DOF], to: [f64; ARM_DOF], joint_speed: f64, t0_s: f64) -> Self {
        let largest = from.iter().zip(&to).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
        Self { from, to, t0_s, duration_s: (largest / joint_speed).max(0.5) }
    }

    /// Its duration (s).
    pub fn duration_s(&self) -> f64 {
        self.duration_s
    }

    /// When it ends (s).
    pub fn end_s(&self) -> f64 {
        self.t0_s + self.duration_s
    }

    /// The JEP at `time_s` (`from` before `t0_s`, exactly `to` from the end on).
    pub fn jep(&self, time_s: f64) -> [f64; ARM_DOF] {
        let t = time_s - self.t0_s;
        if t >= self.duration_s {
            return self.to;
        }
        let s = (t / self.duration_s).clamp(0.0, 1.0);
        std::array::from_fn(|i| self.from[i] + s * (self.to[i] - self.from[i]))
    }
}

impl HookArm {
    /// Plan the hooking of the handle at `handle_odom` on the surface through `surface_odom`
    /// with normal `normal_odom` (towards the robot) with `hook`, from the measured `inputs`
    /// (the approach done: the base stands where the handle is in reach). Fails when an input
    /// is not finite or the start pose has no IK solution.
    pub fn new(
        model: &RobotModel,
        hook: HookOrientation,
        handle_odom: &Point3<f64>,
        surface_odom: &Point3<f64>,
        normal_odom: &Unit<Vector3<f64>>,
        p: HookArmParams,
        inputs: &Inputs,
    ) -> Result<Self, CepError> {
        if let Some(what) = inputs.first_non_finite() {
            return Err(CepError::NonFiniteInput { what: what.into() });
        }
        let robot = RobotKinematics::new(model)?;
        let ik = IkSolver::new(epc_arm_chain(model)?, IkConfig::default())?;
        let odom_from_torso = robot.odom_from_torso(&inputs.odom_from_base, inputs.torso_m)?;
        let finger = odom_from_torso.rotation * hook.finger_direction_in_torso();
        let hooking = Hooking::new(handle_odom, surface_odom, normal_odom, &finger, p.hooking)?;
        let mut arm = Self {
            p,
            hook,
            robot,
            ik,
            hooking,
            reach: None,
            jep: inputs.q_arm,
            last_time_s: None,
            arrived_since: None,
        };
        let to = arm
            .solve(inputs, &arm.hooking.cep(), 200, false)
            .map_err(|reason| CepError::InvalidGoal { reason: format!("hooking start out of reach: {reason}") })?;
        arm.reach = Some(JointRamp::new(inputs.q_arm, to, p.reach_joint_speed_rad_per_s, inputs.time_s));
        Ok(arm)
    }

    /// The hooking state machine (its phase, slide, depth).
    pub fn hooking(&self) -> &Hooking {
        &self.hooking
    }

    /// The phase now.
    pub fn phase(&self) -> HookArmPhase {
        match self.reach {
            Some(_) => HookArmPhase::Reach,
            None => HookArmPhase::Hooking(self.hooking.phase().clone()),
        }
    }

    /// Give up now (a cancel, an exhausted time budget): the phase becomes `Failed(reason)`.
    pub fn fail(&mut self, reason: impl Into<String>) {
        self.reach = None;
        self.hooking.fail(reason.into());
    }

    /// One tick (10 Hz) on the measured `inputs`. A non-finite input holds the last JEP.
    pub fn tick(&mut self, inputs: &Inputs) -> HookArmTick {
        let dt = self.last_time_s.map_or(0.1, |t| inputs.time_s - t);
        self.last_time_s = Some(inputs.time_s);
        let measured = if inputs.first_non_finite().is_some() { None } else { self.measure(inputs).ok() };
        let Some((force, tip)) = measured else {
            return self.output(Vector3::zeros(), Point3::origin());
        };
        if let Some(r) = &self.reach {
            self.jep = r.jep(inputs.time_s);
            let since_s = inputs.time_s - r.t0_s - r.duration_s();
            let off_m = (tip - self.hooking.cep()).norm();
            let arrived = off_m <= self.p.reach_tolerance_m;
            self.arrived_since = match (arrived && since_s >= 0.0, self.arrived_since) {
                (true, None) => Some(inputs.time_s),
                (true, kept) => kept,
                (false, _) => None,
            };
            let dwelt = self.arrived_since.is_some_and(|t| inputs.time_s - t >= self.p.reach_dwell_s);
            if dwelt {
                self.reach = None;
            } else if since_s >= self.p.reach_settle_s {
                self.reach = None;
                if off_m > self.p.reach_blocked_m {
                    self.hooking.fail(format!(
                        "the hook tip stayed {:.1} cm from the hooking's start ({:.1} s after its JEP arrived): held off by an obstacle",
                        off_m * 100.0,
                        since_s
                    ));
                }
            }
            return self.output(force, tip);
        }
        if self.phase().outcome().is_some() {
            return self.output(force, tip);
        }
        let cep = self.hooking.tick(&force, dt.max(1e-3));
        match self.solve(inputs, &cep, 0, true) {
            Ok(q) => self.jep = q,
            Err(reason) => self.hooking.fail(format!("the hooking's CEP {cep} is out of reach: {reason}")),
        }
        self.output(force, tip)
    }

    fn output(&self, force_odom_n: Vector3<f64>, hook_tip_odom: Point3<f64>) -> HookArmTick {
        HookArmTick { jep: self.jep, phase: self.phase(), cep_odom: self.hooking.cep(), force_odom_n, hook_tip_odom }
    }

    /// The force on the hook and the hook tip, in `odom`, from the measured inputs.
    fn measure(&self, inputs: &Inputs) -> Result<(Vector3<f64>, Point3<f64>), CepError> {
        let odom_from_torso = self.robot.odom_from_torso(&inputs.odom_from_base, inputs.torso_m)?;
        let torso_from_ft = self.robot.arm().fk_link(&inputs.q_arm, robot_model::frames::FT_SENSOR)?;
        let force = (odom_from_torso * torso_from_ft).rotation * inputs.wrench_ft.force_n;
        let tip = self.robot.hook_tip_in_odom(&inputs.odom_from_base, inputs.torso_m, &inputs.q_arm)?;
        Ok((force, tip))
    }

    /// IK for the hook tip at `cep_odom` with the hook orientation, seeded with the current JEP
    /// ([`solve_hook_pose`]). With `limit_step`, a solution further than `max_jep_step_rad` from
    /// the current JEP is approached at that rate over the next ticks (the JEP moves towards it).
    fn solve(
        &self,
        inputs: &Inputs,
        cep_odom: &Point3<f64>,
        restarts: u32,
        limit_step: bool,
    ) -> Result<[f64; ARM_DOF], String> {
        let odom_from_torso =
            self.robot.odom_from_torso(&inputs.odom_from_base, inputs.torso_m).map_err(|e| e.to_string())?;
        let q = solve_hook_pose(&self.ik, self.hook, &self.p, &odom_from_torso, cep_odom, &self.jep, restarts)?;
        if !limit_step {
            return Ok(q);
        }
        let m = self.p.max_jep_step_rad;
        Ok(std::array::from_fn(|i| self.jep[i] + (q[i] - self.jep[i]).clamp(-m, m)))
    }
}

/// IK for the hook tip at `cep_odom` with `hook`'s orientation, the torso at `odom_from_torso`,
/// seeded with `seed`. An iterate that did not reach the solver's 0.1 mm but is within
/// `ik_accept_position_m` and `ik_accept_rotation_rad` is taken (the compliant arm settles
/// centimetres from its JEP under contact anyway).
fn solve_hook_pose(
    ik: &IkSolver,
    hook: HookOrientation,
    p: &HookArmParams,
    odom_from_torso: &Isometry3<f64>,
    cep_odom: &Point3<f64>,
    seed: &[f64; ARM_DOF],
    restarts: u32,
) -> Result<[f64; ARM_DOF], String> {
    let target_p = odom_from_torso.inverse() * cep_odom;
    let target = Isometry3::from_parts(Translation3::from(target_p.coords), hook.target_rotation_in_torso());
    let q = match ik.solve(&target, seed, IkMode::Pose, IkBudget::deterministic(restarts)) {
        Ok(sol) => sol.q,
        Err(IkError::NotConverged { best_position_error_m, best_rotation_error_rad, best_q, .. })
            if best_position_error_m <= p.ik_accept_position_m
                && best_rotation_error_rad <= p.ik_accept_rotation_rad =>
        {
            best_q
        }
        Err(e) => return Err(e.to_string()),
    };
    Ok(std::array::from_fn(|i| q[i]))
}

/// The arm posture to take before the approach drives (ours): the hook `approach_clearance_m`
/// further out from the surface than the hooking's start, as it will be once the base stands at
/// `goal`. Only when needed: `None` when the posture `q_now` would hold the hook tip less than
/// `approach_max_press_m` behind the surface there (or `approach_clearance_m` is 0). The arm's
/// start posture holds the hook tip 0.50 m ahead of the torso: 4 cm out from the panel beside a
/// bar handle at targets 1-3, about at the panel for a recessed handle (no bar standing out),
/// and 6-10 cm behind it at target 4 (10 cm closer). Driven there, the hook was pressed into
/// the panel at 40-45 N, and on low bars (0.58-0.66 m, where the lift cannot bring the handle
/// down to its target height) it came to lie on the bar (generated doors of both evaluation
/// sets). Taken for every approach, the posture also changed how the arm met recessed slots
/// afterwards (at targets 1-3, where the old approach touched the panel at 2-4 N), and of about
/// 340 trials 6 that had succeeded failed (4 slips out of recessed slots): hence only when the
/// hook would be pressed in. An error when an input is not finite or the IK finds no posture.
#[allow(clippy::too_many_arguments)]
pub fn ready_posture(
    model: &RobotModel,
    hook: HookOrientation,
    goal: &ApproachGoal,
    handle_odom: &Point3<f64>,
    surface_odom: &Point3<f64>,
    normal_odom: &Unit<Vector3<f64>>,
    p: &HookArmParams,
    q_now: &[f64; ARM_DOF],
) -> Result<Option<[f64; ARM_DOF]>, CepError> {
    if p.approach_clearance_m <= 0.0 {
        return Ok(None);
    }
    if !q_now.iter().all(|v| v.is_finite()) {
        return Err(CepError::NonFiniteInput { what: "q_arm".into() });
    }
    let robot = RobotKinematics::new(model)?;
    let tip_at_goal = robot.hook_tip_in_odom(&goal.odom_from_base, goal.torso_m, q_now)?;
    if (tip_at_goal - surface_odom).dot(normal_odom) >= -p.approach_max_press_m {
        return Ok(None);
    }
    let ik = IkSolver::new(epc_arm_chain(model)?, IkConfig::default())?;
    let odom_from_torso = robot.odom_from_torso(&goal.odom_from_base, goal.torso_m)?;
    let finger = odom_from_torso.rotation * hook.finger_direction_in_torso();
    let start = Hooking::new(handle_odom, surface_odom, normal_odom, &finger, p.hooking)?.cep();
    let bad = |reason: String| CepError::InvalidGoal { reason: format!("the approach's arm posture: {reason}") };
    // The start's posture as the reach would solve it from here, then the one out from it:
    // the reach back in keeps the start's arm configuration (the 7-DOF arm's redundancy).
    let at_start = solve_hook_pose(&ik, hook, p, &odom_from_torso, &start, q_now, 200).map_err(bad)?;
    let via = start + normal_odom.as_ref() * p.approach_clearance_m;
    solve_hook_pose(&ik, hook, p, &odom_from_torso, &via, &at_start, 0).map(Some).map_err(bad)
}

#[cfg(test)]
mod tests {
    use super::*;
    use robot_model::Wrench;

    fn inputs(model: &RobotModel, q: [f64; ARM_DOF], t: f64) -> Inputs {
        let _ = model;
        Inputs {
            time_s: t,
            q_arm: q,
            torso_m: 0.2,
            odom_from_base: Isometry3::identity(),
            wrench_ft: Wrench::zero(),
            wrench_mean_ft: Wrench::zero(),
            estimate: None,
        }
    }

    #[test]
    fn the_reach_ends_at_the_start_and_contact_free_hooking_moves_towards_the_surface() {
        let model = RobotModel::epc_robot().unwrap();
        let robot = RobotKinematics::new(&model).unwrap();
        let hook = HookOrientation::Left;
        // A handle 0.6 m ahead of the torso, the surface facing the robot (normal -x).
        let odom_from_torso = robot.odom_from_torso(&Isometry3::identity(), 0.2).unwrap();
        let handle = odom_from_torso * Point3::new(0.56, -0.27, -0.16);
        let surface = handle + Vector3::x() * 0.045;
        let n = -Vector3::x_axis();
        let q0 = [0.0; ARM_DOF];
        let mut arm =
            HookArm::new(&model, hook, &handle, &surface, &n, HookArmParams::default(), &inputs(&model, q0, 0.0))
                .unwrap();
        assert_eq!(arm.phase(), HookArmPhase::Reach);
        let start = arm.hooking().cep();
        // The JEP ramps to the start posture; with the measured posture following, the reach ends.
        let mut t = 0.0;
        let mut q = q0;
        while arm.phase() == HookArmPhase::Reach {
            t += 0.1;
            q = arm.tick(&inputs(&model, q, t)).jep;
            assert!(t < 20.0, "the reach did not end");
        }
        let tip = robot.hook_tip_in_odom(&Isometry3::identity(), 0.2, &q).unwrap();
        assert!((tip - start).norm() < 0.02, "reach ended {:.3} m from the start", (tip - start).norm());
        // No force: the CEP moves into the surface at the approach speed.
        let before = arm.hooking().depth_m();
        let out = arm.tick(&inputs(&model, q, t + 0.1));
        assert_eq!(out.phase, HookArmPhase::Hooking(HookPhase::ToSurface));
        let moved = arm.hooking().depth_m() - before;
        assert!((moved - 0.0035).abs() < 1e-9, "moved {moved}");
        assert!(out.jep != q, "a new JEP");
    }

    /// A handle `x` m ahead of the torso at lift 0.2, the surface facing the robot (normal -x).
    fn scene(robot: &RobotKinematics, x: f64) -> (Point3<f64>, Point3<f64>, Unit<Vector3<f64>>) {
        let odom_from_torso = robot.odom_from_torso(&Isometry3::identity(), 0.2).unwrap();
        let handle = odom_from_torso * Point3::new(x, -0.27, -0.16);
        (handle, handle + Vector3::x() * 0.045, -Vector3::x_axis())
    }

    #[test]
    fn a_hook_held_off_its_start_fails_the_hooking_instead_of_taring_there() {
        let model = RobotModel::epc_robot().unwrap();
        let robot = RobotKinematics::new(&model).unwrap();
        let (handle, surface, n) = scene(&robot, 0.56);
        // The measured posture never leaves q0 (the hook held off by something): the hooking
        // fails when reach_settle_s has passed after the JEP arrived.
        let q0 = [0.0; ARM_DOF];
        let mut arm = HookArm::new(
            &model,
            HookOrientation::Up,
            &handle,
            &surface,
            &n,
            HookArmParams::default(),
            &inputs(&model, q0, 0.0),
        )
        .unwrap();
        let mut t = 0.0;
        while arm.phase() == HookArmPhase::Reach {
            t += 0.1;
            arm.tick(&inputs(&model, q0, t));
            assert!(t < 30.0, "the reach did not end");
        }
        let Some(Err(reason)) = arm.phase().outcome() else { panic!("{:?}", arm.phase()) };
        assert!(reason.contains("held off by an obstacle"), "{reason}");
    }

    #[test]
    fn the_approach_posture_is_taken_only_when_the_hook_would_end_at_the_surface() {
        let model = RobotModel::epc_robot().unwrap();
        let robot = RobotKinematics::new(&model).unwrap();
        let odom_from_torso = robot.odom_from_torso(&Isometry3::identity(), 0.2).unwrap();
        let p = HookArmParams::default();
        // The mock arm's start posture: its hook tip 0.504 m ahead of the torso.
        let q0 = [0.35, 0.15, 0.0, 1.3, 0.0, 0.0, 0.0];
        let goal_for = |handle: &Point3<f64>| ApproachGoal {
            odom_from_base: Isometry3::identity(),
            torso_m: 0.2,
            handle_in_torso_m: (odom_from_torso.inverse() * handle).coords,
        };
        // The surface 0.605 m ahead (target 2's handle depth): the tip would stand 10 cm out.
        let (handle, surface, n) = scene(&robot, 0.56);
        let posture = ready_posture(&model, HookOrientation::Left, &goal_for(&handle), &handle, &surface, &n, &p, &q0);
        assert_eq!(posture.unwrap(), None);
        // 0.445 m ahead (target 4's): the tip would be 6 cm behind the surface. The posture
        // holds it 25 cm out, and a Left hook's start lies 8 cm to the right of the handle.
        let (handle, surface, n) = scene(&robot, 0.40);
        let goal = goal_for(&handle);
        let q = ready_posture(&model, HookOrientation::Left, &goal, &handle, &surface, &n, &p, &q0).unwrap().unwrap();
        let tip = robot.hook_tip_in_odom(&goal.odom_from_base, goal.torso_m, &q).unwrap();
        assert!(((tip - surface).dot(&n) - 0.25).abs() < 0.003, "{tip}");
        assert!(((tip - handle).y + 0.08).abs() < 0.003 && (tip - handle).z.abs() < 0.003, "{tip} vs {handle}");
        let none = HookArmParams { approach_clearance_m: 0.0, ..p };
        assert_eq!(
            ready_posture(&model, HookOrientation::Left, &goal, &handle, &surface, &n, &none, &q0).unwrap(),
            None
        );
        let e = ready_posture(&model, HookOrientation::Left, &goal, &handle, &surface, &n, &p, &[f64::NAN; ARM_DOF]);
        assert!(e.is_err());
    }

    #[test]
    fn a_start_out_of_reach_is_refused_with_the_reason() {
        let model = RobotModel::epc_robot().unwrap();
        let handle = Point3::new(3.0, 0.0, 1.0);
        let n = -Vector3::x_axis();
        let e = HookArm::new(
            &model,
            HookOrientation::Up,
            &handle,
            &(handle + Vector3::x() * 0.045),
            &n,
            HookArmParams::default(),
            &inputs(&model, [0.0; ARM_DOF], 0.0),
        )
        .err()
        .unwrap()
        .to_string();
        assert!(e.contains("out of reach"), "{e}");
    }
}
