//! Behaviour of `CepController`: eqs. (2)-(8) of Jain & Kemp ICRA 2010 sec. V with the frames and
//! signs of the crate docs, on the real robot model.

mod common;

use cep_controller_core::task::{force_threshold_n, radial_step_length_m};
use cep_controller_core::*;
use common::*;
use nalgebra::{Isometry3, Point3, Translation3, Vector3};
use robot_model::{IkBudget, IkConfig, IkMode, IkSolver};

/// Hinge 0.5 m to the robot's right of the handle (a door opening to the right, towards the
/// robot): centre (0, -0.5, 0) in w, axis +z, so at the handle v_rad = -y_w, v_tan = -x_w.
const HINGE_W: [f64; 3] = [0.0, -0.5, 0.0];

fn hinge() -> Point3<f64> {
    Point3::new(HINGE_W[0], HINGE_W[1], HINGE_W[2])
}

/// The force on an Up hook whose bar presses down with the lift target (no lift step), so the
/// CEP's motion is eqs. (5)(6) alone: -`lift_force_target_n` along z_w (N).
fn seated_z_n() -> f64 {
    -CepConfig::default().lift_force_target_n
}

/// Start with hook Up and tick once with a force (in w) of `f_rad` along v_rad = -y_w, a
/// resisting 20 N along +x_w and the bar seated (`seated_z_n`); returns the CEP displacement
/// in w and the output.
fn one_tick_with_radial_force(f_rad: f64) -> (Vector3<f64>, TickOutput) {
    let rig = Rig::identity();
    let q = rig.start_q(HookOrientation::Up);
    let (mut ctl, odom_from_w) = rig.started(&q, HookOrientation::Up);
    let est = rotary_estimate(&odom_from_w, hinge(), Vector3::z(), 0.0, 0.05);
    let force_w = Vector3::new(20.0, -f_rad, seated_z_n());
    let out = ctl.tick(&rig.inputs(0.1, &q, rig.wrench(&q, &odom_from_w, force_w), Some(est))).unwrap();
    (out.cep_w.translation.vector, out)
}

#[test]
fn frame_w_is_the_documented_frame_at_the_start_hook_tip() {
    for rig in [Rig::identity(), Rig::moved_base()] {
        let q = rig.start_q(HookOrientation::Up);
        let (_, got) = rig.started(&q, HookOrientation::Up);
        let want = rig.documented_odom_from_w(&q);
        assert!((got.translation.vector - want.translation.vector).norm() < 1e-9);
        assert!(got.rotation.angle_to(&want.rotation) < 1e-9);
        assert!((got.rotation * Vector3::z() - Vector3::z()).norm() < 1e-12, "z_w must be odom z");
    }
}

#[test]
fn radial_force_above_5n_moves_the_cep_inward_by_eq6() {
    let (d5, out5) = one_tick_with_radial_force(5.0);
    let (d10, out10) = one_tick_with_radial_force(10.0);
    let v_rad = out10.v_rad_w;
    assert!(
        (v_rad - Vector3::new(0.0, -1.0, 0.0)).norm() < 1e-9,
        "v_rad must point from the handle to the hinge: {v_rad:?}"
    );
    assert!((out10.force_radial_n - 10.0).abs() < 1e-6, "F_rad = {}", out10.force_radial_n);
    assert_eq!(out10.mode, CepMode::Pull);
    // F_rad = 5 N: pure m (1 cm along v_tan = -x_w, no radial part).
    assert!((d5 - Vector3::new(-0.01, 0.0, 0.0)).norm() < 1e-9, "pure m: {d5:?}");
    assert!((out5.force_radial_n - 5.0).abs() < 1e-6);
    // F_rad = 10 N: h = 0.001 m/N * 5 N = 5 mm towards the hinge (inward).
    let h = d10 - d5;
    assert!(h.dot(&v_rad) > 0.0, "the CEP must move inward: {h:?}");
    assert!((h.dot(&v_rad) - 0.005).abs() < 1e-9, "|h| = {} m, eq. (6) says 0.005", h.dot(&v_rad));
    assert!(h.dot(&out10.v_tan_w).abs() < 1e-9);
}

#[test]
fn zero_radial_force_moves_the_cep_outward_by_the_slack_gain() {
    let (d0, out) = one_tick_with_radial_force(0.0);
    let (d5, _) = one_tick_with_radial_force(5.0);
    let h = d0 - d5;
    // F_rad - 5 = -5 N, gain 0.002 m/N: 1 cm away from the hinge.
    assert!((h.dot(&out.v_rad_w) + 0.010).abs() < 1e-9, "h = {h:?}");
    assert!(d0.z.abs() < 1e-12, "the CEP stays at the start height");
}

#[test]
fn radial_gain_is_asymmetric_as_in_the_released_code() {
    let cfg = CepConfig::default();
    for (f_rad, want) in [(5.0, 0.0), (7.0, 0.002), (15.0, 0.010), (3.0, -0.004), (0.0, -0.010), (-2.0, -0.014)] {
        let got = radial_step_length_m(f_rad, &cfg);
        assert!((got - want).abs() < 1e-12, "F_rad {f_rad}: {got} != {want}");
    }
    // The cap (not in the paper) only bites far beyond the operating range.
    assert!((radial_step_length_m(80.0, &cfg) - 0.03).abs() < 1e-12);
    for f_rad in [7.0, 3.0] {
        let (d, _) = one_tick_with_radial_force(f_rad);
        let want = radial_step_length_m(f_rad, &cfg);
        assert!((d.y - (-want)).abs() < 1e-9, "F_rad {f_rad}: CEP y {} (v_rad = -y)", d.y);
    }
}

#[test]
fn pulls_straight_towards_the_robot_until_the_estimate_is_usable() {
    let rig = Rig::moved_base();
    let q = rig.start_q(HookOrientation::Up);
    let unusable = |ow: &Isometry3<f64>| {
        let mut few = rotary_estimate(ow, hinge(), Vector3::z(), 0.0, 0.05);
        few.num_points = 5;
        let stale = rotary_estimate(ow, hinge(), Vector3::z(), 0.0, -1.0);
        let mut nan = rotary_estimate(ow, hinge(), Vector3::z(), 0.0, 0.05);
        nan.radius_m = f64::NAN;
        vec![None, Some(MechanismEstimate::unknown(50_000_000)), Some(few), Some(stale), Some(nan)]
    };
    for i in 0..5 {
        let (mut ctl, ow) = rig.started(&q, HookOrientation::Up);
        let est = unusable(&ow)[i];
        // Radial force present: with hook Up and no usable estimate there is no radial term.
        let w = rig.wrench(&q, &ow, Vector3::new(20.0, 12.0, seated_z_n()));
        let mut prev = Vector3::zeros();
        for k in 1..=3 {
            let out = ctl.tick(&rig.inputs(0.1 * k as f64, &q, w, est)).unwrap();
            assert_eq!(out.mode, CepMode::StraightPull, "case {i}");
            let d = out.cep_w.translation.vector - prev;
            assert!((d - Vector3::new(-0.01, 0.0, 0.0)).norm() < 1e-9, "case {i} tick {k}: {d:?}");
            prev = out.cep_w.translation.vector;
            assert_eq!(out.kind, None);
        }
    }
}

#[test]
fn tangent_sign_follows_the_estimated_axis() {
    let rig = Rig::identity();
    let q = rig.start_q(HookOrientation::Up);
    // (hinge y in w, axis z, expected v_tan): right hinge, counter-clockwise from above -> the
    // handle comes towards the robot; flipping the axis flips v_tan; a left hinge needs -z.
    for (hy, az, want_x) in [(-0.5, 1.0, -1.0), (-0.5, -1.0, 1.0), (0.5, -1.0, -1.0), (0.5, 1.0, 1.0)] {
        let (mut ctl, ow) = rig.started(&q, HookOrientation::Up);
        let est = rotary_estimate(&ow, Point3::new(0.0, hy, 0.0), Vector3::new(0.0, 0.0, az), 0.0, 0.05);
        let w = rig.wrench(&q, &ow, Vector3::new(0.0, 5.0 * hy.signum(), 0.0)); // F_rad = 5 N
        let out = ctl.tick(&rig.inputs(0.1, &q, w, Some(est))).unwrap();
        assert!(
            (out.v_tan_w - Vector3::new(want_x, 0.0, 0.0)).norm() < 1e-9,
            "hinge y {hy}, axis {az}: {:?}",
            out.v_tan_w
        );
        assert!((out.cep_w.translation.x - 0.01 * want_x).abs() < 1e-9);
    }
    // Axis unusable (horizontal): the sign continues the straight pull (-x_w).
    let (mut ctl, ow) = rig.started(&q, HookOrientation::Up);
    let est = rotary_estimate(&ow, Point3::new(0.0, 0.5, 0.0), Vector3::x(), 0.0, 0.05);
    let out = ctl.tick(&rig.inputs(0.1, &q, Wrench::zero(), Some(est))).unwrap();
    assert!((out.v_tan_w - Vector3::new(-1.0, 0.0, 0.0)).norm() < 1e-9, "{:?}", out.v_tan_w);
}

#[test]
fn prismatic_estimate_pulls_along_its_direction_towards_the_robot() {
    let rig = Rig::identity();
    let q = rig.start_q(HookOrientation::Up);
    let (mut ctl, ow) = rig.started(&q, HookOrientation::Up);
    // Direction given pointing away from the robot: the sign is taken towards the robot.
    let dir = Vector3::new(1.0, 0.2, 0.0).normalize();
    let est = prismatic_estimate(&ow, dir, 0.05, 0.05);
    let seated = rig.wrench(&q, &ow, Vector3::z() * seated_z_n());
    let out = ctl.tick(&rig.inputs(0.1, &q, seated, Some(est))).unwrap();
    assert_eq!(out.mode, CepMode::Pull);
    assert!((out.v_tan_w + dir).norm() < 1e-9, "{:?}", out.v_tan_w);
    assert!((out.cep_w.translation.vector + 0.01 * dir).norm() < 1e-9, "hook Up: no radial term");
}

#[test]
fn hook_left_presses_towards_its_finger_without_a_rotary_estimate() {
    let rig = Rig::identity();
    let q = rig.start_q(HookOrientation::Left);
    let (mut ctl, ow) = rig.started(&q, HookOrientation::Left);
    // Finger +y_w, so v_rad = -y_w; no force: F_rad = 0 < 5 N, the CEP moves 1 cm towards the
    // finger side (+y_w) while pulling 1 cm along -x_w.
    let out = ctl.tick(&rig.inputs(0.1, &q, rig.wrench(&q, &ow, Vector3::new(20.0, 0.0, 0.0)), None)).unwrap();
    assert_eq!(out.mode, CepMode::StraightPull, "{out:?}");
    assert!((out.v_rad_w - Vector3::new(0.0, -1.0, 0.0)).norm() < 0.02, "v_rad {:?}", out.v_rad_w);
    let d = out.cep_w.translation.vector;
    assert!((d.x + 0.01).abs() < 1e-9 && (d.y - 0.01).abs() < 2e-4, "{d:?}");
}

#[test]
fn force_threshold_latches_at_t_mv() {
    let rig = Rig::identity();
    let q0 = rig.start_q(HookOrientation::Up);
    let (mut ctl, ow) = rig.started(&q0, HookOrientation::Up);
    // A stiff arm: the measured posture is the previous JEP, so the hook follows the CEP.
    // |F| = 20 N, except 55 N at tick 3 (below 80 N: no stop before t_mv) and 55 N from the
    // tick after t_mv on (above the latched 20 + 30 = 50 N: that tick stops, the paper's rule,
    // `force_threshold_ticks` = 1).
    let mut q = q0;
    let mut t_mv = None;
    for k in 1..=30 {
        let f = if k == 3 || t_mv.is_some() { 55.0 } else { 20.0 };
        let out =
            ctl.tick(&rig.inputs(0.1 * k as f64, &q, rig.wrench(&q, &ow, Vector3::new(f, 0.0, 0.0)), None)).unwrap();
        let moved = (out.hook_tip_w - Point3::origin()).norm();
        if let Some(stop) = out.stop {
            assert_eq!(stop.reason, StopReason::ForceThreshold, "{}", stop.message);
            assert_eq!(t_mv.map(|m| m + 1), Some(k), "must stop on the tick after t_mv, stopped at {k}");
            assert!((out.force_threshold_n - 50.0).abs() < 1e-6);
            assert_eq!(out.jep, q, "the held JEP");
            return;
        }
        if moved >= 0.10 {
            assert!(t_mv.is_none(), "tick {k}: t_mv {t_mv:?} but no stop at 55 N");
            t_mv = Some(k);
            assert!(
                (out.force_threshold_n - 50.0).abs() < 1e-6,
                "F_th = 20 + 30 N at t_mv, got {}",
                out.force_threshold_n
            );
        } else {
            assert_eq!(out.force_threshold_n, 80.0, "tick {k}: moved {moved}");
        }
        q = out.jep;
    }
    panic!("no force stop; t_mv {t_mv:?}");
}

#[test]
fn force_above_80n_stops_before_t_mv_and_holds() {
    assert_eq!(force_threshold_n(None, &CepConfig::default()), 80.0);
    assert_eq!(force_threshold_n(Some(70.0), &CepConfig::default()), 80.0);
    let rig = Rig::identity();
    let q = rig.start_q(HookOrientation::Up);
    let (mut ctl, ow) = rig.started(&q, HookOrientation::Up);
    let a = ctl.tick(&rig.inputs(0.1, &q, rig.wrench(&q, &ow, Vector3::new(79.0, 0.0, 0.0)), None)).unwrap();
    assert!(a.stop.is_none());
    let b = ctl.tick(&rig.inputs(0.2, &q, rig.wrench(&q, &ow, Vector3::new(81.0, 0.0, 0.0)), None)).unwrap();
    assert_eq!(b.stop.as_ref().map(|s| s.reason), Some(StopReason::ForceThreshold));
    assert_eq!(b.mode, CepMode::Hold);
    // The release (`force_stop_release` 0.5): the CEP halfway back to the measured hook tip.
    let halfway = b.hook_tip_w.coords + (a.cep_w.translation.vector - b.hook_tip_w.coords) * 0.5;
    assert!((b.cep_w.translation.vector - halfway).norm() < 1e-9, "{:?}", b.cep_w.translation);
    let c = ctl.tick(&rig.inputs(0.3, &q, Wrench::zero(), None)).unwrap();
    assert_eq!(c.jep, b.jep, "a stopped controller keeps holding");
    assert_eq!(c.stop.map(|s| s.reason), Some(StopReason::ForceThreshold));
}

#[test]
fn hook_slipped_after_more_than_1s_below_1n() {
    let rig = Rig::identity();
    let q = rig.start_q(HookOrientation::Up);
    let (mut ctl, ow) = rig.started(&q, HookOrientation::Up);
    let low = rig.wrench(&q, &ow, Vector3::new(0.5, 0.0, 0.0));
    let firm = rig.wrench(&q, &ow, Vector3::new(10.0, 0.0, 0.0));
    // 0.8 s low, one firm tick (resets the timer), then low again from t = 1.0 s.
    for k in 1..=8 {
        assert!(ctl.tick(&rig.inputs(0.1 * k as f64, &q, low, None)).unwrap().stop.is_none());
    }
    assert!(ctl.tick(&rig.inputs(0.9, &q, firm, None)).unwrap().stop.is_none());
    let mut stopped_at = None;
    for k in 10..=25 {
        let t = 0.1 * k as f64;
        if let Some(s) = ctl.tick(&rig.inputs(t, &q, low, None)).unwrap().stop {
            assert_eq!(s.reason, StopReason::HookSlipped, "{}", s.message);
            stopped_at = Some(t);
            break;
        }
    }
    let t = stopped_at.expect("no slip stop");
    assert!(t > 2.0 + 1e-9 && t < 2.15, "low from 1.0 s; must stop just after 2.0 s, stopped at {t}");
}

#[test]
fn non_finite_input_holds_the_cep_then_times_out() {
    let rig = Rig::identity();
    let q = rig.start_q(HookOrientation::Up);
    let (mut ctl, ow) = rig.started(&q, HookOrientation::Up);
    let w = rig.wrench(&q, &ow, Vector3::new(10.0, 0.0, 0.0));
    let a = ctl.tick(&rig.inputs(0.1, &q, w, None)).unwrap();
    let mut bad_q = q;
    bad_q[3] = f64::NAN;
    let mut bad_w = w;
    bad_w.force_n.y = f64::INFINITY;
    for (k, inp) in [rig.inputs(0.2, &bad_q, w, None), rig.inputs(0.3, &q, bad_w, None)].iter().enumerate() {
        let b = ctl.tick(inp).unwrap();
        assert_eq!(b.mode, CepMode::Hold);
        assert_eq!(b.cep_w.translation, a.cep_w.translation, "a NaN tick must not move the CEP");
        assert_eq!(b.jep, a.jep);
        assert_eq!(b.non_finite_ticks, k as u32 + 1);
        assert!(b.stop.is_none());
    }
    // Recovers: the next good tick moves on by one step.
    let c = ctl.tick(&rig.inputs(0.4, &q, w, None)).unwrap();
    assert_eq!(c.non_finite_ticks, 0);
    assert!((c.cep_w.translation.x - a.cep_w.translation.x + 0.01).abs() < 1e-9);
    // NaN for more than sensor_timeout_s (0.5 s) -> SensorTimeout.
    let mut stop = None;
    for k in 5..=12 {
        let out = ctl.tick(&rig.inputs(0.1 * k as f64, &q, bad_w, None)).unwrap();
        assert_eq!(out.cep_w.translation, c.cep_w.translation);
        if out.stop.is_some() {
            stop = out.stop.map(|s| (s.reason, 0.1 * k as f64));
            break;
        }
    }
    let (reason, t) = stop.expect("no timeout");
    assert_eq!(reason, StopReason::SensorTimeout);
    assert!(t > 0.9 && t < 1.05, "last good 0.4 s + 0.5 s: {t}");
}

#[test]
fn goal_opening_stops_the_pull_and_no_goal_continues() {
    let rig = Rig::identity();
    let q = rig.start_q(HookOrientation::Up);
    let ow0 = rig.documented_odom_from_w(&q);
    let cases = [
        (
            PullGoal { hook: HookOrientation::Up, goal_angle_rad: 0.4, goal_distance_m: 0.0 },
            rotary_estimate(&ow0, hinge(), Vector3::z(), 0.41, 0.05),
            true,
        ),
        (
            PullGoal { hook: HookOrientation::Up, goal_angle_rad: 0.4, goal_distance_m: 0.0 },
            rotary_estimate(&ow0, hinge(), Vector3::z(), 0.39, 0.05),
            false,
        ),
        (goal(HookOrientation::Up), rotary_estimate(&ow0, hinge(), Vector3::z(), 2.0, 0.05), false),
        (
            PullGoal { hook: HookOrientation::Up, goal_angle_rad: 0.0, goal_distance_m: 0.2 },
            prismatic_estimate(&ow0, -Vector3::x(), 0.25, 0.05),
            true,
        ),
        (
            PullGoal { hook: HookOrientation::Up, goal_angle_rad: 0.3, goal_distance_m: 0.0 },
            prismatic_estimate(&ow0, -Vector3::x(), 0.35, 0.05),
            false,
        ),
    ];
    let w = rig.wrench(&q, &ow0, Vector3::new(10.0, 0.0, 0.0));
    for (i, (g, est, stops)) in cases.into_iter().enumerate() {
        let mut ctl = rig.controller();
        ctl.start(g, &rig.inputs(0.0, &q, Wrench::zero(), None)).unwrap();
        let out = ctl.tick(&rig.inputs(0.1, &q, w, Some(est))).unwrap();
        assert_eq!(out.stop.as_ref().map(|s| s.reason), stops.then_some(StopReason::GoalReached), "case {i}");
        assert_eq!(out.opening, est.opening);
        if stops {
            assert!(ctl.opened_enough());
        }
    }
    // Without a goal, success means past 60 deg / 0.30 m.
    let mut ctl = rig.controller();
    ctl.start(goal(HookOrientation::Up), &rig.inputs(0.0, &q, Wrench::zero(), None)).unwrap();
    ctl.tick(&rig.inputs(0.1, &q, w, Some(rotary_estimate(&ow0, hinge(), Vector3::z(), 1.0, 0.05)))).unwrap();
    assert!(!ctl.opened_enough());
    ctl.tick(&rig.inputs(0.2, &q, w, Some(rotary_estimate(&ow0, hinge(), Vector3::z(), 1.06, 0.15)))).unwrap();
    assert!(ctl.opened_enough());
}

#[test]
fn the_90_deg_end_of_a_door_pull_needs_the_hooks_track_to_agree() {
    // An estimate of 100 deg with the hook where it started (its track has not turned): the
    // released code ends the pull after 3 ticks; with the track check (default) it goes on.
    let rig = Rig::identity();
    let q = rig.start_q(HookOrientation::Up);
    let ow0 = rig.documented_odom_from_w(&q);
    let est = rotary_estimate(&ow0, hinge(), Vector3::z(), 100f64.to_radians(), 0.05);
    let w = rig.wrench(&q, &ow0, Vector3::new(10.0, 0.0, 0.0));
    for (tolerance, stops) in
        [(CepConfig::default().max_opening_track_tolerance_rad, false), (std::f64::consts::PI, true)]
    {
        let cfg = CepConfig { max_opening_track_tolerance_rad: tolerance, ..Default::default() };
        let mut ctl = rig.controller_with(cfg);
        ctl.start(goal(HookOrientation::Up), &rig.inputs(0.0, &q, Wrench::zero(), None)).unwrap();
        let stop = (1..=4).filter_map(|k| ctl.tick(&rig.inputs(0.1 * k as f64, &q, w, Some(est))).unwrap().stop).next();
        assert_eq!(stop.as_ref().map(|s| s.reason), stops.then_some(StopReason::GoalReached), "{tolerance}");
        if let Some(s) = stop {
            assert!(s.message.contains("the hook's track turned 0.0 deg"), "{}", s.message);
        }
    }
}

#[test]
fn jep_forward_kinematics_equals_the_cep_along_a_door_arc() {
    for rig in [Rig::identity(), Rig::moved_base()] {
        let q0 = rig.start_q(HookOrientation::Up);
        let (mut ctl, ow) = rig.started(&q0, HookOrientation::Up);
        let est = rotary_estimate(&ow, hinge(), Vector3::z(), 0.0, 0.05);
        // Stiff arm (q = previous JEP) with F_rad held at 5 N and 15 N resisting the opening:
        // the CEP walks the door's arc. The task frame for the wrench is computed here from the
        // hinge and the measured hook tip.
        let mut q = q0;
        let mut out = None;
        for k in 1..=18 {
            let p_w = ow.inverse() * Point3::from(rig.odom_from_hook(&q).translation.vector);
            let outward = (p_w - hinge()).xy().normalize();
            let v_rad = -Vector3::new(outward.x, outward.y, 0.0);
            let v_tan = Vector3::z().cross(&-v_rad);
            let w = rig.wrench(&q, &ow, 5.0 * v_rad - 15.0 * v_tan + Vector3::z() * seated_z_n());
            let o = ctl.tick(&rig.inputs(0.1 * k as f64, &q, w, Some(est))).unwrap();
            assert!(o.stop.is_none(), "tick {k}: {:?}", o.stop);
            assert_eq!(
                o.mode,
                CepMode::Pull,
                "tick {k}: yaw {} deg, ik failures {}",
                o.hook_yaw_rad.to_degrees(),
                o.ik_failures
            );
            assert!((o.force_radial_n - 5.0).abs() < 1e-6 && (o.force_tangential_n + 15.0).abs() < 1e-6);
            assert!((o.v_tan_w - v_tan).norm() < 1e-9);
            let fk = rig.odom_from_hook(&o.jep);
            let dp = (fk.translation.vector - o.cep_odom.translation.vector).norm();
            let dr = fk.rotation.angle_to(&o.cep_odom.rotation);
            assert!(dp < 1e-4 && dr < 1e-3, "tick {k}: |FK(JEP) - CEP| = {dp} m, {dr} rad");
            assert!((o.cep_w.translation.z).abs() < 1e-12);
            q = o.jep;
            out = Some(o);
        }
        // The hook turned with the door: approach axis along -v_tan (within a couple of ticks of
        // lag), and the CEP stayed on the door's circle.
        let o = out.unwrap();
        let approach = o.cep_w.rotation * Vector3::x();
        let turn = (-o.v_tan_w).angle(&Vector3::new(approach.x, approach.y, 0.0));
        assert!(o.hook_yaw_rad > 15f64.to_radians(), "yaw {}", o.hook_yaw_rad.to_degrees());
        assert!(turn < 3f64.to_radians(), "approach vs -v_tan: {} deg", turn.to_degrees());
        let r = (o.cep_w.translation.vector - hinge().coords).xy().norm();
        assert!((r - 0.5).abs() < 0.005, "radius {r}");
    }
}

#[test]
fn cancel_holds_the_last_jep() {
    let rig = Rig::identity();
    let q = rig.start_q(HookOrientation::Up);
    let (mut ctl, ow) = rig.started(&q, HookOrientation::Up);
    let w = rig.wrench(&q, &ow, Vector3::new(10.0, 0.0, 0.0));
    let a = ctl.tick(&rig.inputs(0.1, &q, w, None)).unwrap();
    ctl.cancel();
    for k in 2..6 {
        let b = ctl.tick(&rig.inputs(0.1 * k as f64, &q, w, None)).unwrap();
        assert_eq!(b.jep, a.jep);
        assert_eq!(b.mode, CepMode::Hold);
        assert_eq!(b.stop.map(|s| s.reason), Some(StopReason::Canceled));
    }
}

#[test]
fn leaving_the_workspace_stops_after_ik_fail_limit_ticks() {
    let rig = Rig::identity();
    let q = rig.start_q(HookOrientation::Up);
    let (mut ctl, ow) = rig.started(&q, HookOrientation::Up);
    let w = rig.wrench(&q, &ow, Vector3::new(10.0, 0.0, 0.0));
    // Straight pull towards the robot: the CEP reaches the torso after ~45 ticks.
    let mut last_move = None;
    for k in 1..=80 {
        let o = ctl.tick(&rig.inputs(0.1 * k as f64, &q, w, None)).unwrap();
        if o.ik_failures > 0 {
            assert_eq!(o.mode, CepMode::Hold);
        } else if o.stop.is_none() {
            last_move = Some(o.clone());
        }
        if let Some(s) = o.stop {
            assert_eq!(s.reason, StopReason::LeftWorkspace, "{}", s.message);
            assert_eq!(o.ik_failures, CepConfig::default().ik_fail_limit);
            let lm = last_move.unwrap();
            assert_eq!(o.jep, lm.jep, "holds the last reachable JEP");
            assert_eq!(o.cep_w.translation, lm.cep_w.translation);
            println!("left the workspace at tick {k}, CEP x_w = {:.2} m", lm.cep_w.translation.x);
            return;
        }
    }
    panic!("never left the workspace");
}

#[test]
fn seed_table_entries_reach_their_cells() {
    let rig = Rig::identity();
    let q = rig.start_q(HookOrientation::Up);
    let mut ctl = rig.controller();
    ctl.start(goal(HookOrientation::Up), &rig.inputs(0.0, &q, Wrench::zero(), None)).unwrap();
    let table = ctl.seed_table().unwrap();
    println!("seed table: {} cells", table.len());
    assert!(table.len() > 40, "{} cells", table.len());
    for (x, y) in [(0.45, -0.15), (0.3, -0.3), (0.5, 0.0), (0.26, -0.41)] {
        let (c, seed) = table.nearest(x, y).unwrap();
        assert!((c[0] - x).abs() <= 0.05 && (c[1] - y).abs() <= 0.05, "({x}, {y}) -> {c:?}");
        let fk = rig.arm.fk(seed).unwrap();
        assert!((fk.translation.x - c[0]).abs() < 1e-3 && (fk.translation.y - c[1]).abs() < 1e-3);
        assert!((fk.translation.z - START_TIP_TORSO_M[2]).abs() < 1e-3);
    }
}

#[test]
fn start_and_config_refuse_bad_values() {
    let rig = Rig::identity();
    let q = rig.start_q(HookOrientation::Up);
    let mut ctl = rig.controller();
    assert!(matches!(ctl.tick(&rig.inputs(0.0, &q, Wrench::zero(), None)), Err(CepError::NotStarted)));
    for (a, d) in [(-0.1, 0.0), (f64::NAN, 0.0), (0.0, f64::INFINITY), (0.0, -1.0)] {
        let g = PullGoal { hook: HookOrientation::Up, goal_angle_rad: a, goal_distance_m: d };
        assert!(matches!(ctl.start(g, &rig.inputs(0.0, &q, Wrench::zero(), None)), Err(CepError::InvalidGoal { .. })));
    }
    // A goal whose hook orientation is not the one the arm holds is refused, naming both.
    match ctl.start(goal(HookOrientation::Left), &rig.inputs(0.0, &q, Wrench::zero(), None)) {
        Err(CepError::BadStartPose { reason }) => assert!(reason.contains("hook left"), "{reason}"),
        other => panic!("a Left goal on an Up hook: {other:?}"),
    }
    let q_left = rig.start_q(HookOrientation::Left);
    assert!(matches!(
        ctl.start(goal(HookOrientation::Up), &rig.inputs(0.0, &q_left, Wrench::zero(), None)),
        Err(CepError::BadStartPose { .. })
    ));
    let mut bad = q;
    bad[0] = f64::NAN;
    assert!(matches!(
        ctl.start(goal(HookOrientation::Up), &rig.inputs(0.0, &bad, Wrench::zero(), None)),
        Err(CepError::NonFiniteInput { .. })
    ));
    assert!(!ctl.is_active());
    assert!(CepConfig::default().validate().is_ok());
    let cases: Vec<(CepConfig, &str)> = vec![
        (CepConfig { step_m: 0.0, ..Default::default() }, "step_m"),
        (CepConfig { radial_gain_slack_m_per_n: f64::NAN, ..Default::default() }, "radial_gain_slack_m_per_n"),
        (CepConfig { ik_fail_limit: 0, ..Default::default() }, "ik_fail_limit"),
        (CepConfig { force_threshold_ticks: 0, ..Default::default() }, "force_threshold_ticks"),
        (CepConfig { branch_wait_tick_limit: 2, ..Default::default() }, "branch_wait_tick_limit"),
        (CepConfig { branch_wait_tick_limit: 101, ..Default::default() }, "branch_wait_tick_limit"),
        (CepConfig { slip_force_n: 90.0, ..Default::default() }, "slip_force_n"),
        (CepConfig { seed_table_x_m: [0.5, 0.1], ..Default::default() }, "seed_table_x_m"),
    ];
    for (cfg, name) in cases {
        match cfg.validate() {
            Err(CepError::InvalidConfig { name: n, .. }) => assert_eq!(n, name),
            other => panic!("{name}: {other:?}"),
        }
        assert!(CepController::new(&rig.model, cfg).is_err());
    }
}

#[test]
fn hook_yaw_is_rate_limited_and_clamped() {
    let rig = Rig::identity();
    let q = rig.start_q(HookOrientation::Up);
    let cfg = CepConfig {
        max_hook_yaw_rad: 10f64.to_radians(),
        max_hook_yaw_step_rad: 5f64.to_radians(),
        ..Default::default()
    };
    let mut ctl = rig.controller_with(cfg.clone());
    ctl.start(goal(HookOrientation::Up), &rig.inputs(0.0, &q, Wrench::zero(), None)).unwrap();
    let ow = ctl.odom_from_w().unwrap();
    // Hinge at (0.3, 0.3) in w, axis +z: at the handle v_tan = z x (p - c)/|p - c| =
    // (0.707, -0.707), so -v_tan asks for a yaw of +135 deg; the hook turns 5 deg per tick up
    // to the 10 deg clamp.
    let c = Point3::new(0.3, 0.3, 0.0);
    let est = rotary_estimate(&ow, c, Vector3::z(), 0.0, 0.05);
    let mut yaws = vec![];
    for k in 1..=4 {
        let o = ctl
            .tick(&rig.inputs(0.1 * k as f64, &q, rig.wrench(&q, &ow, Vector3::new(5.0, 5.0, 0.0)), Some(est)))
            .unwrap();
        assert!(o.stop.is_none());
        yaws.push(o.hook_yaw_rad.to_degrees());
    }
    for (i, want) in [5.0, 10.0, 10.0, 10.0].iter().enumerate() {
        assert!((yaws[i] - want).abs() < 1e-6, "yaws {yaws:?}");
    }
}

#[test]
fn the_hook_yaw_limit_is_relative_to_the_torso() {
    // The base turns 8 deg (counter-clockwise) after the start: the 10 deg limit then allows
    // hook yaws in w from -2 to 18 deg, and the hook, asked for +135 deg, goes 5, 10, 15, 18
    // (no lead bound: with it the unmoved hook's chord would hold the goal within 10 deg of 0).
    let mut rig = Rig::identity();
    let q = rig.start_q(HookOrientation::Up);
    let cfg = CepConfig {
        max_hook_yaw_rad: 10f64.to_radians(),
        max_hook_yaw_step_rad: 5f64.to_radians(),
        max_yaw_lead_rad: 0.0,
        ..Default::default()
    };
    let mut ctl = rig.controller_with(cfg.clone());
    ctl.start(goal(HookOrientation::Up), &rig.inputs(0.0, &q, Wrench::zero(), None)).unwrap();
    let ow = ctl.odom_from_w().unwrap();
    let c = Point3::new(0.3, 0.3, 0.0);
    let est = rotary_estimate(&ow, c, Vector3::z(), 0.0, 0.05);
    // Turn the base about the hook tip (as the base controller's rotation compensation does),
    // so the CEP stays reachable.
    let tip_odom = ow.translation.vector;
    let turn = Isometry3::rotation(Vector3::z() * 8f64.to_radians());
    rig.odom_from_base = Isometry3::translation(tip_odom.x, tip_odom.y, 0.0)
        * turn
        * Isometry3::translation(-tip_odom.x, -tip_odom.y, 0.0)
        * rig.odom_from_base;
    let mut yaws = vec![];
    for k in 1..=5 {
        let o = ctl
            .tick(&rig.inputs(0.1 * k as f64, &q, rig.wrench(&q, &ow, Vector3::new(5.0, 5.0, 0.0)), Some(est)))
            .unwrap();
        assert!(o.stop.is_none(), "{:?}", o.stop);
        yaws.push(o.hook_yaw_rad.to_degrees());
    }
    for (i, want) in [5.0, 10.0, 15.0, 18.0, 18.0].iter().enumerate() {
        assert!((yaws[i] - want).abs() < 1e-6, "yaws {yaws:?}");
    }
}

#[test]
fn a_cep_reachable_only_on_another_ik_branch_holds_then_stops_as_ik_failed() {
    // With a JEP step limit far below what a 1 cm CEP step needs, every solution is "another
    // branch": the CEP and JEP hold for `branch_wait_tick_limit` ticks (not `ik_fail_limit`:
    // the base may bring the CEP back onto the branch meanwhile), then the stop says IK_FAILED,
    // not that the CEP left the workspace.
    let rig = Rig::identity();
    let q = rig.start_q(HookOrientation::Up);
    let cfg = CepConfig { max_jep_step_rad: 1e-4, ..CepConfig::default() };
    let limit = cfg.branch_wait_tick_limit;
    assert!(limit > cfg.ik_fail_limit, "the default waits longer for the base than for the reach");
    let mut ctl = rig.controller_with(cfg);
    ctl.start(goal(HookOrientation::Up), &rig.inputs(0.0, &q, Wrench::zero(), None)).unwrap();
    let ow = ctl.odom_from_w().unwrap();
    let w = rig.wrench(&q, &ow, Vector3::new(10.0, 0.0, 0.0));
    for k in 1..=limit + 5 {
        let o = ctl.tick(&rig.inputs(0.1 * k as f64, &q, w, None)).unwrap();
        assert_eq!(o.jep, q, "holds the start JEP (tick {k})");
        if let Some(s) = o.stop {
            assert_eq!(k, limit, "stopped after {k} ticks");
            assert_eq!(s.reason, StopReason::IkFailed, "{}", s.message);
            assert!(s.message.contains("another IK branch"), "{}", s.message);
            assert!(s.message.contains(&format!("for {limit} ticks")), "{}", s.message);
            return;
        }
        assert_eq!(o.mode, CepMode::Boundary, "tick {k}: the base coordination stays on (not MODE_HOLD)");
        assert_eq!(o.ik_failures, k);
    }
    panic!("never stopped");
}

#[test]
fn waiting_on_an_ik_branch_holds_the_cep_in_w_while_the_base_moves() {
    // A JEP step limit (1e-3 rad) below what the pull's 1 cm CEP step needs (~0.02 rad) but above
    // what a 0.2 mm shift of the base needs: the new CEP is a branch jump, the held CEP is not.
    let mut rig = Rig::identity();
    let q = rig.start_q(HookOrientation::Up);
    let cfg = CepConfig { max_jep_step_rad: 1e-3, ..CepConfig::default() };
    let mut ctl = rig.controller_with(cfg);
    ctl.start(goal(HookOrientation::Up), &rig.inputs(0.0, &q, Wrench::zero(), None)).unwrap();
    let ow = ctl.odom_from_w().unwrap();
    let w = rig.wrench(&q, &ow, Vector3::new(10.0, 0.0, 0.0));
    let first = ctl.tick(&rig.inputs(0.1, &q, w, None)).unwrap();
    assert_eq!((first.mode, first.ik_failures, first.jep), (CepMode::Boundary, 1, q), "the new CEP needs a jump");
    let held_odom = rig.odom_from_hook(&q).translation.vector;
    let mut jep = q;
    for k in 2..=5 {
        // The base backs away 0.2 mm per tick: the hook tip must stay where it was in odom.
        rig.odom_from_base = Isometry3::translation(-0.0002 * (k - 1) as f64, 0.0, 0.0);
        let o = ctl.tick(&rig.inputs(0.1 * k as f64, &jep, w, None)).unwrap();
        assert_eq!((o.mode, o.ik_failures), (CepMode::Boundary, k), "tick {k}");
        assert!(o.stop.is_none());
        let tip = rig.odom_from_hook(&o.jep).translation.vector;
        assert!(
            (tip - held_odom).norm() < 2e-5,
            "tick {k}: the JEP's hook tip {:.2e} m off the held CEP",
            (tip - held_odom).norm()
        );
        assert_ne!(o.jep, jep, "tick {k}: re-solved for the moved torso");
        jep = o.jep;
    }
}

/// Hook Up on a horizontal bar (our extension, `CepConfig::lift_force_target_n`): the CEP rises
/// by `lift_gain_m_per_n` x (target - the upward force on the bar) per tick, up to `max_lift_m`
/// and never below the start height; a Left hook stays at the start height. Without the lift an
/// Up hook pulling a door that needs 0.5 N kept the CEP at z_w = 0 and |F| at 0.5 N, under the
/// 1 N slip floor (the seeded unseen doors' false HookSlipped).
#[test]
fn an_up_hook_lifts_the_cep_until_the_bar_presses_down_with_the_lift_target() {
    let cfg = CepConfig::default();
    let rig = Rig::identity();
    let q = rig.start_q(HookOrientation::Up);
    let (mut ctl, ow) = rig.started(&q, HookOrientation::Up);
    // A light door: 0.5 N along the pull, nothing pressing down on the hook.
    let light = rig.wrench(&q, &ow, Vector3::new(0.5, 0.0, 0.0));
    let out = ctl.tick(&rig.inputs(0.1, &q, light, None)).unwrap();
    let z1 = out.cep_w.translation.z;
    let want = cfg.lift_gain_m_per_n * cfg.lift_force_target_n;
    assert!(want > 0.0, "the default lifts");
    assert!((z1 - want).abs() < 1e-9, "first lift step {z1} m, want {want} m");
    let mut z = z1;
    for k in 2..=60 {
        z = ctl.tick(&rig.inputs(0.1 * k as f64, &q, light, None)).unwrap().cep_w.translation.z;
    }
    assert!((z - cfg.max_lift_m).abs() < 1e-9, "capped at max_lift_m: {z}");
    // The bar presses down with the target: no step; harder: down, but not below the start.
    let (mut ctl, ow) = rig.started(&q, HookOrientation::Up);
    let seated = rig.wrench(&q, &ow, Vector3::new(0.5, 0.0, -cfg.lift_force_target_n));
    let out = ctl.tick(&rig.inputs(0.1, &q, seated, None)).unwrap();
    assert!(out.cep_w.translation.z.abs() < 1e-9, "at the target: {}", out.cep_w.translation.z);
    let pressed = rig.wrench(&q, &ow, Vector3::new(0.5, 0.0, -cfg.lift_force_target_n - 5.0));
    let out = ctl.tick(&rig.inputs(0.2, &q, pressed, None)).unwrap();
    assert!(out.cep_w.translation.z.abs() < 1e-9, "never below the start height: {}", out.cep_w.translation.z);
    // Hook Left: no lift.
    let q = rig.start_q(HookOrientation::Left);
    let (mut ctl, ow) = rig.started(&q, HookOrientation::Left);
    let light = rig.wrench(&q, &ow, Vector3::new(0.5, 0.0, 0.0));
    let out = ctl.tick(&rig.inputs(0.1, &q, light, None)).unwrap();
    assert!(out.cep_w.translation.z.abs() < 1e-12, "hook Left stays at the start height");
}

#[test]
fn without_a_rotary_estimate_the_tangent_follows_the_hooks_last_5_cm_of_motion() {
    // The hook tip is carried 1 cm a tick along a line 30 deg to the right of -x (the handle
    // leading it, as a door's would); no estimate. Until 5 cm of path v_tan is -x_w (the
    // straight pull), then the direction of the last 5 cm (the track starts at the first tick's
    // point, 5 cm from tick 6's only within rounding: checked from tick 7).
    let rig = Rig::identity();
    let q0 = rig.start_q(HookOrientation::Up);
    let ow = rig.documented_odom_from_w(&q0);
    let solver = IkSolver::new(rig.arm.clone(), IkConfig::default()).unwrap();
    let torso_from_hook0 = rig.arm.fk(&q0).unwrap();
    let a = 30f64.to_radians();
    let dir_torso = Vector3::new(-a.cos(), -a.sin(), 0.0);
    let dir_w = ow.rotation.inverse() * (rig.odom_from_torso().rotation * dir_torso);
    let cfg = CepConfig { follow_motion_m: 0.05, ..Default::default() };
    let mut ctl = rig.controller_with(cfg);
    ctl.start(goal(HookOrientation::Up), &rig.inputs(0.0, &q0, Wrench::zero(), None)).unwrap();
    let mut q = q0;
    for k in 1..=8 {
        let p = torso_from_hook0.translation.vector + dir_torso * (0.01 * k as f64);
        let target = Isometry3::from_parts(Translation3::from(p), torso_from_hook0.rotation);
        let sol = solver.solve(&target, &q, IkMode::Pose, IkBudget::deterministic(200)).unwrap();
        q.copy_from_slice(&sol.q);
        let out = ctl.tick(&rig.inputs(0.1 * k as f64, &q, Wrench::zero(), None)).unwrap();
        assert!(out.stop.is_none(), "{:?}", out.stop);
        if k <= 4 {
            assert!((out.v_tan_w + Vector3::x()).norm() < 1e-9, "tick {k}: {:?}", out.v_tan_w);
        } else if k >= 7 {
            assert!((out.v_tan_w - dir_w).norm() < 1e-4, "tick {k}: {:?} vs {dir_w:?}", out.v_tan_w);
        }
    }
    // Off (0): the straight pull throughout.
    let mut ctl = rig.controller_with(CepConfig { follow_motion_m: 0.0, ..Default::default() });
    ctl.start(goal(HookOrientation::Up), &rig.inputs(0.0, &q0, Wrench::zero(), None)).unwrap();
    let out = ctl.tick(&rig.inputs(0.1, &q, Wrench::zero(), None)).unwrap();
    assert!((out.v_tan_w + Vector3::x()).norm() < 1e-9);
}

/// A force stop releases (`force_stop_release`): the CEP moves back towards the measured hook tip
/// to that fraction of its offset, and the JEP published with the stop is the one of that CEP
/// (the DDS node publishes no JEP after the stop's). 1 keeps the paper's hold.
#[test]
fn a_force_stop_moves_the_cep_back_towards_the_hook_tip_by_the_release_fraction() {
    let rig = Rig::identity();
    let q = rig.start_q(HookOrientation::Up);
    for release in [0.0, 0.5, 1.0] {
        let mut ctl = rig.controller_with(CepConfig { force_stop_release: release, ..CepConfig::default() });
        ctl.start(goal(HookOrientation::Up), &rig.inputs(0.0, &q, Wrench::zero(), None)).unwrap();
        let ow = ctl.odom_from_w().unwrap();
        // Three pulling ticks with the arm held at q (a blocked mechanism): the CEP leads the tip.
        let mut last = None;
        for k in 1..=3 {
            last = Some(
                ctl.tick(&rig.inputs(0.1 * k as f64, &q, rig.wrench(&q, &ow, Vector3::new(20.0, 0.0, 0.0)), None))
                    .unwrap(),
            );
        }
        let a = last.unwrap();
        assert!(a.stop.is_none() && a.mode != CepMode::Hold);
        let b = ctl.tick(&rig.inputs(0.4, &q, rig.wrench(&q, &ow, Vector3::new(85.0, 0.0, 0.0)), None)).unwrap();
        assert_eq!(b.stop.as_ref().map(|s| s.reason), Some(StopReason::ForceThreshold));
        let offset = a.cep_w.translation.vector - b.hook_tip_w.coords;
        assert!(offset.norm() > 0.02, "the CEP led the tip by {:.3} m", offset.norm());
        let want = b.hook_tip_w.coords + offset * release;
        assert!((b.cep_w.translation.vector - want).norm() < 1e-9, "release {release}");
        // The JEP sent with the stop reaches that CEP (the tip of its FK in w).
        let tip_w = ow.inverse_transform_point(&Point3::from(rig.odom_from_hook(&b.jep).translation.vector));
        let cep = Point3::from(b.cep_w.translation.vector);
        assert!((cep - tip_w).norm() < 1e-4, "release {release}: JEP tip {tip_w:?} vs CEP {cep:?}");
        if release < 1.0 {
            assert_ne!(b.jep, a.jep, "release {release}: a new JEP");
        }
    }
    let bad = CepConfig { force_stop_release: 1.5, ..CepConfig::default() };
    assert!(CepController::new(&rig.model, bad).is_err(), "1.5 is refused");
}

/// With `force_threshold_ticks` 2 the first tick above F_th holds the CEP in w: its JEP is
/// solved again for where the torso is now, so a base still moving does not carry the
/// equilibrium point along (the held JEP of before did).
#[test]
fn a_force_hold_keeps_the_cep_fixed_in_w_while_the_base_moves() {
    let mut rig = Rig::identity();
    let q0 = rig.start_q(HookOrientation::Up);
    let mut ctl = rig.controller_with(CepConfig { force_threshold_ticks: 2, ..CepConfig::default() });
    ctl.start(goal(HookOrientation::Up), &rig.inputs(0.0, &q0, Wrench::zero(), None)).unwrap();
    let ow = ctl.odom_from_w().unwrap();
    // A stiff arm (the measured posture is the previous JEP) pulling at 20 N until t_mv latches
    // F_th = 50 N.
    let (mut q, mut k, mut last) = (q0, 0, None);
    while last.as_ref().is_none_or(|o: &TickOutput| (o.hook_tip_w - Point3::origin()).norm() < 0.10) {
        k += 1;
        assert!(k < 30, "no t_mv");
        let o =
            ctl.tick(&rig.inputs(0.1 * k as f64, &q, rig.wrench(&q, &ow, Vector3::new(20.0, 0.0, 0.0)), None)).unwrap();
        q = o.jep;
        last = Some(o);
    }
    let o = ctl
        .tick(&rig.inputs(0.1 * (k + 1) as f64, &q, rig.wrench(&q, &ow, Vector3::new(20.0, 0.0, 0.0)), None))
        .unwrap();
    assert!((o.force_threshold_n - 50.0).abs() < 1e-6 && o.stop.is_none());
    q = o.jep;
    // The base has backed away 5 mm when 55 N comes: the tick holds, the CEP where it was in w.
    rig.odom_from_base = Isometry3::translation(-0.005, 0.0, 0.0);
    let held = ctl
        .tick(&rig.inputs(0.1 * (k + 2) as f64, &q, rig.wrench(&q, &ow, Vector3::new(55.0, 0.0, 0.0)), None))
        .unwrap();
    assert_eq!((held.mode, held.stop.is_none()), (CepMode::Hold, true), "the first tick above F_th holds");
    assert!((held.cep_w.translation.vector - o.cep_w.translation.vector).norm() < 1e-12, "held in w");
    let tip_odom = rig.odom_from_hook(&held.jep).translation.vector;
    let cep_odom = held.cep_odom.translation.vector;
    assert!(
        (tip_odom - cep_odom).norm() < 1e-4,
        "the held JEP reaches the CEP from the moved base: {:.2e} m",
        (tip_odom - cep_odom).norm()
    );
    assert_ne!(held.jep, q, "re-solved for the moved torso");
    // Still above on the next tick: the stop.
    let stop = ctl
        .tick(&rig.inputs(
            0.1 * (k + 3) as f64,
            &held.jep,
            rig.wrench(&held.jep, &ow, Vector3::new(55.0, 0.0, 0.0)),
            None,
        ))
        .unwrap();
    assert_eq!(stop.stop.map(|s| s.reason), Some(StopReason::ForceThreshold));
}
