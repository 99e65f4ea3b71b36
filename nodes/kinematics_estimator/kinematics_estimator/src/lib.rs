//! `kinematics_estimator`: the mechanism kinematics estimator of paper sec. V-B. Every
//! `/joint_states` sample (100 Hz, not only at the output rate: the fit needs many points) gives
//! one hook-tip sample in `odom`, p = T_odom_base(o) T_base_torso(torso) FK(q)
//! ([`robot_model::RobotKinematics::hook_tip_in_odom`], o the latest `odom` pose), pushed into the
//! core's [`Tracker`]; at `rate_hz` on the ROS clock the track is fitted
//! ([`kinematics_estimator_core::estimate`]: circle or line in odom's XY plane, rotary vs
//! prismatic by BIC) and published as [`track_estimate`] says. The fit is planar,
//! so it holds unchanged in the paper's frame w (a translation and a rotation about z from
//! `odom`). Interfaces, parameters and behaviour: `docs/nodes/kinematics_estimator.md`.
//!
//! Safe degradation: the output is UNKNOWN, never a stale or wild estimate, without odom, with
//! odom or joint states older than `input_timeout_s` (samples are dropped while odom is stale),
//! and before the hook has moved `min_publish_travel_m`; each case is a throttled warning. A
//! refused message (the conversion rule of its type) is reported and changes nothing; a
//! hook-tip jump of more than 0.5 m (a teleport, a simulator reset) restarts the track.
//! The latest odom pose is paired with each joint state (no stamp matching): with the base at
//! 0.15 m/s and both streams at 100 Hz that is at most ~1.5 mm, near the 1 mm noise floor.

// Product code: no bare unwrap() (an error carries its context); tests may unwrap.
#![cfg_attr(not(test), warn(clippy::unwrap_used))]

pub mod params;

use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use epc_msgs::epc_msgs::msg::MechanismKinematics;
use epc_msgs::nav_msgs::msg::Odometry;
use epc_msgs::sensor_msgs::msg::JointState;
use epc_msgs::std_srvs::srv::{Trigger, TriggerResponse};
use epc_ros::guard::InputGuard;
use epc_ros::log::Logger;
use epc_ros::params::ParamStore;
use epc_ros::{lock, qos, EpcNode, Rate, RosClock};
use futures::StreamExt;
use kinematics_estimator_core::{estimate, track_estimate, Pushed, Tracker, JUMP_RESET_M};
use msg_conversions::{mechanism_kinematics_msg, odom_from_base, time::stamp_ns, ArmJoints};
use nalgebra::Isometry3;
use robot_model::{frames, MechanismEstimate, MechanismKind, RobotKinematics, RobotModel};

pub use params::Params;

/// What the subscription tasks and the output loop share.
pub struct Shared {
    /// The hook-tip track of the current pull.
    pub tracker: Tracker,
    /// The latest base pose and when it arrived (steady clock).
    pub odom: Option<(Isometry3<f64>, Instant)>,
    /// When the latest valid joint state arrived (steady clock).
    pub last_joint_state: Option<Instant>,
}

impl Shared {
    /// An empty track, no inputs yet.
    pub fn new(tracker: Tracker) -> Self {
        Self { tracker, odom: None, last_joint_state: None }
    }
}

/// Why the output is forced to UNKNOWN (None: the inputs are fine), with a throttling key.
pub fn input_problem(
    s: &Shared,
    now: Instant,
    timeout: Duration,
    joint_topic: &str,
    odom_topic: &str,
) -> Option<(&'static str, String)> {
    let age = |t: Instant| now.saturating_duration_since(t);
    match (s.odom.map(|(_, t)| t), s.last_joint_state) {
        (None, _) => Some((
            "no_odom",
            format!("no odom yet on {odom_topic}: joint states are not turned into hook-tip samples; publishing UNKNOWN"),
        )),
        (Some(t), _) if age(t) > timeout => Some((
            "stale_odom",
            format!(
                "odom on {odom_topic} is stale ({:.2} s old > input_timeout_s): hook-tip samples dropped; publishing UNKNOWN",
                age(t).as_secs_f64()
            ),
        )),
        (_, None) => Some(("no_joint_states", format!("no joint states yet on {joint_topic}; publishing UNKNOWN"))),
        (_, Some(t)) if age(t) > timeout => Some((
            "stale_joint_states",
            format!(
                "joint states on {joint_topic} are stale ({:.2} s old > input_timeout_s); publishing UNKNOWN",
                age(t).as_secs_f64()
            ),
        )),
        _ => None,
    }
}

/// One line about an estimate, for the log.
fn describe(e: &MechanismEstimate) -> String {
    let c = &e.center_odom_m;
    match e.kind {
        Some(MechanismKind::Rotary) => format!(
            "ROTARY: centre ({:.3}, {:.3}, {:.3}) m, radius {:.3} m, axis z {:+.0}, opening {:.1} deg, residual {:.2} mm, {} points",
            c.x,
            c.y,
            c.z,
            e.radius_m,
            e.axis_odom.z,
            e.opening.to_degrees(),
            e.fit_residual_m * 1e3,
            e.num_points
        ),
        Some(MechanismKind::Prismatic) => format!(
            "PRISMATIC: direction ({:.3}, {:.3}), opening {:.3} m, residual {:.2} mm, {} points",
            e.axis_odom.x,
            e.axis_odom.y,
            e.opening,
            e.fit_residual_m * 1e3,
            e.num_points
        ),
        None => format!("UNKNOWN ({} points)", e.num_points),
    }
}

/// What turning a joint state into a hook-tip sample needs.
pub struct JointInput {
    /// The robot's chains.
    pub robot: Arc<RobotKinematics>,
    /// The shared track and inputs.
    pub shared: Arc<Mutex<Shared>>,
    /// Counts and reports refused joint states.
    pub guard: InputGuard,
    /// The node's logger.
    pub logger: Logger,
}

impl JointInput {
    /// Turns one joint state into a hook-tip sample with the latest odom pose (none without a
    /// current pose: the output loop says so); `timeout` is `input_timeout_s`, `now_ns` the ROS
    /// time that stamps an unstamped sample.
    pub fn on_joint_state(&mut self, msg: &JointState, timeout: Duration, now_ns: i64) {
        let logger = &self.logger;
        let Some(joints) = self.guard.admit(ArmJoints::from_msg(msg), |t| logger.warn(t)) else {
            return;
        };
        let now = Instant::now();
        let mut s = lock(&self.shared);
        s.last_joint_state = Some(now);
        let Some((odom_from_base, _)) = s.odom.filter(|(_, t)| now.saturating_duration_since(*t) <= timeout) else {
            return;
        };
        let stamp = stamp_ns(&msg.header).unwrap_or(now_ns);
        match s.tracker.push_joints(&self.robot, &odom_from_base, joints.torso_m, &joints.arm_rad, stamp) {
            Pushed::Added => {}
            Pushed::Restarted { jump_m, dropped_points } => logger.warn(&format!(
                "hook tip jumped {jump_m:.3} m (> {JUMP_RESET_M} m: teleport or simulator reset): track restarted ({dropped_points} points dropped)"
            )),
            Pushed::Rejected => logger.warn_throttled("hook_tip_nan", "hook tip not finite; sample ignored"),
        }
    }
}

fn spawn_joint_states(node: &mut EpcNode<Params>, mut input: JointInput) -> anyhow::Result<()> {
    let joint_states = node.subscription::<JointState>("/joint_states", qos::reliable_depth(100))?;
    let (store, clock, logger) = (node.param_store(), node.clock(), node.logger());
    tokio::spawn(async move {
        let mut stream = Box::pin(joint_states.async_stream());
        while let Some(sample) = stream.next().await {
            let Ok((msg, _)) = sample else {
                logger.warn_throttled("joint_states_rx", "/joint_states: cannot read sample");
                continue;
            };
            let timeout = Duration::from_secs_f64(store.snapshot().input_timeout_s);
            input.on_joint_state(&msg, timeout, clock.now_ns());
        }
    });
    Ok(())
}

fn spawn_odom(node: &mut EpcNode<Params>, shared: Arc<Mutex<Shared>>) -> anyhow::Result<()> {
    let odom = node.subscription::<Odometry>("odom", qos::reliable())?;
    let mut guard = InputGuard::new(&node.resolve("odom")?.to_string());
    let (logger, frame) = (node.logger(), node.params().odom_frame.clone());
    tokio::spawn(async move {
        let mut stream = Box::pin(odom.async_stream());
        while let Some(sample) = stream.next().await {
            let Ok((msg, _)) = sample else {
                logger.warn_throttled("odom_rx", "odom: cannot read sample");
                continue;
            };
            if let Some(pose) = guard.admit(odom_from_base(&msg, &frame, frames::BASE), |t| logger.warn(t)) {
                lock(&shared).odom = Some((pose, Instant::now()));
            }
        }
    });
    Ok(())
}

fn spawn_reset(node: &mut EpcNode<Params>, shared: Arc<Mutex<Shared>>) -> anyhow::Result<()> {
    let reset = node.service_server::<Trigger>("~/reset")?;
    let (logger, store) = (node.logger(), node.param_store());
    tokio::spawn(epc_ros::service::serve::<Trigger, _, _>(reset, logger.clone(), "~/reset".into(), move |_| {
        let dropped = lock(&shared).tracker.reset(&store.snapshot().estimator);
        let message = format!("track cleared ({dropped} points dropped)");
        logger.info(&format!("~/reset: {message}"));
        std::future::ready(TriggerResponse { success: true, message })
    }));
    Ok(())
}

/// The output loop's state: what it last said, to log changes only.
struct Output {
    publisher: ros2_client::Publisher<MechanismKinematics>,
    shared: Arc<Mutex<Shared>>,
    store: Arc<ParamStore<Params>>,
    logger: Logger,
    topics: (String, String),
    last_kind: Option<Option<MechanismKind>>,
    degraded: bool,
}

impl Output {
    /// One output tick at ROS time `now_ns`: the estimate, or UNKNOWN with the reason.
    async fn tick(&mut self, now_ns: i64) {
        let p = self.store.snapshot();
        let timeout = Duration::from_secs_f64(p.input_timeout_s);
        let (track, problem) = {
            let s = lock(&self.shared);
            (s.tracker.snapshot(), input_problem(&s, Instant::now(), timeout, &self.topics.0, &self.topics.1))
        };
        match &problem {
            Some((key, text)) => {
                self.degraded = true;
                self.logger.warn_throttled(key, text);
            }
            None if self.degraded => {
                self.degraded = false;
                self.logger.info("joint states and odom current again: estimating");
            }
            None => {}
        }
        let fit = (problem.is_none() && track.travel_m >= p.min_publish_travel_m)
            .then(|| estimate(&track.points_xy_m, &p.estimator));
        let published = track_estimate(&track, fit.as_ref(), now_ns);
        if self.last_kind != Some(published.kind) {
            let why =
                fit.as_ref().filter(|e| e.kind.is_none()).map(|e| format!(", fit: {:?}", e.reason)).unwrap_or_default();
            self.logger.info(&format!("estimate now {}{why}", describe(&published)));
            self.last_kind = Some(published.kind);
        }
        self.logger.debug(&describe(&published));
        if let Err(e) = self.publisher.async_publish(mechanism_kinematics_msg(&published, &p.odom_frame)).await {
            self.logger.warn_throttled("output_pub", &format!("cannot publish mechanism/kinematics: {e:?}"));
        }
    }
}

/// The output loop, at `rate_hz` on the ROS clock (rebuilt when `rate_hz` changes).
fn spawn_output(node: &mut EpcNode<Params>, shared: Arc<Mutex<Shared>>) -> anyhow::Result<()> {
    let topics = (node.resolve("/joint_states")?.to_string(), node.resolve("odom")?.to_string());
    let publisher = node.publisher::<MechanismKinematics>("mechanism/kinematics", qos::reliable())?;
    let mut out = Output {
        publisher,
        shared,
        store: node.param_store(),
        logger: node.logger(),
        topics,
        last_kind: None,
        degraded: false,
    };
    let (clock, mut watch, shutdown): (RosClock, _, _) = (node.clock(), node.params_watch(), node.shutdown());
    tokio::spawn(async move {
        loop {
            let mut rate = Rate::hz(clock.clone(), watch.borrow_and_update().rate_hz);
            loop {
                tokio::select! {
                    tick = rate.tick() => out.tick(tick.now_ns).await,
                    changed = watch.changed() => { if changed.is_err() { return; } break; }
                    _ = shutdown.wait() => return,
                }
            }
        }
    });
    Ok(())
}

/// Runs the node until SIGINT or SIGTERM.
pub async fn run() -> anyhow::Result<()> {
    let mut node = EpcNode::<Params>::from_env("kinematics_estimator")?;
    let logger = node.logger();
    let params = node.params();
    let model = if params.urdf_path.is_empty() {
        RobotModel::epc_robot()?
    } else {
        RobotModel::from_urdf_file(&params.urdf_path)?
    };
    let robot = Arc::new(RobotKinematics::new(&model)?);
    let shared = Arc::new(Mutex::new(Shared::new(Tracker::new(params.estimator.clone())?)));
    let guard = InputGuard::new(&node.resolve("/joint_states")?.to_string());
    let input = JointInput { robot: Arc::clone(&robot), shared: Arc::clone(&shared), guard, logger: logger.clone() };
    spawn_joint_states(&mut node, input)?;
    spawn_odom(&mut node, Arc::clone(&shared))?;
    spawn_reset(&mut node, Arc::clone(&shared))?;
    spawn_output(&mut node, Arc::clone(&shared))?;
    logger.info(&format!(
        "ready: {} (use_sim_time={}, {} Hz, torso {} + arm {:?}, min_publish_travel_m {})",
        node.fully_qualified_name(),
        node.clock().is_sim(),
        params.rate_hz,
        robot.torso_joint(),
        robot.arm_joints(),
        params.min_publish_travel_m
    ));
    node.shutdown().wait().await;
    logger.info("shutting down");
    Ok(())
}
