//! `base_controller`: the controller of the omnidirectional base (paper sec. VI, eqs. (9)-(12),
//! and sec. VII; the algorithm is `base_controller_core`). At `rate_hz` (10 Hz) on the node clock
//! it ticks a [`BaseController`] and publishes `base_controller/state`; while it coordinates a
//! pull or drives a `~/move_to` goal it also publishes `cmd_vel` (geometry_msgs/Twist in
//! `base_link`). Interfaces, parameters and behaviour: `docs/nodes/base_controller.md`.
//!
//! Pull coordination: on while the latest `cep` (from the CEP controller) is fresh (younger than
//! `cep_timeout_s` by arrival on the node clock) and reports a pull mode (MODE_STRAIGHT_PULL,
//! MODE_PULL, MODE_BOUNDARY); the workspace slices are those of the hook orientation the CEP's
//! pose shows. Off, with one zero twist, when a fresh `cep` reports MODE_HOLD or MODE_HOOKING,
//! or when `cep` has been stale for `cep_lost_disable_s` (zero twists until then). A pull
//! preempts a running `~/move_to` goal (REASON_PREEMPTED).
//!
//! Safe states: a missing, stale (`cep_timeout_s`, `joints_timeout_s`, `odom_timeout_s`, by
//! arrival on the node clock) or non-finite input makes the tick a zero twist, published every
//! tick while the pull or goal lasts (the core's rule); a refused message (the conversion rule of
//! its type, `msg_conversions`) is reported and ages like a missing one. Every time the
//! controller stops commanding it publishes one zero twist; on shutdown too. Beyond that the
//! base's own `cmd_vel` timeout (mock_hardware: 0.25 s) stops it if this node dies.
//! The e-stop (`e_stop`, `epc_ros::estop`): a running pull coordination or `~/move_to` goal ends
//! (the goal with REASON_FAULT), every tick is a zero twist and new goals are refused, until the
//! reset. `mechanism/kinematics` is optional: a rotary estimate younger than `mechanism_timeout_s` adds
//! the door clearance (`base_controller_core::door`); a missing, stale or refused one only
//! removes it.
//!
//! The workspace boundary: the slices of `robot_model::workspace` for both hook orientations,
//! loaded from the cache in `workspace_cache_dir` or computed at start (and cached).

// Product code: no bare unwrap() (an error carries its context); tests may unwrap.
#![cfg_attr(not(test), warn(clippy::unwrap_used))]

pub mod params;

use std::sync::{Arc, Mutex};

use base_controller_core::{
    planar_pose, BaseCommand, BaseController, BaseInputs, BaseStatus, Input, Measurements, MoveToFailure,
    MoveToProgress, MoveToState, PlanarTwist, RotaryEstimate, Stamped, WorkspaceBoundary,
};
use epc_msgs::epc_msgs::action::{MoveBase, MoveBaseFeedback, MoveBaseGoal, MoveBaseResult};
use epc_msgs::epc_msgs::msg::{BaseControllerState, CartesianEquilibriumPoint, MechanismKinematics};
use epc_msgs::geometry_msgs::msg::Twist;
use epc_msgs::nav_msgs::msg::Odometry;
use epc_msgs::RosMessage;
use epc_ros::action::{GoalContext, GoalOutcome};
use epc_ros::estop::EStop;
use epc_ros::guard::InputGuard;
use epc_ros::log::Logger;
use epc_ros::params::ParamStore;
use epc_ros::workspace::load_workspace_report;
use epc_ros::{lock, qos, EpcNode, Rate, RosClock, Shutdown};
use futures::StreamExt;
use msg_conversions::{
    base_controller_state_msg, cep_sample, mechanism_estimate, move_base_feedback, move_base_result, move_base_target,
    odom_from_base, twist_msg, ArmJoints, CepSample, InputError,
};
use nalgebra::{Isometry3, Point3};
use robot_model::workspace::WorkspaceReport;
use robot_model::{frames, HookOrientation, MechanismEstimate, MechanismKind, RobotKinematics, RobotModel};
use tokio::sync::mpsc;

pub use params::Params;

/// A sample with the node-clock time it arrived.
#[derive(Debug, Clone, Copy)]
pub struct Received<T> {
    /// The accepted value.
    pub value: T,
    /// Arrival time (ns, node clock).
    pub rx_ns: i64,
}

/// The latest accepted input of every stream.
#[derive(Debug, Default, Clone, Copy)]
pub struct Latest {
    /// `cep`.
    pub cep: Option<Received<CepSample>>,
    /// `/joint_states`.
    pub joints: Option<Received<ArmJoints>>,
    /// `odom`: `base_link` in `odom`.
    pub odom: Option<Received<Isometry3<f64>>>,
    /// `mechanism/kinematics`: the estimator's newest estimate (any kind).
    pub mechanism: Option<Received<MechanismEstimate>>,
}

fn s_of(ns: i64) -> f64 {
    ns as f64 * 1e-9
}

impl Latest {
    /// The measurements of the core, stamped with their arrival times (s).
    pub fn measurements(&self) -> Measurements {
        Measurements {
            joints: self.joints.map(|r| Stamped::new((r.value.arm_rad, r.value.torso_m), s_of(r.rx_ns))),
            odom_from_base: self.odom.map(|r| Stamped::new(r.value, s_of(r.rx_ns))),
            cep_odom_m: self
                .cep
                .map(|r| Stamped::new(Point3::from(r.value.frame_from_cep.translation.vector), s_of(r.rx_ns))),
            cep_odom_rotation: self.cep.map(|r| r.value.frame_from_cep.rotation),
            rotary_estimate: self
                .mechanism
                .filter(|r| r.value.kind == Some(MechanismKind::Rotary) && r.value.radius_m > 0.0)
                .map(|r| {
                    let e = RotaryEstimate {
                        center_odom_m: r.value.center_odom_m,
                        axis_odom: r.value.axis_odom,
                        radius_m: r.value.radius_m,
                    };
                    Stamped::new(e, s_of(r.rx_ns))
                }),
        }
    }

    /// The `cep` sample when it is younger than `timeout_s` at `now_ns`.
    pub fn fresh_cep(&self, now_ns: i64, timeout_s: f64) -> Option<CepSample> {
        self.cep.filter(|c| s_of(now_ns - c.rx_ns) <= timeout_s).map(|c| c.value)
    }
}

/// The workspace boundaries (every non-empty slice, by height) of each hook orientation.
#[derive(Debug, Clone)]
pub struct Workspace {
    up: Vec<WorkspaceBoundary>,
    left: Vec<WorkspaceBoundary>,
}

impl Workspace {
    /// The boundaries of `report`; an error when an orientation has no non-empty slice.
    pub fn from_report(report: &WorkspaceReport) -> anyhow::Result<Self> {
        let of = |o: HookOrientation| -> anyhow::Result<Vec<WorkspaceBoundary>> {
            let sweep = report.sweep(o).ok_or_else(|| anyhow::anyhow!("workspace: no sweep for hook {o}"))?;
            let b = WorkspaceBoundary::of_slices(&sweep.slices);
            anyhow::ensure!(!b.is_empty(), "workspace: every slice of hook {o} is empty");
            Ok(b)
        };
        Ok(Self { up: of(HookOrientation::Up)?, left: of(HookOrientation::Left)? })
    }

    /// The boundaries of one orientation.
    pub fn of(&self, hook: HookOrientation) -> &[WorkspaceBoundary] {
        match hook {
            HookOrientation::Up => &self.up,
            HookOrientation::Left => &self.left,
        }
    }
}

/// Loads the workspace slices from the cache or computes them (and caches them;
/// [`epc_ros::workspace::load_workspace_report`]). Returns the boundaries and a line saying what
/// happened and how long it took.
pub fn load_workspace(model: &RobotModel, p: &Params) -> anyhow::Result<(Workspace, String)> {
    let wp = p.workspace();
    let (report, how) = load_workspace_report(model, &wp, &p.workspace_cache_dir, p.workspace_threads)?;
    let ws = Workspace::from_report(&report)?;
    let line = format!("workspace: {} + {} slices (hook up, left), {how}", ws.up.len(), ws.left.len());
    Ok((ws, line))
}

/// What the control loop tells a running `~/move_to` goal.
pub enum MoveEvent {
    /// Progress of a tick.
    Feedback(MoveToProgress),
    /// The goal ended.
    Done(GoalOutcome<MoveBaseResult>),
}

/// What the controller is doing.
pub enum Mode {
    /// Nothing: no `cmd_vel`.
    Idle,
    /// Coordinating a pull.
    Pull {
        /// The controller (pull mode), built at the pull's start.
        ctl: Box<BaseController>,
        /// When `cep` went stale (ns, node clock), if it is.
        cep_stale_since_ns: Option<i64>,
    },
    /// Driving a `~/move_to` goal.
    MoveTo {
        /// The controller (move-to mode), built at the goal's start.
        ctl: Box<BaseController>,
        /// Which goal.
        goal_id: u64,
        /// To the goal's task.
        events: mpsc::UnboundedSender<MoveEvent>,
        /// When `odom` stopped being usable (ns, node clock), if it has.
        odom_lost_since_ns: Option<i64>,
        /// The latest progress.
        last: Option<MoveToProgress>,
    },
}

/// The state the input tasks, the control loop and the action share.
pub struct Core {
    /// The latest inputs.
    pub latest: Latest,
    /// The mode.
    pub mode: Mode,
    /// The hook orientation of the current or last pull (the state message's, and the slices a
    /// move-to controller is built with; they are not used by it).
    pub hook: HookOrientation,
    /// Publish one zero twist at the next tick (the controller just stopped commanding).
    pub pending_zero: bool,
    next_goal_id: u64,
}

impl Default for Core {
    fn default() -> Self {
        Self {
            latest: Latest::default(),
            mode: Mode::Idle,
            hook: HookOrientation::Up,
            pending_zero: false,
            next_goal_id: 0,
        }
    }
}

/// What one tick publishes.
pub struct TickOutput {
    /// `cmd_vel`, if anything is to be sent.
    pub cmd_vel: Option<PlanarTwist>,
    /// `base_controller/state`.
    pub state: BaseControllerState,
}

fn disabled() -> BaseCommand {
    BaseCommand { twist: PlanarTwist::ZERO, status: BaseStatus::Disabled, pull: None }
}

fn end_goal(events: &mpsc::UnboundedSender<MoveEvent>, outcome: GoalOutcome<MoveBaseResult>) {
    let _ = events.send(MoveEvent::Done(outcome));
}

impl Core {
    /// True while a pull is coordinated, or about to be (a fresh `cep` in a pull mode).
    pub fn pulling(&self, now_ns: i64, p: &Params) -> Option<String> {
        if matches!(self.mode, Mode::Pull { .. }) {
            return Some("a pull is being coordinated".into());
        }
        self.latest
            .fresh_cep(now_ns, p.controller.cep_timeout_s)
            .filter(|c| c.mode.is_pull())
            .map(|c| format!("cep reports {}", c.mode.as_str()))
    }

    /// Starts, keeps or ends the pull coordination from the latest `cep` (module docs).
    fn engage(&mut self, now_ns: i64, p: &Params, ws: &Workspace, logger: &Logger) {
        let fresh = self.latest.fresh_cep(now_ns, p.controller.cep_timeout_s);
        match (&mut self.mode, fresh) {
            (Mode::Pull { cep_stale_since_ns, .. }, None) => {
                let since = *cep_stale_since_ns.get_or_insert(now_ns);
                if s_of(now_ns - since) > p.cep_lost_disable_s {
                    logger.warn(&format!(
                        "pull coordination off: cep stale for {:.2} s (> cep_lost_disable_s): base stopped",
                        s_of(now_ns - since)
                    ));
                    self.mode = Mode::Idle;
                    self.pending_zero = true;
                }
            }
            (Mode::Pull { cep_stale_since_ns, .. }, Some(c)) if c.mode.is_pull() => *cep_stale_since_ns = None,
            (Mode::Pull { .. }, Some(c)) => {
                logger.info(&format!("pull coordination off: cep reports {}", c.mode.as_str()));
                self.mode = Mode::Idle;
                self.pending_zero = true;
            }
            (_, Some(CepSample { mode, hook: Some(hook), .. })) if mode.is_pull() => {
                let mut ctl = match BaseController::new(p.controller.clone(), ws.of(hook).to_vec()) {
                    Ok(c) => Box::new(c),
                    Err(e) => {
                        logger.warn_throttled("pull_start", &format!("cannot coordinate the pull: {e}"));
                        return;
                    }
                };
                ctl.enable_pull(None);
                if let Mode::MoveTo { events, last, .. } = &self.mode {
                    let why = format!("preempted: cep reports {} (a pull started)", mode.as_str());
                    logger.warn(&format!("move_to: {why}"));
                    end_goal(
                        events,
                        GoalOutcome::Aborted(move_base_result(MoveBaseResult::REASON_PREEMPTED, why, last.as_ref())),
                    );
                }
                logger.info(&format!(
                    "pull coordination on: cep reports {}, hook {hook} ({} slices)",
                    mode.as_str(),
                    ws.of(hook).len()
                ));
                self.hook = hook;
                self.mode = Mode::Pull { ctl, cep_stale_since_ns: None };
            }
            _ => {}
        }
    }

    /// One control tick at `now_ns` (node clock): the engagement, the controller's tick, the
    /// move-to goal's events, and what to publish.
    /// The e-stop engaged: whatever runs ends (a `~/move_to` goal with REASON_FAULT), and every
    /// tick is a zero twist until the reset.
    fn estopped(&mut self, now_ns: i64, why: &str, logger: &Logger) -> TickOutput {
        match std::mem::replace(&mut self.mode, Mode::Idle) {
            Mode::MoveTo { events, .. } => {
                end_goal(&events, aborted(MoveBaseResult::REASON_FAULT, format!("{why}: base stopped"), logger))
            }
            Mode::Pull { .. } => logger.warn(&format!("pull coordination off: {why}: base stopped")),
            Mode::Idle => {}
        }
        let cmd = disabled();
        TickOutput {
            cmd_vel: Some(PlanarTwist::ZERO),
            state: base_controller_state_msg(now_ns, frames::TORSO, self.hook, &cmd),
        }
    }

    pub fn tick(
        &mut self,
        now_ns: i64,
        p: &Params,
        kin: &RobotKinematics,
        ws: &Workspace,
        logger: &Logger,
        estop: Option<&str>,
    ) -> TickOutput {
        if let Some(why) = estop {
            return self.estopped(now_ns, why, logger);
        }
        self.engage(now_ns, p, ws, logger);
        let inputs = BaseInputs::from_measurements(kin, &self.latest.measurements());
        let now_s = s_of(now_ns);
        let cmd = match (&mut self.mode, inputs) {
            (Mode::Idle, _) => disabled(),
            (Mode::Pull { .. } | Mode::MoveTo { .. }, Err(e)) => {
                logger.warn_throttled("fk", &format!("forward kinematics failed: {e}: base stopped"));
                BaseCommand {
                    twist: PlanarTwist::ZERO,
                    status: BaseStatus::InputNonFinite { input: Input::JointStates },
                    pull: None,
                }
            }
            (Mode::Pull { ctl, .. }, Ok(i)) => ctl.tick(now_s, &i),
            (Mode::MoveTo { ctl, .. }, Ok(i)) => ctl.tick(now_s, &i),
        };
        self.report_move_to(now_ns, p, &cmd, logger);
        if matches!(
            cmd.status,
            BaseStatus::InputMissing { .. } | BaseStatus::InputStale { .. } | BaseStatus::InputNonFinite { .. }
        ) {
            logger.warn_throttled("inputs", &cmd.status.describe());
        }
        let active = !matches!(self.mode, Mode::Idle);
        let cmd_vel = if active {
            Some(cmd.twist)
        } else if std::mem::take(&mut self.pending_zero) {
            Some(PlanarTwist::ZERO)
        } else {
            None
        };
        let state = base_controller_state_msg(now_ns, frames::TORSO, self.hook, &cmd);
        TickOutput { cmd_vel, state }
    }

    /// A move-to goal's feedback, or its end (succeeded, failed, odom lost too long).
    fn report_move_to(&mut self, now_ns: i64, p: &Params, cmd: &BaseCommand, logger: &Logger) {
        let Mode::MoveTo { events, odom_lost_since_ns, last, .. } = &mut self.mode else { return };
        let outcome = match cmd.status {
            BaseStatus::MoveTo(MoveToState::Running(Some(progress))) => {
                *odom_lost_since_ns = None;
                *last = Some(progress);
                let _ = events.send(MoveEvent::Feedback(progress));
                None
            }
            BaseStatus::MoveTo(MoveToState::Succeeded(progress)) => {
                let text = format!(
                    "reached: errors x {:+.3} m, y {:+.3} m, yaw {:+.2} deg in {:.1} s",
                    progress.error_goal_x_m,
                    progress.error_goal_y_m,
                    progress.yaw_error_rad.to_degrees(),
                    progress.elapsed_s
                );
                logger.info(&format!("move_to: {text}"));
                Some(GoalOutcome::Succeeded(move_base_result(MoveBaseResult::REASON_SUCCEEDED, text, Some(&progress))))
            }
            BaseStatus::MoveTo(MoveToState::Failed { reason, progress }) => {
                let code = match reason {
                    MoveToFailure::Timeout => MoveBaseResult::REASON_TIMEOUT,
                    MoveToFailure::Stalled => MoveBaseResult::REASON_STALLED,
                };
                let text = match reason {
                    MoveToFailure::Timeout => {
                        format!("not within tolerance after move_to.timeout_s = {} s", p.controller.move_to.timeout_s)
                    }
                    MoveToFailure::Stalled => format!(
                        "no progress of {} m within move_to.progress_window_s = {} s (wheel slip, an obstacle?)",
                        p.controller.move_to.progress_min_m, p.controller.move_to.progress_window_s
                    ),
                };
                logger.warn(&format!("move_to: {text}"));
                Some(GoalOutcome::Aborted(move_base_result(code, text, progress.as_ref().or(last.as_ref()))))
            }
            _ => {
                let since = *odom_lost_since_ns.get_or_insert(now_ns);
                (s_of(now_ns - since) > p.move_to_odom_lost_s).then(|| {
                    let text = format!(
                        "no usable odom for {:.2} s (> move_to_odom_lost_s): {}",
                        s_of(now_ns - since),
                        cmd.status.describe()
                    );
                    logger.warn(&format!("move_to: {text}"));
                    GoalOutcome::Aborted(move_base_result(MoveBaseResult::REASON_ODOM_LOST, text, last.as_ref()))
                })
            }
        };
        if let Some(outcome) = outcome {
            end_goal(events, outcome);
            self.mode = Mode::Idle;
            self.pending_zero = true;
        }
    }
}

/// What the action's goals need.
struct Ctx {
    core: Arc<Mutex<Core>>,
    estop: EStop,
    workspace: Arc<Workspace>,
    clock: RosClock,
    store: Arc<ParamStore<Params>>,
    logger: Logger,
    shutdown: Shutdown,
}

/// Subscribes `topic`: each message through its conversion rule (`convert`), the accepted value
/// stored with `store` and the node-clock time it arrived.
fn spawn_input<M: RosMessage, T: Send + 'static>(
    node: &mut EpcNode<Params>,
    topic: &str,
    core: Arc<Mutex<Core>>,
    convert: impl Fn(&M) -> Result<T, InputError> + Send + 'static,
    store: impl Fn(&mut Latest, Received<T>) + Send + 'static,
) -> anyhow::Result<()> {
    let sub = node.subscription::<M>(topic, qos::reliable())?;
    let mut guard = InputGuard::new(&node.resolve(topic)?.to_string());
    let (clock, logger) = (node.clock(), node.logger());
    tokio::spawn(async move {
        let mut stream = Box::pin(sub.async_stream());
        while let Some(sample) = stream.next().await {
            let Ok((msg, _)) = sample else {
                logger.warn_throttled(guard.topic(), &format!("{}: cannot read sample", guard.topic()));
                continue;
            };
            if let Some(value) = guard.admit(convert(&msg), |t| logger.warn(t)) {
                store(&mut lock(&core).latest, Received { value, rx_ns: clock.now_ns() });
            }
        }
    });
    Ok(())
}

fn spawn_inputs(node: &mut EpcNode<Params>, core: &Arc<Mutex<Core>>) -> anyhow::Result<()> {
    let frame = node.params().odom_frame.clone();
    let f = frame.clone();
    spawn_input(
        node,
        "cep",
        core.clone(),
        move |m: &CartesianEquilibriumPoint| cep_sample(m, &f),
        |l, r| l.cep = Some(r),
    )?;
    spawn_input(node, "/joint_states", core.clone(), ArmJoints::from_msg, |l, r| l.joints = Some(r))?;
    let f = frame.clone();
    spawn_input(
        node,
        "mechanism/kinematics",
        core.clone(),
        move |m: &MechanismKinematics| mechanism_estimate(m, &f),
        |l, r| l.mechanism = Some(r),
    )?;
    spawn_input(
        node,
        "odom",
        core.clone(),
        move |m: &Odometry| odom_from_base(m, &frame, frames::BASE),
        |l, r| l.odom = Some(r),
    )
}

/// The control loop at `rate_hz` on the node clock (rebuilt when `rate_hz` changes); on
/// shutdown one zero twist if it was commanding.
fn spawn_loop(
    node: &mut EpcNode<Params>,
    core: Arc<Mutex<Core>>,
    kin: Arc<RobotKinematics>,
    ws: Arc<Workspace>,
    estop: EStop,
) -> anyhow::Result<()> {
    let cmd_pub = node.publisher::<Twist>("cmd_vel", qos::reliable())?;
    let state_pub = node.publisher::<BaseControllerState>("base_controller/state", qos::reliable())?;
    let (clock, logger, store, mut watch, shutdown) =
        (node.clock(), node.logger(), node.param_store(), node.params_watch(), node.shutdown());
    tokio::spawn(async move {
        let publish = |out: TickOutput| {
            if let Some(t) = out.cmd_vel {
                if let Err(e) = cmd_pub.publish(twist_msg(t.vx_m_per_s, t.vy_m_per_s, t.wz_rad_per_s)) {
                    logger.warn_throttled("cmd_pub", &format!("cannot publish cmd_vel: {e:?}"));
                }
            }
            if let Err(e) = state_pub.publish(out.state) {
                logger.warn_throttled("state_pub", &format!("cannot publish base_controller/state: {e:?}"));
            }
        };
        loop {
            let mut rate = Rate::hz(clock.clone(), watch.borrow_and_update().rate_hz);
            loop {
                tokio::select! {
                    tick = rate.tick() => {
                        let p = store.snapshot();
                        let why = estop.engaged();
                        let out = lock(&core).tick(tick.now_ns, &p, &kin, &ws, &logger, why.as_deref());
                        publish(out);
                    }
                    changed = watch.changed() => { if changed.is_err() { return; } break; }
                    _ = shutdown.wait() => {
                        let was_active = !matches!(std::mem::replace(&mut lock(&core).mode, Mode::Idle), Mode::Idle);
                        if was_active {
                            let _ = cmd_pub.publish(twist_msg(0.0, 0.0, 0.0));
                        }
                        return;
                    }
                }
            }
        }
    });
    Ok(())
}

/// Goal-level check: a malformed goal, or one during a pull, is rejected (the reason logged).
fn check_goal(ctx: &Ctx, goal: &MoveBaseGoal) -> Result<(), String> {
    if let Some(why) = ctx.estop.engaged() {
        return Err(format!("{why}: ~/move_to is refused until the reset"));
    }
    let p = ctx.store.snapshot();
    move_base_target(goal, &p.odom_frame).map_err(|e| e.to_string())?;
    if let Some(why) = lock(&ctx.core).pulling(ctx.clock.now_ns(), &p) {
        return Err(format!("{why}: ~/move_to is refused during a pull"));
    }
    Ok(())
}

fn aborted(reason: u8, text: String, logger: &Logger) -> GoalOutcome<MoveBaseResult> {
    logger.warn(&format!("move_to: {text}"));
    GoalOutcome::Aborted(move_base_result(reason, text, None))
}

/// Starts the goal in the shared controller; its id and the events receiver.
fn start_goal(
    ctx: &Ctx,
    goal: &MoveBaseGoal,
) -> Result<(u64, mpsc::UnboundedReceiver<MoveEvent>), GoalOutcome<MoveBaseResult>> {
    let p = ctx.store.snapshot();
    let logger = &ctx.logger;
    let target = move_base_target(goal, &p.odom_frame)
        .map_err(|e| aborted(MoveBaseResult::REASON_FAULT, e.to_string(), logger))?;
    let mut cfg = p.controller.clone();
    cfg.move_to.tolerance_xy_m = target.tolerance_xy_m.unwrap_or(cfg.move_to.tolerance_xy_m);
    cfg.move_to.tolerance_yaw_rad = target.tolerance_yaw_rad.unwrap_or(cfg.move_to.tolerance_yaw_rad);
    let goal_pose = planar_pose(&target.frame_from_base);
    let now_ns = ctx.clock.now_ns();
    let mut core = lock(&ctx.core);
    if let Some(why) = core.pulling(now_ns, &p) {
        return Err(aborted(MoveBaseResult::REASON_PREEMPTED, format!("{why}: not started"), logger));
    }
    let mut ctl = BaseController::new(cfg.clone(), ctx.workspace.of(core.hook).to_vec())
        .map_err(|e| aborted(MoveBaseResult::REASON_FAULT, e.to_string(), logger))?;
    ctl.start_move_to(s_of(now_ns), goal_pose)
        .map_err(|e| aborted(MoveBaseResult::REASON_FAULT, e.to_string(), logger))?;
    let (tx, rx) = mpsc::unbounded_channel();
    core.next_goal_id += 1;
    let goal_id = core.next_goal_id;
    core.mode = Mode::MoveTo { ctl: Box::new(ctl), goal_id, events: tx, odom_lost_since_ns: None, last: None };
    drop(core);
    logger.info(&format!(
        "move_to: driving base_link to ({:.3}, {:.3}) m, yaw {:.1} deg in {}, tolerance {:.3} m / {:.1} deg",
        goal_pose.translation.x,
        goal_pose.translation.y,
        goal_pose.rotation.angle().to_degrees(),
        p.odom_frame,
        cfg.move_to.tolerance_xy_m,
        cfg.move_to.tolerance_yaw_rad.to_degrees()
    ));
    Ok((goal_id, rx))
}

async fn execute(
    ctx: Arc<Ctx>,
    goal: MoveBaseGoal,
    mut gctx: GoalContext<MoveBaseFeedback>,
) -> GoalOutcome<MoveBaseResult> {
    let (goal_id, mut events) = match start_goal(&ctx, &goal) {
        Ok(started) => started,
        Err(outcome) => return outcome,
    };
    loop {
        tokio::select! {
            ev = events.recv() => match ev {
                Some(MoveEvent::Feedback(p)) => gctx.feedback(move_base_feedback(&p)),
                Some(MoveEvent::Done(outcome)) => return outcome,
                None => return aborted(MoveBaseResult::REASON_FAULT, "the control loop ended".into(), &ctx.logger),
            },
            _ = gctx.cancelled() => {
                let last = {
                    let mut core = lock(&ctx.core);
                    match &core.mode {
                        Mode::MoveTo { goal_id: id, last, .. } if *id == goal_id => {
                            let last = *last;
                            core.mode = Mode::Idle;
                            core.pending_zero = true;
                            last
                        }
                        // It ended (or was preempted) meanwhile: that outcome stands.
                        _ => {
                            while let Ok(ev) = events.try_recv() {
                                if let MoveEvent::Done(outcome) = ev {
                                    return outcome;
                                }
                            }
                            None
                        }
                    }
                };
                let (reason, text) = if ctx.shutdown.is_requested() {
                    (MoveBaseResult::REASON_SHUTDOWN, "the node is shutting down: base stopped")
                } else {
                    (MoveBaseResult::REASON_CANCELED, "cancelled: base stopped")
                };
                ctx.logger.info(&format!("move_to: {text}"));
                return GoalOutcome::Canceled(move_base_result(reason, text.into(), last.as_ref()));
            }
        }
    }
}

/// Runs the node until SIGINT or SIGTERM.
pub async fn run() -> anyhow::Result<()> {
    let mut node = EpcNode::<Params>::from_env("base_controller")?;
    let logger = node.logger();
    let params = node.params();
    let model = if params.urdf_path.is_empty() {
        RobotModel::epc_robot()?
    } else {
        RobotModel::from_urdf_file(&params.urdf_path)?
    };
    let kin = Arc::new(RobotKinematics::new(&model)?);
    let p2 = Arc::clone(&params);
    let (workspace, line) = tokio::task::spawn_blocking(move || load_workspace(&model, &p2)).await??;
    logger.info(&line);
    let workspace = Arc::new(workspace);
    let core = Arc::new(Mutex::new(Core::default()));
    spawn_inputs(&mut node, &core)?;
    let estop = EStop::spawn(&mut node)?;
    spawn_loop(&mut node, Arc::clone(&core), kin, Arc::clone(&workspace), estop.clone())?;
    let ctx = Arc::new(Ctx {
        core,
        estop,
        workspace,
        clock: node.clock(),
        store: node.param_store(),
        logger: logger.clone(),
        shutdown: node.shutdown(),
    });
    let server = node.action_server::<MoveBase>("~/move_to")?;
    let check_ctx = Arc::clone(&ctx);
    tokio::spawn(epc_ros::action::serve::<MoveBase, _, _, _>(
        server,
        logger.clone(),
        node.shutdown(),
        move |goal| check_goal(&check_ctx, goal),
        move |goal, gctx| execute(Arc::clone(&ctx), goal, gctx),
    ));
    logger.info(&format!(
        "ready: {} (rate {} Hz, use_sim_time={}, odom frame {})",
        node.fully_qualified_name(),
        params.rate_hz,
        node.clock().is_sim(),
        params.odom_frame
    ));
    node.shutdown().wait().await;
    logger.info("shutting down");
    Ok(())
}
