//! `arm_impedance`: the arm's joint impedance controller (paper sec. IV, the law in
//! `arm_impedance_core`): tau = -g(q) - Kp (q - q_eq) - Kd qdot for J0..J4, J5, J6 position
//! targets. It answers every `arm/state` with one `arm/command` (so it runs at the hardware's
//! 1 kHz, and in lock step with the lock-step simulation) and takes its JEP from `arm/jep`
//! under the core's JEP policy (limits with a margin, slew limit). Interfaces, parameters and
//! behaviour: `docs/nodes/arm_impedance.md`.
//!
//! Safe states: before the first JEP the arm holds its first measured position with gravity
//! compensation; a non-finite state is answered with MODE_HOLD; a refused JEP keeps the
//! previous one; no state for `state_timeout_s` (steady clock): the node says so and sends
//! nothing (the hardware holds) until states resume. A measured posture that jumps by more than
//! `POSTURE_JUMP_RAD` between two states (a simulation reset, a sensor fault) clears the JEP: the
//! arm holds where it is until the next JEP. The e-stop (`e_stop`, `epc_ros::estop`):
//! every state is answered with MODE_HOLD until a reset.

// Product code: no bare unwrap() (an error carries its context); tests may unwrap.
#![cfg_attr(not(test), warn(clippy::unwrap_used))]

pub mod params;

use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use arm_impedance_core::ImpedanceController;
use epc_msgs::epc_msgs::msg::{ArmCommand, ArmState, JointEquilibriumPoint};
use epc_ros::estop::EStop;
use epc_ros::guard::InputGuard;
use epc_ros::log::Logger;
use epc_ros::{lock, qos, EpcNode, Rate};
use futures::StreamExt;
use msg_conversions::{arm_command_msg, jep_msg, ArmStateSample, JepRequest};
use robot_model::frames::ARM_JOINTS;

pub use params::Params;

/// Rate of `arm_impedance/applied_jep` (Hz, node clock).
pub const APPLIED_JEP_RATE_HZ: f64 = 10.0;

/// What the state and JEP tasks share.
struct Shared {
    controller: ImpedanceController,
    /// The last measured posture (a JEP naming a subset of the joints needs it).
    last_q: Option<[f64; 7]>,
    /// A JEP that arrived before the first state.
    pending_jep: Option<JepRequest>,
    /// When the last state arrived (steady clock), for the watchdog.
    last_state: Option<Instant>,
    /// Rejections of `arm/jep`, by the message rule or the controller's policy.
    jep_guard: InputGuard,
    /// The e-stop latch: while engaged every state is answered with MODE_HOLD.
    estop: EStop,
}

fn keep_previous(logger: &Logger) -> impl FnOnce(&str) + '_ {
    move |t| logger.warn(&format!("{t} (keeping the previous JEP)"))
}

/// Hands `jep` to the controller (the core's policy decides), reporting clamps and refusals.
fn apply_jep(s: &mut Shared, jep: JepRequest, logger: &Logger) {
    if let Some(why) = s.estop.engaged() {
        logger.warn_throttled("jep_estop", &format!("arm/jep refused: {why}"));
        return;
    }
    let Some(q_now) = s.last_q else {
        s.pending_jep = Some(jep);
        return;
    };
    let result = s.controller.set_jep_named(&jep.names, &jep.positions_rad, &jep.stiffness_scale, &q_now);
    let Some(report) = s.jep_guard.admit(result, keep_previous(logger)) else {
        return;
    };
    if !report.clamped.is_empty() {
        let text: Vec<String> = report
            .clamped
            .iter()
            .map(|(i, req, got)| format!("{} {:.1} -> {:.1} deg", ARM_JOINTS[*i], req.to_degrees(), got.to_degrees()))
            .collect();
        logger
            .warn_throttled("jep_clamped", &format!("arm/jep outside the joint limits, clamped: {}", text.join(", ")));
    }
}

/// The `arm/jep` subscription: each JEP through the message rule, then the core's policy.
fn spawn_jep_input(node: &mut EpcNode<Params>, shared: Arc<Mutex<Shared>>) -> anyhow::Result<()> {
    let jeps = node.subscription::<JointEquilibriumPoint>("arm/jep", qos::reliable())?;
    let logger = node.logger();
    tokio::spawn(async move {
        let mut stream = Box::pin(jeps.async_stream());
        while let Some(sample) = stream.next().await {
            let Ok((msg, _)) = sample else {
                logger.warn_throttled("jep_rx", "arm/jep: cannot read sample");
                continue;
            };
            let mut s = lock(&shared);
            if let Some(jep) = s.jep_guard.admit(JepRequest::from_msg(&msg), keep_previous(&logger)) {
                apply_jep(&mut s, jep, &logger);
            }
        }
    });
    Ok(())
}

/// `arm_impedance/applied_jep` at [`APPLIED_JEP_RATE_HZ`] on the node clock: the JEP the law
/// tracks now (the requested one within the joint limits and the slew limit; before the first JEP
/// the posture the arm holds). It is also this node's heartbeat: `cep_controller` ends a pull
/// with STOP_FAULT when it stops.
fn spawn_applied_jep(node: &mut EpcNode<Params>, shared: Arc<Mutex<Shared>>) -> anyhow::Result<()> {
    let publisher = node.publisher::<JointEquilibriumPoint>("arm_impedance/applied_jep", qos::reliable())?;
    let (clock, logger) = (node.clock(), node.logger());
    tokio::spawn(async move {
        let mut rate = Rate::hz(clock, APPLIED_JEP_RATE_HZ);
        loop {
            let now_ns = rate.tick().await.now_ns;
            let msg = {
                let s = lock(&shared);
                let scale = s.controller.jep().map_or([1.0; 5], |j| j.stiffness_scale);
                s.controller.applied_jep().copied().or(s.last_q).map(|q| {
                    let mut m = jep_msg(now_ns, &q);
                    m.stiffness_scale = scale.iter().copied().chain([1.0, 1.0]).collect();
                    m
                })
            };
            if let Some(m) = msg {
                if let Err(e) = publisher.async_publish(m).await {
                    logger
                        .warn_throttled("applied_jep_pub", &format!("cannot publish arm_impedance/applied_jep: {e:?}"));
                }
            }
        }
    });
    Ok(())
}

/// Watchdog on the steady clock: says when states stop and when they resume.
fn spawn_watchdog(node: &EpcNode<Params>, shared: Arc<Mutex<Shared>>) {
    let (logger, store) = (node.logger(), node.param_store());
    tokio::spawn(async move {
        let mut stale = false;
        loop {
            tokio::time::sleep(Duration::from_millis(10)).await;
            let timeout = Duration::from_secs_f64(store.snapshot().state_timeout_s);
            let Some(last) = lock(&shared).last_state else { continue };
            let late = last.elapsed() > timeout;
            if late && !stale {
                let s = last.elapsed().as_secs_f64();
                logger.warn(&format!(
                    "no arm state for {s:.3} s (> state_timeout_s): not commanding; the hardware holds"
                ));
            } else if !late && stale {
                logger.info("arm state resumed: commanding again");
            }
            stale = late;
        }
    });
}

/// A measured joint angle change between two consecutive states above this (rad) is not motion:
/// the arm's joints move at most ~3 rad/s, 0.003 rad per 1 ms state.
pub const POSTURE_JUMP_RAD: f64 = 0.05;

/// The joint whose measured angle moved more than [`POSTURE_JUMP_RAD`] since `last`, and by how
/// much.
fn posture_jump(last: Option<&[f64; 7]>, q: &[f64; 7]) -> Option<(&'static str, f64)> {
    let last = last?;
    let (i, d) = last.iter().zip(q).map(|(a, b)| (b - a).abs()).enumerate().max_by(|a, b| a.1.total_cmp(&b.1))?;
    (d > POSTURE_JUMP_RAD).then(|| (ARM_JOINTS[i], d))
}

/// The command answering one state: MODE_EFFORT from the law, or MODE_HOLD for a non-finite state.
fn answer(
    s: &mut Shared,
    state: Result<ArmStateSample, msg_conversions::InputError>,
    guard: &mut InputGuard,
    logger: &Logger,
    step: u64,
    now_ns: i64,
) -> ArmCommand {
    s.last_state = Some(Instant::now());
    if s.estop.engaged().is_some() {
        // The JEP is forgotten: after the reset the arm holds where it stands until a new JEP.
        s.controller.clear_jep();
        s.pending_jep = None;
        if let Ok(state) = state {
            s.last_q = Some(state.position_rad);
        }
        return arm_command_msg(now_ns, step, None);
    }
    let command = guard.admit(state, |t| logger.warn(&format!("{t}; answered with MODE_HOLD"))).and_then(|state| {
        if let Some((joint, jump)) = posture_jump(s.last_q.as_ref(), &state.position_rad) {
            // No arm moves this far in one control period: the hardware was reset (or a sensor
            // failed). The old JEP would drag the arm back to where it stood before: forget it.
            s.controller.clear_jep();
            s.pending_jep = None;
            s.last_q = Some(state.position_rad);
            logger.warn(&format!(
                "{joint} jumped {:.3} rad between two arm states (> {POSTURE_JUMP_RAD} rad: a hardware reset or a \
                 sensor fault): JEP cleared, the arm holds where it is until the next JEP",
                jump
            ));
            return None;
        }
        s.last_q = Some(state.position_rad);
        if let Some(jep) = s.pending_jep.take() {
            apply_jep(s, jep, logger);
        }
        s.controller.command(&state.position_rad, &state.velocity_rad_per_s)
    });
    arm_command_msg(now_ns, step, command.map(|c| (c.effort_nm, c.position_rad)))
}

/// Runs the node until SIGINT or SIGTERM.
pub async fn run() -> anyhow::Result<()> {
    let mut node = EpcNode::<Params>::from_env("arm_impedance")?;
    let logger = node.logger();
    let model = robot_model::RobotModel::epc_robot()?;
    let p = node.params();
    let controller = ImpedanceController::with_policy(&model, p.gains.clone(), p.jep)?;
    let jep_guard = InputGuard::new(&node.resolve("arm/jep")?.to_string());
    let estop = EStop::spawn(&mut node)?;
    let shared = Arc::new(Mutex::new(Shared {
        controller,
        last_q: None,
        pending_jep: None,
        last_state: None,
        jep_guard,
        estop,
    }));
    let states = node.subscription::<ArmState>("arm/state", qos::reliable())?;
    let commands = node.publisher::<ArmCommand>("arm/command", qos::reliable())?;
    let mut guard = InputGuard::new(&node.resolve("arm/state")?.to_string());
    spawn_jep_input(&mut node, Arc::clone(&shared))?;
    spawn_watchdog(&node, Arc::clone(&shared));
    spawn_applied_jep(&mut node, Arc::clone(&shared))?;
    let (clock, mut params, loop_logger) = (node.clock(), node.params_watch(), logger.clone());
    let control = async move {
        let mut stream = Box::pin(states.async_stream());
        while let Some(sample) = stream.next().await {
            let Ok((state, _)) = sample else {
                loop_logger.warn_throttled("state_rx", "arm/state: cannot read sample");
                continue;
            };
            let msg = {
                let mut s = lock(&shared);
                if params.has_changed().unwrap_or(false) {
                    let p = params.borrow_and_update().clone();
                    let result = s.controller.set_gains(p.gains.clone()).and_then(|()| s.controller.set_policy(p.jep));
                    if let Err(e) = result {
                        loop_logger.warn(&format!("new parameters refused: {e}"));
                    }
                }
                answer(&mut s, ArmStateSample::from_msg(&state), &mut guard, &loop_logger, state.step, clock.now_ns())
            };
            if let Err(e) = commands.async_publish(msg).await {
                loop_logger.warn_throttled("cmd_pub", &format!("cannot publish arm/command: {e:?}"));
            }
        }
    };
    let g = &p.gains;
    logger.info(&format!(
        "ready: {} (Kp {:?} Nm/rad, Kd {:?} Nms/rad)",
        node.fully_qualified_name(),
        g.stiffness_nm_per_rad,
        g.damping_nms_per_rad
    ));
    let shutdown = node.shutdown();
    tokio::select! {
        _ = control => logger.error("arm/state stream ended"),
        _ = shutdown.wait() => logger.info("shutting down"),
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_posture_jump_is_a_change_no_arm_makes_in_one_state() {
        let q = [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7];
        assert_eq!(posture_jump(None, &q), None);
        let mut moved = q;
        moved[1] += 0.004; // 4 rad/s for 1 ms: fast, but motion
        assert_eq!(posture_jump(Some(&q), &moved), None);
        moved[3] -= 0.2;
        let (joint, d) = posture_jump(Some(&q), &moved).unwrap();
        assert_eq!(joint, ARM_JOINTS[3]);
        assert!((d - 0.2).abs() < 1e-12);
    }
}
