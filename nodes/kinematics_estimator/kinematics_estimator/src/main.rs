//! `kinematics_estimator`: the mechanism kinematics estimator of Jain & Kemp, ICRA 2010,
//! section V-B (SPEC.md "Mechanism kinematics estimator"). It tracks the hook tip in a frame
//! fixed to the floor, from forward kinematics (x_ee) and the base pose (o), and fits a circle
//! or a line to the track (`kinematics_estimator_core`: Taubin + Levenberg-Marquardt circle, total least
//! squares line, rotary vs prismatic by BIC, degeneracy guards) so the CEP controller can move
//! along the tangent v_tan and regulate the radial force along v_rad (eqs. (5), (6)).
//!
//! # Frames, equations, units
//! Every joint state sample (100 Hz from `mock_hardware`, not only at the 5 Hz output rate: the
//! fit needs many points) gives one hook-tip sample in `odom` (issue 4 contract):
//!
//!   p_odom = T_odom_base(o) * T_base_torso(torso_lift_joint) * FK_torso->hook_tip(q)
//!
//! with o the latest `odom` pose (`base_link` in `odom`), T_base_torso from the URDF chain
//! `base_link` -> `torso_link` and FK from the arm chain `torso_link` -> `hook_tip`
//! (`robot_model`). The mechanism moves in a plane parallel to the floor, so the fit is in
//! odom's XY plane (`Estimator::push_world`: XY fitted, Z averaged). The paper fits in its world
//! frame w; w differs from `odom` by a translation and a rotation about z only (contract:
//! z_w = odom z), so a circle or line in odom XY is the same circle or line in w XY: the CEP
//! controller transforms the result with its fixed T_odom_w. Metres, radians throughout.
//! The latest odom pose is paired with each joint state (no stamp matching): with the base at
//! 0.15 m/s and both streams at 100 Hz that is at most ~1.5 mm, near the 1 mm noise floor.
//!
//! # Interfaces
//! | interface | name | type | QoS | |
//! |---|---|---|---|---|
//! | sub | `/joint_states` | sensor_msgs/JointState | reliable, depth 100 | arm_j0..6 + torso_lift_joint by name, any order (other joints ignored) |
//! | sub | `odom` | nav_msgs/Odometry | reliable | `base_link` in `odom` (launch remaps `odom:=ground_truth/odom`) |
//! | pub | `mechanism/kinematics` | epc_msgs/MechanismKinematics | reliable | `rate_hz` (5) on the ROS clock; frame `odom`, stamp = newest sample |
//! | service | `~/reset` | std_srvs/Trigger | | clears the track (the CEP controller calls it when a goal starts) |
//!
//! Message fields: see [`convert::kinematics_msg`] (ROTARY: fitted centre at the track's mean
//! height, axis +-z right-handed with the sense of opening, radius, opening = swept angle >= 0;
//! PRISMATIC: first point, unit direction of motion, opening = distance; UNKNOWN: first point
//! and zeros).
//!
//! # Safe degradation (the output is UNKNOWN, never a stale or wild estimate)
//! - No odom yet: joint states are not turned into samples; UNKNOWN; "no odom" warning
//!   (throttled). Odom older than `input_timeout_s` (steady clock): samples are dropped (the
//!   base pose is unknown) and UNKNOWN is published with a warning; so is a joint-state stream
//!   older than `input_timeout_s`. The track is kept and continues when the streams resume.
//! - Non-finite or malformed input (`position` not as long as `name`, a joint missing or
//!   named twice, a non-finite used position; odometry with a non-finite pose, a non-unit
//!   quaternion or the wrong frames) is rejected with a warning naming the topic and field;
//!   nothing else is lost.
//! - A hook-tip sample more than 0.5 m ([`track::JUMP_RESET_M`]) from the previous one is a
//!   teleport or a simulator reset: the track restarts at it, with a warning.
//! - The fit never panics; invalid configurations are refused when set.
//!
//! # `min_publish_travel_m` (default 0): why not the released code's 0.15 m
//! The released code publishes nothing before the hook has moved 0.15 m because its fit always
//! returns a circle, however little data it has. `kinematics_estimator_core` decides on evidence instead:
//! UNKNOWN for fewer than `min_points` points, less than `min_travel_m` (3 cm) of path, a path
//! shorter than `min_travel_to_rms` residuals, or a residual above `max_rms_residual_m`; ROTARY
//! only when the circle beats the line by `min_bic_margin` (with the noise floored at
//! `noise_floor_m`) and the radius is plausible; otherwise PRISMATIC, i.e. the direction of
//! motion, which is what the CEP controller's straight pull does anyway (its tests: 1 cm of
//! travel and noise-only data stay UNKNOWN, a circle far larger than the cap over a short arc
//! is PRISMATIC, not a wild radius). A fixed 0.15 m wait on top would withhold a significant
//! curvature for ~17 deg of a 0.5 m door. Set 0.15 to reproduce the released code.
//!
//! # Parameters
//! | parameter | type | default | unit | range | meaning |
//! |---|---|---|---|---|---|
//! | `rate_hz` | double | 5.0 | Hz | 0.1 .. 100 | output rate on the ROS clock |
//! | `input_timeout_s` | double | 0.5 | s | 0.01 .. 60 | a stream older than this (steady clock) is stale |
//! | `min_publish_travel_m` | double | 0.0 | m | 0 .. 2 | UNKNOWN until the hook tip has moved this far from the track's first sample |
//! | `odom_frame` | string | odom | | | frame of `odom` and of the output (read-only) |
//! | `urdf_path` | string | "" | | | URDF file; empty = the repository's `urdf/epc_robot.urdf` (read-only) |
//! | `min_points` | integer | 10 | | 5 .. 100000 | fewest fitted points for any estimate |
//! | `min_travel_m` | double | 0.03 | m | 1e-4 .. 10 | shortest path for any estimate |
//! | `min_travel_to_rms` | double | 20 | 1 | 1 .. 1e6 | path / RMS residual below which the data are noise |
//! | `max_rms_residual_m` | double | 0.01 | m | 1e-6 .. 1 | residual above which the result is UNKNOWN |
//! | `noise_floor_m` | double | 0.001 | m | 1e-6 .. 0.1 | expected hook-tip noise (1 sigma), floor of the noise model |
//! | `min_bic_margin` | double | 6 | 1 | 0 .. 1e6 | BIC(line) - BIC(circle) needed for ROTARY |
//! | `min_radius_m` | double | 0.1 | m | 1e-3 .. 100 | smaller significant curves are UNKNOWN |
//! | `max_radius_m` | double | 2.5 | m | 1e-3 .. 1000 | larger circles are PRISMATIC (> `min_radius_m`) |
//! | `min_spacing_m` | double | 0.002 | m | 0 .. 1 | samples closer than this are averaged into one point (from the next track) |
//! | `max_points` | integer | 4000 | | 10 .. 1000000 | most stored points; then thinned 2:1 (>= 2 `min_points`; from the next track) |
//!
//! The fit parameters apply at the next fit; `min_spacing_m` and `max_points` shape the
//! accumulation and apply from the next reset (service or jump).

mod convert;
mod hook_tip;
mod track;

use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use epc_msgs::epc_msgs::msg::MechanismKinematics;
use epc_msgs::nav_msgs::msg::Odometry;
use epc_msgs::sensor_msgs::msg::JointState;
use epc_msgs::std_srvs::srv::{Trigger, TriggerResponse};
use epc_ros::log::Logger;
use epc_ros::{qos, EpcNode, NodeParams, ParamSpec, ParamValues, Rate};
use futures::StreamExt;
use kinematics_estimator_core::{estimate, EstimatorConfig, Kind};
use nalgebra::Isometry3;
use robot_model::{frames, RobotModel};

use hook_tip::HookTipModel;
use track::{Pushed, Tracker};

#[derive(Debug, Clone)]
struct Params {
    /// The fit (`kinematics_estimator_core`), one node parameter per field, same names and units.
    estimator: EstimatorConfig,
    /// [Hz] Output rate on the ROS clock. Default 5.
    rate_hz: f64,
    /// [s] A stream older than this (steady clock) is stale. Default 0.5.
    input_timeout_s: f64,
    /// [m] UNKNOWN until the hook tip has moved this far from the first sample. Default 0.
    min_publish_travel_m: f64,
    /// Frame of the odometry and of the output. Default `odom`. Read-only.
    odom_frame: String,
    /// URDF file; empty = the repository's robot. Read-only.
    urdf_path: String,
}

impl NodeParams for Params {
    fn declare() -> Vec<ParamSpec> {
        let d = EstimatorConfig::default();
        vec![
            ParamSpec::double("rate_hz", 5.0, "Hz", "Rate of mechanism/kinematics on the ROS clock.").range(0.1, 100.0),
            ParamSpec::double("input_timeout_s", 0.5, "s", "A joint-state or odom stream older than this (steady clock) is stale: UNKNOWN is published.").range(0.01, 60.0),
            ParamSpec::double("min_publish_travel_m", 0.0, "m", "Publish UNKNOWN until the hook tip has moved this far from the track's first sample (released code: 0.15).").range(0.0, 2.0),
            ParamSpec::string("odom_frame", "odom", "Frame fixed to the floor: header.frame_id of the odometry and of the output.").read_only(),
            ParamSpec::string("urdf_path", "", "URDF file of the robot; empty = the repository's urdf/epc_robot.urdf (built in).").read_only(),
            ParamSpec::integer("min_points", d.min_points as i64, "", "Fewest fitted points for any estimate.").range(5.0, 100_000.0),
            ParamSpec::double("min_travel_m", d.min_travel_m, "m", "Shortest path (largest distance of a point from the first) for any estimate.").range(1e-4, 10.0),
            ParamSpec::double("min_travel_to_rms", d.min_travel_to_rms, "1", "Path length over RMS residual below which the data are noise only (UNKNOWN).").range(1.0, 1e6),
            ParamSpec::double("max_rms_residual_m", d.max_rms_residual_m, "m", "RMS residual of the chosen model above which the result is UNKNOWN.").range(1e-6, 1.0),
            ParamSpec::double("noise_floor_m", d.noise_floor_m, "m", "Expected hook-tip position noise (1 sigma per axis); the noise model never goes below it.").range(1e-6, 0.1),
            ParamSpec::double("min_bic_margin", d.min_bic_margin, "1", "BIC(line) - BIC(circle) needed to call the mechanism rotary (6 = strong evidence).").range(0.0, 1e6),
            ParamSpec::double("min_radius_m", d.min_radius_m, "m", "Smallest plausible hinge-to-handle radius; a significant tighter curve is UNKNOWN.").range(1e-3, 100.0),
            ParamSpec::double("max_radius_m", d.max_radius_m, "m", "Largest radius reported as rotary; a larger circle is a line (must be > min_radius_m).").range(1e-3, 1000.0),
            ParamSpec::double("min_spacing_m", d.min_spacing_m, "m", "Samples closer than this to the current bin's first are averaged into one point (applies from the next reset).").range(0.0, 1.0),
            ParamSpec::integer("max_points", d.max_points as i64, "", "Most stored points, then every other is dropped and the spacing doubled (>= 2 min_points; applies from the next reset).").range(10.0, 1_000_000.0),
        ]
    }

    fn from_values(v: &ParamValues) -> Result<Self, String> {
        let estimator = EstimatorConfig {
            min_points: v.i64("min_points")? as usize,
            min_travel_m: v.f64("min_travel_m")?,
            min_travel_to_rms: v.f64("min_travel_to_rms")?,
            max_rms_residual_m: v.f64("max_rms_residual_m")?,
            noise_floor_m: v.f64("noise_floor_m")?,
            min_bic_margin: v.f64("min_bic_margin")?,
            min_radius_m: v.f64("min_radius_m")?,
            max_radius_m: v.f64("max_radius_m")?,
            min_spacing_m: v.f64("min_spacing_m")?,
            max_points: v.i64("max_points")? as usize,
        };
        estimator.validate().map_err(|e| e.to_string())?;
        Ok(Self {
            estimator,
            rate_hz: v.f64("rate_hz")?,
            input_timeout_s: v.f64("input_timeout_s")?,
            min_publish_travel_m: v.f64("min_publish_travel_m")?,
            odom_frame: v.string("odom_frame")?,
            urdf_path: v.string("urdf_path")?,
        })
    }
}

/// What the subscription tasks and the output loop share.
struct Shared {
    tracker: Tracker,
    /// The latest base pose and when it arrived (steady clock).
    odom: Option<(Isometry3<f64>, Instant)>,
    /// When the latest valid joint state arrived (steady clock).
    last_joint_state: Option<Instant>,
}

fn lock(shared: &Mutex<Shared>) -> std::sync::MutexGuard<'_, Shared> {
    shared.lock().unwrap_or_else(|e| e.into_inner())
}

/// Why the output is forced to UNKNOWN (None: the inputs are fine).
fn input_problem(
    s: &Shared,
    now: Instant,
    timeout: Duration,
    joint_topic: &str,
    odom_topic: &str,
) -> Option<(&'static str, String)> {
    let age = |t: Instant| now.saturating_duration_since(t);
    match (s.odom.map(|(_, t)| t), s.last_joint_state) {
        (None, _) => Some(("no_odom", format!("no odom yet on {odom_topic}: joint states are not turned into hook-tip samples; publishing UNKNOWN"))),
        (Some(t), _) if age(t) > timeout => Some((
            "stale_odom",
            format!("odom on {odom_topic} is stale ({:.2} s old > input_timeout_s): hook-tip samples dropped; publishing UNKNOWN", age(t).as_secs_f64()),
        )),
        (_, None) => Some(("no_joint_states", format!("no joint states yet on {joint_topic}; publishing UNKNOWN"))),
        (_, Some(t)) if age(t) > timeout => Some((
            "stale_joint_states",
            format!("joint states on {joint_topic} are stale ({:.2} s old > input_timeout_s); publishing UNKNOWN", age(t).as_secs_f64()),
        )),
        _ => None,
    }
}

fn describe(m: &MechanismKinematics) -> String {
    let c = &m.rotation_center;
    match m.kind {
        MechanismKinematics::KIND_ROTARY => format!(
            "ROTARY: centre ({:.3}, {:.3}, {:.3}) m, radius {:.3} m, axis z {:+.0}, opening {:.1} deg, residual {:.2} mm, {} points",
            c.x,
            c.y,
            c.z,
            m.radius,
            m.axis.z,
            m.opening.to_degrees(),
            m.fit_residual * 1e3,
            m.num_points
        ),
        MechanismKinematics::KIND_PRISMATIC => format!(
            "PRISMATIC: direction ({:.3}, {:.3}), opening {:.3} m, residual {:.2} mm, {} points",
            m.axis.x,
            m.axis.y,
            m.opening,
            m.fit_residual * 1e3,
            m.num_points
        ),
        _ => format!("UNKNOWN ({} points)", m.num_points),
    }
}

/// Turns each joint state into a hook-tip sample with the latest odom pose.
#[allow(clippy::too_many_arguments)]
fn on_joint_state(
    msg: &JointState,
    topic: &str,
    model: &HookTipModel,
    arm_joints: &[&str],
    shared: &Mutex<Shared>,
    timeout: Duration,
    now_ns: i64,
    logger: &Logger,
) {
    let sample = match convert::joint_sample(topic, msg, arm_joints, model.torso_joint()) {
        Ok(s) => s,
        Err(e) => {
            logger.warn_throttled("joint_state_rejected", &format!("rejected input: {e}"));
            return;
        }
    };
    let now = Instant::now();
    let odom = {
        let mut s = lock(shared);
        s.last_joint_state = Some(now);
        s.odom
    };
    // Without a current base pose there is no hook tip in odom (the output loop says so).
    let Some((odom_from_base, _)) = odom.filter(|(_, t)| now.saturating_duration_since(*t) <= timeout) else {
        return;
    };
    let p = match model.hook_tip_in_odom(&odom_from_base, sample.torso_m, &sample.arm_rad) {
        Ok(p) => p,
        Err(e) => {
            logger.warn_throttled("hook_tip", &format!("{topic}: cannot compute the hook tip: {e:#}"));
            return;
        }
    };
    let stamp = convert::stamp_ns(&msg.header).unwrap_or(now_ns);
    match lock(shared).tracker.push(p, stamp) {
        Pushed::Added => {}
        Pushed::Restarted { jump_m, dropped_points } => logger.warn(&format!(
            "hook tip jumped {jump_m:.3} m (> {} m: teleport or simulator reset): track restarted ({dropped_points} points dropped)",
            track::JUMP_RESET_M
        )),
        Pushed::Rejected => logger.warn_throttled("hook_tip_nan", &format!("{topic}: hook tip not finite; sample ignored")),
    }
}

async fn run() -> anyhow::Result<()> {
    let mut node = EpcNode::<Params>::from_env("kinematics_estimator")?;
    let logger = node.logger();
    let params = node.params();
    let robot = if params.urdf_path.is_empty() {
        RobotModel::epc_robot()?
    } else {
        RobotModel::from_urdf_file(&params.urdf_path)?
    };
    let model = Arc::new(HookTipModel::new(&robot)?);
    let shared = Arc::new(Mutex::new(Shared {
        tracker: Tracker::new(params.estimator.clone())?,
        odom: None,
        last_joint_state: None,
    }));

    let joint_states = node.subscription::<JointState>("/joint_states", qos::reliable_depth(100))?;
    let odom = node.subscription::<Odometry>("odom", qos::reliable())?;
    let output = node.publisher::<MechanismKinematics>("mechanism/kinematics", qos::reliable())?;
    let joint_topic = node.resolve("/joint_states")?.to_string();
    let odom_topic = node.resolve("odom")?.to_string();

    {
        let (shared, logger, model, store, clock, topic) = (
            Arc::clone(&shared),
            logger.clone(),
            Arc::clone(&model),
            node.param_store(),
            node.clock(),
            joint_topic.clone(),
        );
        tokio::spawn(async move {
            let arm_joints = model.arm_joints();
            let mut stream = Box::pin(joint_states.async_stream());
            while let Some(sample) = stream.next().await {
                let Ok((msg, _)) = sample else {
                    logger.warn_throttled("joint_states_rx", &format!("{topic}: cannot read sample"));
                    continue;
                };
                let timeout = Duration::from_secs_f64(store.snapshot().input_timeout_s);
                on_joint_state(&msg, &topic, &model, &arm_joints, &shared, timeout, clock.now_ns(), &logger);
            }
        });
    }
    {
        let (shared, logger, topic, frame) =
            (Arc::clone(&shared), logger.clone(), odom_topic.clone(), params.odom_frame.clone());
        tokio::spawn(async move {
            let mut stream = Box::pin(odom.async_stream());
            while let Some(sample) = stream.next().await {
                let Ok((msg, _)) = sample else {
                    logger.warn_throttled("odom_rx", &format!("{topic}: cannot read sample"));
                    continue;
                };
                match convert::odom_from_base(&topic, &msg, &frame, frames::BASE) {
                    Ok(pose) => lock(&shared).odom = Some((pose, Instant::now())),
                    Err(e) => logger.warn_throttled("odom_rejected", &format!("rejected input: {e}")),
                }
            }
        });
    }

    let reset = node.service_server::<Trigger>("~/reset")?;
    {
        let (shared, logger, store) = (Arc::clone(&shared), logger.clone(), node.param_store());
        tokio::spawn(epc_ros::service::serve::<Trigger, _, _>(reset, logger.clone(), "~/reset".into(), move |_| {
            let dropped = lock(&shared).tracker.reset(&store.snapshot().estimator);
            let message = format!("track cleared ({dropped} points dropped)");
            logger.info(&format!("~/reset: {message}"));
            std::future::ready(TriggerResponse { success: true, message })
        }));
    }

    // The output loop, on the ROS clock; follows a changed rate_hz.
    {
        let (clock, mut watch, store, shutdown, logger, shared) = (
            node.clock(),
            node.params_watch(),
            node.param_store(),
            node.shutdown(),
            logger.clone(),
            Arc::clone(&shared),
        );
        tokio::spawn(async move {
            let mut last_kind = None;
            let mut degraded = false;
            loop {
                let hz = watch.borrow_and_update().rate_hz;
                let mut rate = Rate::hz(clock.clone(), hz);
                loop {
                    tokio::select! {
                        tick = rate.tick() => {
                            let p = store.snapshot();
                            let timeout = Duration::from_secs_f64(p.input_timeout_s);
                            let (track, problem) = {
                                let s = lock(&shared);
                                (s.tracker.snapshot(), input_problem(&s, Instant::now(), timeout, &joint_topic, &odom_topic))
                            };
                            match &problem {
                                Some((key, text)) => {
                                    degraded = true;
                                    logger.warn_throttled(key, text);
                                }
                                None if degraded => {
                                    degraded = false;
                                    logger.info("joint states and odom current again: estimating");
                                }
                                None => {}
                            }
                            let fit = (problem.is_none() && track.travel_m >= p.min_publish_travel_m).then(|| estimate(&track.points_xy_m, &p.estimator));
                            let msg = convert::kinematics_msg(&track, fit.as_ref(), &p.odom_frame, tick.now_ns);
                            if last_kind != Some(msg.kind) {
                                let why = fit.as_ref().filter(|e| e.kind == Kind::Unknown).map(|e| format!(", fit: {:?}", e.reason)).unwrap_or_default();
                                logger.info(&format!("estimate now {}{why}", describe(&msg)));
                                last_kind = Some(msg.kind);
                            }
                            logger.debug(&describe(&msg));
                            if let Err(e) = output.async_publish(msg).await {
                                logger.warn_throttled("output_pub", &format!("cannot publish mechanism/kinematics: {e:?}"));
                            }
                        }
                        changed = watch.changed() => { if changed.is_err() { return; } break; }
                        _ = shutdown.wait() => return,
                    }
                }
            }
        });
    }

    logger.info(&format!(
        "ready: {} (use_sim_time={}, {} Hz, torso {} + arm {:?}, min_publish_travel_m {})",
        node.fully_qualified_name(),
        node.clock().is_sim(),
        params.rate_hz,
        model.torso_joint(),
        model.arm_joints(),
        params.min_publish_travel_m
    ));
    node.shutdown().wait().await;
    logger.info("shutting down");
    Ok(())
}

fn main() -> std::process::ExitCode {
    epc_ros::node::run(run)
}

#[cfg(test)]
mod tests {
    use super::*;
    use epc_msgs::std_msgs::msg::Header;
    use epc_ros::ParamValue;
    use nalgebra::{Point3, Translation3, UnitQuaternion, Vector2, Vector3};

    fn defaults() -> ParamValues {
        ParamValues(Params::declare().into_iter().map(|s| (s.name, s.default)).collect())
    }

    #[test]
    fn parameter_defaults_are_the_estimator_library_defaults_and_bad_sets_are_refused() {
        let p = Params::from_values(&defaults()).unwrap();
        assert_eq!(p.estimator, EstimatorConfig::default());
        assert_eq!(
            (p.rate_hz, p.input_timeout_s, p.min_publish_travel_m, p.odom_frame.as_str()),
            (5.0, 0.5, 0.0, "odom")
        );
        let mut v = defaults();
        v.0.insert("max_radius_m".into(), ParamValue::Double(0.05));
        assert!(Params::from_values(&v).unwrap_err().contains("max_radius_m"));
        let mut v = defaults();
        v.0.insert("max_points".into(), ParamValue::Integer(12));
        assert!(Params::from_values(&v).unwrap_err().contains("max_points"));
    }

    const NAMES: [&str; 8] = ["torso_lift_joint", "arm_j6", "arm_j5", "arm_j4", "arm_j3", "arm_j2", "arm_j1", "arm_j0"];

    fn joint_state(torso: f64, q: &[f64; 7], stamp_ns: i64) -> JointState {
        let mut position = vec![torso];
        position.extend(q.iter().rev());
        JointState {
            header: Header { stamp: epc_ros::clock::ns_to_time(stamp_ns), frame_id: String::new() },
            name: NAMES.iter().map(|s| s.to_string()).collect(),
            position,
            ..Default::default()
        }
    }

    fn shared() -> Mutex<Shared> {
        Mutex::new(Shared {
            tracker: Tracker::new(EstimatorConfig::default()).unwrap(),
            odom: None,
            last_joint_state: None,
        })
    }

    /// Joints fixed, the whole robot turned about a vertical axis through `hinge`: the hook tip
    /// moves on a circle about the hinge (no IK needed).
    #[test]
    fn base_turned_about_a_hinge_with_fixed_joints_gives_that_hinge_and_radius() {
        let robot = RobotModel::epc_robot().unwrap();
        let model = HookTipModel::new(&robot).unwrap();
        let arm = model.arm_joints();
        let (torso, q) = (0.4, [0.35, 0.15, 0.0, 1.3, 0.0, 0.0, 0.0]);
        let tip0 = model.hook_tip_in_odom(&Isometry3::identity(), torso, &q).unwrap();
        let hinge = tip0 + Vector3::new(0.0, 0.5, 0.0);
        let s = shared();
        let logger = Logger::stderr("test");
        // No odom yet: nothing is pushed, and the inputs are reported.
        on_joint_state(
            &joint_state(torso, &q, 1),
            "/joint_states",
            &model,
            &arm,
            &s,
            Duration::from_secs(1),
            0,
            &logger,
        );
        assert_eq!(lock(&s).tracker.snapshot().samples, 0);
        assert_eq!(input_problem(&lock(&s), Instant::now(), Duration::from_secs(1), "j", "o").unwrap().0, "no_odom");
        let n = 600;
        for i in 0..n {
            let angle = -60f64.to_radians() * i as f64 / (n - 1) as f64;
            let turn = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), angle);
            let base = Isometry3::from_parts(Translation3::from(hinge + turn * (-hinge)), turn);
            lock(&s).odom = Some((base, Instant::now()));
            on_joint_state(
                &joint_state(torso, &q, 1_000 + i),
                "/joint_states",
                &model,
                &arm,
                &s,
                Duration::from_secs(1),
                0,
                &logger,
            );
        }
        assert!(input_problem(&lock(&s), Instant::now(), Duration::from_secs(1), "j", "o").is_none());
        let track = lock(&s).tracker.snapshot();
        let fit = estimate(&track.points_xy_m, &EstimatorConfig::default());
        let m = convert::kinematics_msg(&track, Some(&fit), "odom", 0);
        assert_eq!(m.kind, MechanismKinematics::KIND_ROTARY, "{fit:?}");
        assert!((m.radius - 0.5).abs() < 1e-6, "{}", m.radius);
        let c = Point3::new(m.rotation_center.x, m.rotation_center.y, m.rotation_center.z);
        assert!((c.coords - hinge).norm() < 1e-6, "{c:?} vs {hinge:?}");
        assert_eq!(m.axis.z, -1.0);
        // The first and last fitted points are bin means (2 mm bins): within 2 mm / 0.5 m of 60 deg.
        assert!((m.opening - 60f64.to_radians()).abs() < 0.005, "{}", m.opening.to_degrees());
        assert_eq!(time_ns(&m), 1_000 + n - 1);
        // Stale odom: samples are dropped and the output is forced to UNKNOWN.
        lock(&s).odom = Some((Isometry3::identity(), Instant::now() - Duration::from_secs(2)));
        on_joint_state(
            &joint_state(torso, &q, 5_000),
            "/joint_states",
            &model,
            &arm,
            &s,
            Duration::from_secs(1),
            0,
            &logger,
        );
        assert_eq!(lock(&s).tracker.snapshot().samples, track.samples);
        assert_eq!(input_problem(&lock(&s), Instant::now(), Duration::from_secs(1), "j", "o").unwrap().0, "stale_odom");
        // A teleported base: the track restarts at the new sample.
        lock(&s).odom = Some((Isometry3::translation(5.0, 0.0, 0.0), Instant::now()));
        on_joint_state(
            &joint_state(torso, &q, 6_000),
            "/joint_states",
            &model,
            &arm,
            &s,
            Duration::from_secs(1),
            0,
            &logger,
        );
        let after = lock(&s).tracker.snapshot();
        assert_eq!((after.samples, after.points_xy_m.len()), (1, 1));
        assert!((after.points_xy_m[0] - (tip0.xy() + Vector2::new(5.0, 0.0))).norm() < 1e-9);
    }

    fn time_ns(m: &MechanismKinematics) -> i64 {
        epc_ros::clock::time_to_ns(&m.header.stamp)
    }

    #[test]
    fn a_rejected_joint_state_does_not_touch_the_track() {
        let robot = RobotModel::epc_robot().unwrap();
        let model = HookTipModel::new(&robot).unwrap();
        let arm = model.arm_joints();
        let s = shared();
        lock(&s).odom = Some((Isometry3::identity(), Instant::now()));
        let mut bad = joint_state(0.4, &[0.1; 7], 1);
        bad.position[4] = f64::NAN;
        on_joint_state(&bad, "/joint_states", &model, &arm, &s, Duration::from_secs(1), 0, &Logger::stderr("test"));
        let mut short = joint_state(0.4, &[0.1; 7], 2);
        short.name.pop();
        on_joint_state(&short, "/joint_states", &model, &arm, &s, Duration::from_secs(1), 0, &Logger::stderr("test"));
        let st = lock(&s);
        assert_eq!(st.tracker.snapshot().samples, 0);
        assert!(st.last_joint_state.is_none(), "a rejected sample does not count as a live stream");
    }
}
