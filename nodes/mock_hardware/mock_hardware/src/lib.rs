//! `mock_hardware`: the simulated robot (`mock_hardware_core`: the rapier multibody arm on the
//! torso lift on the base, series elastic actuators, the wrist F/T sensor, doors and drawers) as
//! the robot's hardware node. Interfaces, parameters and the simulation model:
//! `docs/nodes/mock_hardware.md` and `docs/simulation.md`.
//!
//! Modes (`mode` parameter):
//! - `lockstep` (default): after publishing the state of step k, the simulation waits for the
//!   `arm/command` whose `step` is k, at most `command_timeout_s` of wall time; on timeout it
//!   applies the last command and counts a missed deadline. Results do not depend on host timing:
//!   the same seed and commands give the same trajectory. Commands lost (none for
//!   `command_lost_s` of wall time, e.g. arm_impedance died): the arm holds (MODE_HOLD) and the
//!   steps are paced by the wall clock, so `/clock` goes on and the other nodes see the fault;
//!   the first answer to a step since ends it.
//! - `realtime`: the simulation is paced by the wall clock (the physics thread sleeps to each 1 ms
//!   deadline), commands are zero-order held, and the loop's lateness is reported; after
//!   `command_lost_s` without a command the arm holds until one comes.
//!
//! The base: `cmd_vel` stopped for the omni base's `cmd_timeout_s` (0.25 s sim time) brakes it.
//!
//! Time: `/clock` and every stamp are simulated time, monotonic across resets (a reset does not
//! send time backwards); `step` numbers are monotonic too, so a late command from before a reset
//! can never be taken for a new one. The physics runs in its own thread; services and
//! subscriptions hand it requests between steps. A refused command (the conversion rule of
//! epc_msgs/ArmCommand) still answers its step, as MODE_HOLD: the lock step must not stall.

// Product code: no bare unwrap() (an error carries its context); tests may unwrap.
#![cfg_attr(not(test), warn(clippy::unwrap_used))]

pub mod camera;
pub mod params;
pub mod perception;
pub mod services;

use std::sync::mpsc;
use std::time::{Duration, Instant};

use epc_msgs::epc_msgs::msg::{ArmCommand as ArmCommandMsg, ArmState as ArmStateMsg};
use epc_msgs::epc_msgs::srv::{ApplyWrench, ApplyWrenchResponse, ResetSimulation, ResetSimulationResponse};
use epc_msgs::geometry_msgs::msg::{PointStamped, PoseStamped, Twist, WrenchStamped};
use epc_msgs::nav_msgs::msg::Odometry;
use epc_msgs::rosgraph_msgs::msg::Clock;
use epc_msgs::sensor_msgs::msg::JointState;
use epc_msgs::std_msgs::msg::Float64;
use epc_msgs::std_srvs::srv::{Trigger, TriggerResponse};
use epc_msgs::tf2_msgs::msg::TFMessage;
use epc_msgs::RosService;
use epc_ros::estop::EStop;
use epc_ros::guard::InputGuard;
use epc_ros::log::Logger;
use epc_ros::{qos, EpcNode};
use futures::StreamExt;
use mock_hardware_core::floor_camera::{base_from_floor_camera, FloorCameraConfig};
use mock_hardware_core::{ArmCommand, BaseMode, FtAverager, GroundTruth, PlanarTwist, Simulation, WheelOdometry};
use msg_conversions::time::{header, ns_to_time};
use msg_conversions::transform_stamped_msg;
use msg_conversions::{
    arm_state_msg, joint_state_msg, odometry_sample_msg, planar_twist, point_msg, pose_from_isometry, torso_command_m,
    wrench_msg, ArmCommandRequest, OdometrySample,
};
use nalgebra::Point3;
use robot_model::frames;
use tokio::sync::oneshot;

pub use params::{Mode, Params};

/// The simulation's ground-truth frame.
const WORLD_FRAME: &str = "world";

/// A service reply: the message, or why the request was refused.
type Reply = oneshot::Sender<Result<String, String>>;

/// Requests from services and subscriptions, served by the physics thread between steps.
enum Request {
    Reset {
        req: epc_msgs::epc_msgs::srv::ResetSimulationRequest,
        reply: Reply,
    },
    Wrench {
        req: epc_msgs::epc_msgs::srv::ApplyWrenchRequest,
        reply: Reply,
    },
    Tare {
        reply: Reply,
    },
    Torso(f64),
    /// A `cmd_vel` (vx, vy, wz in `base_link`) that passed its conversion rule.
    CmdVel([f64; 3]),
}

struct Outputs {
    state: ros2_client::Publisher<ArmStateMsg>,
    joint_states: ros2_client::Publisher<JointState>,
    clock: ros2_client::Publisher<Clock>,
    truth_joints: ros2_client::Publisher<JointState>,
    truth_hook: ros2_client::Publisher<PoseStamped>,
    ft: ros2_client::Publisher<WrenchStamped>,
    truth_odom: ros2_client::Publisher<Odometry>,
    wheel_odom: ros2_client::Publisher<Odometry>,
    truth_mechanism: ros2_client::Publisher<JointState>,
    truth_axis: ros2_client::Publisher<PointStamped>,
    truth_handle: ros2_client::Publisher<PointStamped>,
    /// `base_link -> torso_link` (the lift) and `torso_link -> laser_link` (the tilt).
    tf: ros2_client::Publisher<TFMessage>,
}

impl Outputs {
    fn new(node: &mut EpcNode<Params>) -> anyhow::Result<Self> {
        Ok(Self {
            state: node.publisher("arm/state", qos::reliable_depth(100))?,
            joint_states: node.publisher("/joint_states", qos::reliable())?,
            clock: node.publisher("/clock", qos::clock_publisher())?,
            truth_joints: node.publisher("ground_truth/joint_states", qos::reliable())?,
            truth_hook: node.publisher("ground_truth/hook_tip", qos::reliable())?,
            ft: node.publisher("ft/wrench", qos::reliable())?,
            truth_odom: node.publisher("ground_truth/odom", qos::reliable())?,
            wheel_odom: node.publisher("wheel_odom", qos::reliable())?,
            truth_mechanism: node.publisher("ground_truth/mechanism", qos::reliable())?,
            truth_axis: node.publisher("ground_truth/mechanism_axis", qos::reliable())?,
            truth_handle: node.publisher("ground_truth/handle", qos::reliable())?,
            tf: node.publisher("/tf", qos::reliable_depth(100))?,
        })
    }

    /// The ground truth at `stamp_ns`: joints, hook tip, base, and the mechanism if there is one.
    fn publish_truth(&self, stamp_ns: i64, t: &GroundTruth) {
        let _ = self.truth_joints.publish(joint_state_msg(
            stamp_ns,
            &t.position_rad,
            &t.velocity_rad_per_s,
            &t.spring_torque_nm,
            t.torso_position_m,
        ));
        let hook =
            PoseStamped { header: header(stamp_ns, WORLD_FRAME), pose: pose_from_isometry(&t.world_from_hook_tip) };
        let _ = self.truth_hook.publish(hook);
        // `odom` is the world: the base starts at its configured pose in it, and every odometry
        // (wheels, vision) starts there.
        let r = t.world_from_base_link.rotation.inverse();
        let truth = OdometrySample {
            frame_from_child: t.world_from_base_link,
            linear_child_m_per_s: r * t.base_linear_velocity_world_m_per_s,
            angular_child_rad_per_s: r * t.base_angular_velocity_world_rad_per_s,
            pose_covariance: [0.0; 36],
            twist_covariance: [0.0; 36],
        };
        let _ = self.truth_odom.publish(odometry_sample_msg(stamp_ns, "odom", frames::BASE, &truth));
        if let Some(m) = &t.mechanism {
            let _ = self.truth_mechanism.publish(JointState {
                header: header(stamp_ns, ""),
                name: vec![m.joint.clone()],
                position: vec![m.opening],
                velocity: vec![m.opening_rate],
                effort: vec![],
            });
            let axis = PointStamped {
                header: header(stamp_ns, WORLD_FRAME),
                point: point_msg(&Point3::from(m.axis_point_world_m)),
            };
            let _ = self.truth_axis.publish(axis);
            let handle = PointStamped {
                header: header(stamp_ns, WORLD_FRAME),
                point: point_msg(&Point3::from(m.world_from_grasp.translation.vector)),
            };
            let _ = self.truth_handle.publish(handle);
        }
    }
}

fn to_sim_command(request: ArmCommandRequest) -> ArmCommand {
    match request {
        ArmCommandRequest::Effort { effort_nm, position_rad } => ArmCommand::effort(effort_nm, position_rad),
        ArmCommandRequest::Hold => ArmCommand::hold(),
    }
}

/// Lateness statistics of the realtime loop, command round trips of the lock step, and missed
/// deadlines of either mode.
#[derive(Default)]
struct Timing {
    lateness_us: Vec<f64>,
    /// Lock step: wall time from publishing the state of step k to receiving its command (us).
    round_trip_us: Vec<f64>,
    missed: u64,
    steps: u64,
}

/// `, <what> p50 .. us p99 .. us max .. us` of the samples (emptied), or nothing without samples.
pub(crate) fn distribution(what: &str, samples: &mut Vec<f64>) -> String {
    let mut v = std::mem::take(samples);
    if v.is_empty() {
        return String::new();
    }
    v.sort_by(f64::total_cmp);
    let q = |p: f64| v[((v.len() - 1) as f64 * p) as usize];
    format!(", {what} p50 {:.0} us p99 {:.0} us max {:.0} us", q(0.5), q(0.99), v[v.len() - 1])
}

impl Timing {
    fn report(&mut self, logger: &Logger, mode: &Mode, elapsed_s: f64, camera: String) {
        let lateness = distribution("wake lateness", &mut self.lateness_us);
        let round_trip = distribution("command round trip", &mut self.round_trip_us);
        logger.info(&format!(
            "{mode:?}: {} steps in {elapsed_s:.1} s wall ({:.2}x real time), {} missed deadlines{round_trip}{lateness}{camera}",
            self.steps,
            self.steps as f64 * 0.001 / elapsed_s.max(1e-9),
            self.missed
        ));
        self.steps = 0;
        self.missed = 0;
    }
}

/// A command as the subscription hands it to the physics thread: the step it answers, what it
/// asks, and the wall time it was read (for the lock step's round trip).
struct Command {
    step: u64,
    request: ArmCommandRequest,
    received: Instant,
}

/// The physics thread: the simulation stepped in lock step or paced by the wall clock, its
/// sensors published.
struct Physics {
    sim: Simulation,
    params: Params,
    /// New parameter sets (the run-time settable ones apply from the next step).
    params_rx: tokio::sync::watch::Receiver<std::sync::Arc<Params>>,
    outputs: Outputs,
    commands: mpsc::Receiver<Command>,
    requests: mpsc::Receiver<Request>,
    shutdown: epc_ros::Shutdown,
    logger: Logger,
    /// Time and step numbering before the last reset, so both stay monotonic.
    base_ns: i64,
    base_step: u64,
    last_cmd: ArmCommand,
    ft: FtAverager,
    timing: Timing,
    /// Realtime mode: the wall-clock start and the steps paced since.
    start: Instant,
    rt_step: u64,
    /// When the last `arm/command` arrived (None: none yet; the arm holds until the first).
    last_command_at: Option<Instant>,
    /// Commands lost for `command_lost_s`: the arm holds until they resume.
    lost: Option<Lost>,
    /// The e-stop latch (`epc_ros::estop`): while engaged the arm holds and the base brakes,
    /// whatever is commanded.
    estop: EStop,
    estopped: bool,
    pacing: Pacing,
    /// The floor camera's schedule (omni base with `floor_camera`), else None.
    camera: Option<camera::CameraFeed>,
    /// The tilting laser's and the front camera's schedules, if either is enabled.
    perception: Option<perception::PerceptionFeed>,
    /// The robot's movable sensor-mount joints, for `/tf`.
    mounts: Mounts,
}

/// Commands stopped for `command_lost_s`: the arm holds (MODE_HOLD), and in lock step the steps are
/// paced by the wall clock from `anchor` so that `/clock` goes on.
struct Lost {
    anchor: Instant,
    steps: u64,
    /// The first step without a command: an answer to it or a later step ends the loss.
    since_step: u64,
}

/// The lift and the laser tilt as `/tf` transforms (the fixed joints go on `/tf_static` once).
struct Mounts {
    kinematics: robot_model::RobotKinematics,
    torso_from_laser_joint: nalgebra::Isometry3<f64>,
    laser_axis: nalgebra::Unit<nalgebra::Vector3<f64>>,
}

impl Mounts {
    fn new(model: &robot_model::RobotModel) -> anyhow::Result<Self> {
        let j = model.joint(frames::LASER_TILT_JOINT)?;
        if model.links[j.parent].name != frames::TORSO {
            anyhow::bail!("`{}` must hang from `{}`", frames::LASER_TILT_JOINT, frames::TORSO);
        }
        Ok(Self {
            kinematics: robot_model::RobotKinematics::new(model)?,
            torso_from_laser_joint: j.parent_from_joint,
            laser_axis: j.axis,
        })
    }

    fn message(&self, stamp_ns: i64, torso_m: f64, tilt_rad: f64) -> Option<TFMessage> {
        let base_from_torso = self.kinematics.base_from_torso(torso_m).ok()?;
        let torso_from_laser =
            self.torso_from_laser_joint * nalgebra::UnitQuaternion::from_axis_angle(&self.laser_axis, tilt_rad);
        Some(TFMessage {
            transforms: vec![
                transform_stamped_msg(stamp_ns, frames::BASE, frames::TORSO, &base_from_torso),
                transform_stamped_msg(stamp_ns, frames::TORSO, frames::LASER, &torso_from_laser),
            ],
        })
    }
}

/// Every fixed joint of the URDF as `parent -> child` on `/tf_static` (REP-105; tf2's static
/// broadcaster QoS: reliable, transient local, so late subscribers get it).
fn static_transforms(model: &robot_model::RobotModel) -> TFMessage {
    let transforms = model
        .joints
        .iter()
        .filter(|j| j.kind == robot_model::JointKind::Fixed)
        .map(|j| {
            transform_stamped_msg(0, &model.links[j.parent].name, &model.links[j.child].name, &j.parent_from_joint)
        })
        .collect();
    TFMessage { transforms }
}

/// What the loop derives from the parameters, recomputed only when they change.
struct Pacing {
    /// The sensors and ground truth go out every this many steps (`joint_states_rate_hz`).
    sensor_every_steps: u64,
    command_timeout: Duration,
    command_lost: Duration,
    report_period: Duration,
    /// The physics step (ns); `dt_s` is read once at start.
    dt_ns: i64,
}

impl Pacing {
    fn of(p: &Params) -> Self {
        Self {
            sensor_every_steps: ((1.0 / p.joint_states_rate_hz) / p.sim.dt_s).round().max(1.0) as u64,
            command_timeout: Duration::from_secs_f64(p.command_timeout_s),
            command_lost: Duration::from_secs_f64(p.command_lost_s),
            report_period: Duration::from_secs_f64(p.report_period_s),
            dt_ns: (p.sim.dt_s * 1e9).round() as i64,
        }
    }
}

impl Physics {
    /// Until shutdown: requests, state out, the step's command, one physics step.
    fn run(mut self) {
        let (mut last_report, mut report_at) = (Instant::now(), Instant::now() + self.pacing.report_period);
        while !self.shutdown.is_requested() {
            if self.params_rx.has_changed().unwrap_or(false) {
                let p = self.params_rx.borrow_and_update().clone();
                self.params.command_timeout_s = p.command_timeout_s;
                self.params.command_lost_s = p.command_lost_s;
                self.params.joint_states_rate_hz = p.joint_states_rate_hz;
                self.params.report_period_s = p.report_period_s;
                self.pacing = Pacing::of(&self.params);
            }
            self.serve_requests();
            self.follow_estop();
            let (step, published) = self.publish_state();
            let connected = match self.params.mode {
                Mode::Lockstep => self.await_command(step, published),
                Mode::Realtime => self.pace_realtime(),
            };
            if !connected {
                return;
            }
            let command = if self.estopped { ArmCommand::hold() } else { self.last_cmd };
            self.sim.step(&command);
            self.timing.steps += 1;
            if Instant::now() >= report_at {
                let now = Instant::now();
                let cam = self.sensor_report();
                self.timing.report(&self.logger, &self.params.mode, now.duration_since(last_report).as_secs_f64(), cam);
                (last_report, report_at) = (now, now + self.pacing.report_period);
            }
        }
        let cam = self.sensor_report();
        self.timing.report(
            &self.logger,
            &self.params.mode,
            Instant::now().duration_since(last_report).as_secs_f64(),
            cam,
        );
    }

    /// The sensor threads' part of the timing report.
    fn sensor_report(&mut self) -> String {
        let floor = self.camera.as_mut().map(camera::CameraFeed::report).unwrap_or_default();
        let perception = self.perception.as_mut().map(perception::PerceptionFeed::report).unwrap_or_default();
        format!("{floor}{perception}")
    }

    /// The e-stop's edges: engaged, the base is commanded to a stop at once (and `cmd_vel` and
    /// `torso/command` are ignored, [`Physics::serve_requests`]); the arm holds in the step.
    fn follow_estop(&mut self) {
        let engaged = self.estop.engaged();
        if engaged.is_some() == self.estopped {
            return;
        }
        self.estopped = engaged.is_some();
        match engaged {
            Some(why) => {
                if self.sim.omni_base().is_some() {
                    let _ = self.sim.command_base(PlanarTwist { vx_m_per_s: 0.0, vy_m_per_s: 0.0, wz_rad_per_s: 0.0 });
                }
                let torso = self.sim.state().torso_position_m;
                let _ = self.sim.set_torso_target(torso);
                let t = (self.base_ns as f64) * 1e-9 + self.sim.time_s();
                self.logger.warn(&format!(
                    "{why} at {t:.3} s sim time: the arm holds (MODE_HOLD), the base brakes, the lift stops"
                ));
            }
            None => self.logger.info("e-stop reset: commands are applied again"),
        }
    }

    /// The services' and the torso's requests, between two steps.
    fn serve_requests(&mut self) {
        while let Ok(r) = self.requests.try_recv() {
            match r {
                Request::CmdVel(_) | Request::Torso(_) if self.estopped => {
                    self.logger
                        .warn_throttled("estop_ignored", "cmd_vel / torso/command ignored: the e-stop is engaged");
                }
                Request::CmdVel([vx, vy, wz]) => {
                    let twist = PlanarTwist { vx_m_per_s: vx, vy_m_per_s: vy, wz_rad_per_s: wz };
                    if let Err(e) = self.sim.command_base(twist) {
                        self.logger.warn_throttled("cmd_vel", &format!("cmd_vel refused: {e}"));
                    }
                }
                Request::Torso(m) => {
                    if let Err(e) = self.sim.set_torso_target(m) {
                        self.logger.warn(&format!("torso/command {m} m refused (keeping the last target): {e}"));
                    }
                }
                Request::Wrench { req, reply } => {
                    let _ = reply.send(services::apply_wrench(&mut self.sim, &req));
                }
                Request::Tare { reply } => {
                    self.sim.tare_ft();
                    let _ = reply.send(Ok("F/T sensor tared".into()));
                }
                Request::Reset { req, reply } => {
                    let before_ns = self.base_ns + (self.sim.time_s() * 1e9).round() as i64;
                    let before_step = self.base_step + self.sim.step_count();
                    let result = services::reset(&mut self.sim, &self.params, &req);
                    self.ft.clear();
                    if let Some(c) = &mut self.camera {
                        c.clear();
                    }
                    if let Some(p) = &mut self.perception {
                        p.clear();
                    }
                    if result.is_ok() {
                        (self.base_ns, self.base_step) = (before_ns, before_step);
                        self.last_cmd = ArmCommand::hold();
                        while self.commands.try_recv().is_ok() {}
                    }
                    let _ = reply.send(result);
                }
            }
        }
    }

    /// `/clock` and `arm/state` of the current step, and at `joint_states_rate_hz` the other
    /// sensors and the ground truth. Returns the step number and when its state went out.
    fn publish_state(&mut self) -> (u64, Instant) {
        let s = self.sim.state();
        let step = self.base_step + s.step;
        let now_ns = self.base_ns + (s.time_s * 1e9).round() as i64;
        let _ = self.outputs.clock.publish(Clock { clock: ns_to_time(now_ns) });
        let msg = arm_state_msg(now_ns, step, &s.position_rad, &s.velocity_rad_per_s, &s.effort_nm, s.torso_position_m);
        let published = Instant::now();
        if let Err(e) = self.outputs.state.publish(msg) {
            self.logger.warn_throttled("state_pub", &format!("cannot publish arm/state: {e:?}"));
        }
        self.ft.push(&s);
        if s.step.is_multiple_of(self.pacing.sensor_every_steps) {
            if let Some(w) = self.ft.take_mean() {
                let _ = self.outputs.ft.publish(wrench_msg(now_ns, &w));
            }
            let js = joint_state_msg(now_ns, &s.position_rad, &s.velocity_rad_per_s, &s.effort_nm, s.torso_position_m);
            let _ = self.outputs.joint_states.publish(js);
            self.outputs.publish_truth(now_ns, &self.sim.ground_truth());
            if let Some(base) = self.sim.omni_base() {
                let _ = self.outputs.wheel_odom.publish(wheel_odometry_msg(now_ns, &base.odometry()));
            }
            let tilt = self.perception.as_ref().map_or(0.0, |p| p.tilt_rad);
            if let Some(tf) = self.mounts.message(now_ns, s.torso_position_m, tilt) {
                let _ = self.outputs.tf.publish(tf);
            }
        }
        if let Some(p) = &mut self.perception {
            p.on_step(&self.sim, s.step, now_ns);
        }
        if let Some(c) = &mut self.camera {
            let sim = &self.sim;
            c.on_step(s.step, now_ns, || camera::world_from_base(sim));
        }
        (step, published)
    }

    /// Lock step: the command answering `step`, waited for at most `command_timeout_s` (then the
    /// last one again, and a missed deadline). Once no command has come for `command_lost_s`, the
    /// arm holds and the steps are paced by the wall clock ([`Physics::free_run`]) until one does.
    /// False when the subscription is gone.
    fn await_command(&mut self, step: u64, published: Instant) -> bool {
        if self.lost.is_some() {
            return self.free_run(step);
        }
        let deadline = Instant::now() + self.pacing.command_timeout;
        loop {
            match self.commands.recv_timeout(deadline.saturating_duration_since(Instant::now())) {
                Ok(c) if c.step == step => {
                    self.last_cmd = to_sim_command(c.request);
                    self.last_command_at = Some(Instant::now());
                    self.timing.round_trip_us.push(c.received.saturating_duration_since(published).as_secs_f64() * 1e6);
                    return true;
                }
                Ok(c) if c.step > step => {
                    // From the future cannot happen; take it rather than stall.
                    self.last_cmd = to_sim_command(c.request);
                    self.last_command_at = Some(Instant::now());
                    return true;
                }
                Ok(_) => continue, // an answer to an earlier step, arrived late
                Err(mpsc::RecvTimeoutError::Timeout) => {
                    self.timing.missed += 1;
                    self.check_lost(step);
                    return true;
                }
                Err(mpsc::RecvTimeoutError::Disconnected) => return false,
            }
        }
    }

    /// After `command_lost_s` without a command (once one has come): the arm holds.
    fn check_lost(&mut self, step: u64) {
        let Some(at) = self.last_command_at else { return };
        if self.lost.is_some() || at.elapsed() < self.pacing.command_lost {
            return;
        }
        self.last_cmd = ArmCommand::hold();
        self.lost = Some(Lost { anchor: Instant::now(), steps: 0, since_step: step });
        let pace = match self.params.mode {
            Mode::Lockstep => "; stepping at real-time pace until commands resume",
            Mode::Realtime => "",
        };
        self.logger.warn(&format!(
            "no arm/command for {:.3} s (> command_lost_s = {} s; is arm_impedance running?): the arm holds (MODE_HOLD){pace}",
            at.elapsed().as_secs_f64(),
            self.params.command_lost_s
        ));
    }

    /// A command arrived: a loss, if any, ends.
    fn commands_resumed(&mut self) {
        self.last_command_at = Some(Instant::now());
        if let Some(l) = self.lost.take() {
            self.logger.info(&format!(
                "arm/command resumed after {:.2} s of holding: commanding again",
                l.anchor.elapsed().as_secs_f64()
            ));
        }
    }

    /// Lock step with commands lost: a command answering the first step without one, or a later
    /// step, ends the loss; until then the arm holds and each step waits for its 1 ms of wall time.
    fn free_run(&mut self, step: u64) -> bool {
        let since = self.lost.as_ref().map_or(step, |l| l.since_step);
        loop {
            match self.commands.try_recv() {
                Ok(c) if c.step >= since => {
                    self.last_cmd = to_sim_command(c.request);
                    self.commands_resumed();
                    return true;
                }
                Ok(_) => continue,
                Err(mpsc::TryRecvError::Empty) => break,
                Err(mpsc::TryRecvError::Disconnected) => return false,
            }
        }
        let dt_ns = self.pacing.dt_ns as u64;
        if let Some(l) = &mut self.lost {
            l.steps += 1;
            let target = l.anchor + Duration::from_nanos(l.steps * dt_ns);
            let now = Instant::now();
            if target > now {
                std::thread::sleep(target - now);
            }
        }
        true
    }

    /// Realtime: the newest command (zero-order hold; the arm holds once none has come for
    /// `command_lost_s`), then sleep to this step's 1 ms deadline.
    fn pace_realtime(&mut self) -> bool {
        let mut arrived = false;
        while let Ok(c) = self.commands.try_recv() {
            self.last_cmd = to_sim_command(c.request);
            arrived = true;
        }
        if arrived {
            self.commands_resumed();
        } else {
            let step = self.base_step + self.sim.step_count();
            self.check_lost(step);
        }
        self.rt_step += 1;
        let dt_ns = self.pacing.dt_ns;
        let target = self.start + Duration::from_nanos((self.rt_step as i64 * dt_ns) as u64);
        let now = Instant::now();
        if target > now {
            std::thread::sleep(target - now);
        }
        let late = Instant::now().saturating_duration_since(target);
        self.timing.lateness_us.push(late.as_secs_f64() * 1e6);
        if late > Duration::from_nanos(dt_ns as u64) {
            self.timing.missed += 1;
        }
        true
    }
}

/// `arm/command`: each command through its conversion rule; a refused one answers its step as
/// MODE_HOLD (the safe state; the lock step must not stall).
fn spawn_commands(node: &mut EpcNode<Params>, tx: mpsc::Sender<Command>) -> anyhow::Result<()> {
    let commands = node.subscription::<ArmCommandMsg>("arm/command", qos::reliable_depth(100))?;
    let mut guard = InputGuard::new(&node.resolve("arm/command")?.to_string());
    let logger = node.logger();
    tokio::spawn(async move {
        let mut stream = Box::pin(commands.async_stream());
        while let Some(sample) = stream.next().await {
            let msg = match sample {
                Ok((msg, _)) => msg,
                Err(e) => {
                    logger.warn_throttled("cmd_rx", &format!("arm/command: cannot read sample: {e:?}"));
                    continue;
                }
            };
            let request = guard
                .admit(ArmCommandRequest::from_msg(&msg), |t| logger.warn(&format!("{t}; holding")))
                .unwrap_or(ArmCommandRequest::Hold);
            if tx.send(Command { step: msg.step, request, received: Instant::now() }).is_err() {
                return;
            }
        }
    });
    Ok(())
}

/// `torso/command`: a finite target goes to the simulation (which refuses one out of reach).
fn spawn_torso(node: &mut EpcNode<Params>, tx: mpsc::Sender<Request>) -> anyhow::Result<()> {
    let torso = node.subscription::<Float64>("torso/command", qos::reliable())?;
    let mut guard = InputGuard::new(&node.resolve("torso/command")?.to_string());
    let logger = node.logger();
    tokio::spawn(async move {
        let mut stream = Box::pin(torso.async_stream());
        while let Some(sample) = stream.next().await {
            let Ok((msg, _)) = sample else {
                logger.warn_throttled("torso_rx", "torso/command: cannot read sample");
                continue;
            };
            if let Some(m) =
                guard.admit(torso_command_m(&msg), |t| logger.warn(&format!("{t} (keeping the last target)")))
            {
                let _ = tx.send(Request::Torso(m));
            }
        }
    });
    Ok(())
}

/// `cmd_vel` (geometry_msgs/Twist in `base_link`): a finite planar twist goes to the omni base
/// (which clamps it to its limits and brakes when they stop for its timeout); a refused one is
/// logged and the base keeps its last command until that timeout.
fn spawn_cmd_vel(node: &mut EpcNode<Params>, tx: mpsc::Sender<Request>) -> anyhow::Result<()> {
    let cmd_vel = node.subscription::<Twist>("cmd_vel", qos::reliable())?;
    let mut guard = InputGuard::new(&node.resolve("cmd_vel")?.to_string());
    let logger = node.logger();
    tokio::spawn(async move {
        let mut stream = Box::pin(cmd_vel.async_stream());
        while let Some(sample) = stream.next().await {
            let Ok((msg, _)) = sample else {
                logger.warn_throttled("cmd_vel_rx", "cmd_vel: cannot read sample");
                continue;
            };
            let admitted =
                guard.admit(planar_twist(&msg), |t| logger.warn(&format!("{t} (the base brakes when commands stop)")));
            if let Some(t) = admitted {
                let _ = tx.send(Request::CmdVel(t));
            }
        }
    });
    Ok(())
}

/// `wheel_odom`: the base's wheel odometry (drifting with its slip), `base_link` in `odom`.
fn wheel_odometry_msg(stamp_ns: i64, o: &WheelOdometry) -> Odometry {
    let t = o.twist;
    let sample = OdometrySample::planar(
        [o.pose.x_m, o.pose.y_m, o.pose.yaw_rad],
        [t.vx_m_per_s, t.vy_m_per_s, t.wz_rad_per_s],
        [o.position_std_m.max(1e-4), o.yaw_std_rad.max(1e-4)],
        [0.01, 0.02],
    );
    odometry_sample_msg(stamp_ns, "odom", frames::BASE, &sample)
}

/// Serves `name`: each request goes to the physics thread as `request(req, reply)`, the outcome
/// back as `response(success, message)`, logged.
fn spawn_service<S: RosService + 'static>(
    node: &mut EpcNode<Params>,
    name: &'static str,
    tx: mpsc::Sender<Request>,
    request: fn(S::Request, Reply) -> Request,
    response: fn(bool, String) -> S::Response,
) -> anyhow::Result<()> {
    let server = node.service_server::<S>(name)?;
    let logger = node.logger();
    tokio::spawn(epc_ros::service::serve::<S, _, _>(server, logger.clone(), name.into(), move |req| {
        let (tx, logger) = (tx.clone(), logger.clone());
        async move {
            let (reply, answer) = oneshot::channel();
            let stopped = || Err("the simulation stopped".to_string());
            let result = if tx.send(request(req, reply)).is_ok() {
                answer.await.unwrap_or_else(|_| stopped())
            } else {
                stopped()
            };
            match result {
                Ok(message) => {
                    logger.info(&format!("{name}: {message}"));
                    response(true, message)
                }
                Err(message) => {
                    logger.warn(&format!("{name}: refused: {message}"));
                    response(false, message)
                }
            }
        }
    }));
    Ok(())
}

fn spawn_services(node: &mut EpcNode<Params>, tx: &mpsc::Sender<Request>) -> anyhow::Result<()> {
    spawn_service::<ResetSimulation>(
        node,
        "~/reset",
        tx.clone(),
        |req, reply| Request::Reset { req, reply },
        |success, message| ResetSimulationResponse { success, message },
    )?;
    spawn_service::<ApplyWrench>(
        node,
        "~/apply_wrench",
        tx.clone(),
        |req, reply| Request::Wrench { req, reply },
        |success, message| ApplyWrenchResponse { success, message },
    )?;
    spawn_service::<Trigger>(
        node,
        "~/tare_ft",
        tx.clone(),
        |_, reply| Request::Tare { reply },
        |success, message| TriggerResponse { success, message },
    )
}

/// Runs the node until SIGINT or SIGTERM.
pub async fn run() -> anyhow::Result<()> {
    let mut node = EpcNode::<Params>::from_env("mock_hardware")?;
    let logger = node.logger();
    let params = (*node.params()).clone();
    let sim = services::build_sim(&params.sim, &params.mechanism, params.start_back_m)
        .map_err(|e| anyhow::anyhow!("mechanism `{}`: {e}", params.mechanism))?;
    let outputs = Outputs::new(&mut node)?;
    let (cmd_tx, commands) = mpsc::channel::<Command>();
    let (req_tx, requests) = mpsc::channel::<Request>();
    spawn_commands(&mut node, cmd_tx)?;
    spawn_torso(&mut node, req_tx.clone())?;
    spawn_cmd_vel(&mut node, req_tx.clone())?;
    spawn_services(&mut node, &req_tx)?;
    let estop = EStop::spawn(&mut node)?;
    let (camera, camera_thread) = if params.floor_camera && params.sim.base_mode == BaseMode::Omni {
        let base_from_camera = base_from_floor_camera(sim.model())?;
        let period = Duration::from_secs_f64(params.report_period_s);
        let (feed, thread) =
            camera::start(&mut node, FloorCameraConfig::default(), base_from_camera, params.sim.dt_s, period)?;
        (Some(feed), Some(thread))
    } else {
        (None, None)
    };
    let period = Duration::from_secs_f64(params.report_period_s);
    let enabled = perception::Enabled { laser: params.tilt_laser, camera: params.front_camera };
    let (perception, perception_thread) = match perception::start(&mut node, enabled, &sim, period)? {
        Some((feed, thread)) => (Some(feed), Some(thread)),
        None => (None, None),
    };
    let mounts = Mounts::new(sim.model())?;
    let tf_static = node.publisher::<TFMessage>("/tf_static", qos::latched())?;
    tf_static
        .publish(static_transforms(sim.model()))
        .map_err(|e| anyhow::anyhow!("cannot publish /tf_static: {e:?}"))?;
    let shutdown = node.shutdown();
    let on = |b: bool| if b { "on" } else { "off" };
    logger.info(&format!(
        "ready: {} ({:?}, seed {}, dt {} s, floor camera {}, tilting laser {}, front camera {})",
        node.fully_qualified_name(),
        params.mode,
        params.sim.seed,
        params.sim.dt_s,
        on(camera.is_some()),
        on(params.tilt_laser.is_some()),
        on(params.front_camera.is_some()),
    ));
    let physics = Physics {
        sim,
        pacing: Pacing::of(&params),
        params,
        params_rx: node.params_watch(),
        outputs,
        commands,
        requests,
        shutdown: shutdown.clone(),
        logger: logger.clone(),
        base_ns: 0,
        base_step: 0,
        last_cmd: ArmCommand::hold(),
        ft: FtAverager::default(),
        timing: Timing::default(),
        start: Instant::now(),
        rt_step: 0,
        last_command_at: None,
        lost: None,
        estop,
        estopped: false,
        camera,
        perception,
        mounts,
    };
    let thread = std::thread::Builder::new().name("physics".into()).spawn(move || physics.run())?;
    shutdown.wait().await;
    logger.info("shutting down");
    let _ = tokio::task::spawn_blocking(move || {
        let _ = thread.join();
        // The physics thread's end drops the sensors' queues: their threads end too.
        let _ = camera_thread.map(std::thread::JoinHandle::join);
        let _ = perception_thread.map(std::thread::JoinHandle::join);
        // Keep /tf_static's writer alive to the end (transient local: late joiners get it).
        drop(tf_static);
    })
    .await;
    Ok(())
}
