//! `mock_hardware`: the simulated robot (`mock_hardware_core`: rapier multibody arm on the torso lift on the
//! base, series elastic actuators, sensors) as the robot's hardware node.
//!
//! | interface | name | type | rate / QoS |
//! |---|---|---|---|
//! | pub | `arm/state` | epc_msgs/ArmState | every physics step (1 kHz sim time), reliable |
//! | pub | `/joint_states` | sensor_msgs/JointState (arm_j0..6, torso_lift_joint) | `joint_states_rate_hz` (100), reliable |
//! | pub | `/clock` | rosgraph_msgs/Clock | every step, reliable depth 1 |
//! | pub | `ground_truth/joint_states` | sensor_msgs/JointState (true values, spring torques) | `joint_states_rate_hz` |
//! | pub | `ground_truth/hook_tip` | geometry_msgs/PoseStamped (frame `world`) | `joint_states_rate_hz` |
//! | pub | `ft/wrench` | geometry_msgs/WrenchStamped (frame `ft_sensor_link`) | `joint_states_rate_hz`, the mean of the 1 kHz samples since the last message |
//! | pub | `ground_truth/odom` | nav_msgs/Odometry (`odom` -> `base_link`; the fixed base: odom = world) | `joint_states_rate_hz` |
//! | pub | `ground_truth/mechanism` | sensor_msgs/JointState (the mechanism's joint: opening rad or m, rate) | `joint_states_rate_hz`, only with a mechanism |
//! | pub | `ground_truth/mechanism_axis` | geometry_msgs/PointStamped (frame `world`): a point on the mechanism's joint axis (a door's hinge) | `joint_states_rate_hz`, only with a mechanism |
//! | sub | `arm/command` | epc_msgs/ArmCommand | reliable |
//! | sub | `torso/command` | std_msgs/Float64 [m] | reliable |
//! | service | `~/reset` | epc_msgs/ResetSimulation | |
//! | service | `~/apply_wrench` | epc_msgs/ApplyWrench | |
//! | service | `~/tare_ft` | std_srvs/Trigger | zero the F/T sensor in its current load, as its driver does |
//!
//! Mechanisms (`mechanism` parameter, or `mechanisms` of `~/reset`): a file of
//! `urdf/mechanisms/` (by name, e.g. `right_door_1`, or a path). The robot then starts hooked on
//! its handle at the paper's target position 2 (`mock_hardware_core::scenario`), with the hook orientation
//! the file names, overriding `initial_position_deg` and `initial_torso_m`.
//!
//! F/T convention: the force and torque the environment exerts on the hook, in `ft_sensor_link`,
//! torque about its origin; tared at start (hook weight, bias), noisy (see `mock_hardware_core`).
//!
//! Modes (`mode` parameter):
//! - `lockstep` (default): after publishing the state of step k, the simulation waits for the
//!   `arm/command` whose `step` is k, at most `command_timeout_s` of wall time; on timeout it
//!   applies the last command and counts a missed deadline. Results do not depend on host timing:
//!   the same seed and commands give the same trajectory. The command round trip (wall time from
//!   publishing the state of step k to the subscription receiving the command for step k) is
//!   reported.
//! - `realtime`: the simulation is paced by the wall clock (a dedicated thread sleeping to each
//!   1 ms deadline), commands are zero-order held, and the loop's lateness is reported.
//!
//! Time: `/clock` and every stamp are simulated time, monotonic across resets (a reset does not
//! send time backwards); `step` numbers are monotonic too, so a late command from before a reset
//! can never be taken for a new one. The physics runs in its own thread; services and
//! subscriptions hand it requests between steps.

use std::sync::mpsc;
use std::time::{Duration, Instant};

use epc_msgs::epc_msgs::msg::{ArmCommand as ArmCommandMsg, ArmState as ArmStateMsg};
use epc_msgs::epc_msgs::srv::{ApplyWrench, ApplyWrenchResponse, ResetSimulation, ResetSimulationResponse};
use epc_msgs::geometry_msgs::msg::{
    Point, PointStamped, Pose, PoseStamped, PoseWithCovariance, Quaternion, Twist, TwistWithCovariance,
    Vector3 as Vector3Msg, Wrench, WrenchStamped,
};
use epc_msgs::nav_msgs::msg::Odometry;
use epc_msgs::rosgraph_msgs::msg::Clock;
use epc_msgs::sensor_msgs::msg::JointState;
use epc_msgs::std_msgs::msg::{Float64, Header};
use epc_msgs::std_srvs::srv::{Trigger, TriggerResponse};
use epc_ros::clock::ns_to_time;
use epc_ros::guard::first_non_finite;
use epc_ros::log::Logger;
use epc_ros::{qos, EpcNode, NodeParams, ParamSpec, ParamValues};
use futures::StreamExt;
use mock_hardware_core::mechanism::MechanismSpec;
use mock_hardware_core::{hooked_start, ArmCommand, SimConfig, Simulation, TargetPosition};
use nalgebra::Vector3;
use tokio::sync::oneshot;

#[derive(Debug, Clone, PartialEq)]
enum Mode {
    Lockstep,
    Realtime,
}

#[derive(Debug, Clone)]
struct Params {
    /// `lockstep` or `realtime`. Default lockstep. Read-only.
    mode: Mode,
    /// [s] Lock step: wall time to wait for the command of a step. Default 0.1.
    command_timeout_s: f64,
    /// [Hz] Rate of /joint_states and ground truth. Default 100.
    joint_states_rate_hz: f64,
    /// The simulation's configuration (from `sim_config_file`, then `seed`). Read-only.
    sim: SimConfig,
    /// [s] Period of the timing/missed-deadline report in the log. Default 10.
    report_period_s: f64,
    /// The mechanism to start hooked on (name in `urdf/mechanisms` or a path); empty = none.
    mechanism: String,
}

/// Directory of the mechanism files shipped with the repository.
const MECHANISM_DIR: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../../urdf/mechanisms");

/// A mechanism by name (`right_door_1`) or path.
fn load_mechanism(name: &str) -> Result<MechanismSpec, String> {
    let path = if name.ends_with(".urdf") || name.contains('/') {
        name.to_string()
    } else {
        format!("{MECHANISM_DIR}/{name}.urdf")
    };
    MechanismSpec::from_file(&path).map_err(|e| e.to_string())
}

/// The simulation hooked on `mechanism` at target position 2 (or without a mechanism).
fn build_sim(cfg: &SimConfig, mechanism: &str) -> Result<Simulation, String> {
    if mechanism.is_empty() {
        return Simulation::new(cfg.clone()).map_err(|e| e.to_string());
    }
    let spec = load_mechanism(mechanism)?;
    let model = robot_model::RobotModel::epc_robot().map_err(|e| e.to_string())?;
    let hook = spec.hook;
    let start = hooked_start(&model, cfg, spec, hook, &TargetPosition::TARGET_2).map_err(|e| e.to_string())?;
    let mut sim = Simulation::new(start.sim_config(cfg)).map_err(|e| e.to_string())?;
    sim.set_mechanism(Some(start.placed), 0.0).map_err(|e| e.to_string())?;
    Ok(sim)
}

impl NodeParams for Params {
    fn declare() -> Vec<ParamSpec> {
        let d = SimConfig::default();
        vec![
            ParamSpec::string("mode", "lockstep", "lockstep: each step waits for its command; realtime: paced by the wall clock.").read_only(),
            ParamSpec::double("command_timeout_s", 0.1, "s", "Lock step: wall time to wait for a step's command before reusing the last one (a missed deadline).").range(0.0001, 10.0),
            ParamSpec::double("joint_states_rate_hz", 100.0, "Hz", "Rate of /joint_states and the ground-truth topics (sim time).").range(1.0, 1000.0),
            ParamSpec::string("sim_config_file", "", "YAML file with mock_hardware_core's SimConfig fields (SEA parameters, noise, ...); empty = the documented model.").read_only(),
            ParamSpec::integer("seed", d.seed as i64, "", "Seed of the sensor noise; the same seed and commands give the same run.").range(0.0, 9.0e15).read_only(),
            ParamSpec::double_array("initial_position_deg", &d.initial_position_rad.map(f64::to_degrees), "deg", "Arm configuration J0..J6 at start.").read_only(),
            ParamSpec::double("initial_torso_m", d.initial_torso_position_m, "m", "Torso lift position at start (above its lower limit).").range(0.0, 0.8).read_only(),
            ParamSpec::double("report_period_s", 10.0, "s", "Period of the timing report in the log (wall time).").range(0.5, 3600.0),
            ParamSpec::string("mechanism", "", "Mechanism to start hooked on at target position 2: a name in urdf/mechanisms (e.g. right_door_1) or a URDF path; empty = none.").read_only(),
        ]
    }

    fn from_values(v: &ParamValues) -> Result<Self, String> {
        let mode = match v.string("mode")?.as_str() {
            "lockstep" => Mode::Lockstep,
            "realtime" => Mode::Realtime,
            other => return Err(format!("mode `{other}`: expected lockstep or realtime")),
        };
        let file = v.string("sim_config_file")?;
        let mut sim: SimConfig = if file.is_empty() {
            SimConfig::default()
        } else {
            let text = std::fs::read_to_string(&file).map_err(|e| format!("sim_config_file {file}: {e}"))?;
            serde_yaml::from_str(&text).map_err(|e| format!("sim_config_file {file}: {e}"))?
        };
        sim.seed = v.i64("seed")? as u64;
        let q = v.f64_n::<7>("initial_position_deg")?;
        sim.initial_position_rad = q.map(f64::to_radians);
        sim.initial_torso_position_m = v.f64("initial_torso_m")?;
        sim.validate().map_err(|e| e.to_string())?;
        Ok(Self {
            mode,
            command_timeout_s: v.f64("command_timeout_s")?,
            joint_states_rate_hz: v.f64("joint_states_rate_hz")?,
            sim,
            report_period_s: v.f64("report_period_s")?,
            mechanism: v.string("mechanism")?,
        })
    }
}

/// Requests from services and subscriptions, served by the physics thread between steps.
enum Request {
    Reset { req: epc_msgs::epc_msgs::srv::ResetSimulationRequest, reply: oneshot::Sender<Result<String, String>> },
    Wrench { req: epc_msgs::epc_msgs::srv::ApplyWrenchRequest, reply: oneshot::Sender<Result<String, String>> },
    Torso(f64),
    Tare { reply: oneshot::Sender<Result<String, String>> },
}

struct Outputs {
    state: ros2_client::Publisher<ArmStateMsg>,
    joint_states: ros2_client::Publisher<JointState>,
    clock: ros2_client::Publisher<Clock>,
    truth_joints: ros2_client::Publisher<JointState>,
    truth_hook: ros2_client::Publisher<PoseStamped>,
    ft: ros2_client::Publisher<WrenchStamped>,
    truth_odom: ros2_client::Publisher<Odometry>,
    truth_mechanism: ros2_client::Publisher<JointState>,
    truth_axis: ros2_client::Publisher<PointStamped>,
}

fn to_sim_command(msg: &ArmCommandMsg) -> ArmCommand {
    match msg.mode {
        ArmCommandMsg::MODE_EFFORT => ArmCommand::effort(msg.effort, msg.position),
        _ => ArmCommand::hold(),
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
fn distribution(what: &str, samples: &mut Vec<f64>) -> String {
    let mut v = std::mem::take(samples);
    if v.is_empty() {
        return String::new();
    }
    v.sort_by(f64::total_cmp);
    let q = |p: f64| v[((v.len() - 1) as f64 * p) as usize];
    format!(", {what} p50 {:.0} us p99 {:.0} us max {:.0} us", q(0.5), q(0.99), v[v.len() - 1])
}

impl Timing {
    fn report(&mut self, logger: &Logger, mode: &Mode, elapsed_s: f64) {
        let lateness = distribution("wake lateness", &mut self.lateness_us);
        let round_trip = distribution("command round trip", &mut self.round_trip_us);
        logger.info(&format!(
            "{mode:?}: {} steps in {elapsed_s:.1} s wall ({:.2}x real time), {} missed deadlines{round_trip}{lateness}",
            self.steps,
            self.steps as f64 * 0.001 / elapsed_s.max(1e-9),
            self.missed
        ));
        self.steps = 0;
        self.missed = 0;
    }
}

fn joint_state(
    stamp: &epc_msgs::builtin_interfaces::msg::Time,
    q: &[f64; 7],
    qd: &[f64; 7],
    tau: &[f64; 7],
    torso: f64,
) -> JointState {
    let mut name: Vec<String> = Simulation::arm_joint_names().iter().map(|s| s.to_string()).collect();
    name.push("torso_lift_joint".into());
    let mut position = q.to_vec();
    position.push(torso);
    let mut velocity = qd.to_vec();
    velocity.push(0.0);
    let mut effort = tau.to_vec();
    effort.push(0.0);
    JointState { header: Header { stamp: stamp.clone(), frame_id: String::new() }, name, position, velocity, effort }
}

#[allow(clippy::too_many_arguments)]
fn physics_thread(
    mut sim: Simulation,
    params: Params,
    outputs: Outputs,
    commands: mpsc::Receiver<(ArmCommandMsg, Instant)>,
    requests: mpsc::Receiver<Request>,
    shutdown: epc_ros::Shutdown,
    logger: Logger,
) {
    let dt_ns = (params.sim.dt_s * 1e9).round() as i64;
    // Monotonic time and step numbering across resets.
    let mut base_ns: i64 = 0;
    let mut base_step: u64 = 0;
    let mut last_cmd = ArmCommand::hold();
    let publish_every = ((1.0 / params.joint_states_rate_hz) / params.sim.dt_s).round().max(1.0) as u64;
    let mut timing = Timing::default();
    let mut report_at = Instant::now() + Duration::from_secs_f64(params.report_period_s);
    let report_start = Instant::now();
    let mut last_report = report_start;
    let start = Instant::now();
    let mut rt_step: u64 = 0;
    // F/T samples since the last ft/wrench message (their mean is published).
    let mut ft_sum = [0.0; 6];
    let mut ft_n = 0u32;
    let timeout = Duration::from_secs_f64(params.command_timeout_s);
    while !shutdown.is_requested() {
        // Requests between steps.
        while let Ok(r) = requests.try_recv() {
            match r {
                Request::Torso(m) => {
                    if let Err(e) = sim.set_torso_target(m) {
                        logger.warn(&format!("torso/command {m}: {e}"));
                    }
                }
                Request::Wrench { req, reply } => {
                    let _ = reply.send(apply_wrench(&mut sim, &req));
                }
                Request::Tare { reply } => {
                    sim.tare_ft();
                    let _ = reply.send(Ok("F/T sensor tared".into()));
                }
                Request::Reset { req, reply } => {
                    let before_ns = base_ns + (sim.time_s() * 1e9).round() as i64;
                    let before_step = base_step + sim.step_count();
                    let result = reset(&mut sim, &params, &req);
                    ft_sum = [0.0; 6];
                    ft_n = 0;
                    if result.is_ok() {
                        base_ns = before_ns;
                        base_step = before_step;
                        last_cmd = ArmCommand::hold();
                        while commands.try_recv().is_ok() {}
                    }
                    let _ = reply.send(result);
                }
            }
        }
        let s = sim.state();
        let step = base_step + s.step;
        let now_ns = base_ns + (s.time_s * 1e9).round() as i64;
        let stamp = ns_to_time(now_ns);
        let header = Header { stamp: stamp.clone(), frame_id: String::new() };
        let _ = outputs.clock.publish(Clock { clock: stamp.clone() });
        let msg = ArmStateMsg {
            header,
            step,
            position: s.position_rad,
            velocity: s.velocity_rad_per_s,
            effort: s.effort_nm,
            torso_position: s.torso_position_m,
        };
        let published = Instant::now();
        if let Err(e) = outputs.state.publish(msg) {
            logger.warn_throttled("state_pub", &format!("cannot publish arm/state: {e:?}"));
        }
        for i in 0..3 {
            ft_sum[i] += s.ft_force_n[i];
            ft_sum[i + 3] += s.ft_torque_nm[i];
        }
        ft_n += 1;
        if s.step % publish_every == 0 {
            let m = |i: usize| ft_sum[i] / ft_n as f64;
            let _ = outputs.ft.publish(WrenchStamped {
                header: Header { stamp: stamp.clone(), frame_id: "ft_sensor_link".into() },
                wrench: Wrench {
                    force: Vector3Msg { x: m(0), y: m(1), z: m(2) },
                    torque: Vector3Msg { x: m(3), y: m(4), z: m(5) },
                },
            });
            ft_sum = [0.0; 6];
            ft_n = 0;
            let _ = outputs.joint_states.publish(joint_state(
                &stamp,
                &s.position_rad,
                &s.velocity_rad_per_s,
                &s.effort_nm,
                s.torso_position_m,
            ));
            let t = sim.ground_truth();
            let _ = outputs.truth_joints.publish(joint_state(
                &stamp,
                &t.position_rad,
                &t.velocity_rad_per_s,
                &t.spring_torque_nm,
                t.torso_position_m,
            ));
            let p = t.world_from_hook_tip;
            let (tr, r) = (p.translation.vector, p.rotation);
            let _ = outputs.truth_hook.publish(PoseStamped {
                header: Header { stamp: stamp.clone(), frame_id: "world".into() },
                pose: Pose {
                    position: Point { x: tr.x, y: tr.y, z: tr.z },
                    orientation: Quaternion { x: r.i, y: r.j, z: r.k, w: r.w },
                },
            });
            let b = t.world_from_base_link;
            let (bt, br) = (b.translation.vector, b.rotation);
            let _ = outputs.truth_odom.publish(Odometry {
                header: Header { stamp: stamp.clone(), frame_id: "odom".into() },
                child_frame_id: "base_link".into(),
                pose: PoseWithCovariance {
                    pose: Pose {
                        position: Point { x: bt.x, y: bt.y, z: bt.z },
                        orientation: Quaternion { x: br.i, y: br.j, z: br.k, w: br.w },
                    },
                    covariance: [0.0; 36],
                },
                twist: TwistWithCovariance { twist: Twist::default(), covariance: [0.0; 36] },
            });
            if let Some(m) = &t.mechanism {
                let _ = outputs.truth_mechanism.publish(JointState {
                    header: Header { stamp: stamp.clone(), frame_id: String::new() },
                    name: vec![m.joint.clone()],
                    position: vec![m.opening],
                    velocity: vec![m.opening_rate],
                    effort: vec![],
                });
                let a = m.axis_point_world_m;
                let _ = outputs.truth_axis.publish(PointStamped {
                    header: Header { stamp: stamp.clone(), frame_id: "world".into() },
                    point: Point { x: a.x, y: a.y, z: a.z },
                });
            }
        }
        // The command for this step.
        match params.mode {
            Mode::Lockstep => {
                let deadline = Instant::now() + timeout;
                let mut answered = false;
                loop {
                    let left = deadline.saturating_duration_since(Instant::now());
                    match commands.recv_timeout(left) {
                        Ok((c, received)) if c.step == step => {
                            last_cmd = to_sim_command(&c);
                            answered = true;
                            timing
                                .round_trip_us
                                .push(received.saturating_duration_since(published).as_secs_f64() * 1e6);
                            break;
                        }
                        Ok((c, _)) if c.step > step => {
                            // From the future cannot happen; take it rather than stall.
                            last_cmd = to_sim_command(&c);
                            answered = true;
                            break;
                        }
                        Ok(_) => continue, // an answer to an earlier step, arrived late
                        Err(mpsc::RecvTimeoutError::Timeout) => break,
                        Err(mpsc::RecvTimeoutError::Disconnected) => return,
                    }
                }
                if !answered {
                    timing.missed += 1;
                }
            }
            Mode::Realtime => {
                while let Ok((c, _)) = commands.try_recv() {
                    last_cmd = to_sim_command(&c);
                }
                rt_step += 1;
                let target = start + Duration::from_nanos((rt_step as i64 * dt_ns) as u64);
                let now = Instant::now();
                if target > now {
                    std::thread::sleep(target - now);
                }
                let late = Instant::now().saturating_duration_since(target);
                timing.lateness_us.push(late.as_secs_f64() * 1e6);
                if late > Duration::from_nanos(dt_ns as u64) {
                    timing.missed += 1;
                }
            }
        }
        sim.step(&last_cmd);
        timing.steps += 1;
        if Instant::now() >= report_at {
            let now = Instant::now();
            timing.report(&logger, &params.mode, now.duration_since(last_report).as_secs_f64());
            last_report = now;
            report_at = now + Duration::from_secs_f64(params.report_period_s);
        }
    }
    timing.report(&logger, &params.mode, Instant::now().duration_since(last_report).as_secs_f64());
}

fn apply_wrench(sim: &mut Simulation, req: &epc_msgs::epc_msgs::srv::ApplyWrenchRequest) -> Result<String, String> {
    if let Some((field, value)) = first_non_finite(req) {
        return Err(format!("field `{field}` is {value}"));
    }
    if !(req.frame_id.is_empty() || req.frame_id == "world") {
        return Err(format!("frame_id `{}`: only `world` is supported", req.frame_id));
    }
    let d = req.duration.sec as f64 + req.duration.nanosec as f64 * 1e-9;
    if d < 0.0 {
        return Err(format!("negative duration {d} s"));
    }
    let w = &req.wrench;
    sim.apply_external_wrench(
        &req.link_name,
        Vector3::new(w.force.x, w.force.y, w.force.z),
        Vector3::new(w.torque.x, w.torque.y, w.torque.z),
        d,
    )
    .map_err(|e| e.to_string())?;
    Ok(format!(
        "applying ({:.2}, {:.2}, {:.2}) N at {} for {}",
        w.force.x,
        w.force.y,
        w.force.z,
        req.link_name,
        if d == 0.0 { "until reset".to_string() } else { format!("{d} s") }
    ))
}

fn reset(
    sim: &mut Simulation,
    params: &Params,
    req: &epc_msgs::epc_msgs::srv::ResetSimulationRequest,
) -> Result<String, String> {
    if req.name.len() != req.position.len() {
        return Err(format!("{} names but {} positions", req.name.len(), req.position.len()));
    }
    if req.mechanisms.len() > 1 {
        return Err(format!("{} mechanisms: one at a time is simulated", req.mechanisms.len()));
    }
    if let Some(name) = req.mechanisms.first() {
        if name.contains('/') || name.ends_with(".urdf") {
            return Err(format!("mechanism `{name}`: a service request names a file of urdf/mechanisms, not a path"));
        }
        if !req.name.is_empty() {
            return Err("give either joint positions or a mechanism (it sets the hooked posture)".into());
        }
        let mut cfg = sim.config().clone();
        if req.seed != 0 {
            cfg.seed = req.seed;
        }
        *sim = build_sim(&cfg, name)?;
        return Ok(format!("hooked on `{name}` at target position 2, seed {}", sim.config().seed));
    }
    let mut q = params.sim.initial_position_rad;
    let mut torso = params.sim.initial_torso_position_m;
    let names = Simulation::arm_joint_names();
    for (n, &v) in req.name.iter().zip(&req.position) {
        if !v.is_finite() {
            return Err(format!("{n}: {v} is not finite"));
        }
        if n == "torso_lift_joint" {
            torso = v;
        } else if let Some(i) = names.iter().position(|j| j == n) {
            q[i] = v;
        } else {
            return Err(format!("unknown joint `{n}`"));
        }
    }
    if req.seed != 0 && req.seed != sim.config().seed {
        let mut cfg = sim.config().clone();
        cfg.seed = req.seed;
        let mechanism = sim.mechanism().cloned();
        *sim = Simulation::new(cfg).map_err(|e| e.to_string())?;
        if mechanism.is_some() {
            sim.set_mechanism(mechanism, 0.0).map_err(|e| e.to_string())?;
        }
    }
    sim.reset(&q, torso).map_err(|e| e.to_string())?;
    Ok(format!(
        "reset to q = {:?} deg, torso {torso:.3} m, seed {}",
        q.map(|v| (v.to_degrees() * 10.0).round() / 10.0),
        sim.config().seed
    ))
}

async fn run() -> anyhow::Result<()> {
    let mut node = EpcNode::<Params>::from_env("mock_hardware")?;
    let logger = node.logger();
    let params = (*node.params()).clone();
    let sim = build_sim(&params.sim, &params.mechanism)
        .map_err(|e| anyhow::anyhow!("mechanism `{}`: {e}", params.mechanism))?;
    let outputs = Outputs {
        state: node.publisher("arm/state", qos::reliable_depth(100))?,
        joint_states: node.publisher("/joint_states", qos::reliable())?,
        clock: node.publisher("/clock", qos::clock_publisher())?,
        truth_joints: node.publisher("ground_truth/joint_states", qos::reliable())?,
        truth_hook: node.publisher("ground_truth/hook_tip", qos::reliable())?,
        ft: node.publisher("ft/wrench", qos::reliable())?,
        truth_odom: node.publisher("ground_truth/odom", qos::reliable())?,
        truth_mechanism: node.publisher("ground_truth/mechanism", qos::reliable())?,
        truth_axis: node.publisher("ground_truth/mechanism_axis", qos::reliable())?,
    };
    // Each command with the wall time its sample was read (for the lock step's round trip).
    let (cmd_tx, cmd_rx) = mpsc::channel::<(ArmCommandMsg, Instant)>();
    let (req_tx, req_rx) = mpsc::channel::<Request>();

    let commands = node.subscription::<ArmCommandMsg>("arm/command", qos::reliable_depth(100))?;
    {
        let logger = logger.clone();
        let topic = node.resolve("arm/command")?.to_string();
        tokio::spawn(async move {
            let mut guard = epc_ros::guard::InputGuard::new(&topic);
            let mut stream = Box::pin(commands.async_stream());
            while let Some(sample) = stream.next().await {
                match sample {
                    Ok((mut c, _)) => {
                        // A non-finite command still answers its step (the lock step must not
                        // stall), as Hold: the safe state. The simulation would hold too.
                        if guard.check(&c, |_| Ok(()), |t| logger.warn(&format!("{t}; holding"))).is_err() {
                            c.mode = ArmCommandMsg::MODE_HOLD;
                        }
                        if cmd_tx.send((c, Instant::now())).is_err() {
                            return;
                        }
                    }
                    Err(e) => logger.warn_throttled("cmd_rx", &format!("{topic}: cannot read sample: {e:?}")),
                }
            }
        });
    }
    let torso = node.subscription::<Float64>("torso/command", qos::reliable())?;
    {
        let (tx, logger) = (req_tx.clone(), logger.clone());
        tokio::spawn(async move {
            let mut stream = Box::pin(torso.async_stream());
            while let Some(sample) = stream.next().await {
                match sample {
                    Ok((m, _)) if m.data.is_finite() => {
                        let _ = tx.send(Request::Torso(m.data));
                    }
                    Ok((m, _)) => {
                        logger.warn_throttled("torso", &format!("torso/command: {} is not finite; ignored", m.data))
                    }
                    Err(e) => logger.warn_throttled("torso_rx", &format!("torso/command: {e:?}")),
                }
            }
        });
    }
    macro_rules! service {
        ($srv:ty, $name:expr, $variant:ident, $resp:ident) => {{
            let server = node.service_server::<$srv>($name)?;
            let (tx, log) = (req_tx.clone(), logger.clone());
            tokio::spawn(epc_ros::service::serve::<$srv, _, _>(server, logger.clone(), $name.into(), move |req| {
                let (tx, log) = (tx.clone(), log.clone());
                async move {
                    let (reply, answer) = oneshot::channel();
                    let result = if tx.send(Request::$variant { req, reply }).is_ok() {
                        answer.await.unwrap_or_else(|_| Err("the simulation stopped".into()))
                    } else {
                        Err("the simulation stopped".into())
                    };
                    match result {
                        Ok(message) => {
                            log.info(&format!("{}: {message}", $name));
                            $resp { success: true, message }
                        }
                        Err(message) => {
                            log.warn(&format!("{}: refused: {message}", $name));
                            $resp { success: false, message }
                        }
                    }
                }
            }));
        }};
    }
    service!(ResetSimulation, "~/reset", Reset, ResetSimulationResponse);
    service!(ApplyWrench, "~/apply_wrench", Wrench, ApplyWrenchResponse);
    {
        let server = node.service_server::<Trigger>("~/tare_ft")?;
        let tx = req_tx.clone();
        tokio::spawn(epc_ros::service::serve::<Trigger, _, _>(
            server,
            logger.clone(),
            "~/tare_ft".into(),
            move |_req| {
                let tx = tx.clone();
                async move {
                    let (reply, answer) = oneshot::channel();
                    let result = if tx.send(Request::Tare { reply }).is_ok() {
                        answer.await.unwrap_or_else(|_| Err("the simulation stopped".into()))
                    } else {
                        Err("the simulation stopped".into())
                    };
                    match result {
                        Ok(message) => TriggerResponse { success: true, message },
                        Err(message) => TriggerResponse { success: false, message },
                    }
                }
            },
        ));
    }

    let shutdown = node.shutdown();
    logger.info(&format!(
        "ready: {} ({:?}, seed {}, dt {} s)",
        node.fully_qualified_name(),
        params.mode,
        params.sim.seed,
        params.sim.dt_s
    ));
    let thread = {
        let (shutdown, logger) = (shutdown.clone(), logger.clone());
        std::thread::Builder::new()
            .name("physics".into())
            .spawn(move || physics_thread(sim, params, outputs, cmd_rx, req_rx, shutdown, logger))?
    };
    shutdown.wait().await;
    logger.info("shutting down");
    let _ = tokio::task::spawn_blocking(move || thread.join()).await;
    Ok(())
}

fn main() -> std::process::ExitCode {
    epc_ros::node::run(run)
}
