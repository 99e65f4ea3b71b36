//! `cep_controller`: pulls a hooked door or drawer open with equilibrium point control (paper
//! sec. V; the algorithm is `cep_controller_core`), serving the `open_mechanism` action. At `rate_hz`
//! (10 Hz) on the node clock it moves the Cartesian equilibrium point in frame w, solves IK for
//! a joint equilibrium point, and checks the stop conditions.
//!
//! | interface | name | type | QoS / rate | |
//! |---|---|---|---|---|
//! | sub | `/joint_states` | sensor_msgs/JointState | reliable | arm_j0..arm_j6 + torso_lift_joint, measured |
//! | sub | `ft/wrench` | geometry_msgs/WrenchStamped | reliable | frame `ft_sensor_link`, force on the hook |
//! | sub | `odom` | nav_msgs/Odometry | reliable | `odom` -> `base_link` |
//! | sub | `mechanism/kinematics` | epc_msgs/MechanismKinematics | reliable | frame `odom` |
//! | pub | `arm/jep` | epc_msgs/JointEquilibriumPoint | reliable, `rate_hz` during a goal | nothing between goals |
//! | pub | `cep` | epc_msgs/CartesianEquilibriumPoint | reliable, `rate_hz` during a goal | frame `odom` |
//! | client | `kinematics_estimator/reset` | std_srvs/Trigger | at goal start | refused or no answer within `reset_timeout_s`: the goal ends with STOP_FAULT |
//! | action | `open_mechanism` | epc_msgs/action/OpenMechanism | feedback every tick | one goal at a time |
//!
//! Goals: only `start_hooked = true` is served (otherwise the result is STOP_INVALID_GOAL: the
//! approach and hooking come with roadmap step 5); a non-finite or negative goal angle or
//! distance, or an unknown hook orientation, is rejected. Parameters are read at goal start (a
//! change applies to the next goal). Each required stream (`/joint_states`, `ft/wrench`,
//! `odom`) must have delivered within `sensor_timeout_s` of the node clock, at goal start and at
//! every tick; otherwise the CEP holds and the goal ends with STOP_SENSOR_TIMEOUT. Inputs with
//! non-finite fields are rejected at the edge (and so age like a missing stream). Cancel: the CEP
//! stops, the last JEP is published once more and held, the result says STOP_CANCELED. After a
//! goal nothing more is published: the arm impedance node keeps the last JEP.

mod convert;

use std::sync::{Arc, Mutex};
use std::time::Duration;

use cep_controller_core::{
    CepConfig, CepController, CepError, HookOrientation, Inputs, PullGoal, StopReason, TickOutput, Wrench,
};
use epc_msgs::epc_msgs::action::{OpenMechanism, OpenMechanismFeedback, OpenMechanismGoal, OpenMechanismResult};
use epc_msgs::epc_msgs::msg::{CartesianEquilibriumPoint, JointEquilibriumPoint, MechanismKinematics};
use epc_msgs::geometry_msgs::msg::WrenchStamped;
use epc_msgs::nav_msgs::msg::Odometry;
use epc_msgs::sensor_msgs::msg::JointState;
use epc_msgs::std_msgs::msg::Header;
use epc_msgs::std_srvs::srv::{Trigger, TriggerRequest};
use epc_msgs::RosMessage;
use epc_ros::action::{GoalContext, GoalOutcome};
use epc_ros::guard::{InputError, InputGuard};
use epc_ros::log::Logger;
use epc_ros::params::ParamStore;
use epc_ros::{qos, EpcNode, NodeParams, ParamSpec, ParamValues, Rate, RosClock};
use futures::StreamExt;
use nalgebra::Isometry3;
use robot_model::{frames, RobotModel};

#[derive(Debug, Clone)]
struct Params {
    /// The controller's constants (paper defaults), built from the parameters below.
    cep: CepConfig,
    /// [Hz] Control rate on the node clock. Default 10.
    rate_hz: f64,
    /// [s] A required stream older than this (node clock) ends the goal. Default 0.5.
    sensor_timeout_s: f64,
    /// [s] Wait for `kinematics_estimator/reset` at goal start (wall clock). Default 1.
    reset_timeout_s: f64,
    /// [s] Wall time without a control tick (the ROS clock stopped) that ends a goal. Default 5.
    clock_timeout_s: f64,
}

impl NodeParams for Params {
    fn declare() -> Vec<ParamSpec> {
        let d = CepConfig::default();
        vec![
            ParamSpec::double("rate_hz", 10.0, "Hz", "CEP update rate on the node clock (paper: 10 Hz).").range(1.0, 100.0),
            ParamSpec::double("sensor_timeout_s", d.sensor_timeout_s, "s", "A required stream (/joint_states, ft/wrench, odom) older than this ends the goal with STOP_SENSOR_TIMEOUT.").range(0.05, 10.0),
            ParamSpec::double("reset_timeout_s", 1.0, "s", "Wait this long for kinematics_estimator/reset at goal start; no answer ends the goal with STOP_FAULT.").range(0.0, 10.0),
            ParamSpec::double("clock_timeout_s", 5.0, "s", "Wall time without a control tick (the ROS clock stopped, e.g. /clock) that ends a goal with STOP_SENSOR_TIMEOUT.").range(0.5, 600.0),
            ParamSpec::double("step_m", d.step_m, "m", "Eq. (5): CEP step along v_tan per tick.").range(0.001, 0.05),
            ParamSpec::double("radial_force_target_n", d.radial_force_target_n, "N", "Eq. (6): radial force kept on the handle.").range(0.0, 40.0),
            ParamSpec::double("radial_gain_push_m_per_n", d.radial_gain_push_m_per_n, "m/N", "Eq. (6) gain when F_rad exceeds the target (paper 0.1 cm/N).").range(1e-5, 0.01),
            ParamSpec::double("radial_gain_slack_m_per_n", d.radial_gain_slack_m_per_n, "m/N", "Eq. (6) gain when F_rad is below the target (released code 0.2 cm/N).").range(1e-5, 0.01),
            ParamSpec::double("max_radial_step_m", d.max_radial_step_m, "m", "Cap on |h| of eq. (6) per tick (not in the paper).").range(0.001, 0.1),
            ParamSpec::double("max_force_n", d.max_force_n, "N", "Eq. (7): force threshold before t_mv and its upper bound after.").range(1.0, 300.0),
            ParamSpec::double("force_margin_n", d.force_margin_n, "N", "Eq. (7): threshold margin over |F(t_mv)|.").range(0.0, 300.0),
            ParamSpec::double("moved_distance_m", d.moved_distance_m, "m", "Eq. (8): hook-tip travel that defines t_mv.").range(0.005, 1.0),
            ParamSpec::double("slip_force_n", d.slip_force_n, "N", "|F| below this for slip_duration_s: the hook slipped.").range(0.0, 50.0),
            ParamSpec::double("slip_duration_s", d.slip_duration_s, "s", "How long |F| must stay below slip_force_n.").range(0.05, 30.0),
            ParamSpec::integer("ik_fail_limit", d.ik_fail_limit as i64, "ticks", "Consecutive ticks without a JEP for the CEP: it left the workspace.").range(1.0, 100.0),
            ParamSpec::integer("min_estimate_points", d.min_estimate_points as i64, "points", "A rotary/prismatic estimate is used once fitted to this many points.").range(3.0, 100000.0),
            ParamSpec::double("max_hook_yaw_rad", d.max_hook_yaw_rad, "rad", "Largest turn of the hook about z_w to follow the task frame.").range(0.0, std::f64::consts::PI),
            ParamSpec::double("max_hook_yaw_step_rad", d.max_hook_yaw_step_rad, "rad", "Largest change of that turn per tick.").range(0.001, 0.5),
            ParamSpec::double("max_jep_step_rad", d.max_jep_step_rad, "rad", "Largest change of any joint between JEPs (refuses IK branch jumps).").range(0.01, 1.0),
            ParamSpec::double("success_angle_rad", d.success_angle_rad, "rad", "Without an angle goal, a rotary mechanism past this is a success (paper: 60 deg).").range(0.01, 3.2),
            ParamSpec::double("success_distance_m", d.success_distance_m, "m", "Without a distance goal, a prismatic mechanism past this is a success (paper: 0.30 m).").range(0.01, 2.0),
        ]
    }

    fn from_values(v: &ParamValues) -> Result<Self, String> {
        let rate_hz = v.f64("rate_hz")?;
        let sensor_timeout_s = v.f64("sensor_timeout_s")?;
        let cep = CepConfig {
            step_m: v.f64("step_m")?,
            radial_force_target_n: v.f64("radial_force_target_n")?,
            radial_gain_push_m_per_n: v.f64("radial_gain_push_m_per_n")?,
            radial_gain_slack_m_per_n: v.f64("radial_gain_slack_m_per_n")?,
            max_radial_step_m: v.f64("max_radial_step_m")?,
            max_force_n: v.f64("max_force_n")?,
            force_margin_n: v.f64("force_margin_n")?,
            moved_distance_m: v.f64("moved_distance_m")?,
            slip_force_n: v.f64("slip_force_n")?,
            slip_duration_s: v.f64("slip_duration_s")?,
            ik_fail_limit: v.i64("ik_fail_limit")? as u32,
            sensor_timeout_s,
            tick_period_s: 1.0 / rate_hz,
            min_estimate_points: v.i64("min_estimate_points")? as u32,
            max_hook_yaw_rad: v.f64("max_hook_yaw_rad")?,
            max_hook_yaw_step_rad: v.f64("max_hook_yaw_step_rad")?,
            max_jep_step_rad: v.f64("max_jep_step_rad")?,
            success_angle_rad: v.f64("success_angle_rad")?,
            success_distance_m: v.f64("success_distance_m")?,
            ..CepConfig::default()
        };
        cep.validate().map_err(|e| e.to_string())?;
        Ok(Self {
            cep,
            rate_hz,
            sensor_timeout_s,
            reset_timeout_s: v.f64("reset_timeout_s")?,
            clock_timeout_s: v.f64("clock_timeout_s")?,
        })
    }
}

/// A sample with the node-clock time it arrived.
#[derive(Debug, Clone, Copy)]
struct Received<T> {
    value: T,
    rx_ns: i64,
}

/// The latest input of every stream.
#[derive(Default)]
struct Latest {
    joints: Option<Received<([f64; 7], f64)>>,
    wrench: Option<Received<Wrench>>,
    odom: Option<Received<Isometry3<f64>>>,
    estimate: Option<cep_controller_core::MechanismEstimate>,
}

impl Latest {
    /// Inputs at `now_ns`, or what is missing or older than `timeout_s`.
    fn inputs(&self, now_ns: i64, timeout_s: f64) -> Result<Inputs, String> {
        let age = |rx_ns: i64| (now_ns - rx_ns) as f64 * 1e-9;
        let fresh = |name: &str, rx: Option<i64>| match rx {
            None => Err(format!("no {name} received")),
            Some(t) if age(t) > timeout_s => {
                Err(format!("{name}: last sample {:.2} s ago (> sensor_timeout_s = {timeout_s} s)", age(t)))
            }
            Some(_) => Ok(()),
        };
        fresh("/joint_states", self.joints.map(|r| r.rx_ns))?;
        fresh("ft/wrench", self.wrench.map(|r| r.rx_ns))?;
        fresh("odom", self.odom.map(|r| r.rx_ns))?;
        let (Some(j), Some(w), Some(o)) = (self.joints, self.wrench, self.odom) else {
            return Err("inputs missing".into());
        };
        Ok(Inputs {
            time_s: now_ns as f64 * 1e-9,
            q_arm: j.value.0,
            torso_m: j.value.1,
            odom_from_base: o.value,
            wrench_ft: w.value,
            estimate: self.estimate,
        })
    }
}

/// What a goal's task needs.
struct Ctx {
    latest: Arc<Mutex<Latest>>,
    jep_pub: ros2_client::Publisher<JointEquilibriumPoint>,
    cep_pub: ros2_client::Publisher<CartesianEquilibriumPoint>,
    reset: ros2_client::Client<TriggerRequest, epc_msgs::std_srvs::srv::TriggerResponse>,
    clock: RosClock,
    logger: Logger,
    store: Arc<ParamStore<Params>>,
    model: RobotModel,
}

fn lock(m: &Mutex<Latest>) -> std::sync::MutexGuard<'_, Latest> {
    m.lock().unwrap_or_else(|e| e.into_inner())
}

/// Subscribe `topic` and store each accepted sample (after the non-finite guard) with `store`.
fn spawn_input<M: RosMessage>(
    node: &mut EpcNode<Params>,
    topic: &str,
    latest: Arc<Mutex<Latest>>,
    convert: impl Fn(&M, &mut Latest, i64) -> Result<(), String> + Send + 'static,
) -> anyhow::Result<()> {
    let sub = node.subscription::<M>(topic, qos::reliable())?;
    let name = node.resolve(topic)?.to_string();
    let clock = node.clock();
    let logger = node.logger();
    tokio::spawn(async move {
        let mut guard = InputGuard::new(&name);
        let mut stream = Box::pin(sub.async_stream());
        while let Some(sample) = stream.next().await {
            let Ok((msg, _)) = sample else {
                logger.warn_throttled(&name, &format!("{name}: cannot read sample"));
                continue;
            };
            let now = clock.now_ns();
            let _ = guard.check(
                &msg,
                |m| {
                    convert(m, &mut lock(&latest), now)
                        .map_err(|reason| InputError::Malformed { topic: name.clone(), reason })
                },
                |t| logger.warn(t),
            );
        }
    });
    Ok(())
}

fn hook_of(goal: &OpenMechanismGoal) -> Option<HookOrientation> {
    match goal.hook_orientation {
        OpenMechanismGoal::HOOK_UP => Some(HookOrientation::Up),
        OpenMechanismGoal::HOOK_LEFT => Some(HookOrientation::Left),
        _ => None,
    }
}

/// Goal-level check: malformed goals are rejected (with the reason in the log).
fn check_goal(goal: &OpenMechanismGoal) -> Result<(), String> {
    if hook_of(goal).is_none() {
        return Err(format!("hook_orientation = {} is neither HOOK_UP (0) nor HOOK_LEFT (1)", goal.hook_orientation));
    }
    for (name, v) in [("goal_angle", goal.goal_angle), ("goal_distance", goal.goal_distance)] {
        if !(v.is_finite() && v >= 0.0) {
            return Err(format!("{name} = {v}: must be finite and >= 0 (0 = no goal)"));
        }
    }
    Ok(())
}

fn result(stop_reason: u8, message: String, success: bool, out: Option<&TickOutput>) -> OpenMechanismResult {
    OpenMechanismResult {
        success,
        stop_reason,
        message,
        final_opening: out.map_or(0.0, |o| o.opening),
        final_kinematics: convert::estimate_to_msg(out.and_then(|o| o.estimate.as_ref())),
    }
}

fn aborted(stop_reason: u8, message: String, logger: &Logger) -> GoalOutcome<OpenMechanismResult> {
    logger.warn(&format!("open_mechanism: {message}"));
    GoalOutcome::Aborted(result(stop_reason, message, false, None))
}

async fn publish(ctx: &Ctx, out: &TickOutput) {
    let stamp = epc_ros::clock::ns_to_time((out.time_s * 1e9) as i64);
    let jep = JointEquilibriumPoint {
        header: Header { stamp: stamp.clone(), frame_id: String::new() },
        name: frames::ARM_JOINTS.iter().map(|s| s.to_string()).collect(),
        position: out.jep.to_vec(),
        stiffness_scale: vec![],
    };
    if let Err(e) = ctx.jep_pub.async_publish(jep).await {
        ctx.logger.warn_throttled("jep_pub", &format!("cannot publish arm/jep: {e:?}"));
    }
    let cep = CartesianEquilibriumPoint {
        header: Header { stamp, frame_id: convert::ODOM_FRAME.into() },
        pose: convert::pose_from_isometry(&out.cep_odom),
        mode: out.mode.as_u8(),
    };
    if let Err(e) = ctx.cep_pub.async_publish(cep).await {
        ctx.logger.warn_throttled("cep_pub", &format!("cannot publish cep: {e:?}"));
    }
}

/// Clears the estimator's track for the new goal. An estimator that keeps the previous goal's
/// track would fit both mechanisms into one circle, so a failed reset ends the goal (Err).
fn last_inputs_ns(inputs: &Inputs) -> i64 {
    (inputs.time_s * 1e9) as i64
}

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

async fn execute(
    ctx: Arc<Ctx>,
    goal: OpenMechanismGoal,
    mut gctx: GoalContext<OpenMechanismFeedback>,
) -> GoalOutcome<OpenMechanismResult> {
    let params = ctx.store.snapshot();
    let logger = &ctx.logger;
    if !goal.start_hooked {
        return aborted(
            OpenMechanismResult::STOP_INVALID_GOAL,
            "start_hooked = false: this node only pulls a mechanism that is already hooked (approach and hooking come with roadmap step 5)".into(),
            logger,
        );
    }
    let Some(hook) = hook_of(&goal) else {
        return aborted(
            OpenMechanismResult::STOP_INVALID_GOAL,
            format!("unknown hook_orientation {}", goal.hook_orientation),
            logger,
        );
    };
    if let Err(e) = call_reset(&ctx, params.reset_timeout_s).await {
        return aborted(OpenMechanismResult::STOP_FAULT, format!("cannot start: {e}"), logger);
    }
    lock(&ctx.latest).estimate = None;

    // Fresh inputs to start from (wait up to sensor_timeout_s of wall time for them).
    let wait_until = tokio::time::Instant::now() + Duration::from_secs_f64(params.sensor_timeout_s);
    let inputs = loop {
        let ready = lock(&ctx.latest).inputs(ctx.clock.now_ns(), params.sensor_timeout_s);
        match ready {
            Ok(i) => break i,
            Err(e) if tokio::time::Instant::now() >= wait_until => {
                return aborted(OpenMechanismResult::STOP_SENSOR_TIMEOUT, format!("cannot start: {e}"), logger);
            }
            Err(_) => tokio::time::sleep(Duration::from_millis(20)).await,
        }
    };
    let mut ctl = match CepController::new(&ctx.model, params.cep.clone()) {
        Ok(c) => c,
        Err(e) => return aborted(OpenMechanismResult::STOP_FAULT, format!("controller: {e}"), logger),
    };
    let pull = PullGoal { hook, goal_angle_rad: goal.goal_angle, goal_distance_m: goal.goal_distance };
    if let Err(e) = ctl.start(pull, &inputs) {
        let reason = match e {
            CepError::InvalidGoal { .. } | CepError::BadStartPose { .. } => OpenMechanismResult::STOP_INVALID_GOAL,
            CepError::NonFiniteInput { .. } => OpenMechanismResult::STOP_SENSOR_TIMEOUT,
            _ => OpenMechanismResult::STOP_FAULT,
        };
        return aborted(reason, format!("cannot start: {e}"), logger);
    }
    logger.info(&format!(
        "open_mechanism: pulling (hook {hook}, goal {:.3} rad / {:.3} m)",
        goal.goal_angle, goal.goal_distance
    ));

    let mut rate = Rate::hz(ctx.clock.clone(), params.rate_hz);
    let mut last_inputs = inputs;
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
                ctx.clock.now_ns().max(last_inputs_ns(&last_inputs))
            }
        };
        if gctx.is_cancel_requested() {
            ctl.cancel();
        }
        let ready = lock(&ctx.latest).inputs(now_ns, params.sensor_timeout_s);
        let inputs = match ready {
            Ok(i) => i,
            Err(e) => {
                ctl.halt(StopReason::SensorTimeout, e);
                Inputs { time_s: now_ns as f64 * 1e-9, ..last_inputs }
            }
        };
        last_inputs = inputs;
        let out = match ctl.tick(&inputs) {
            Ok(o) => o,
            Err(e) => return aborted(OpenMechanismResult::STOP_FAULT, format!("controller: {e}"), logger),
        };
        publish(&ctx, &out).await;
        gctx.feedback(OpenMechanismFeedback {
            phase: OpenMechanismFeedback::PHASE_PULL,
            opening: out.opening,
            force_magnitude: out.force_magnitude_n,
            force_threshold: out.force_threshold_n,
            estimate: convert::estimate_to_msg(out.estimate.as_ref()),
        });
        if let Some(stop) = out.stop.clone() {
            let success = ctl.opened_enough();
            let r = result(stop.reason.as_u8(), stop.message.clone(), success, Some(&out));
            logger.info(&format!(
                "open_mechanism: stopped ({:?}): {}; opening {:.3}, success {success}",
                stop.reason, stop.message, out.opening
            ));
            return match stop.reason {
                StopReason::Canceled => GoalOutcome::Canceled(r),
                _ if success => GoalOutcome::Succeeded(r),
                _ => GoalOutcome::Aborted(r),
            };
        }
    }
}

async fn run() -> anyhow::Result<()> {
    let mut node = EpcNode::<Params>::from_env("cep_controller")?;
    let logger = node.logger();
    let model = RobotModel::epc_robot()?;
    // Fail at start, not at the first goal, if the model or the parameters do not fit.
    CepController::new(&model, node.params().cep.clone())?;
    let latest = Arc::new(Mutex::new(Latest::default()));

    spawn_input::<JointState>(&mut node, "/joint_states", latest.clone(), |m, l, now| {
        let value = convert::arm_from_joint_state(m)?;
        l.joints = Some(Received { value, rx_ns: now });
        Ok(())
    })?;
    spawn_input::<WrenchStamped>(&mut node, "ft/wrench", latest.clone(), |m, l, now| {
        let value = convert::wrench_from_msg(&m.header.frame_id, &m.wrench)?;
        l.wrench = Some(Received { value, rx_ns: now });
        Ok(())
    })?;
    spawn_input::<Odometry>(&mut node, "odom", latest.clone(), |m, l, now| {
        let value = convert::base_from_odometry(m)?;
        l.odom = Some(Received { value, rx_ns: now });
        Ok(())
    })?;
    spawn_input::<MechanismKinematics>(&mut node, "mechanism/kinematics", latest.clone(), |m, l, _| {
        l.estimate = Some(convert::estimate_from_msg(m)?);
        Ok(())
    })?;

    let ctx = Arc::new(Ctx {
        latest,
        jep_pub: node.publisher::<JointEquilibriumPoint>("arm/jep", qos::reliable())?,
        cep_pub: node.publisher::<CartesianEquilibriumPoint>("cep", qos::reliable())?,
        reset: node.service_client::<Trigger>("kinematics_estimator/reset")?,
        clock: node.clock(),
        logger: logger.clone(),
        store: node.param_store(),
        model,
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

fn main() -> std::process::ExitCode {
    epc_ros::node::run(run)
}
