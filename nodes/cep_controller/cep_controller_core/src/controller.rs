//! [`CepController`]: the 10 Hz CEP update of paper sec. V (eqs. (2)-(8)) as a tick API with
//! all state explicit and time passed in (see the crate docs for frames and signs).

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use robot_model::{frames, HookOrientation, IkBudget, IkMode, IkSolver, RobotModel, SerialChain};

use crate::config::CepConfig;
use crate::error::CepError;
use crate::seed_table::{SeedGrid, SeedTable};
use crate::task::{
    approach_yaw_rad, force_threshold_n, radial_step, tangential_step, task_frame, wrap_angle, EstimateGeometryW,
    TaskFrame, TaskFrameSource,
};
use crate::types::{
    CepMode, Inputs, MechanismEstimate, MechanismKind, PullGoal, Stop, StopReason, TickOutput, ARM_DOF,
};

/// Why an IK attempt gave no acceptable JEP.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum IkMiss {
    /// No solution for the pose (the CEP is outside the arm's reach with that hook orientation).
    Unreachable,
    /// A solution exists but moves a joint by more than `max_jep_step_rad` (another IK branch).
    BranchJump,
}

/// The pulling controller (see the crate docs). One instance serves goal after goal.
#[derive(Debug, Clone)]
pub struct CepController {
    cfg: CepConfig,
    arm_ik: IkSolver,
    torso_chain: SerialChain,
    active: Option<Active>,
}

#[derive(Debug, Clone)]
struct Active {
    goal: PullGoal,
    start_time_s: f64,
    odom_from_w: Isometry3<f64>,
    /// Hook orientation at start, in w.
    hook_rot_start_w: UnitQuaternion<f64>,
    hook_tip_start_w: Point3<f64>,
    cep_w: Point3<f64>,
    yaw_rad: f64,
    jep: [f64; ARM_DOF],
    prev_tan_w: Vector3<f64>,
    force_at_t_mv_n: Option<f64>,
    low_force_since_s: Option<f64>,
    last_good_time_s: f64,
    non_finite_ticks: u32,
    ik_failures: u32,
    estimate: Option<MechanismEstimate>,
    seed_table: SeedTable,
    stop: Option<Stop>,
    last: TickOutput,
}

/// Measured quantities of one tick, in w.
struct Measured {
    hook_tip_w: Point3<f64>,
    hook_tip_odom: Point3<f64>,
    force_w: Vector3<f64>,
    torso_from_w: Isometry3<f64>,
}

fn arr7(q: &[f64]) -> [f64; ARM_DOF] {
    let mut a = [0.0; ARM_DOF];
    a.copy_from_slice(&q[..ARM_DOF]);
    a
}

impl CepController {
    /// A controller for the arm `torso_link` -> `hook_tip` of `model` (7 joints) with `cfg`
    /// (validated).
    pub fn new(model: &RobotModel, cfg: CepConfig) -> Result<Self, CepError> {
        cfg.validate()?;
        let arm = robot_model::epc_arm_chain(model)?;
        if arm.dof() != ARM_DOF {
            return Err(CepError::BadStartPose {
                reason: format!("the arm chain has {} joints, expected 7", arm.dof()),
            });
        }
        arm.fk_link(&[0.0; ARM_DOF], frames::FT_SENSOR)?;
        let torso_chain = model.chain(frames::BASE, frames::TORSO)?;
        if torso_chain.dof() != 1 {
            return Err(CepError::BadStartPose {
                reason: format!("base_link -> torso_link has {} joints, expected 1", torso_chain.dof()),
            });
        }
        let arm_ik = IkSolver::new(arm, cfg.ik)?;
        Ok(Self { cfg, arm_ik, torso_chain, active: None })
    }

    /// The configuration.
    pub fn config(&self) -> &CepConfig {
        &self.cfg
    }

    /// True between `start` and the next `start`/`reset` (also after a stop, while holding).
    pub fn is_active(&self) -> bool {
        self.active.is_some()
    }

    /// The stop of the current pull, if it has ended.
    pub fn stop(&self) -> Option<&Stop> {
        self.active.as_ref().and_then(|a| a.stop.as_ref())
    }

    /// Frame w of the current pull: `odom_from_w`.
    pub fn odom_from_w(&self) -> Option<Isometry3<f64>> {
        self.active.as_ref().map(|a| a.odom_from_w)
    }

    /// The seed table of the current pull.
    pub fn seed_table(&self) -> Option<&SeedTable> {
        self.active.as_ref().map(|a| &a.seed_table)
    }

    /// Forget the current pull (the caller stops publishing JEPs).
    pub fn reset(&mut self) {
        self.active = None;
    }

    fn torso_from_odom(&self, inputs: &Inputs) -> Result<Isometry3<f64>, CepError> {
        let base_from_torso = self.torso_chain.fk(&[inputs.torso_m])?;
        Ok((inputs.odom_from_base * base_from_torso).inverse())
    }

    /// Start pulling: define frame w from the current hook tip (contract: origin = hook tip,
    /// x_w = horizontal projection of its approach axis, z_w up), take the measured posture as
    /// the first JEP, build the IK seed table. Refuses non-finite or negative goal values
    /// ([`CepError::InvalidGoal`]) and non-finite inputs.
    pub fn start(&mut self, goal: PullGoal, inputs: &Inputs) -> Result<(), CepError> {
        for (name, v) in [("goal_angle_rad", goal.goal_angle_rad), ("goal_distance_m", goal.goal_distance_m)] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(CepError::InvalidGoal {
                    reason: format!("{name} = {v}: must be finite and >= 0 (0 = none)"),
                });
            }
        }
        if let Some(what) = inputs.first_non_finite() {
            return Err(CepError::NonFiniteInput { what: what.to_string() });
        }
        let mut q0 = inputs.q_arm;
        self.arm_ik.chain().clamp_to_limits(&mut q0);
        let torso_from_odom = self.torso_from_odom(inputs)?;
        let odom_from_torso = torso_from_odom.inverse();
        let torso_from_hook = self.arm_ik.chain().fk(&q0)?;
        let odom_from_hook = odom_from_torso * torso_from_hook;
        let approach = odom_from_hook.rotation * Vector3::x();
        let x_h = Vector3::new(approach.x, approach.y, 0.0);
        if x_h.norm() < 0.3 {
            return Err(CepError::BadStartPose {
                reason: format!(
                    "the hook's approach axis {:.2?} is within 72 deg of vertical: no horizontal x_w",
                    approach.as_slice()
                ),
            });
        }
        // The goal's hook orientation must be the one the arm holds: its finger up (Up) or
        // sideways (Left). A wrong one would pick the wrong radial rule and press the handle
        // out of the hook.
        let finger = odom_from_hook.rotation * Vector3::z();
        let finger_up = finger.z > 0.7;
        let finger_level = finger.z.abs() < 0.7;
        let matches = match goal.hook {
            HookOrientation::Up => finger_up,
            HookOrientation::Left => finger_level,
        };
        if !matches {
            return Err(CepError::BadStartPose {
                reason: format!(
                    "the goal says hook {} but the hook's finger points ({:.2}, {:.2}, {:.2}) in odom",
                    goal.hook, finger.x, finger.y, finger.z
                ),
            });
        }
        let x_w = x_h.normalize();
        let rot_odom_w = UnitQuaternion::from_basis_unchecked(&[x_w, Vector3::z().cross(&x_w), Vector3::z()]);
        let odom_from_w = Isometry3::from_parts(Translation3::from(odom_from_hook.translation.vector), rot_odom_w);
        let w_from_hook = odom_from_w.inverse() * odom_from_hook;
        let grid = SeedGrid {
            step_m: self.cfg.seed_table_step_m,
            x_m: self.cfg.seed_table_x_m,
            y_m: self.cfg.seed_table_y_m,
            z_m: torso_from_hook.translation.z,
        };
        let seed_table = SeedTable::build(
            &self.arm_ik,
            &torso_from_hook.rotation,
            grid,
            [torso_from_hook.translation.x, torso_from_hook.translation.y],
            &q0,
        );
        let hook_tip_w = Point3::from(w_from_hook.translation.vector);
        let last = TickOutput {
            time_s: inputs.time_s,
            mode: CepMode::Hold,
            cep_w: w_from_hook,
            cep_odom: odom_from_hook,
            jep: q0,
            force_w_n: Vector3::zeros(),
            force_magnitude_n: 0.0,
            force_threshold_n: self.cfg.max_force_n,
            force_radial_n: 0.0,
            force_tangential_n: 0.0,
            v_tan_w: -Vector3::x(),
            v_rad_w: Vector3::zeros(),
            hook_yaw_rad: 0.0,
            hook_tip_w,
            hook_tip_odom: Point3::from(odom_from_hook.translation.vector),
            kind: MechanismKind::Unknown,
            opening: 0.0,
            estimate: None,
            ik_failures: 0,
            non_finite_ticks: 0,
            stop: None,
        };
        self.active = Some(Active {
            goal,
            start_time_s: inputs.time_s,
            odom_from_w,
            hook_rot_start_w: w_from_hook.rotation,
            hook_tip_start_w: hook_tip_w,
            cep_w: hook_tip_w,
            yaw_rad: 0.0,
            jep: q0,
            prev_tan_w: -Vector3::x(),
            force_at_t_mv_n: None,
            low_force_since_s: None,
            last_good_time_s: inputs.time_s,
            non_finite_ticks: 0,
            ik_failures: 0,
            estimate: None,
            seed_table,
            stop: None,
            last,
        });
        Ok(())
    }

    /// Stop moving the CEP and hold the current JEP (further ticks return it with
    /// [`StopReason::Canceled`]). No effect after another stop or before `start`.
    pub fn cancel(&mut self) {
        self.halt(StopReason::Canceled, "cancelled; holding the last JEP");
    }

    /// End the pull from outside with `reason` (e.g. the node's watchdog on a missing sensor
    /// stream: [`StopReason::SensorTimeout`]): like [`CepController::cancel`], further ticks hold
    /// the current JEP and repeat this stop. No effect after another stop or before `start`.
    pub fn halt(&mut self, reason: StopReason, message: impl Into<String>) {
        if let Some(a) = self.active.as_mut() {
            if a.stop.is_none() {
                a.stop = Some(Stop { reason, message: message.into(), time_s: a.last.time_s });
            }
        }
    }

    /// Whether the current estimate says the mechanism is open enough: past the goal for its
    /// kind, or with no goal for that kind, past `success_angle_rad` / `success_distance_m`
    /// (OpenMechanism result `success`).
    pub fn opened_enough(&self) -> bool {
        let Some(a) = self.active.as_ref() else {
            return false;
        };
        let Some(e) = a.estimate.as_ref() else {
            return false;
        };
        match e.kind {
            MechanismKind::Rotary => {
                let g = if a.goal.goal_angle_rad > 0.0 { a.goal.goal_angle_rad } else { self.cfg.success_angle_rad };
                e.opening >= g
            }
            MechanismKind::Prismatic => {
                let g = if a.goal.goal_distance_m > 0.0 { a.goal.goal_distance_m } else { self.cfg.success_distance_m };
                e.opening >= g
            }
            MechanismKind::Unknown => false,
        }
    }

    fn usable(&self, e: &MechanismEstimate, start_time_s: f64) -> bool {
        e.is_finite()
            && e.stamp_s >= start_time_s
            && e.num_points >= self.cfg.min_estimate_points
            && match e.kind {
                MechanismKind::Rotary => e.radius_m > 0.0,
                MechanismKind::Prismatic => e.axis_odom.norm() > 0.5,
                MechanismKind::Unknown => false,
            }
    }

    fn measure(&self, a: &Active, inputs: &Inputs) -> Result<Measured, CepError> {
        let torso_from_odom = self.torso_from_odom(inputs)?;
        let torso_from_w = torso_from_odom * a.odom_from_w;
        let w_from_torso = torso_from_w.inverse();
        let chain = self.arm_ik.chain();
        let torso_from_hook = chain.fk(&inputs.q_arm)?;
        let torso_from_ft = chain.fk_link(&inputs.q_arm, frames::FT_SENSOR)?;
        let hook_tip_w = w_from_torso * Point3::from(torso_from_hook.translation.vector);
        let force_w = w_from_torso.rotation * (torso_from_ft.rotation * inputs.wrench_ft.force_n);
        Ok(Measured { hook_tip_w, hook_tip_odom: a.odom_from_w * hook_tip_w, force_w, torso_from_w })
    }

    /// Desired hook orientation in w for a yaw about z_w.
    fn hook_rotation_w(a: &Active, yaw_rad: f64) -> UnitQuaternion<f64> {
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw_rad) * a.hook_rot_start_w
    }

    /// IK for the CEP at `cep_w` with hook yaw `yaw`: seeded with the previous JEP or (with
    /// `table`) from the seed table; a solution must stay within `max_jep_step_rad` of the
    /// previous JEP.
    fn solve(
        &self,
        a: &Active,
        torso_from_w: &Isometry3<f64>,
        cep_w: &Point3<f64>,
        yaw: f64,
        table: bool,
    ) -> Result<[f64; ARM_DOF], IkMiss> {
        let w_from_cep = Isometry3::from_parts(Translation3::from(cep_w.coords), Self::hook_rotation_w(a, yaw));
        let target = torso_from_w * w_from_cep;
        let budget = IkBudget::deterministic(0);
        let close = |q: &[f64]| q.iter().zip(&a.jep).all(|(n, p)| (n - p).abs() <= self.cfg.max_jep_step_rad);
        let judge = |r: Result<robot_model::IkSolution, robot_model::IkError>| match r {
            Ok(sol) if close(&sol.q) => Ok(arr7(&sol.q)),
            Ok(_) => Err(IkMiss::BranchJump),
            Err(_) => Err(IkMiss::Unreachable),
        };
        if !table {
            return judge(self.arm_ik.solve(&target, &a.jep, IkMode::Pose, budget));
        }
        let t = target.translation.vector;
        let (_, seed) = a.seed_table.nearest(t.x, t.y).ok_or(IkMiss::Unreachable)?;
        judge(self.arm_ik.solve(&target, seed, IkMode::Pose, budget))
    }

    /// One 10 Hz step (see the crate docs for the order of the checks). Before `start`:
    /// [`CepError::NotStarted`]; otherwise never fails: bad input holds, a stop holds.
    pub fn tick(&mut self, inputs: &Inputs) -> Result<TickOutput, CepError> {
        let mut a = self.active.take().ok_or(CepError::NotStarted)?;
        let out = self.tick_active(&mut a, inputs);
        a.last = out.clone();
        self.active = Some(a);
        Ok(out)
    }

    fn hold(a: &Active, mut out: TickOutput) -> TickOutput {
        out.mode = CepMode::Hold;
        out.jep = a.jep;
        out.stop = a.stop.clone();
        out.ik_failures = a.ik_failures;
        out.non_finite_ticks = a.non_finite_ticks;
        out
    }

    fn stop_with(a: &mut Active, reason: StopReason, message: String, time_s: f64) {
        if a.stop.is_none() {
            a.stop = Some(Stop { reason, message, time_s });
        }
    }

    fn tick_active(&self, a: &mut Active, inputs: &Inputs) -> TickOutput {
        let cfg = &self.cfg;
        // 1. Non-finite input: hold (the CEP does not move), count, time out.
        let measured = match inputs.first_non_finite() {
            Some(what) => Err(what.to_string()),
            None => self.measure(a, inputs).map_err(|e| e.to_string()),
        };
        let m = match measured {
            Ok(m) => m,
            Err(what) => {
                a.non_finite_ticks += 1;
                let elapsed = if inputs.time_s.is_finite() {
                    inputs.time_s - a.last_good_time_s
                } else {
                    a.non_finite_ticks as f64 * cfg.tick_period_s
                };
                if elapsed > cfg.sensor_timeout_s {
                    let t = if inputs.time_s.is_finite() { inputs.time_s } else { a.last.time_s };
                    Self::stop_with(
                        a,
                        StopReason::SensorTimeout,
                        format!("input `{what}` not finite for {elapsed:.2} s (> {:.2} s)", cfg.sensor_timeout_s),
                        t,
                    );
                }
                let mut out = a.last.clone();
                if inputs.time_s.is_finite() {
                    out.time_s = inputs.time_s;
                }
                return Self::hold(a, out);
            }
        };
        a.non_finite_ticks = 0;
        a.last_good_time_s = inputs.time_s;
        let t = inputs.time_s;

        // 2. The estimate (latched: the last usable one stays in use).
        if let Some(e) = inputs.estimate.as_ref() {
            if self.usable(e, a.start_time_s) {
                a.estimate = Some(*e);
            }
        }
        let w_from_odom = a.odom_from_w.inverse();
        let geometry = a.estimate.as_ref().map(|e| match e.kind {
            MechanismKind::Rotary => EstimateGeometryW::Rotary {
                center_w: w_from_odom * e.center_odom_m,
                axis_w: w_from_odom.rotation * e.axis_odom,
            },
            _ => EstimateGeometryW::Prismatic { direction_w: w_from_odom.rotation * e.axis_odom },
        });
        let finger_w = Self::hook_rotation_w(a, a.yaw_rad) * Vector3::z();
        let frame: TaskFrame = task_frame(geometry.as_ref(), &m.hook_tip_w, &a.prev_tan_w, a.goal.hook, &finger_w);
        let f_mag = m.force_w.norm();
        let f_rad = frame.v_rad_w.map_or(0.0, |v| m.force_w.dot(&v));
        let f_tan = m.force_w.dot(&frame.v_tan_w);

        // 3. Force threshold (7)(8): latch |F| at t_mv.
        if a.force_at_t_mv_n.is_none() && (m.hook_tip_w - a.hook_tip_start_w).norm() >= cfg.moved_distance_m {
            a.force_at_t_mv_n = Some(f_mag);
        }
        let f_th = force_threshold_n(a.force_at_t_mv_n, cfg);
        let (kind, opening) = a.estimate.as_ref().map_or((MechanismKind::Unknown, 0.0), |e| (e.kind, e.opening));
        let mut out = TickOutput {
            time_s: t,
            mode: CepMode::Hold,
            cep_w: Isometry3::from_parts(Translation3::from(a.cep_w.coords), Self::hook_rotation_w(a, a.yaw_rad)),
            cep_odom: Isometry3::identity(),
            jep: a.jep,
            force_w_n: m.force_w,
            force_magnitude_n: f_mag,
            force_threshold_n: f_th,
            force_radial_n: f_rad,
            force_tangential_n: f_tan,
            v_tan_w: frame.v_tan_w,
            v_rad_w: frame.v_rad_w.unwrap_or_else(Vector3::zeros),
            hook_yaw_rad: a.yaw_rad,
            hook_tip_w: m.hook_tip_w,
            hook_tip_odom: m.hook_tip_odom,
            kind,
            opening,
            estimate: a.estimate,
            ik_failures: a.ik_failures,
            non_finite_ticks: 0,
            stop: None,
        };
        out.cep_odom = a.odom_from_w * out.cep_w;
        if a.stop.is_some() {
            return Self::hold(a, out);
        }

        // 4. Stop conditions.
        if f_mag > f_th {
            let after = match a.force_at_t_mv_n {
                Some(f) => format!("after t_mv (|F(t_mv)| = {f:.1} N)"),
                None => "before t_mv".to_string(),
            };
            Self::stop_with(
                a,
                StopReason::ForceThreshold,
                format!("|F| = {f_mag:.1} N > F_th = {f_th:.1} N ({after})"),
                t,
            );
            return Self::hold(a, out);
        }
        if f_mag < cfg.slip_force_n {
            let since = *a.low_force_since_s.get_or_insert(t);
            if t - since > cfg.slip_duration_s {
                Self::stop_with(
                    a,
                    StopReason::HookSlipped,
                    format!("|F| < {:.1} N for {:.2} s: the hook slipped off", cfg.slip_force_n, t - since),
                    t,
                );
                return Self::hold(a, out);
            }
        } else {
            a.low_force_since_s = None;
        }
        if let Some(e) = a.estimate.as_ref() {
            let reached = match e.kind {
                MechanismKind::Rotary => a.goal.goal_angle_rad > 0.0 && e.opening >= a.goal.goal_angle_rad,
                MechanismKind::Prismatic => a.goal.goal_distance_m > 0.0 && e.opening >= a.goal.goal_distance_m,
                MechanismKind::Unknown => false,
            };
            if reached {
                let (goal, unit) = match e.kind {
                    MechanismKind::Rotary => (a.goal.goal_angle_rad, "rad"),
                    _ => (a.goal.goal_distance_m, "m"),
                };
                Self::stop_with(
                    a,
                    StopReason::GoalReached,
                    format!("opened {:.3} {unit} >= goal {goal:.3} {unit}", e.opening),
                    t,
                );
                return Self::hold(a, out);
            }
        }

        // 5. Eq. (2): x_eq[t] = x_eq[t-1] + m + h (horizontal: z_w stays at the start height).
        let step = tangential_step(&frame, cfg) + radial_step(&frame, f_rad, cfg);
        let mut cep_new = a.cep_w + step;
        cep_new.z = 0.0;
        let yaw_goal = approach_yaw_rad(&frame);
        let yaw_cmd = (a.yaw_rad
            + wrap_angle(yaw_goal - a.yaw_rad).clamp(-cfg.max_hook_yaw_step_rad, cfg.max_hook_yaw_step_rad))
        .clamp(-cfg.max_hook_yaw_rad, cfg.max_hook_yaw_rad);
        // Eqs. (3)(4): into the torso frame, IK in Pose mode; if the rotated hook is not
        // reachable, keep the previous rotation, then halve it, then none.
        let mut candidates = vec![yaw_cmd];
        for y in [a.yaw_rad, 0.5 * a.yaw_rad, 0.0] {
            if candidates.iter().all(|c: &f64| (c - y).abs() > 1e-6) {
                candidates.push(y);
            }
        }
        // Continuity first: every yaw seeded with the previous JEP before any seed-table
        // solution (a table seed is another IK branch: a jump of the compliant arm).
        let mut jump_needed = false;
        let solved = [false, true].iter().find_map(|&table| {
            candidates.iter().find_map(|&y| match self.solve(a, &m.torso_from_w, &cep_new, y, table) {
                Ok(q) => Some((y, q)),
                Err(miss) => {
                    jump_needed |= miss == IkMiss::BranchJump;
                    None
                }
            })
        });
        match solved {
            Some((yaw, q)) => {
                a.cep_w = cep_new;
                a.yaw_rad = yaw;
                a.jep = q;
                a.ik_failures = 0;
                a.prev_tan_w = frame.v_tan_w;
                out.mode =
                    if frame.source == TaskFrameSource::Straight { CepMode::StraightPull } else { CepMode::Pull };
                out.cep_w = Isometry3::from_parts(Translation3::from(cep_new.coords), Self::hook_rotation_w(a, yaw));
                out.cep_odom = a.odom_from_w * out.cep_w;
                out.jep = q;
                out.hook_yaw_rad = yaw;
                out.ik_failures = 0;
                out
            }
            None => {
                a.ik_failures += 1;
                if a.ik_failures >= cfg.ik_fail_limit {
                    let (reason, why) = if jump_needed {
                        (
                            StopReason::IkFailed,
                            format!(
                                "the arm reaches it only on another IK branch (a joint would move > {:.2} rad): stopped rather than jump the compliant arm",
                                cfg.max_jep_step_rad
                            ),
                        )
                    } else {
                        (StopReason::LeftWorkspace, "it left the arm's workspace".to_string())
                    };
                    Self::stop_with(
                        a,
                        reason,
                        format!(
                            "no JEP for the CEP ({:.3}, {:.3}, {:.3}) m in w for {} ticks: {why}",
                            cep_new.x, cep_new.y, cep_new.z, a.ik_failures
                        ),
                        t,
                    );
                }
                Self::hold(a, out)
            }
        }
    }
}
