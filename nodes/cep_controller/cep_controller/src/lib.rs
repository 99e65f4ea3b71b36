//! `cep_controller`: pulls a hooked door or drawer open with equilibrium point control (paper
//! sec. V; the algorithm is `cep_controller_core`), serving the `open_mechanism` action. At
//! `rate_hz` (10 Hz) on the node clock it moves the Cartesian equilibrium point in frame w
//! (eqs. (2), (5), (6)), solves IK for a joint equilibrium point (eqs. (3), (4)) and checks the
//! stop conditions (eqs. (7), (8)). Interfaces, parameters and behaviour:
//! `docs/nodes/cep_controller.md`.
//!
//! Safe states: every required stream (`/joint_states`, `ft/wrench`, `odom`) must have delivered
//! within `sensor_timeout_s` of the node clock, at goal start and at every tick; otherwise the CEP
//! holds and the goal ends with STOP_SENSOR_TIMEOUT. A refused message (the conversion rule of its
//! type) is reported and ages like a missing one. A ROS clock that stops for `clock_timeout_s` of
//! wall time ends the goal. A node heard at the pull's start that goes silent for
//! `node_timeout_s` ends it with STOP_FAULT naming the node ([`watch`]); so does the e-stop
//! (`e_stop`, `epc_ros::estop`), within a tick, and while it is engaged a new goal ends at once
//! with STOP_FAULT. Cancel: the CEP stops, the last JEP is published once more and held.
//! After a goal nothing more is published: the impedance node keeps the last JEP.

// Product code: no bare unwrap() (an error carries its context); tests may unwrap.
#![cfg_attr(not(test), warn(clippy::unwrap_used))]

mod approach;
pub mod params;
mod watch;

use std::sync::{Arc, Mutex};
use std::time::Duration;

use cep_controller_core::{CepController, CepError, Inputs, PullGoal, StopReason, TickOutput};
use epc_msgs::epc_msgs::action::{
    MoveBase, OpenMechanism, OpenMechanismFeedback, OpenMechanismGoal, OpenMechanismResult,
};
use epc_msgs::epc_msgs::msg::{
    BaseControllerState, CartesianEquilibriumPoint, JointEquilibriumPoint, MechanismKinematics, VisualOdometryStatus,
};
use epc_msgs::nav_msgs::msg::Odometry;
use epc_msgs::std_msgs::msg::Float64;
use epc_msgs::std_srvs::srv::{Trigger, TriggerRequest, TriggerResponse};
use epc_msgs::RosMessage;
use epc_ros::action::{GoalContext, GoalOutcome};
use epc_ros::estop::EStop;
use epc_ros::guard::InputGuard;
use epc_ros::log::Logger;
use epc_ros::params::ParamStore;
use epc_ros::workspace::load_workspace_report;
use epc_ros::{lock, qos, EpcNode, Rate, RosClock};
use futures::StreamExt;
use msg_conversions::time::header;
use msg_conversions::{
    hook_orientation, jep_msg, mechanism_estimate, mechanism_kinematics_msg, odom_from_base, pose_from_isometry,
    wrench_from_msg, ArmJoints, InputError,
};
use nalgebra::Isometry3;
use robot_model::workspace::{WorkspaceBoundary, WorkspaceParams, WorkspaceReport};
use robot_model::{frames, HookOrientation, MechanismEstimate, RobotModel, Wrench, WrenchWindow};

pub use params::Params;

/// The frame fixed to the floor: `odom` and `mechanism/kinematics` are in it, `cep` is published
/// in it.
pub const ODOM_FRAME: &str = "odom";

/// A receive time this far after `now` (s) is from before the ROS clock went back, not a sample
/// that arrived after the tick's time was taken.
pub(crate) const CLOCK_BACK_S: f64 = 1.0;

/// A sample with the node-clock time it arrived.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Received<T> {
    pub(crate) value: T,
    pub(crate) rx_ns: i64,
}

/// The latest accepted input of every stream.
#[derive(Default)]
pub(crate) struct Latest {
    pub(crate) joints: Option<Received<ArmJoints>>,
    wrench: Option<Received<Wrench>>,
    /// The recent `ft/wrench` samples (node-clock receive times) for the tick mean.
    wrench_window: WrenchWindow,
    pub(crate) odom: Option<Received<Isometry3<f64>>>,
    estimate: Option<MechanismEstimate>,
    /// The newest `tilt_laser/points` cloud (the approach's surface).
    pub(crate) cloud: Option<approach::CloudSample>,
    /// When the nodes a pull depends on were last heard ([`watch`]).
    heartbeats: watch::Heartbeats,
}

impl Latest {
    /// Inputs at `now_ns`, or what is missing or older than `timeout_s`; `wrench_mean_ft` is the
    /// mean of the samples received in the last `wrench_window_s` (`CepConfig::wrench_window_s`),
    /// or the newest one if none was.
    pub(crate) fn inputs(&self, now_ns: i64, timeout_s: f64, wrench_window_s: f64) -> Result<Inputs, String> {
        fn fresh<T: Copy>(name: &str, rx: Option<Received<T>>, now_ns: i64, timeout_s: f64) -> Result<T, String> {
            let r = rx.ok_or_else(|| format!("no {name} received"))?;
            let age = (now_ns - r.rx_ns) as f64 * 1e-9;
            // A sample that arrived after the tick's time has a small negative age; one from
            // before the clock went back (a restarted simulation), a large one.
            if age < -CLOCK_BACK_S {
                return Err(format!("{name}: nothing since the ROS clock went back (the simulation restarted?)"));
            }
            if age > timeout_s {
                return Err(format!("{name}: last sample {age:.2} s ago (> sensor_timeout_s = {timeout_s} s)"));
            }
            Ok(r.value)
        }
        let j = fresh("/joint_states", self.joints, now_ns, timeout_s)?;
        let w = fresh("ft/wrench", self.wrench, now_ns, timeout_s)?;
        let o = fresh("odom", self.odom, now_ns, timeout_s)?;
        Ok(Inputs {
            time_s: now_ns as f64 * 1e-9,
            q_arm: j.arm_rad,
            torso_m: j.torso_m,
            odom_from_base: o,
            wrench_ft: w,
            wrench_mean_ft: self.wrench_window.mean(now_ns, (wrench_window_s * 1e9) as i64).unwrap_or(w),
            estimate: self.estimate,
        })
    }
}

/// What a goal's task needs.
pub(crate) struct Ctx {
    pub(crate) latest: Arc<Mutex<Latest>>,
    pub(crate) jep_pub: ros2_client::Publisher<JointEquilibriumPoint>,
    pub(crate) cep_pub: ros2_client::Publisher<CartesianEquilibriumPoint>,
    reset: ros2_client::Client<TriggerRequest, TriggerResponse>,
    /// The approach's and the hooking's interfaces.
    approach: approach::ApproachIo,
    pub(crate) clock: RosClock,
    pub(crate) logger: Logger,
    store: Arc<ParamStore<Params>>,
    pub(crate) model: RobotModel,
    /// The arm's workspace map (`coordinate_with_base`), the same sweep the base controller loads.
    workspace: Option<WorkspaceReport>,
    /// The e-stop latch: a goal ends with STOP_FAULT within a tick; none starts while engaged.
    estop: EStop,
}

/// The workspace boundary of eq. (13) for a pull with `hook` starting at `inputs`: the slice of
/// the workspace map nearest the start hook tip's height in the torso frame (the CEP keeps that
/// height).
fn boundary_for(ctx: &Ctx, hook: HookOrientation, inputs: &Inputs) -> Result<Option<WorkspaceBoundary>, String> {
    let Some(report) = ctx.workspace.as_ref() else {
        return Ok(None);
    };
    let arm = ctx.model.chain(frames::TORSO, frames::HOOK_TIP).map_err(|e| e.to_string())?;
    let z = arm.fk(&inputs.q_arm).map_err(|e| e.to_string())?.translation.z;
    let slice = report
        .sweep(hook)
        .and_then(|s| s.slice_near(z))
        .ok_or_else(|| format!("no workspace slice for hook {hook} near z = {z:.3} m"))?;
    WorkspaceBoundary::new(slice).map(Some).map_err(|e| e.to_string())
}

/// Subscribes `topic`: each message through its conversion rule (`convert`), the accepted value
/// stored with `store` and the node-clock time it arrived.
fn spawn_input<M: RosMessage, T: Send + 'static>(
    node: &mut EpcNode<Params>,
    topic: &str,
    latest: Arc<Mutex<Latest>>,
    convert: impl Fn(&M) -> Result<T, InputError> + Send + 'static,
    store: impl Fn(&mut Latest, T, i64) + Send + 'static,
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
                store(&mut lock(&latest), value, clock.now_ns());
            }
        }
    });
    Ok(())
}

fn spawn_inputs(node: &mut EpcNode<Params>, latest: &Arc<Mutex<Latest>>) -> anyhow::Result<()> {
    spawn_input(node, "/joint_states", latest.clone(), ArmJoints::from_msg, |l, value, rx_ns| {
        l.joints = Some(Received { value, rx_ns })
    })?;
    spawn_input(node, "ft/wrench", latest.clone(), wrench_from_msg, |l, value, rx_ns: i64| {
        l.wrench = Some(Received { value, rx_ns });
        l.wrench_window.push(rx_ns, value);
    })?;
    spawn_input(
        node,
        "odom",
        latest.clone(),
        |m: &Odometry| odom_from_base(m, ODOM_FRAME, frames::BASE),
        |l, value, rx_ns| l.odom = Some(Received { value, rx_ns }),
    )?;
    spawn_input(
        node,
        "mechanism/kinematics",
        latest.clone(),
        |m: &MechanismKinematics| mechanism_estimate(m, ODOM_FRAME),
        |l, value, rx_ns| {
            l.estimate = Some(value);
            l.heartbeats.beat(watch::Producer::KinematicsEstimator, rx_ns);
        },
    )?;
    spawn_heartbeat::<JointEquilibriumPoint>(node, watch::Producer::ArmImpedance, latest)?;
    spawn_heartbeat::<BaseControllerState>(node, watch::Producer::BaseController, latest)?;
    spawn_heartbeat::<VisualOdometryStatus>(node, watch::Producer::VisualOdometry, latest)
}

/// Subscribes a producer's heartbeat topic ([`watch`]): any sample that arrives counts.
fn spawn_heartbeat<M: RosMessage>(
    node: &mut EpcNode<Params>,
    producer: watch::Producer,
    latest: &Arc<Mutex<Latest>>,
) -> anyhow::Result<()> {
    let sub = node.subscription::<M>(producer.topic(), qos::reliable())?;
    let (clock, latest) = (node.clock(), latest.clone());
    tokio::spawn(async move {
        let mut stream = Box::pin(sub.async_stream());
        while let Some(sample) = stream.next().await {
            if sample.is_ok() {
                lock(&latest).heartbeats.beat(producer, clock.now_ns());
            }
        }
    });
    Ok(())
}

/// Goal-level check: a malformed goal is rejected (with the reason in the log).
pub fn check_goal(goal: &OpenMechanismGoal) -> Result<(), String> {
    hook_orientation(goal).map_err(|e| e.to_string())?;
    for (name, v) in [("goal_angle", goal.goal_angle), ("goal_distance", goal.goal_distance)] {
        if !(v.is_finite() && v >= 0.0) {
            return Err(format!("{name} = {v}: must be finite and >= 0 (0 = no goal)"));
        }
    }
    Ok(())
}

fn result(stop_reason: u8, message: String, success: bool, out: Option<&TickOutput>) -> OpenMechanismResult {
    let estimate = out.and_then(|o| o.estimate).unwrap_or_else(|| MechanismEstimate::unknown(0));
    OpenMechanismResult {
        success,
        stop_reason,
        message,
        final_opening: out.map_or(0.0, |o| o.opening),
        final_kinematics: mechanism_kinematics_msg(&estimate, ODOM_FRAME),
    }
}

fn aborted(stop_reason: u8, message: String, logger: &Logger) -> GoalOutcome<OpenMechanismResult> {
    logger.warn(&format!("open_mechanism: {message}"));
    GoalOutcome::Aborted(result(stop_reason, message, false, None))
}

async fn publish(ctx: &Ctx, out: &TickOutput) {
    let stamp_ns = (out.time_s * 1e9) as i64;
    if let Err(e) = ctx.jep_pub.async_publish(jep_msg(stamp_ns, &out.jep)).await {
        ctx.logger.warn_throttled("jep_pub", &format!("cannot publish arm/jep: {e:?}"));
    }
    let cep = CartesianEquilibriumPoint {
        header: header(stamp_ns, ODOM_FRAME),
        pose: pose_from_isometry(&out.cep_odom),
        mode: out.mode.as_u8(),
    };
    if let Err(e) = ctx.cep_pub.async_publish(cep).await {
        ctx.logger.warn_throttled("cep_pub", &format!("cannot publish cep: {e:?}"));
    }
}

/// Clears the estimator's track for the new goal. An estimator that keeps the previous goal's
/// track would fit both mechanisms into one circle, so a failed reset ends the goal (Err).
async fn call_reset(ctx: &Ctx, timeout_s: f64) -> Result<(), String> {
    let call = ctx.reset.async_call_service(TriggerRequest::default());
    match tokio::time::timeout(Duration::from_secs_f64(timeout_s), call).await {
        Ok(Ok(r)) if r.success => {
            ctx.logger.info(&format!("kinematics_estimator/reset: {}", r.message));
            Ok(())
        }
        Ok(Ok(r)) => Err(format!("kinematics_estimator/reset refused: {}", r.message)),
        Ok(Err(e)) => Err(format!("kinematics_estimator/reset failed: {e:?}")),
        Err(_) => Err(format!(
            "kinematics_estimator/reset did not answer within {timeout_s} s (is kinematics_estimator running?)"
        )),
    }
}

/// Fresh inputs to start from, waiting up to `sensor_timeout_s` of wall time for them.
async fn start_inputs(ctx: &Ctx, params: &Params) -> Result<Inputs, String> {
    let wait_until = tokio::time::Instant::now() + Duration::from_secs_f64(params.sensor_timeout_s);
    loop {
        let ready = lock(&ctx.latest).inputs(ctx.clock.now_ns(), params.sensor_timeout_s, params.cep.wrench_window_s);
        match ready {
            Ok(i) => return Ok(i),
            Err(e) if tokio::time::Instant::now() >= wait_until => return Err(e),
            Err(_) => tokio::time::sleep(Duration::from_millis(20)).await,
        }
    }
}

/// A failure of the approach or the hooking as the goal's end (a cancel as Canceled; any failure
/// while the e-stop is engaged as STOP_FAULT).
fn approach_outcome(
    (reason, message): approach::Failure,
    estop: &EStop,
    logger: &Logger,
) -> GoalOutcome<OpenMechanismResult> {
    if let Some(why) = estop.engaged() {
        return aborted(OpenMechanismResult::STOP_FAULT, format!("{why} ({message})"), logger);
    }
    if reason == OpenMechanismResult::STOP_CANCELED {
        logger.info(&format!("open_mechanism: {message}"));
        return GoalOutcome::Canceled(result(reason, message, false, None));
    }
    aborted(reason, message, logger)
}

/// The goal's start: with `start_hooked = false` the approach and the hooking first
/// ([`approach`]); then the estimator reset, fresh inputs, the controller started (frame w,
/// first JEP, seed table). A goal that cannot start ends here with its stop reason.
async fn begin(
    ctx: &Ctx,
    goal: &OpenMechanismGoal,
    params: &Params,
    gctx: &mut GoalContext<OpenMechanismFeedback>,
) -> Result<(CepController, Inputs, Vec<watch::Producer>), GoalOutcome<OpenMechanismResult>> {
    let logger = &ctx.logger;
    let hook =
        hook_orientation(goal).map_err(|e| aborted(OpenMechanismResult::STOP_INVALID_GOAL, e.to_string(), logger))?;
    if !goal.start_hooked {
        let inputs = start_inputs(ctx, params)
            .await
            .map_err(|e| aborted(OpenMechanismResult::STOP_SENSOR_TIMEOUT, format!("cannot start: {e}"), logger))?;
        logger.info(&format!("open_mechanism: approach and hooking (hook {hook})"));
        approach::approach_and_hook(ctx, &ctx.approach, goal, hook, params, gctx, &inputs)
            .await
            .map_err(|f| approach_outcome(f, &ctx.estop, logger))?;
    }
    if let Err(e) = call_reset(ctx, params.reset_timeout_s).await {
        return Err(aborted(OpenMechanismResult::STOP_FAULT, format!("cannot start: {e}"), logger));
    }
    lock(&ctx.latest).estimate = None;
    let inputs = start_inputs(ctx, params)
        .await
        .map_err(|e| aborted(OpenMechanismResult::STOP_SENSOR_TIMEOUT, format!("cannot start: {e}"), logger))?;
    let mut ctl = CepController::new(&ctx.model, params.cep.clone())
        .map_err(|e| aborted(OpenMechanismResult::STOP_FAULT, format!("controller: {e}"), logger))?;
    let pull = PullGoal { hook, goal_angle_rad: goal.goal_angle, goal_distance_m: goal.goal_distance };
    let boundary = boundary_for(ctx, hook, &inputs)
        .map_err(|e| aborted(OpenMechanismResult::STOP_FAULT, format!("cannot start: {e}"), logger))?;
    if let Err(e) = ctl.start_coordinated(pull, &inputs, boundary) {
        let reason = match e {
            CepError::InvalidGoal { .. } | CepError::BadStartPose { .. } => OpenMechanismResult::STOP_INVALID_GOAL,
            CepError::NonFiniteInput { .. } => OpenMechanismResult::STOP_SENSOR_TIMEOUT,
            _ => OpenMechanismResult::STOP_FAULT,
        };
        return Err(aborted(reason, format!("cannot start: {e}"), logger));
    }
    let watched = lock(&ctx.latest).heartbeats.alive(ctx.clock.now_ns(), params.node_timeout_s);
    logger.info(&format!(
        "open_mechanism: pulling (hook {hook}, goal {:.3} rad / {:.3} m); {}",
        goal.goal_angle,
        goal.goal_distance,
        watch::describe(&watched)
    ));
    Ok((ctl, inputs, watched))
}

/// How a pull's stop becomes the action's end.
fn finish(ctl: &CepController, out: &TickOutput, logger: &Logger) -> Option<GoalOutcome<OpenMechanismResult>> {
    let stop = out.stop.clone()?;
    let success = ctl.opened_enough();
    let r = result(stop.reason.as_u8(), stop.message.clone(), success, Some(out));
    logger.info(&format!(
        "open_mechanism: stopped ({:?}): {}; opening {:.3}, success {success}",
        stop.reason, stop.message, out.opening
    ));
    Some(match stop.reason {
        StopReason::Canceled => GoalOutcome::Canceled(r),
        _ if success => GoalOutcome::Succeeded(r),
        _ => GoalOutcome::Aborted(r),
    })
}

async fn execute(
    ctx: Arc<Ctx>,
    goal: OpenMechanismGoal,
    mut gctx: GoalContext<OpenMechanismFeedback>,
) -> GoalOutcome<OpenMechanismResult> {
    if let Some(why) = ctx.estop.engaged() {
        return aborted(OpenMechanismResult::STOP_FAULT, format!("not started: {why}"), &ctx.logger);
    }
    let params = ctx.store.snapshot();
    let (mut ctl, mut last_inputs, watched) = match begin(&ctx, &goal, &params, &mut gctx).await {
        Ok(started) => started,
        Err(outcome) => return outcome,
    };
    let mut rate = Rate::hz(ctx.clock.clone(), params.rate_hz);
    // The ROS clock must advance: under use_sim_time a stopped /clock (the simulator died)
    // would otherwise never tick again and the goal would hang.
    let clock_timeout = Duration::from_secs_f64(params.clock_timeout_s);
    loop {
        let now_ns = tokio::select! {
            t = rate.tick() => t.now_ns,
            _ = gctx.cancelled(), if ctl.stop().is_none() => {
                ctl.cancel();
                ctx.clock.now_ns()
            }
            _ = tokio::time::sleep(clock_timeout) => {
                ctl.halt(
                    StopReason::SensorTimeout,
                    format!("the ROS clock did not reach the next tick within {:.1} s of wall time (/clock stopped?)", params.clock_timeout_s),
                );
                ctx.clock.now_ns().max((last_inputs.time_s * 1e9) as i64)
            }
        };
        if gctx.is_cancel_requested() {
            ctl.cancel();
        }
        let last_ns = (last_inputs.time_s * 1e9) as i64;
        // A clock that went back keeps the last inputs (and their time) for the stopping tick.
        let went_back = now_ns < last_ns;
        if went_back {
            ctl.halt(
                StopReason::Fault,
                format!(
                    "the ROS clock went back from {:.3} s to {:.3} s (the simulation restarted?)",
                    last_ns as f64 * 1e-9,
                    now_ns as f64 * 1e-9
                ),
            );
        }
        let (silent, ready) = {
            let l = lock(&ctx.latest);
            let silent = l.heartbeats.silent(&watched, now_ns, params.node_timeout_s);
            (silent, l.inputs(now_ns, params.sensor_timeout_s, params.cep.wrench_window_s))
        };
        if let Some(why) = ctx.estop.engaged() {
            ctl.halt(StopReason::Fault, why);
        }
        if let Some(why) = silent {
            ctl.halt(StopReason::Fault, why);
        }
        match ready {
            _ if went_back => {}
            Ok(inputs) => last_inputs = inputs,
            Err(e) => {
                ctl.halt(StopReason::SensorTimeout, e);
                last_inputs.time_s = now_ns as f64 * 1e-9;
            }
        }
        let out = match ctl.tick(&last_inputs) {
            Ok(o) => o,
            Err(e) => return aborted(OpenMechanismResult::STOP_FAULT, format!("controller: {e}"), &ctx.logger),
        };
        publish(&ctx, &out).await;
        let estimate = out.estimate.unwrap_or_else(|| MechanismEstimate::unknown(0));
        gctx.feedback(OpenMechanismFeedback {
            phase: OpenMechanismFeedback::PHASE_PULL,
            opening: out.opening,
            force_magnitude: out.force_magnitude_n,
            force_threshold: out.force_threshold_n,
            estimate: mechanism_kinematics_msg(&estimate, ODOM_FRAME),
        });
        if let Some(outcome) = finish(&ctl, &out, &ctx.logger) {
            return outcome;
        }
    }
}

/// Runs the node until SIGINT or SIGTERM.
pub async fn run() -> anyhow::Result<()> {
    let mut node = EpcNode::<Params>::from_env("cep_controller")?;
    let logger = node.logger();
    let model = RobotModel::epc_robot()?;
    // Fail at start, not at the first goal, if the model or the parameters do not fit.
    CepController::new(&model, node.params().cep.clone())?;
    let p = node.params().clone();
    let workspace = if p.coordinate_with_base {
        let m = model.clone();
        let (report, line) = tokio::task::spawn_blocking(move || {
            load_workspace_report(&m, &WorkspaceParams::default(), &p.workspace_cache_dir, p.workspace_threads)
        })
        .await??;
        logger.info(&format!("coordinate_with_base: eq. (13) against the {line}"));
        Some(report)
    } else {
        None
    };
    let latest = Arc::new(Mutex::new(Latest::default()));
    spawn_inputs(&mut node, &latest)?;
    let estop = EStop::spawn(&mut node)?;
    approach::spawn_cloud(&mut node, latest.clone())?;
    let approach = approach::ApproachIo {
        move_to: node.action_client::<MoveBase>("base_controller/move_to")?,
        tare: node.service_client::<Trigger>("mock_hardware/tare_ft")?,
        torso_pub: node.publisher::<Float64>("torso/command", qos::reliable())?,
    };
    let ctx = Arc::new(Ctx {
        latest,
        jep_pub: node.publisher::<JointEquilibriumPoint>("arm/jep", qos::reliable())?,
        cep_pub: node.publisher::<CartesianEquilibriumPoint>("cep", qos::reliable())?,
        reset: node.service_client::<Trigger>("kinematics_estimator/reset")?,
        approach,
        clock: node.clock(),
        logger: logger.clone(),
        store: node.param_store(),
        model,
        workspace,
        estop,
    });
    let server = node.action_server::<OpenMechanism>("open_mechanism")?;
    tokio::spawn(epc_ros::action::serve::<OpenMechanism, _, _, _>(
        server,
        logger.clone(),
        node.shutdown(),
        check_goal,
        move |goal, gctx| execute(Arc::clone(&ctx), goal, gctx),
    ));
    logger.info(&format!(
        "ready: {} (rate {} Hz, use_sim_time={})",
        node.fully_qualified_name(),
        node.params().rate_hz,
        node.clock().is_sim()
    ));
    node.shutdown().wait().await;
    logger.info("shutting down");
    Ok(())
}
