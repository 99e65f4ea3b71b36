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
//!   start for `reach_dwell_s` (or `reach_settle_s` has passed): the arm at rest, so that the F/T
//!   sensor can be tared for the hooking (a tare while the arm still swings left a 2 N offset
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
    /// ... or this long after the JEP arrived in any case (s). Default 3.
    pub reach_settle_s: f64,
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
    reach: Option<Reach>,
    jep: [f64; ARM_DOF],
    last_time_s: Option<f64>,
    /// Since when the hook tip has been at the start with the reach's JEP arrived (s).
    arrived_since: Option<f64>,
}

#[derive(Debug, Clone, Copy)]
struct Reach {
    from: [f64; ARM_DOF],
    to: [f64; ARM_DOF],
    t0_s: f64,
    duration_s: f64,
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
        let largest = inputs.q_arm.iter().zip(&to).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
        let duration_s = (largest / p.reach_joint_speed_rad_per_s).max(0.5);
        arm.reach = Some(Reach { from: inputs.q_arm, to, t0_s: inputs.time_s, duration_s });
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
        if let Some(r) = self.reach {
            let s = ((inputs.time_s - r.t0_s) / r.duration_s).clamp(0.0, 1.0);
            self.jep = std::array::from_fn(|i| r.from[i] + s * (r.to[i] - r.from[i]));
            let since_s = inputs.time_s - r.t0_s - r.duration_s;
            let arrived = (tip - self.hooking.cep()).norm() <= self.p.reach_tolerance_m;
            self.arrived_since = match (arrived && since_s >= 0.0, self.arrived_since) {
                (true, None) => Some(inputs.time_s),
                (true, kept) => kept,
                (false, _) => None,
            };
            let dwelt = self.arrived_since.is_some_and(|t| inputs.time_s - t >= self.p.reach_dwell_s);
            if dwelt || since_s >= self.p.reach_settle_s {
                self.reach = None;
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

    /// IK for the hook tip at `cep_odom` with the hook orientation, seeded with the current JEP.
    /// An iterate that did not reach the solver's 0.1 mm but is within `ik_accept_position_m` and
    /// `ik_accept_rotation_rad` is taken (the compliant arm settles centimetres from its JEP
    /// under contact anyway). With `limit_step`, a solution further than `max_jep_step_rad` from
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
        let p = odom_from_torso.inverse() * cep_odom;
        let target = Isometry3::from_parts(Translation3::from(p.coords), self.hook.target_rotation_in_torso());
        let q = match self.ik.solve(&target, &self.jep, IkMode::Pose, IkBudget::deterministic(restarts)) {
            Ok(sol) => sol.q,
            Err(IkError::NotConverged { best_position_error_m, best_rotation_error_rad, best_q, .. })
                if best_position_error_m <= self.p.ik_accept_position_m
                    && best_rotation_error_rad <= self.p.ik_accept_rotation_rad =>
            {
                best_q
            }
            Err(e) => return Err(e.to_string()),
        };
        let q: [f64; ARM_DOF] = std::array::from_fn(|i| q[i]);
        if !limit_step {
            return Ok(q);
        }
        let m = self.p.max_jep_step_rad;
        Ok(std::array::from_fn(|i| self.jep[i] + (q[i] - self.jep[i]).clamp(-m, m)))
    }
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
