//! The approach and the hooking of an `open_mechanism` goal with `start_hooked = false` (paper
//! sec. III, VIII-C), before the pull. The same steps as `composition::autonomy` runs in one
//! process, here over DDS:
//!
//! 1. **The handle in `odom`**: `goal.handle` in `odom`, or in `base_link` (what `click_ui`
//!    publishes: the cloud's frame) through the current `odom` pose (the robot stands still
//!    between the click and the goal).
//! 2. **The surface** (sec. III: "aligned parallel to the surface"): from the newest
//!    `tilt_laser/points` cloud (PointCloud2 in `base_link`, at most `max_cloud_age_s` old, taken
//!    with the `odom` pose at its arrival): [`click_ui_core::fit_plane_around`] around the
//!    handle gives the surface and its normal; [`click_ui_core::snap_to_handle`] moves a handle
//!    point that missed the bar onto it, or with no bar there [`click_ui_core::snap_to_recess`]
//!    onto the lip of a recessed handle (both with `snap_to_handle`).
//! 3. **Approach**: [`cep_controller_core::approach_goal`] for `approach_target`; first, when
//!    the arm's posture would press the hook into the surface at the goal, the arm to
//!    [`cep_controller_core::ready_posture`] on `arm/jep` (a joint-space ramp at 0.5 rad/s: the
//!    hook 25 cm out from the surface once the base stands at the goal), then the torso lift
//!    on `torso/command` (std_msgs/Float64, m), the base by `base_controller/move_to`
//!    (epc_msgs/action/MoveBase, tolerances `approach_tolerance_xy_m`, `approach_tolerance_yaw_rad`);
//!    done when the goal succeeded and the measured lift is within 5 mm of its target.
//!    Feedback PHASE_APPROACH. A refused or failed MoveBase goal, or `approach_timeout_s`:
//!    STOP_APPROACH_FAILED with the base controller's reason. A cancel cancels the MoveBase goal.
//! 4. **Hooking**: [`cep_controller_core::HookArm`] at `rate_hz` on `arm/jep`, the CEP on `cep`
//!    with MODE_HOOKING (the base controller stays off); when the reach ends (the arm at rest
//!    at the hooking's start) `mock_hardware/tare_ft` (std_srvs/Trigger) zeroes the F/T sensor.
//!    Feedback PHASE_HOOK. Given up, or `hook_timeout_s`: STOP_HOOK_FAILED with the reason.
//!
//! Frames: `odom` for the handle, the surface, the base goal and the CEP; the cloud in
//! `base_link`. Units SI.

use std::time::Duration;

use cep_controller_core::{
    approach_goal, ready_posture, ApproachGoal, HookArm, HookArmParams, HookArmPhase, Inputs, JointRamp,
};
use click_ui_core::{fit_plane_around, snap, RecessParams, SnapParams, Snapped};
use epc_msgs::epc_msgs::action::{
    MoveBase, MoveBaseGoal, OpenMechanismFeedback, OpenMechanismGoal, OpenMechanismResult,
};
use epc_msgs::epc_msgs::msg::{CartesianEquilibriumPoint, MechanismKinematics};
use epc_msgs::geometry_msgs::msg::PoseStamped;
use epc_msgs::std_msgs::msg::Float64;
use epc_msgs::std_srvs::srv::{TriggerRequest, TriggerResponse};
use epc_ros::action::GoalContext;
use epc_ros::node::ActionClient;
use epc_ros::{lock, Rate};
use futures::StreamExt;
use msg_conversions::time::header;
use msg_conversions::{jep_msg, pose_from_isometry};
use nalgebra::{Isometry3, Point3, Translation3, Unit};
use robot_model::{frames, HookOrientation, RobotKinematics};

use crate::{Ctx, Params, ODOM_FRAME};

/// The newest laser cloud: points in `base_link` and the `odom` pose at its arrival.
#[derive(Debug, Clone)]
pub(crate) struct CloudSample {
    pub(crate) points: Vec<Point3<f32>>,
    pub(crate) odom_from_base: Option<Isometry3<f64>>,
    pub(crate) rx_ns: i64,
}

/// The interfaces of the approach and the hooking.
pub(crate) struct ApproachIo {
    pub(crate) move_to: ActionClient<MoveBase>,
    pub(crate) tare: ros2_client::Client<TriggerRequest, TriggerResponse>,
    pub(crate) torso_pub: ros2_client::Publisher<Float64>,
}

/// How long `base_controller/move_to` may take to accept or refuse a goal (s, wall clock).
const MOVE_TO_ANSWER_S: f64 = 10.0;

/// Why the approach or the hooking ended the goal: stop reason and message.
pub(crate) type Failure = (u8, String);

fn fail<T>(reason: u8, message: impl Into<String>) -> Result<T, Failure> {
    Err((reason, message.into()))
}

fn feedback(gctx: &GoalContext<OpenMechanismFeedback>, phase: u8, force_n: f64) {
    gctx.feedback(OpenMechanismFeedback {
        phase,
        opening: 0.0,
        force_magnitude: force_n,
        force_threshold: 0.0,
        estimate: MechanismKinematics { header: header(0, ODOM_FRAME), ..Default::default() },
    });
}

/// The handle in `odom` (module docs, step 1).
fn handle_in_odom(goal: &OpenMechanismGoal, inputs: &Inputs) -> Result<Point3<f64>, Failure> {
    let p = &goal.handle.point;
    let point = Point3::new(p.x, p.y, p.z);
    if !point.iter().all(|v| v.is_finite()) {
        return fail(OpenMechanismResult::STOP_INVALID_GOAL, format!("handle {point}: not finite"));
    }
    match goal.handle.header.frame_id.trim_start_matches('/') {
        ODOM_FRAME => Ok(point),
        frames::BASE => Ok(inputs.odom_from_base * point),
        other => fail(
            OpenMechanismResult::STOP_INVALID_GOAL,
            format!(
                "handle.header.frame_id '{other}': give the handle in {ODOM_FRAME} or {} (click_ui's clicked_point)",
                frames::BASE
            ),
        ),
    }
}

/// The handle, a point of the surface around it and the surface's normal (towards the robot),
/// in `odom`.
struct Surface {
    handle: Point3<f64>,
    point: Point3<f64>,
    normal: Unit<nalgebra::Vector3<f64>>,
}

/// The surface around the handle and the handle snapped onto its bar or a recess's lip, in
/// `odom` (step 2); `finger_base` is the hook's finger direction in `base_link`.
fn surface(
    ctx: &Ctx,
    params: &Params,
    handle_odom: &Point3<f64>,
    finger_base: &nalgebra::Vector3<f64>,
    now_ns: i64,
) -> Result<Surface, Failure> {
    let failed = OpenMechanismResult::STOP_APPROACH_FAILED;
    let cloud = lock(&ctx.latest).cloud.clone();
    let Some(cloud) = cloud else {
        return fail(failed, "no tilt_laser/points cloud received: the surface around the handle is unknown");
    };
    let age_s = (now_ns - cloud.rx_ns) as f64 * 1e-9;
    if age_s > params.max_cloud_age_s {
        return fail(
            failed,
            format!(
                "the newest tilt_laser/points cloud is {age_s:.1} s old (max_cloud_age_s {})",
                params.max_cloud_age_s
            ),
        );
    }
    let Some(odom_from_cloud) = cloud.odom_from_base else {
        return fail(failed, "no odom pose when the cloud arrived: cannot place it in odom");
    };
    let handle_cloud = odom_from_cloud.inverse() * handle_odom;
    let plane =
        fit_plane_around(&cloud.points, &handle_cloud, params.plane_inner_m, params.plane_outer_m, &Point3::origin())
            .map_err(|e| (failed, format!("no surface around the handle: {e}")))?;
    let (bar, recess) = (SnapParams::default(), RecessParams::default());
    let snapped = params
        .snap_to_handle
        .then(|| snap(&cloud.points, &handle_cloud, &plane, finger_base, Some(&bar), Some(&recess)))
        .flatten();
    let handle = odom_from_cloud * snapped.map_or(handle_cloud, |s| s.point());
    ctx.logger.info(&format!(
        "approach: surface normal {:?} (rms {:.1} mm over {} points), handle {}",
        (odom_from_cloud.rotation * plane.normal.as_ref()).as_slice(),
        plane.rms_m * 1e3,
        plane.points,
        match snapped {
            Some(Snapped::Bar(_)) => "snapped onto the bar",
            Some(Snapped::Lip(_)) => "snapped onto a recess's lip",
            None => "as given",
        }
    ));
    Ok(Surface {
        handle,
        point: odom_from_cloud * plane.centroid,
        normal: Unit::new_normalize(odom_from_cloud.rotation * plane.normal.as_ref()),
    })
}

/// Drive to the approach goal (step 3).
async fn drive(
    ctx: &Ctx,
    io: &ApproachIo,
    params: &Params,
    gctx: &mut GoalContext<OpenMechanismFeedback>,
    odom_from_base: &Isometry3<f64>,
    torso_m: f64,
) -> Result<(), Failure> {
    let failed = OpenMechanismResult::STOP_APPROACH_FAILED;
    if let Err(e) = io.torso_pub.async_publish(Float64 { data: torso_m }).await {
        return fail(failed, format!("cannot publish torso/command: {e:?}"));
    }
    let goal = MoveBaseGoal {
        target: PoseStamped {
            header: header(ctx.clock.now_ns(), ODOM_FRAME),
            pose: pose_from_isometry(odom_from_base),
        },
        tolerance_xy: params.approach_tolerance_xy_m,
        tolerance_yaw: params.approach_tolerance_yaw_rad,
    };
    let sent = tokio::time::timeout(Duration::from_secs_f64(MOVE_TO_ANSWER_S), io.move_to.async_send_goal(goal)).await;
    let (goal_id, response) = match sent {
        Ok(Ok(answer)) => answer,
        Ok(Err(e)) => return fail(failed, format!("base_controller/move_to could not be sent: {e:?}")),
        Err(_) => {
            return fail(
                failed,
                format!(
                    "base_controller/move_to did not answer within {MOVE_TO_ANSWER_S} s (is base_controller running?)"
                ),
            )
        }
    };
    if !response.accepted {
        return fail(failed, "base_controller/move_to refused the goal (see base_controller's log)");
    }
    let result = io.move_to.async_request_result(goal_id);
    let deadline = tokio::time::sleep(Duration::from_secs_f64(params.approach_timeout_s));
    tokio::pin!(result, deadline);
    let mut ticker = tokio::time::interval(Duration::from_millis(200));
    let outcome = loop {
        tokio::select! {
            r = &mut result => break r,
            _ = gctx.cancelled() => {
                let _ = io.move_to.async_cancel_goal(goal_id, ros2_client::builtin_interfaces::Time::ZERO).await;
                return fail(OpenMechanismResult::STOP_CANCELED, "cancelled during the approach: the base stopped");
            }
            _ = &mut deadline => {
                let _ = io.move_to.async_cancel_goal(goal_id, ros2_client::builtin_interfaces::Time::ZERO).await;
                return fail(failed, format!("not at the approach goal within approach_timeout_s = {} s", params.approach_timeout_s));
            }
            _ = ticker.tick() => feedback(gctx, OpenMechanismFeedback::PHASE_APPROACH, 0.0),
        }
    };
    match outcome {
        Ok((_, r)) if r.success => {
            ctx.logger.info(&format!(
                "approach: at the goal (error {:+.3} m, {:+.3} m, {:+.1} deg)",
                r.error_x,
                r.error_y,
                r.error_yaw.to_degrees()
            ));
        }
        Ok((_, r)) => return fail(failed, format!("base_controller/move_to: {}", r.message)),
        Err(e) => return fail(failed, format!("base_controller/move_to gave no result: {e:?}")),
    }
    // The lift: within 5 mm of its target.
    let wait_until = tokio::time::Instant::now() + Duration::from_secs_f64(params.approach_timeout_s);
    loop {
        let torso = lock(&ctx.latest).joints.map(|j| j.value.torso_m);
        if torso.is_some_and(|t| (t - torso_m).abs() <= 0.005) {
            return Ok(());
        }
        if tokio::time::Instant::now() >= wait_until {
            return fail(
                failed,
                format!("the torso lift is at {torso:?} m, not at {torso_m:.3} m within approach_timeout_s"),
            );
        }
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
}

/// The next `rate` tick's time (ns), or the goal's end: cancelled during `phase` (the arm
/// holds), or a ROS clock that did not reach the tick within `clock_timeout_s` of wall time.
async fn next_tick(
    rate: &mut Rate,
    gctx: &mut GoalContext<OpenMechanismFeedback>,
    params: &Params,
    phase: &str,
) -> Result<i64, Failure> {
    tokio::select! {
        t = rate.tick() => Ok(t.now_ns),
        _ = gctx.cancelled() => fail(OpenMechanismResult::STOP_CANCELED, format!("cancelled during {phase}: the arm holds")),
        _ = tokio::time::sleep(Duration::from_secs_f64(params.clock_timeout_s)) => fail(
            OpenMechanismResult::STOP_SENSOR_TIMEOUT,
            format!("the ROS clock did not reach the next tick within {:.1} s of wall time (/clock stopped?)", params.clock_timeout_s),
        ),
    }
}

/// Tare the F/T sensor (`mock_hardware/tare_ft`).
async fn tare(ctx: &Ctx, io: &ApproachIo, timeout_s: f64) -> Result<(), Failure> {
    let call = io.tare.async_call_service(TriggerRequest::default());
    match tokio::time::timeout(Duration::from_secs_f64(timeout_s), call).await {
        Ok(Ok(r)) if r.success => {
            ctx.logger.info(&format!("hooking: {}", r.message));
            Ok(())
        }
        Ok(Ok(r)) => {
            fail(OpenMechanismResult::STOP_HOOK_FAILED, format!("mock_hardware/tare_ft refused: {}", r.message))
        }
        Ok(Err(e)) => fail(OpenMechanismResult::STOP_HOOK_FAILED, format!("mock_hardware/tare_ft failed: {e:?}")),
        Err(_) => fail(
            OpenMechanismResult::STOP_HOOK_FAILED,
            format!("mock_hardware/tare_ft did not answer within {timeout_s} s"),
        ),
    }
}

/// The hooking (step 4): returns when the handle is in the hook.
#[allow(clippy::too_many_arguments)]
async fn hook(
    ctx: &Ctx,
    io: &ApproachIo,
    params: &Params,
    gctx: &mut GoalContext<OpenMechanismFeedback>,
    hook: HookOrientation,
    handle: &Point3<f64>,
    surface_point: &Point3<f64>,
    normal: &Unit<nalgebra::Vector3<f64>>,
) -> Result<(), Failure> {
    let failed = OpenMechanismResult::STOP_HOOK_FAILED;
    let now = ctx.clock.now_ns();
    let inputs = lock(&ctx.latest)
        .inputs(now, params.sensor_timeout_s, params.cep.wrench_window_s)
        .map_err(|e| (OpenMechanismResult::STOP_SENSOR_TIMEOUT, e))?;
    let mut arm = HookArm::new(&ctx.model, hook, handle, surface_point, normal, HookArmParams::default(), &inputs)
        .map_err(|e| (failed, e.to_string()))?;
    let robot = RobotKinematics::new(&ctx.model).map_err(|e| (OpenMechanismResult::STOP_FAULT, e.to_string()))?;
    let mut rate = Rate::hz(ctx.clock.clone(), params.rate_hz);
    let t0 = now;
    let mut tared = false;
    loop {
        let now_ns = next_tick(&mut rate, gctx, params, "the hooking").await?;
        let inputs = lock(&ctx.latest)
            .inputs(now_ns, params.sensor_timeout_s, params.cep.wrench_window_s)
            .map_err(|e| (OpenMechanismResult::STOP_SENSOR_TIMEOUT, format!("hooking: {e}")))?;
        let tick = arm.tick(&inputs);
        if let Err(e) = ctx.jep_pub.async_publish(jep_msg(now_ns, &tick.jep)).await {
            ctx.logger.warn_throttled("jep_pub", &format!("cannot publish arm/jep: {e:?}"));
        }
        let rotation = robot
            .odom_from_torso(&inputs.odom_from_base, inputs.torso_m)
            .map(|t| t.rotation * hook.target_rotation_in_torso())
            .unwrap_or_default();
        let cep = CartesianEquilibriumPoint {
            header: header(now_ns, ODOM_FRAME),
            pose: pose_from_isometry(&Isometry3::from_parts(Translation3::from(tick.cep_odom.coords), rotation)),
            mode: CartesianEquilibriumPoint::MODE_HOOKING,
        };
        if let Err(e) = ctx.cep_pub.async_publish(cep).await {
            ctx.logger.warn_throttled("cep_pub", &format!("cannot publish cep: {e:?}"));
        }
        feedback(gctx, OpenMechanismFeedback::PHASE_HOOK, tick.force_odom_n.norm());
        if tick.phase != HookArmPhase::Reach && !tared {
            tare(ctx, io, params.reset_timeout_s).await?;
            // The tick mean starts again on the tared samples.
            lock(&ctx.latest).wrench_window.clear();
            tared = true;
        }
        match tick.phase.outcome() {
            Some(Ok(())) => {
                ctx.logger.info(&format!("hooking: hooked after {:.1} cm of slide", arm.hooking().slid_m() * 100.0));
                return Ok(());
            }
            Some(Err(reason)) => return fail(failed, reason),
            None => {}
        }
        if (now_ns - t0) as f64 * 1e-9 > params.hook_timeout_s {
            return fail(
                failed,
                format!("not hooked within hook_timeout_s = {} s ({})", params.hook_timeout_s, tick.phase.as_str()),
            );
        }
    }
}

/// Step 3's first part: the JEP ramps on `arm/jep` to [`ready_posture`] (the hook clear of the
/// surface once the base stands at `target`) before the base drives, when the arm's posture
/// would press the hook into the surface there. Without a posture (not needed, or no IK
/// solution: it says so) the approach drives with the arm as it is.
#[allow(clippy::too_many_arguments)]
async fn ready(
    ctx: &Ctx,
    params: &Params,
    gctx: &mut GoalContext<OpenMechanismFeedback>,
    hook: HookOrientation,
    target: &ApproachGoal,
    handle: &Point3<f64>,
    surface_point: &Point3<f64>,
    normal: &Unit<nalgebra::Vector3<f64>>,
) -> Result<(), Failure> {
    let now = ctx.clock.now_ns();
    let q_now = lock(&ctx.latest)
        .inputs(now, params.sensor_timeout_s, params.cep.wrench_window_s)
        .map_err(|e| (OpenMechanismResult::STOP_SENSOR_TIMEOUT, e))?
        .q_arm;
    let arm = HookArmParams::default();
    let q = match ready_posture(&ctx.model, hook, target, handle, surface_point, normal, &arm, &q_now) {
        Ok(Some(q)) => q,
        Ok(None) => return Ok(()),
        Err(e) => {
            ctx.logger.warn(&format!("approach: driving with the arm as it is ({e})"));
            return Ok(());
        }
    };
    let ramp = JointRamp::new(q_now, q, arm.reach_joint_speed_rad_per_s, now as f64 * 1e-9);
    ctx.logger.info(&format!(
        "approach: the arm to its approach posture first ({:.1} s; the hook {:.2} m further out than the hooking's start at the goal)",
        ramp.duration_s(),
        arm.approach_clearance_m
    ));
    let mut rate = Rate::hz(ctx.clock.clone(), params.rate_hz);
    loop {
        let now_ns = next_tick(&mut rate, gctx, params, "the approach").await?;
        let t = now_ns as f64 * 1e-9;
        if let Err(e) = ctx.jep_pub.async_publish(jep_msg(now_ns, &ramp.jep(t))).await {
            ctx.logger.warn_throttled("jep_pub", &format!("cannot publish arm/jep: {e:?}"));
        }
        feedback(gctx, OpenMechanismFeedback::PHASE_APPROACH, 0.0);
        if t >= ramp.end_s() {
            return Ok(());
        }
    }
}

/// Steps 1-4 for `goal` (module docs); `Ok` when the handle is in the hook.
pub(crate) async fn approach_and_hook(
    ctx: &Ctx,
    io: &ApproachIo,
    goal: &OpenMechanismGoal,
    hook_orientation: HookOrientation,
    params: &Params,
    gctx: &mut GoalContext<OpenMechanismFeedback>,
    inputs: &Inputs,
) -> Result<(), Failure> {
    let now = ctx.clock.now_ns();
    let handle = handle_in_odom(goal, inputs)?;
    let lift =
        ctx.model.chain(frames::BASE, frames::TORSO).map_err(|e| (OpenMechanismResult::STOP_FAULT, e.to_string()))?;
    let base_from_torso0 = lift.fk(&[0.0]).map_err(|e| (OpenMechanismResult::STOP_FAULT, e.to_string()))?;
    let finger_base = base_from_torso0.rotation * hook_orientation.finger_direction_in_torso();
    let Surface { handle, point: surface_point, normal } = surface(ctx, params, &handle, &finger_base, now)?;
    let j = &lift.joints()[0];
    let target = approach_goal(&handle, &normal, params.approach_target, &base_from_torso0, (j.lower, j.upper))
        .map_err(|e| (OpenMechanismResult::STOP_APPROACH_FAILED, e.to_string()))?;
    ctx.logger.info(&format!(
        "approach: target {} -> base at ({:.3}, {:.3}) m, yaw {:.1} deg in odom, torso {:.3} m",
        params.approach_target,
        target.odom_from_base.translation.x,
        target.odom_from_base.translation.y,
        target.odom_from_base.rotation.euler_angles().2.to_degrees(),
        target.torso_m
    ));
    ready(ctx, params, gctx, hook_orientation, &target, &handle, &surface_point, &normal).await?;
    drive(ctx, io, params, gctx, &target.odom_from_base, target.torso_m).await?;
    hook(ctx, io, params, gctx, hook_orientation, &handle, &surface_point, &normal).await
}

/// Keeps the newest cloud of `tilt_laser/points` with the `odom` pose at its arrival.
pub(crate) fn spawn_cloud(
    node: &mut epc_ros::EpcNode<Params>,
    latest: std::sync::Arc<std::sync::Mutex<crate::Latest>>,
) -> anyhow::Result<()> {
    use epc_msgs::sensor_msgs::msg::PointCloud2;
    let clouds = node.subscription::<PointCloud2>("tilt_laser/points", epc_ros::qos::reliable_depth(2))?;
    let mut guard = epc_ros::guard::InputGuard::new(&node.resolve("tilt_laser/points")?.to_string());
    let (clock, logger) = (node.clock(), node.logger());
    tokio::spawn(async move {
        let mut stream = Box::pin(clouds.async_stream());
        while let Some(sample) = stream.next().await {
            let Ok((msg, _)) = sample else {
                logger.warn_throttled("cloud_rx", "tilt_laser/points: cannot read sample");
                continue;
            };
            let frame_ok = msg.header.frame_id.trim_start_matches('/') == frames::BASE;
            let read = if frame_ok {
                msg_conversions::xyz_points(&msg)
            } else {
                Err(msg_conversions::InputError::WrongValue {
                    field: "header.frame_id".into(),
                    got: msg.header.frame_id.clone(),
                    expected: frames::BASE.into(),
                })
            };
            let Some(points) = guard.admit(read, |t| logger.warn(&format!("{t} (keeping the last cloud)"))) else {
                continue;
            };
            let mut l = lock(&latest);
            let odom_from_base = l.odom.map(|o| o.value);
            l.cloud = Some(CloudSample { points: points.points, odom_from_base, rx_ns: clock.now_ns() });
        }
    });
    Ok(())
}
