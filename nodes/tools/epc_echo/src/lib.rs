//! `epc_echo`: the node layer's diagnostics node. It exercises every part of `epc_ros` the way
//! the product nodes will, so the rclpy harness can test the layer over DDS:
//!
//! | interface | name (relative, remappable) | type | behaviour |
//! |---|---|---|---|
//! | sub -> pub | `chatter` -> `chatter_echo` | std_msgs/String | echoed with the `prefix` parameter prepended |
//! | sub -> pub | `value` -> `value_echo` | std_msgs/Float64 | echoed times `gain`; non-finite input rejected |
//! | sub -> pub | `pose` -> `pose_echo` | geometry_msgs/PoseStamped | echoed; non-finite input rejected |
//! | sub -> pub | `kinematics` -> `kinematics_echo` | epc_msgs/MechanismKinematics | echoed; non-finite or unknown kind rejected |
//! | sub -> pub | `joint_equilibrium` -> `joint_equilibrium_echo` | epc_msgs/JointEquilibriumPoint | echoed; non-finite or mismatched lengths rejected |
//! | pub | `tick` | std_msgs/Header | at `tick_rate_hz` on the node clock: stamp = clock time, frame_id = tick count |
//! | service | `~/reset` | std_srvs/Trigger | resets the counters, reports them |
//! | service | `~/enable` | std_srvs/SetBool | turns echoing on or off |
//! | action | `~/self_test` | epc_msgs/SelfTest | `steps` checks `period` apart on the node clock; cancellable |

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;
use std::time::Duration;

use epc_msgs::epc_msgs::action::{SelfTest, SelfTestFeedback, SelfTestGoal, SelfTestResult};
use epc_msgs::epc_msgs::msg::{JointEquilibriumPoint, MechanismKinematics};
use epc_msgs::geometry_msgs::msg::PoseStamped;
use epc_msgs::std_msgs::msg::{Float64, Header, String as StringMsg};
use epc_msgs::std_srvs::srv::{SetBool, SetBoolResponse, Trigger, TriggerResponse};
use epc_msgs::RosMessage;
use epc_ros::action::{GoalContext, GoalOutcome};
use epc_ros::guard::{check_range, InputError, InputGuard};
use epc_ros::{qos, EpcNode, NodeParams, ParamSpec, ParamValues, Rate, RosClock};
use futures::StreamExt;

/// The parameters of `epc_echo`.
#[derive(Debug, Clone)]
pub struct EchoParams {
    /// Rate of `tick` (Hz, node clock).
    pub tick_rate_hz: f64,
    /// Factor on echoed std_msgs/Float64.
    pub gain: f64,
    /// Text prepended to echoed std_msgs/String.
    pub prefix: String,
}

impl NodeParams for EchoParams {
    fn declare() -> Vec<ParamSpec> {
        vec![
            ParamSpec::double("tick_rate_hz", 10.0, "Hz", "Rate of the tick topic on the node clock.")
                .range(0.1, 1000.0),
            ParamSpec::double("gain", 1.0, "1", "Factor applied to echoed std_msgs/Float64.").range(-100.0, 100.0),
            ParamSpec::string("prefix", "", "Text prepended to echoed std_msgs/String."),
        ]
    }

    fn from_values(v: &ParamValues) -> Result<Self, String> {
        let p = Self { tick_rate_hz: v.f64("tick_rate_hz")?, gain: v.f64("gain")?, prefix: v.string("prefix")? };
        if p.prefix.len() > 256 {
            return Err(format!("prefix is {} bytes long; at most 256", p.prefix.len()));
        }
        Ok(p)
    }
}

#[derive(Default)]
struct Counters {
    echoed: AtomicU64,
    rejected: AtomicU64,
    enabled: AtomicBool,
}

/// Echo `input` to `output` through `transform`, after the input guard and `check`.
fn spawn_echo<M: RosMessage>(
    node: &mut EpcNode<EchoParams>,
    input: &str,
    output: &str,
    counters: Arc<Counters>,
    check: fn(&M) -> Result<(), InputError>,
    transform: impl Fn(M, &EchoParams) -> M + Send + 'static,
) -> anyhow::Result<()> {
    let sub = node.subscription::<M>(input, qos::reliable())?;
    let publisher = node.publisher::<M>(output, qos::reliable())?;
    let topic = node.resolve(input)?.to_string();
    let store = node.param_store();
    let logger = node.logger();
    tokio::spawn(async move {
        let mut guard = InputGuard::new(&topic);
        let mut stream = Box::pin(sub.async_stream());
        while let Some(sample) = stream.next().await {
            let msg = match sample {
                Ok((msg, _)) => msg,
                Err(e) => {
                    logger.warn_throttled(&topic, &format!("{topic}: cannot read sample: {e:?}"));
                    continue;
                }
            };
            if guard.check(&msg, check, |text| logger.warn(text)).is_err() {
                counters.rejected.fetch_add(1, Ordering::Relaxed);
                continue;
            }
            if !counters.enabled.load(Ordering::Relaxed) {
                continue;
            }
            let params = store.snapshot();
            if let Err(e) = publisher.async_publish(transform(msg, &params)).await {
                logger.warn_throttled("echo_pub", &format!("cannot publish echo: {e:?}"));
            } else {
                counters.echoed.fetch_add(1, Ordering::Relaxed);
            }
        }
    });
    Ok(())
}

fn no_check<M>(_: &M) -> Result<(), InputError> {
    Ok(())
}

/// The message rule of MechanismKinematics (in whatever frame it is echoed), and a plausible radius.
fn check_kinematics(m: &MechanismKinematics) -> Result<(), InputError> {
    msg_conversions::mechanism_estimate(m, &m.header.frame_id)?;
    check_range("radius", m.radius, 0.0, 1e3).map(|_| ())
}

/// The message rule of JointEquilibriumPoint.
fn check_jep(m: &JointEquilibriumPoint) -> Result<(), InputError> {
    msg_conversions::JepRequest::from_msg(m).map(|_| ())
}

fn check_self_test(goal: &SelfTestGoal) -> Result<(), String> {
    if !(1..=10_000).contains(&goal.steps) {
        return Err(format!("steps = {} is outside 1..=10000", goal.steps));
    }
    if !(goal.period >= 0.001 && goal.period <= 10.0) {
        return Err(format!("period = {} s is outside [0.001, 10]", goal.period));
    }
    Ok(())
}

async fn self_test(
    clock: RosClock,
    goal: SelfTestGoal,
    mut ctx: GoalContext<SelfTestFeedback>,
) -> GoalOutcome<SelfTestResult> {
    let mut rate = Rate::new(clock.clone(), Duration::from_secs_f64(goal.period));
    let mut first = None;
    let mut last = 0;
    for step in 1..=goal.steps {
        tokio::select! {
            tick = rate.tick() => {
                first.get_or_insert(tick.now_ns);
                last = tick.now_ns;
                ctx.feedback(SelfTestFeedback { step, stamp: epc_ros::clock::ns_to_time(tick.now_ns), status: format!("check {step}/{} ok", goal.steps) });
            }
            _ = ctx.cancelled() => {
                let elapsed = (last - first.unwrap_or(last)) as f64 * 1e-9;
                return GoalOutcome::Canceled(SelfTestResult { success: false, steps_done: step - 1, elapsed, message: "canceled".into() });
            }
        }
    }
    let elapsed = (last - first.unwrap_or(last)) as f64 * 1e-9;
    GoalOutcome::Succeeded(SelfTestResult {
        success: true,
        steps_done: goal.steps,
        elapsed,
        message: format!("{} checks passed", goal.steps),
    })
}

/// `tick`: a rate loop on the node clock that follows a changed `tick_rate_hz`.
fn spawn_tick(node: &mut EpcNode<EchoParams>) -> anyhow::Result<()> {
    let logger = node.logger();
    let tick_pub = node.publisher::<Header>("tick", qos::reliable())?;
    {
        let clock = node.clock();
        let mut params = node.params_watch();
        let shutdown = node.shutdown();
        let logger = logger.clone();
        tokio::spawn(async move {
            let mut count: u64 = 0;
            loop {
                let hz = params.borrow_and_update().tick_rate_hz;
                let mut rate = Rate::hz(clock.clone(), hz);
                loop {
                    tokio::select! {
                        tick = rate.tick() => {
                            count += 1;
                            let msg = Header { stamp: epc_ros::clock::ns_to_time(tick.now_ns), frame_id: count.to_string() };
                            if let Err(e) = tick_pub.async_publish(msg).await {
                                logger.warn_throttled("tick", &format!("cannot publish tick: {e:?}"));
                            }
                        }
                        changed = params.changed() => { if changed.is_err() { return; } break; }
                        _ = shutdown.wait() => return,
                    }
                }
            }
        });
    }
    Ok(())
}

/// `~/reset` (the counters) and `~/enable` (echo on or off).
fn spawn_services(node: &mut EpcNode<EchoParams>, counters: &Arc<Counters>) -> anyhow::Result<()> {
    let logger = node.logger();
    let reset = node.service_server::<Trigger>("~/reset")?;
    let c = counters.clone();
    tokio::spawn(epc_ros::service::serve::<Trigger, _, _>(reset, logger.clone(), "~/reset".into(), move |_| {
        let echoed = c.echoed.swap(0, Ordering::Relaxed);
        let rejected = c.rejected.swap(0, Ordering::Relaxed);
        std::future::ready(TriggerResponse { success: true, message: format!("echoed {echoed}, rejected {rejected}") })
    }));
    let enable = node.service_server::<SetBool>("~/enable")?;
    let c = counters.clone();
    tokio::spawn(epc_ros::service::serve::<SetBool, _, _>(enable, logger.clone(), "~/enable".into(), move |req| {
        let was = c.enabled.swap(req.data, Ordering::Relaxed);
        std::future::ready(SetBoolResponse {
            success: true,
            message: format!("echo was {}, now {}", on_off(was), on_off(req.data)),
        })
    }));

    Ok(())
}

/// Runs the node until SIGINT or SIGTERM.
pub async fn run() -> anyhow::Result<()> {
    let mut node = EpcNode::<EchoParams>::from_env("epc_echo")?;
    let logger = node.logger();
    let counters = Arc::new(Counters { enabled: AtomicBool::new(true), ..Default::default() });

    spawn_echo::<StringMsg>(&mut node, "chatter", "chatter_echo", counters.clone(), no_check, |m, p| StringMsg {
        data: format!("{}{}", p.prefix, m.data),
    })?;
    spawn_echo::<Float64>(&mut node, "value", "value_echo", counters.clone(), no_check, |m, p| Float64 {
        data: m.data * p.gain,
    })?;
    spawn_echo::<PoseStamped>(&mut node, "pose", "pose_echo", counters.clone(), no_check, |m, _| m)?;
    spawn_echo::<MechanismKinematics>(
        &mut node,
        "kinematics",
        "kinematics_echo",
        counters.clone(),
        check_kinematics,
        |m, _| m,
    )?;
    spawn_echo::<JointEquilibriumPoint>(
        &mut node,
        "joint_equilibrium",
        "joint_equilibrium_echo",
        counters.clone(),
        check_jep,
        |m, _| m,
    )?;

    spawn_tick(&mut node)?;
    spawn_services(&mut node, &counters)?;

    let server = node.action_server::<SelfTest>("~/self_test")?;
    let clock = node.clock();
    tokio::spawn(epc_ros::action::serve::<SelfTest, _, _, _>(
        server,
        logger.clone(),
        node.shutdown(),
        check_self_test,
        move |goal, ctx| self_test(clock.clone(), goal, ctx),
    ));

    logger.info(&format!("ready: {} (use_sim_time={})", node.fully_qualified_name(), node.clock().is_sim()));
    node.shutdown().wait().await;
    logger.info("shutting down");
    Ok(())
}

fn on_off(b: bool) -> &'static str {
    if b {
        "on"
    } else {
        "off"
    }
}
