//! `arm_impedance`: the arm's joint impedance controller (paper section IV; the law and its
//! constants are in `arm_impedance_core`). It answers every arm state step with a command, so it
//! runs at the hardware's rate (1 kHz) and, against the lock-step simulation, in lock step.
//!
//! | interface | name | type | QoS | |
//! |---|---|---|---|---|
//! | sub | `arm/state` | epc_msgs/ArmState | reliable, depth 10 | each hardware step |
//! | sub | `arm/jep` | epc_msgs/JointEquilibriumPoint | reliable | ~10 Hz from the CEP controller |
//! | pub | `arm/command` | epc_msgs/ArmCommand | reliable, depth 10 | one per state, `step` = the state's step |
//!
//! Safety: a JEP with a non-finite value, an unknown joint or mismatched lengths is rejected
//! (the previous JEP stays); a JEP outside the joint limits is clamped and the clamped joints are
//! reported; before the first JEP the arm holds its current position with gravity compensation;
//! a non-finite state is answered with `MODE_HOLD`; no state for `state_timeout_s` (steady
//! clock): the node says so and sends nothing (the hardware holds) until states resume.

use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use arm_impedance_core::{ImpedanceController, ImpedanceGains, ARM_JOINTS};
use epc_msgs::epc_msgs::msg::{ArmCommand, ArmState, JointEquilibriumPoint};
use epc_msgs::std_msgs::msg::Header;
use epc_ros::guard::InputGuard;
use epc_ros::{qos, EpcNode, NodeParams, ParamSpec, ParamValues};
use futures::StreamExt;

#[derive(Debug, Clone)]
struct Params {
    /// Kp J0..J4 (Nm/rad). Default: the paper's [20, 50, 15, 25, 2.5].
    gains: ImpedanceGains,
    /// [s] No arm state for this long (steady clock): stop commanding. Default 0.05.
    state_timeout_s: f64,
}

impl NodeParams for Params {
    fn declare() -> Vec<ParamSpec> {
        let d = ImpedanceGains::default();
        vec![
            ParamSpec::double_array(
                "stiffness_nm_per_rad",
                &d.stiffness_nm_per_rad,
                "Nm/rad",
                "Joint stiffness Kp of J0..J4 (paper sec. IV).",
            )
            .range(0.0, 500.0),
            ParamSpec::double_array(
                "damping_nms_per_rad",
                &d.damping_nms_per_rad,
                "Nms/rad",
                "Joint damping Kd of J0..J4 (default: critical damping at the nominal pulling posture).",
            )
            .range(0.0, 50.0),
            ParamSpec::double_array("torque_limit_nm", &d.torque_limit_nm, "Nm", "Effort saturation of J0..J4.")
                .range(0.01, 200.0),
            ParamSpec::double(
                "state_timeout_s",
                0.05,
                "s",
                "No arm state for this long (steady clock): stop commanding, the hardware holds.",
            )
            .range(0.002, 5.0),
        ]
    }

    fn from_values(v: &ParamValues) -> Result<Self, String> {
        let gains = ImpedanceGains {
            stiffness_nm_per_rad: v.f64_n::<5>("stiffness_nm_per_rad")?,
            damping_nms_per_rad: v.f64_n::<5>("damping_nms_per_rad")?,
            torque_limit_nm: v.f64_n::<5>("torque_limit_nm")?,
        };
        gains.validate().map_err(|e| e.to_string())?;
        Ok(Self { gains, state_timeout_s: v.f64("state_timeout_s")? })
    }
}

/// A JEP waiting for the first state (the subset semantics need the current position).
struct Shared {
    controller: ImpedanceController,
    last_q: Option<[f64; 7]>,
    pending_jep: Option<JointEquilibriumPoint>,
    last_state: Option<Instant>,
}

fn apply_jep(shared: &mut Shared, jep: &JointEquilibriumPoint, logger: &epc_ros::log::Logger) {
    let Some(q_now) = shared.last_q else {
        shared.pending_jep = Some(jep.clone());
        return;
    };
    match shared.controller.set_jep_named(&jep.name, &jep.position, &jep.stiffness_scale, &q_now) {
        Ok(report) if !report.clamped.is_empty() => {
            let text: Vec<String> = report
                .clamped
                .iter()
                .map(|(i, req, got)| {
                    format!("{} {:.1} -> {:.1} deg", ARM_JOINTS[*i], req.to_degrees(), got.to_degrees())
                })
                .collect();
            logger.warn_throttled(
                "jep_clamped",
                &format!("arm/jep outside the joint limits, clamped: {}", text.join(", ")),
            );
        }
        Ok(_) => {}
        Err(e) => logger.warn_throttled("jep_rejected", &format!("arm/jep rejected (keeping the previous JEP): {e}")),
    }
}

async fn run() -> anyhow::Result<()> {
    let mut node = EpcNode::<Params>::from_env("arm_impedance")?;
    let logger = node.logger();
    let model = robot_model::RobotModel::epc_robot()?;
    let controller = ImpedanceController::new(&model, node.params().gains.clone())?;
    let shared = Arc::new(Mutex::new(Shared { controller, last_q: None, pending_jep: None, last_state: None }));

    let states = node.subscription::<ArmState>("arm/state", qos::reliable())?;
    let jeps = node.subscription::<JointEquilibriumPoint>("arm/jep", qos::reliable())?;
    let commands = node.publisher::<ArmCommand>("arm/command", qos::reliable())?;
    let state_topic = node.resolve("arm/state")?.to_string();
    let jep_topic = node.resolve("arm/jep")?.to_string();

    {
        let shared = Arc::clone(&shared);
        let logger = logger.clone();
        tokio::spawn(async move {
            let mut guard = InputGuard::new(&jep_topic);
            let mut stream = Box::pin(jeps.async_stream());
            while let Some(sample) = stream.next().await {
                let Ok((jep, _)) = sample else {
                    logger.warn_throttled("jep_rx", "arm/jep: cannot read sample");
                    continue;
                };
                if guard.check(&jep, |_| Ok(()), |t| logger.warn(t)).is_err() {
                    continue;
                }
                let mut s = shared.lock().unwrap_or_else(|e| e.into_inner());
                apply_jep(&mut s, &jep, &logger);
            }
        });
    }

    // Watchdog on the steady clock: report when states stop and when they resume.
    {
        let shared = Arc::clone(&shared);
        let logger = logger.clone();
        let store = node.param_store();
        tokio::spawn(async move {
            let mut stale = false;
            loop {
                tokio::time::sleep(Duration::from_millis(10)).await;
                let timeout = Duration::from_secs_f64(store.snapshot().state_timeout_s);
                let last = shared.lock().unwrap_or_else(|e| e.into_inner()).last_state;
                match last {
                    Some(t) if t.elapsed() > timeout && !stale => {
                        stale = true;
                        logger.warn(&format!(
                            "no arm state for {:.3} s (> state_timeout_s): not commanding; the hardware holds",
                            t.elapsed().as_secs_f64()
                        ));
                    }
                    Some(t) if t.elapsed() <= timeout && stale => {
                        stale = false;
                        logger.info("arm state resumed: commanding again");
                    }
                    _ => {}
                }
            }
        });
    }

    let clock = node.clock();
    let mut params = node.params_watch();
    let loop_logger = logger.clone();
    let control = async move {
        let mut guard = InputGuard::new(&state_topic);
        let mut stream = Box::pin(states.async_stream());
        while let Some(sample) = stream.next().await {
            let Ok((state, _)) = sample else {
                loop_logger.warn_throttled("state_rx", "arm/state: cannot read sample");
                continue;
            };
            let header = Header { stamp: clock.now(), frame_id: String::new() };
            let mut s = shared.lock().unwrap_or_else(|e| e.into_inner());
            s.last_state = Some(Instant::now());
            if params.has_changed().unwrap_or(false) {
                let p = params.borrow_and_update().clone();
                if let Err(e) = s.controller.set_gains(p.gains.clone()) {
                    loop_logger.warn(&format!("new gains refused: {e}"));
                }
            }
            let finite = guard.check(&state, |_| Ok(()), |t| loop_logger.warn(t)).is_ok();
            let command = if finite {
                s.last_q = Some(state.position);
                if let Some(jep) = s.pending_jep.take() {
                    apply_jep(&mut s, &jep, &loop_logger);
                }
                s.controller.command(&state.position, &state.velocity)
            } else {
                None
            };
            let msg = match command {
                Some(c) => ArmCommand {
                    header,
                    step: state.step,
                    mode: ArmCommand::MODE_EFFORT,
                    effort: c.effort_nm,
                    position: c.position_rad,
                },
                None => ArmCommand {
                    header,
                    step: state.step,
                    mode: ArmCommand::MODE_HOLD,
                    effort: [0.0; 5],
                    position: [0.0; 2],
                },
            };
            drop(s);
            if let Err(e) = commands.async_publish(msg).await {
                loop_logger.warn_throttled("cmd_pub", &format!("cannot publish arm/command: {e:?}"));
            }
        }
    };
    logger.info(&format!(
        "ready: {} (Kp {:?} Nm/rad, Kd {:?} Nms/rad)",
        node.fully_qualified_name(),
        node.params().gains.stiffness_nm_per_rad,
        node.params().gains.damping_nms_per_rad
    ));
    let shutdown = node.shutdown();
    tokio::select! {
        _ = control => logger.error("arm/state stream ended"),
        _ = shutdown.wait() => logger.info("shutting down"),
    }
    Ok(())
}

fn main() -> std::process::ExitCode {
    epc_ros::node::run(run)
}
