//! [`CepController`]: the 10 Hz CEP update of paper sec. V (eqs. (2)-(8)) as a tick API with
//! all state explicit and time passed in (see the crate docs for frames and signs). A tick is
//! the sequence of its steps, each its own function: the input check, the estimate latch and
//! task frame, the force threshold and stop conditions ([`crate::stops`]), the next CEP (2)(5)(6)
//! and the JEP by IK (3)(4).

use std::collections::VecDeque;

use base_controller_core::repulsion::{repulsion_resultant_per_m, x_close};
use base_controller_core::BaseControllerConfig;
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use nalgebra::{Point2, Vector2};
use robot_model::workspace::WorkspaceBoundary;
use robot_model::{frames, HookOrientation, IkBudget, IkMode, IkSolver, MechanismKind, RobotKinematics, RobotModel};

use crate::config::CepConfig;
use crate::error::CepError;
use crate::seed_table::{SeedGrid, SeedTable};
use crate::stops::StopMonitor;
use crate::task::{
    approach_yaw_rad, lift_step_m, radial_step, tangential_step, task_frame, task_frame_along, wrap_angle,
    EstimateGeometryW, TaskFrame, TaskFrameSource,
};
use crate::types::{
    BoundaryReport, CepMode, ClosePoint, Inputs, MechanismEstimate, PullGoal, Stop, StopReason, TickOutput, ARM_DOF,
};

/// The motion following keeps at most this many hook-tip points (10 min at 10 Hz): a hook
/// that stands still keeps adding points within `follow_motion_m` of each other.
const MAX_FOLLOW_TRACK_POINTS: usize = 6000;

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
    robot: RobotKinematics,
    active: Option<Active>,
}

#[derive(Debug, Clone)]
struct Active {
    goal: PullGoal,
    start_time_s: f64,
    odom_from_w: Isometry3<f64>,
    /// Its inverse, computed once at start.
    w_from_odom: Isometry3<f64>,
    /// Hook orientation at start, in w.
    hook_rot_start_w: UnitQuaternion<f64>,
    hook_tip_start_w: Point3<f64>,
    cep_w: Point3<f64>,
    /// Hook yaw about z_w from `hook_rot_start_w` (rad).
    yaw_rad: f64,
    /// Yaw of the torso frame in w at the start (rad): the base's turn since then is the yaw
    /// of the torso now minus this ([`torso_yaw_w`]).
    torso_yaw_start_w: f64,
    jep: [f64; ARM_DOF],
    prev_tan_w: Vector3<f64>,
    stops: StopMonitor,
    last_good_time_s: f64,
    non_finite_ticks: u32,
    ik_failures: u32,
    estimate: Option<MechanismEstimate>,
    seed_table: SeedTable,
    stop: Option<Stop>,
    last: TickOutput,
    /// The arm's planar workspace boundary at the pull's height (the base moves: eq. 13).
    boundary: Option<WorkspaceBoundary>,
    frozen_ticks: u32,
    /// Consecutive ticks with the tangent turned past `max_opening_rad`.
    opened_ticks: u32,
    /// The hook tip's horizontal track in w, one point per tick (newest last), as far back as
    /// `follow_motion_m` of path needs.
    track_w: VecDeque<Point2<f64>>,
}

/// Measured quantities of one tick, in w.
struct Measured {
    hook_tip_w: Point3<f64>,
    hook_tip_odom: Point3<f64>,
    force_w: Vector3<f64>,
    torso_from_w: Isometry3<f64>,
    /// The base's (torso's) turn about z_w since the start (rad).
    base_turn_rad: f64,
    /// The hook's measured yaw about z_w from `hook_rot_start_w` (rad; FK of the joint angles).
    hook_yaw_rad: f64,
}

/// The wrist force split along the task frame (N).
struct Forces {
    magnitude_n: f64,
    radial_n: f64,
    tangential_n: f64,
}

impl Forces {
    fn new(force_w: &Vector3<f64>, frame: &TaskFrame) -> Self {
        Self {
            magnitude_n: force_w.norm(),
            radial_n: frame.v_rad_w.map_or(0.0, |v| force_w.dot(&v)),
            tangential_n: force_w.dot(&frame.v_tan_w),
        }
    }
}

/// [m] A chord shorter than this gives no turn in [`chord_turn_rad`].
const CHORD_MIN_M: f64 = 0.03;

/// The turn of a circle's tangent (rad, about z_w) from the straight pull's direction (-x_w) at
/// the end of `chord_w` (the hook tip's horizontal displacement since the start, m), for a
/// circle through the start tangent to -x_w there: twice the chord's angle from -x_w (a chord
/// subtends half the tangent's turn). 0 for a chord shorter than [`CHORD_MIN_M`]. It is also
/// the yaw the hook's approach axis needs to stay square to such a door.
pub fn chord_turn_rad(chord_w: &Vector2<f64>) -> f64 {
    if chord_w.norm() < CHORD_MIN_M {
        return 0.0;
    }
    // The angle of the chord from -x_w: atan2(cross(-x, c), dot(-x, c)).
    2.0 * (-chord_w.y).atan2(-chord_w.x)
}

/// Yaw about z of a pose's x axis projected on the xy plane (rad): for `w_from_torso`, the
/// torso's (the base's) heading in w.
fn torso_yaw_w(w_from_torso: &Isometry3<f64>) -> f64 {
    let x = w_from_torso.rotation * Vector3::x();
    x.y.atan2(x.x)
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
        let robot = RobotKinematics::new(model)?;
        robot.arm().fk_link(&[0.0; ARM_DOF], frames::FT_SENSOR)?;
        let arm_ik = IkSolver::new(robot.arm().clone(), cfg.ik)?;
        Ok(Self { cfg, arm_ik, robot, active: None })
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
        Ok(self.robot.odom_from_torso(&inputs.odom_from_base, inputs.torso_m)?.inverse())
    }

    /// Start pulling: define frame w from the current hook tip (origin = hook tip, x_w =
    /// horizontal projection of its approach axis, z_w up), take the measured posture as the
    /// first JEP, build the IK seed table. Refuses non-finite or negative goal values
    /// ([`CepError::InvalidGoal`]), non-finite inputs, and a hook orientation the arm does not
    /// hold ([`CepError::BadStartPose`]).
    pub fn start(&mut self, goal: PullGoal, inputs: &Inputs) -> Result<(), CepError> {
        self.start_coordinated(goal, inputs, None)
    }

    /// [`CepController::start`] for a pull whose base moves: with the arm's planar workspace
    /// `boundary` at the hook's height (torso frame l; the slice of the goal's hook orientation
    /// nearest the start hook tip's z), every tick applies eq. (13) (see
    /// [`CepController::tick`]). `None` = the base is fixed (eqs. (2)-(8) only).
    pub fn start_coordinated(
        &mut self,
        goal: PullGoal,
        inputs: &Inputs,
        boundary: Option<WorkspaceBoundary>,
    ) -> Result<(), CepError> {
        check_goal(&goal)?;
        if let Some(what) = inputs.first_non_finite() {
            return Err(CepError::NonFiniteInput { what: what.to_string() });
        }
        let mut q0 = inputs.q_arm;
        self.arm_ik.chain().clamp_to_limits(&mut q0);
        let odom_from_torso = self.torso_from_odom(inputs)?.inverse();
        let torso_from_hook = self.arm_ik.chain().fk(&q0)?;
        let odom_from_hook = odom_from_torso * torso_from_hook;
        let odom_from_w = frame_w(&odom_from_hook)?;
        check_hook_matches(goal.hook, &odom_from_hook)?;
        let w_from_odom = odom_from_w.inverse();
        let w_from_hook = w_from_odom * odom_from_hook;
        let grid = SeedGrid {
            step_m: self.cfg.seed_table_step_m,
            x_m: self.cfg.seed_table_x_m,
            y_m: self.cfg.seed_table_y_m,
            z_m: torso_from_hook.translation.z,
        };
        let xy = [torso_from_hook.translation.x, torso_from_hook.translation.y];
        let seed_table = SeedTable::build(&self.arm_ik, &torso_from_hook.rotation, grid, xy, &q0);
        let hook_tip_w = Point3::from(w_from_hook.translation.vector);
        let last = self.start_output(inputs.time_s, &w_from_hook, &odom_from_hook, q0);
        self.active = Some(Active {
            goal,
            start_time_s: inputs.time_s,
            odom_from_w,
            w_from_odom,
            hook_rot_start_w: w_from_hook.rotation,
            hook_tip_start_w: hook_tip_w,
            cep_w: hook_tip_w,
            yaw_rad: 0.0,
            torso_yaw_start_w: torso_yaw_w(&(w_from_odom * odom_from_torso)),
            jep: q0,
            prev_tan_w: -Vector3::x(),
            track_w: VecDeque::new(),
            stops: StopMonitor::default(),
            last_good_time_s: inputs.time_s,
            non_finite_ticks: 0,
            ik_failures: 0,
            estimate: None,
            seed_table,
            stop: None,
            last,
            boundary,
            frozen_ticks: 0,
            opened_ticks: 0,
        });
        Ok(())
    }

    /// The output a pull holds with before its first tick: the start posture as the JEP, the
    /// CEP at the hook.
    fn start_output(
        &self,
        time_s: f64,
        w_from_hook: &Isometry3<f64>,
        odom_from_hook: &Isometry3<f64>,
        q0: [f64; ARM_DOF],
    ) -> TickOutput {
        TickOutput {
            time_s,
            mode: CepMode::Hold,
            cep_w: *w_from_hook,
            cep_odom: *odom_from_hook,
            jep: q0,
            force_w_n: Vector3::zeros(),
            force_magnitude_n: 0.0,
            force_threshold_n: self.cfg.max_force_n,
            force_radial_n: 0.0,
            force_tangential_n: 0.0,
            v_tan_w: -Vector3::x(),
            v_rad_w: Vector3::zeros(),
            hook_yaw_rad: 0.0,
            hook_tip_w: Point3::from(w_from_hook.translation.vector),
            hook_tip_odom: Point3::from(odom_from_hook.translation.vector),
            kind: None,
            opening: 0.0,
            estimate: None,
            ik_failures: 0,
            non_finite_ticks: 0,
            stop: None,
            boundary: None,
        }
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
            let t = a.last.time_s;
            Self::stop_with(a, reason, message.into(), t);
        }
    }

    /// Whether the current estimate says the mechanism is open enough: past the goal for its
    /// kind, or with no goal for that kind, past `success_angle_rad` / `success_distance_m`
    /// (OpenMechanism result `success`).
    pub fn opened_enough(&self) -> bool {
        let Some(a) = self.active.as_ref() else {
            return false;
        };
        let Some((e, kind)) = a.estimate.as_ref().and_then(|e| Some((e, e.kind?))) else {
            return false;
        };
        let goal = a.goal.opening_goal(kind);
        let default = match kind {
            MechanismKind::Rotary => self.cfg.success_angle_rad,
            MechanismKind::Prismatic => self.cfg.success_distance_m,
        };
        e.opening >= if goal > 0.0 { goal } else { default }
    }

    fn usable(&self, e: &MechanismEstimate, start_time_s: f64) -> bool {
        e.is_finite()
            && e.stamp_s() >= start_time_s
            && e.num_points >= self.cfg.min_estimate_points
            && match e.kind {
                Some(MechanismKind::Rotary) => e.radius_m > 0.0,
                Some(MechanismKind::Prismatic) => e.axis_odom.norm() > 0.5,
                None => false,
            }
    }

    /// The hook tip and the wrist force in w, and the torso frame, from one tick's inputs.
    fn measure(&self, a: &Active, inputs: &Inputs) -> Result<Measured, CepError> {
        let torso_from_w = self.torso_from_odom(inputs)? * a.odom_from_w;
        let w_from_torso = torso_from_w.inverse();
        let torso_from_ft = self.arm_ik.chain().fk_link(&inputs.q_arm, frames::FT_SENSOR)?;
        let hook_tip_odom = self.robot.hook_tip_in_odom(&inputs.odom_from_base, inputs.torso_m, &inputs.q_arm)?;
        let hook_tip_w = a.w_from_odom * hook_tip_odom;
        let force_w = w_from_torso.rotation * (torso_from_ft.rotation * inputs.wrench_ft.force_n);
        let base_turn_rad = wrap_angle(torso_yaw_w(&w_from_torso) - a.torso_yaw_start_w);
        let torso_from_hook = self.arm_ik.chain().fk_link(&inputs.q_arm, frames::HOOK_TIP)?;
        let turned = (w_from_torso.rotation * torso_from_hook.rotation) * a.hook_rot_start_w.inverse();
        let hook_yaw_rad = torso_yaw_w(&Isometry3::from_parts(Translation3::identity(), turned));
        Ok(Measured { hook_tip_w, hook_tip_odom, force_w, torso_from_w, base_turn_rad, hook_yaw_rad })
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
        let budget = IkBudget::deterministic(self.cfg.ik_restarts_from_table);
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

    /// A force hold: the CEP `cep_w` stays fixed in w, its JEP solved again for where the
    /// torso is now, so a base still moving does not carry the equilibrium point with it (the
    /// last JEP, held in the torso frame, did: a drawer's end stop went from 38 N to 54 N in the
    /// tick the CEP held while the base backed away 6 mm). Where no JEP reaches it, the last JEP
    /// holds.
    fn hold_in_w(&self, a: &mut Active, m: &Measured, out: TickOutput, cep_w: Point3<f64>) -> TickOutput {
        if let Ok((yaw, q)) = self.solve_jep(a, &m.torso_from_w, &cep_w, a.yaw_rad, m.base_turn_rad) {
            a.cep_w = cep_w;
            a.yaw_rad = yaw;
            a.jep = q;
        }
        let mut out = out;
        out.cep_w = Isometry3::from_parts(Translation3::from(a.cep_w.coords), Self::hook_rotation_w(a, a.yaw_rad));
        out.cep_odom = a.odom_from_w * out.cep_w;
        out.hook_yaw_rad = a.yaw_rad;
        Self::hold(a, out)
    }

    fn stop_with(a: &mut Active, reason: StopReason, message: String, time_s: f64) {
        if a.stop.is_none() {
            a.stop = Some(Stop { reason, message, time_s });
        }
    }

    /// The steps of a tick, in order (crate docs, "Stop conditions").
    fn tick_active(&self, a: &mut Active, inputs: &Inputs) -> TickOutput {
        let m = match self.check_inputs(a, inputs) {
            Ok(m) => m,
            Err(held) => return *held,
        };
        let t = inputs.time_s;
        let frame = self.latch_estimate(a, inputs, &m);
        let frame = self.follow_motion(a, &m, frame);
        let forces = Forces::new(&m.force_w, &frame);
        let f_th = a.stops.threshold((m.hook_tip_w - a.hook_tip_start_w).norm(), forces.magnitude_n, &self.cfg);
        let out = Self::observation(a, &m, &frame, &forces, f_th, t);
        if a.stop.is_some() {
            return Self::hold(a, out);
        }
        if let Some((reason, message)) = a.stops.check(
            t,
            forces.magnitude_n,
            inputs.wrench_mean_ft.force_n.norm(),
            f_th,
            a.estimate.as_ref(),
            &a.goal,
            &self.cfg,
        ) {
            Self::stop_with(a, reason, message, t);
            if reason == StopReason::ForceThreshold {
                let release = self.cfg.force_stop_release;
                let cep = m.hook_tip_w + (a.cep_w - m.hook_tip_w) * release;
                return self.hold_in_w(a, &m, out, cep);
            }
            return Self::hold(a, out);
        }
        if a.stops.holding() {
            // |F| > F_th on fewer than `force_threshold_ticks` ticks: hold, as the stop would.
            let cep = a.cep_w;
            return self.hold_in_w(a, &m, out, cep);
        }
        if let Some(message) = self.opened_past_limit(a, &m) {
            Self::stop_with(a, StopReason::GoalReached, message, t);
            return Self::hold(a, out);
        }
        let (m_step, h_step, yaw_cmd) = self.next_cep(&*a, &frame, &m, forces.radial_n);
        let (cep_new, report) = self.coordinate(a, &m, m_step, h_step);
        let mut out = out;
        out.boundary = report;
        if let Some(r) = report.filter(|r| r.frozen_ticks >= self.cfg.frozen_tick_limit) {
            let which = match r.close {
                ClosePoint::Cep => "the CEP",
                ClosePoint::HookTip => "the hook tip",
            };
            let message = format!(
                "unable to move the equilibrium point away from the workspace boundary for {} ticks ({which} {:.3} m from it, eq. 13)",
                r.frozen_ticks, r.distance_m
            );
            Self::stop_with(a, StopReason::LeftWorkspace, message, t);
            return Self::hold(a, out);
        }
        self.apply_jep(a, out, &m, &frame, cep_new, yaw_cmd)
    }

    /// Step 3b: with no goal angle, a rotary estimate opened more than `max_opening_rad` on
    /// `max_opening_ticks` ticks in a row ends the pull (the released code's end of a door pull),
    /// when the hook's track turned at least `max_opening_track_tolerance_rad` less (ours).
    fn opened_past_limit(&self, a: &mut Active, m: &Measured) -> Option<String> {
        let limit = self.cfg.max_opening_rad;
        let opening = a.estimate.filter(|e| e.kind == Some(MechanismKind::Rotary)).map_or(0.0, |e| e.opening);
        let track = chord_turn_rad(&(m.hook_tip_w - a.hook_tip_start_w).xy()).abs();
        let past = limit > 0.0
            && a.goal.goal_angle_rad == 0.0
            && opening > limit
            && track >= limit - self.cfg.max_opening_track_tolerance_rad;
        a.opened_ticks = if past { a.opened_ticks + 1 } else { 0 };
        (a.opened_ticks >= self.cfg.max_opening_ticks).then(|| {
            format!(
                "opened {:.1} deg > {:.1} deg for {} ticks with no goal angle (the released code's end of a door pull; the hook's track turned {:.1} deg)",
                opening.to_degrees(),
                limit.to_degrees(),
                a.opened_ticks,
                track.to_degrees()
            )
        })
    }

    /// Step 4b, sec. VII eq. (13): with a workspace boundary, x_close (eq. 9: the one of the CEP
    /// and the hook tip nearer the boundary, in the torso frame l of this tick's base pose, eq.
    /// 3) within `freeze_distance_m` of it, or within `freeze_outward_distance_m` while m points
    /// outward (more than `freeze_outward_angle_rad` from the inward direction), freezes m:
    /// x_eq[t] = x_eq[t-1] + h, and the base carries the CEP back inside. Otherwise eq. (2).
    fn coordinate(
        &self,
        a: &mut Active,
        m: &Measured,
        m_step: Vector3<f64>,
        h_step: Vector3<f64>,
    ) -> (Point3<f64>, Option<BoundaryReport>) {
        let max_lift_m = self.cfg.max_lift_m;
        let moved = |step: Vector3<f64>| {
            let mut p = a.cep_w + step;
            p.z = p.z.clamp(0.0, max_lift_m);
            p
        };
        let Some(boundary) = a.boundary.as_ref() else {
            return (moved(m_step + h_step), None);
        };
        let in_l = |p: &Point3<f64>| {
            let q = m.torso_from_w * p;
            Point2::new(q.x, q.y)
        };
        let Some(x) = x_close(boundary, &in_l(&a.cep_w), &in_l(&m.hook_tip_w)) else {
            return (moved(m_step + h_step), None);
        };
        // "Points outward", against the inward direction of the boundary nearby: the eq. (10)
        // resultant over the same neighbourhood as the base controller's (the staircase's own
        // normal at one edge can be 30 deg off), or the nearest edge's normal without one.
        let base = BaseControllerConfig::default();
        let (r, n) =
            repulsion_resultant_per_m(boundary, &x.x_close_l_m, base.repulsion_min_distance_m, base.repulsion_radius_m);
        let inward = if n > 0 && r.norm() > 1e-9 { r.normalize() } else { -x.boundary.outward_l };
        let m_l = m.torso_from_w.rotation * m_step;
        let m_l = Vector2::new(m_l.x, m_l.y);
        let outward = m_l.norm() > 1e-12 && m_l.normalize().dot(&inward) < self.cfg.freeze_outward_angle_rad.cos();
        let dist = x.boundary.signed_distance_m;
        let frozen = dist < self.cfg.freeze_distance_m || (dist <= self.cfg.freeze_outward_distance_m && outward);
        a.frozen_ticks = if frozen { a.frozen_ticks + 1 } else { 0 };
        let report = BoundaryReport {
            close: x.which,
            x_close_l_m: [x.x_close_l_m.x, x.x_close_l_m.y],
            distance_m: dist,
            inward_l: [inward.x, inward.y],
            frozen,
            frozen_ticks: a.frozen_ticks,
        };
        let step = if frozen { h_step } else { m_step + h_step };
        (moved(step), Some(report))
    }

    /// Step 1: non-finite input holds (the CEP does not move), is counted, and ends the pull with
    /// [`StopReason::SensorTimeout`] after `sensor_timeout_s`; otherwise the measured quantities.
    fn check_inputs(&self, a: &mut Active, inputs: &Inputs) -> Result<Measured, Box<TickOutput>> {
        let cfg = &self.cfg;
        let measured = match inputs.first_non_finite() {
            Some(what) => Err(what.to_string()),
            None => self.measure(a, inputs).map_err(|e| e.to_string()),
        };
        let what = match measured {
            Ok(m) => {
                a.non_finite_ticks = 0;
                a.last_good_time_s = inputs.time_s;
                return Ok(m);
            }
            Err(what) => what,
        };
        a.non_finite_ticks += 1;
        let time_finite = inputs.time_s.is_finite();
        let elapsed = if time_finite {
            inputs.time_s - a.last_good_time_s
        } else {
            a.non_finite_ticks as f64 * cfg.tick_period_s
        };
        if elapsed > cfg.sensor_timeout_s {
            let t = if time_finite { inputs.time_s } else { a.last.time_s };
            let message = format!("input `{what}` not finite for {elapsed:.2} s (> {:.2} s)", cfg.sensor_timeout_s);
            Self::stop_with(a, StopReason::SensorTimeout, message, t);
        }
        let mut out = a.last.clone();
        if time_finite {
            out.time_s = inputs.time_s;
        }
        Err(Box::new(Self::hold(a, out)))
    }

    /// Step 2: latch a usable estimate (the last usable one stays in use) and build the task
    /// frame at the measured hook tip.
    fn latch_estimate(&self, a: &mut Active, inputs: &Inputs, m: &Measured) -> TaskFrame {
        if let Some(e) = inputs.estimate.as_ref() {
            if self.usable(e, a.start_time_s) {
                a.estimate = Some(*e);
            }
        }
        let w_from_odom = a.w_from_odom;
        let geometry = a.estimate.as_ref().map(|e| match e.kind {
            Some(MechanismKind::Rotary) => EstimateGeometryW::Rotary {
                center_w: w_from_odom * e.center_odom_m,
                axis_w: w_from_odom.rotation * e.axis_odom,
            },
            _ => EstimateGeometryW::Prismatic { direction_w: w_from_odom.rotation * e.axis_odom },
        });
        let finger_w = Self::hook_rotation_w(a, a.yaw_rad) * Vector3::z();
        task_frame(geometry.as_ref(), &m.hook_tip_w, &a.prev_tan_w, a.goal.hook, &finger_w)
    }

    /// Without a rotary estimate, the direction the hook tip moved over its last
    /// `follow_motion_m` of path replaces v_tan (our addition, after G. Niemeyer and J.-J. E.
    /// Slotine, "A simple strategy for opening an unknown door", ICRA 1997): the compliant arm
    /// lets the handle carry the hook along the mechanism's own path.
    fn follow_motion(&self, a: &mut Active, m: &Measured, frame: TaskFrame) -> TaskFrame {
        let reach = self.cfg.follow_motion_m;
        let p = m.hook_tip_w.xy();
        if reach <= 0.0 {
            return frame;
        }
        a.track_w.push_back(p);
        while (a.track_w.len() > 2 && (p - a.track_w[1]).norm() >= reach) || a.track_w.len() > MAX_FOLLOW_TRACK_POINTS {
            a.track_w.pop_front();
        }
        if frame.source == TaskFrameSource::Rotary {
            return frame;
        }
        let Some(back) = a.track_w.front().filter(|b| (p - *b).norm() >= reach) else {
            return frame;
        };
        let d = (p - back).normalize();
        let v_tan = Vector3::new(d.x, d.y, 0.0);
        // Only a direction that goes on opening: within 90 deg of the last tangent.
        if v_tan.dot(&a.prev_tan_w) <= 0.0 {
            return frame;
        }
        let finger_w = Self::hook_rotation_w(a, a.yaw_rad) * Vector3::z();
        task_frame_along(v_tan, a.goal.hook, &finger_w, frame.source)
    }

    /// What this tick observed, with the CEP and JEP where they are (a hold unless the CEP
    /// moves).
    fn observation(a: &Active, m: &Measured, frame: &TaskFrame, forces: &Forces, f_th: f64, t: f64) -> TickOutput {
        let (kind, opening) = a.estimate.as_ref().map_or((None, 0.0), |e| (e.kind, e.opening));
        let cep_w = Isometry3::from_parts(Translation3::from(a.cep_w.coords), Self::hook_rotation_w(a, a.yaw_rad));
        TickOutput {
            time_s: t,
            mode: CepMode::Hold,
            cep_w,
            cep_odom: a.odom_from_w * cep_w,
            jep: a.jep,
            force_w_n: m.force_w,
            force_magnitude_n: forces.magnitude_n,
            force_threshold_n: f_th,
            force_radial_n: forces.radial_n,
            force_tangential_n: forces.tangential_n,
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
            boundary: a.last.boundary,
        }
    }

    /// Step 4, eqs. (2)(5)(6): x_eq[t] = x_eq[t-1] + m + h, m and the eq. (6) part of h
    /// horizontal; for hook UP h also carries the lift ([`lift_step_m`], from the force's z in
    /// w, `force_w_z_n`), so z_w goes from the start height up to `max_lift_m` (hook LEFT: z_w
    /// stays 0). The hook yaw turns towards -v_tan, kept within `max_yaw_lead_rad` of the chord
    /// rule's turn ([`chord_turn_rad`]), less `left_hook_yaw_deflection_gain` x the measured
    /// hook yaw's deflection from the last command (hook LEFT, base coordinating), within its rate limit and within
    /// `max_hook_yaw_rad` of the torso's own turn since the start, `m.base_turn_rad` (the wrist's
    /// joint limits are in the arm's frame: when the base turns with the door, the hook can
    /// follow the door further). Returns m
    /// (eq. 5) and h in w and the new hook yaw; [`Self::coordinate`] adds them to the CEP (eq. 2
    /// or 13).
    fn next_cep(&self, a: &Active, frame: &TaskFrame, m: &Measured, f_rad: f64) -> (Vector3<f64>, Vector3<f64>, f64) {
        let cfg = &self.cfg;
        let base_turn_rad = m.base_turn_rad;
        let m_step = tangential_step(frame, cfg);
        let h_step = radial_step(frame, f_rad, cfg) + Vector3::z() * lift_step_m(a.goal.hook, m.force_w.z, cfg);
        let mut yaw_goal = approach_yaw_rad(frame);
        if cfg.max_yaw_lead_rad > 0.0 {
            let chord = (m.hook_tip_w - a.hook_tip_start_w).xy();
            let turn = chord_turn_rad(&chord);
            yaw_goal = yaw_goal.clamp(turn - cfg.max_yaw_lead_rad, turn + cfg.max_yaw_lead_rad);
        }
        if a.goal.hook == HookOrientation::Left && a.boundary.is_some() {
            // The compliant arm yields to the pull's force in yaw (J4 has 2.5 Nm/rad): take the
            // measured deflection from the last command out of the goal. Only when the base
            // coordinates (and turns after the hook): with the base fixed the yield is what lets
            // the hook follow the door past the wrist's limit.
            yaw_goal -= cfg.left_hook_yaw_deflection_gain * wrap_angle(m.hook_yaw_rad - a.yaw_rad);
        }
        let turn = wrap_angle(yaw_goal - a.yaw_rad).clamp(-cfg.max_hook_yaw_step_rad, cfg.max_hook_yaw_step_rad);
        let relative = wrap_angle(a.yaw_rad + turn - base_turn_rad).clamp(-cfg.max_hook_yaw_rad, cfg.max_hook_yaw_rad);
        (m_step, h_step, base_turn_rad + relative)
    }

    /// Step 5, eqs. (3)(4): the JEP for the new CEP by Pose IK in the torso frame; if the turned
    /// hook is not reachable, the previous yaw, then half of it relative to the torso
    /// (`base_turn_rad`: the base's turn since the start), then none. Continuity first:
    /// every yaw seeded with the previous JEP before any seed-table solution (a table seed is
    /// another IK branch: a jump of the compliant arm). `Err(jump_needed)` when none is
    /// acceptable.
    fn solve_jep(
        &self,
        a: &Active,
        torso_from_w: &Isometry3<f64>,
        cep_new: &Point3<f64>,
        yaw_cmd: f64,
        base_turn_rad: f64,
    ) -> Result<(f64, [f64; ARM_DOF]), bool> {
        let mut candidates = vec![yaw_cmd];
        let relative = a.yaw_rad - base_turn_rad;
        for y in [a.yaw_rad, base_turn_rad + 0.5 * relative, base_turn_rad] {
            if candidates.iter().all(|c: &f64| (c - y).abs() > 1e-6) {
                candidates.push(y);
            }
        }
        let mut jump_needed = false;
        let solved = [false, true].iter().find_map(|&table| {
            candidates.iter().find_map(|&y| match self.solve(a, torso_from_w, cep_new, y, table) {
                Ok(q) => Some((y, q)),
                Err(miss) => {
                    jump_needed |= miss == IkMiss::BranchJump;
                    None
                }
            })
        });
        solved.ok_or(jump_needed)
    }

    /// Step 5 applied: the CEP and JEP move, or the tick holds and counts an IK failure
    /// (`ik_fail_limit` in a row: [`StopReason::LeftWorkspace`]; `branch_wait_tick_limit` in a
    /// row while only another IK branch reaches the CEP: [`StopReason::IkFailed`]).
    fn apply_jep(
        &self,
        a: &mut Active,
        mut out: TickOutput,
        m: &Measured,
        frame: &TaskFrame,
        cep_new: Point3<f64>,
        yaw_cmd: f64,
    ) -> TickOutput {
        let cfg = &self.cfg;
        match self.solve_jep(a, &m.torso_from_w, &cep_new, yaw_cmd, m.base_turn_rad) {
            Ok((yaw, q)) => {
                a.cep_w = cep_new;
                a.yaw_rad = yaw;
                a.jep = q;
                a.ik_failures = 0;
                a.prev_tan_w = frame.v_tan_w;
                out.mode = if out.boundary.is_some_and(|b| b.frozen) {
                    CepMode::Boundary
                } else if frame.source == TaskFrameSource::Straight {
                    CepMode::StraightPull
                } else {
                    CepMode::Pull
                };
                out.cep_w = Isometry3::from_parts(Translation3::from(cep_new.coords), Self::hook_rotation_w(a, yaw));
                out.cep_odom = a.odom_from_w * out.cep_w;
                out.jep = q;
                out.hook_yaw_rad = yaw;
                out.ik_failures = 0;
                out
            }
            Err(jump_needed) => {
                a.ik_failures += 1;
                // Where only another branch reaches the CEP, hold longer: the base moving on
                // brings it back within the current branch's reach.
                let limit = if jump_needed { cfg.branch_wait_tick_limit } else { cfg.ik_fail_limit };
                if a.ik_failures >= limit {
                    let (reason, why) = if jump_needed {
                        let why = format!(
                            "the arm reaches it only on another IK branch (a joint would move > {:.2} rad): stopped rather than jump the compliant arm",
                            cfg.max_jep_step_rad
                        );
                        (StopReason::IkFailed, why)
                    } else {
                        (StopReason::LeftWorkspace, "it left the arm's workspace".to_string())
                    };
                    let (p, n) = (cep_new, a.ik_failures);
                    let message =
                        format!("no JEP for the CEP ({:.3}, {:.3}, {:.3}) m in w for {n} ticks: {why}", p.x, p.y, p.z);
                    Self::stop_with(a, reason, message, out.time_s);
                } else if jump_needed {
                    // Waiting for the base: hold the CEP in w, not the JEP, where the arm's
                    // branch still reaches it (the base moves the torso under the held CEP).
                    if let Ok(q) = self.solve(a, &m.torso_from_w, &a.cep_w, a.yaw_rad, false) {
                        a.jep = q;
                    }
                    // MODE_BOUNDARY, not HOLD: the base coordination stays on (the
                    // base_controller node stops the base on MODE_HOLD).
                    let mut held = Self::hold(a, out);
                    held.mode = CepMode::Boundary;
                    return held;
                }
                Self::hold(a, out)
            }
        }
    }
}

/// A goal with a non-finite or negative goal angle or distance is refused.
fn check_goal(goal: &PullGoal) -> Result<(), CepError> {
    for (name, v) in [("goal_angle_rad", goal.goal_angle_rad), ("goal_distance_m", goal.goal_distance_m)] {
        if !(v.is_finite() && v >= 0.0) {
            return Err(CepError::InvalidGoal { reason: format!("{name} = {v}: must be finite and >= 0 (0 = none)") });
        }
    }
    Ok(())
}

/// Frame w from the hook at the start: origin at the hook tip, x_w the horizontal projection of
/// its approach axis, z_w up; refused when the approach axis is within 17 deg of vertical (its horizontal part < 0.3).
fn frame_w(odom_from_hook: &Isometry3<f64>) -> Result<Isometry3<f64>, CepError> {
    let approach = odom_from_hook.rotation * Vector3::x();
    let x_h = Vector3::new(approach.x, approach.y, 0.0);
    if x_h.norm() < 0.3 {
        return Err(CepError::BadStartPose {
            reason: format!(
                "the hook's approach axis {:.2?} is within 17 deg of vertical: no horizontal x_w",
                approach.as_slice()
            ),
        });
    }
    let x_w = x_h.normalize();
    let rot_odom_w = UnitQuaternion::from_basis_unchecked(&[x_w, Vector3::z().cross(&x_w), Vector3::z()]);
    Ok(Isometry3::from_parts(Translation3::from(odom_from_hook.translation.vector), rot_odom_w))
}

/// The goal's hook orientation must be the one the arm holds: its finger up (Up) or sideways
/// (Left). A wrong one would pick the wrong radial rule and press the handle out of the hook.
fn check_hook_matches(hook: HookOrientation, odom_from_hook: &Isometry3<f64>) -> Result<(), CepError> {
    let finger = odom_from_hook.rotation * Vector3::z();
    let matches = match hook {
        HookOrientation::Up => finger.z > 0.7,
        HookOrientation::Left => finger.z.abs() < 0.7,
    };
    if matches {
        return Ok(());
    }
    Err(CepError::BadStartPose {
        reason: format!(
            "the goal says hook {hook} but the hook's finger points ({:.2}, {:.2}, {:.2}) in odom",
            finger.x, finger.y, finger.z
        ),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_chord_rule_gives_the_tangents_turn_on_circles_of_any_radius_and_side() {
        // A circle through the origin tangent to -x there, centre (0, +-r): after an arc of
        // theta the point is (-r sin theta, +-r (1 - cos theta)). Moving along -x and curving
        // towards +y, the tangent turns clockwise (-theta about z); towards -y, +theta.
        for r in [0.25, 0.5, 0.85] {
            for theta in [10f64, 45.0, 90.0] {
                let t = theta.to_radians();
                let left = Vector2::new(-r * t.sin(), r * (1.0 - t.cos()));
                assert!((chord_turn_rad(&left) + t).abs() < 1e-12, "r {r} theta {theta}: {}", chord_turn_rad(&left));
                let right = Vector2::new(-r * t.sin(), -r * (1.0 - t.cos()));
                assert!((chord_turn_rad(&right) - t).abs() < 1e-12);
            }
        }
        // A drawer's straight line: no turn; a chord under 3 cm: no turn.
        assert_eq!(chord_turn_rad(&Vector2::new(-0.3, 0.0)), 0.0);
        assert_eq!(chord_turn_rad(&Vector2::new(-0.02, 0.01)), 0.0);
    }
}
