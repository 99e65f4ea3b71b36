//! The node's own logic without DDS: parameters, joint states into the track with the odom pose,
//! the inputs' staleness, and refused input that changes nothing.

use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use epc_msgs::sensor_msgs::msg::JointState;
use epc_msgs::std_msgs::msg::Header;
use epc_ros::guard::InputGuard;
use epc_ros::log::Logger;
use epc_ros::{NodeParams, ParamValue, ParamValues};
use kinematics_estimator::{input_problem, JointInput, Params, Shared};
use kinematics_estimator_core::{estimate, track_estimate, EstimatorConfig, Tracker};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector2, Vector3};
use robot_model::{MechanismKind, RobotKinematics, RobotModel};

fn defaults() -> ParamValues {
    ParamValues(Params::declare().into_iter().map(|s| (s.name, s.default)).collect())
}

#[test]
fn parameter_defaults_are_the_estimator_library_defaults_and_bad_sets_are_refused() {
    let p = Params::from_values(&defaults()).unwrap();
    assert_eq!(p.estimator, EstimatorConfig::default());
    assert_eq!((p.rate_hz, p.input_timeout_s, p.min_publish_travel_m, p.odom_frame.as_str()), (5.0, 0.5, 0.0, "odom"));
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
        header: Header { stamp: msg_conversions::time::ns_to_time(stamp_ns), frame_id: String::new() },
        name: NAMES.iter().map(|s| s.to_string()).collect(),
        position,
        ..Default::default()
    }
}

fn input() -> (JointInput, Arc<Mutex<Shared>>, Arc<RobotKinematics>) {
    let robot = Arc::new(RobotKinematics::new(&RobotModel::epc_robot().unwrap()).unwrap());
    let shared = Arc::new(Mutex::new(Shared::new(Tracker::new(EstimatorConfig::default()).unwrap())));
    let input = JointInput {
        robot: Arc::clone(&robot),
        shared: Arc::clone(&shared),
        guard: InputGuard::new("/joint_states"),
        logger: Logger::stderr("test"),
    };
    (input, shared, robot)
}

fn problem(shared: &Mutex<Shared>) -> Option<&'static str> {
    input_problem(&shared.lock().unwrap(), Instant::now(), Duration::from_secs(1), "j", "o").map(|p| p.0)
}

/// Joints fixed, the whole robot turned about a vertical axis through `hinge`: the hook tip
/// moves on a circle about the hinge (no IK needed).
#[test]
fn base_turned_about_a_hinge_with_fixed_joints_gives_that_hinge_and_radius() {
    let (mut input, s, robot) = input();
    let (torso, q) = (0.4, [0.35, 0.15, 0.0, 1.3, 0.0, 0.0, 0.0]);
    let tip0 = robot.hook_tip_in_odom(&Isometry3::identity(), torso, &q).unwrap().coords;
    let hinge = tip0 + Vector3::new(0.0, 0.5, 0.0);
    let second = Duration::from_secs(1);
    // No odom yet: nothing is pushed, and the inputs are reported.
    input.on_joint_state(&joint_state(torso, &q, 1), second, 0);
    assert_eq!(s.lock().unwrap().tracker.snapshot().samples, 0);
    assert_eq!(problem(&s), Some("no_odom"));
    let n = 600;
    for i in 0..n {
        let angle = -60f64.to_radians() * i as f64 / (n - 1) as f64;
        let turn = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), angle);
        let base = Isometry3::from_parts(Translation3::from(hinge + turn * (-hinge)), turn);
        s.lock().unwrap().odom = Some((base, Instant::now()));
        input.on_joint_state(&joint_state(torso, &q, 1_000 + i), second, 0);
    }
    assert_eq!(problem(&s), None);
    let track = s.lock().unwrap().tracker.snapshot();
    let fit = estimate(&track.points_xy_m, &EstimatorConfig::default());
    let m = track_estimate(&track, Some(&fit), 0);
    assert_eq!(m.kind, Some(MechanismKind::Rotary), "{fit:?}");
    assert!((m.radius_m - 0.5).abs() < 1e-6, "{}", m.radius_m);
    assert!((m.center_odom_m.coords - hinge).norm() < 1e-6, "{:?} vs {hinge:?}", m.center_odom_m);
    assert_eq!(m.axis_odom.z, -1.0);
    // The first and last fitted points are bin means (2 mm bins): within 2 mm / 0.5 m of 60 deg.
    assert!((m.opening - 60f64.to_radians()).abs() < 0.005, "{}", m.opening.to_degrees());
    assert_eq!(m.stamp_ns, 1_000 + n - 1);
    // Stale odom: samples are dropped and the output is forced to UNKNOWN.
    s.lock().unwrap().odom = Some((Isometry3::identity(), Instant::now() - Duration::from_secs(2)));
    input.on_joint_state(&joint_state(torso, &q, 5_000), second, 0);
    assert_eq!(s.lock().unwrap().tracker.snapshot().samples, track.samples);
    assert_eq!(problem(&s), Some("stale_odom"));
    // A teleported base: the track restarts at the new sample.
    s.lock().unwrap().odom = Some((Isometry3::translation(5.0, 0.0, 0.0), Instant::now()));
    input.on_joint_state(&joint_state(torso, &q, 6_000), second, 0);
    let after = s.lock().unwrap().tracker.snapshot();
    assert_eq!((after.samples, after.points_xy_m.len()), (1, 1));
    assert!((after.points_xy_m[0] - (tip0.xy() + Vector2::new(5.0, 0.0))).norm() < 1e-9);
}

#[test]
fn a_rejected_joint_state_does_not_touch_the_track() {
    let (mut input, s, _) = input();
    s.lock().unwrap().odom = Some((Isometry3::identity(), Instant::now()));
    let mut bad = joint_state(0.4, &[0.1; 7], 1);
    bad.position[4] = f64::NAN;
    input.on_joint_state(&bad, Duration::from_secs(1), 0);
    let mut short = joint_state(0.4, &[0.1; 7], 2);
    short.name.pop();
    input.on_joint_state(&short, Duration::from_secs(1), 0);
    let st = s.lock().unwrap();
    assert_eq!(st.tracker.snapshot().samples, 0);
    assert!(st.last_joint_state.is_none(), "a rejected sample does not count as a live stream");
    assert_eq!(input.guard.rejected(), 2);
}
