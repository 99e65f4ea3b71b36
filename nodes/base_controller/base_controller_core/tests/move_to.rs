//! [`MoveTo`] on a simple kinematic base (the commanded twist is what the base does): it
//! converges within the released code's 3 cm / 4 deg (`reposition_robot`) and respects its
//! velocity and acceleration limits; a stuck base or a lost pose ends the goal.

mod common;

use base_controller_core::{
    BaseController, BaseControllerConfig, BaseStatus, Input, MoveTo, MoveToConfig, MoveToFailure, MoveToState,
    PlanarTwist, Stamped,
};
use nalgebra::{Isometry2, Vector2};

/// Integrates a twist in `base_link` for `dt` (1 ms substeps) from `pose` in odom.
fn integrate(pose: Isometry2<f64>, tw: &PlanarTwist, dt: f64, efficiency: f64) -> Isometry2<f64> {
    let mut p = pose;
    let n = (dt / 0.001).round() as usize;
    for _ in 0..n {
        let v = p.rotation * Vector2::new(tw.vx_m_per_s, tw.vy_m_per_s) * efficiency;
        p = Isometry2::new(p.translation.vector + v * 0.001, p.rotation.angle() + tw.wz_rad_per_s * efficiency * 0.001);
    }
    p
}

#[test]
fn move_to_converges_within_3cm_and_4deg_and_respects_its_speed_and_acceleration_limits() {
    let cfg = MoveToConfig::default();
    let goal = Isometry2::new(Vector2::new(1.0, 0.4), 30f64.to_radians());
    let mut mt = MoveTo::new(cfg.clone(), goal, 0.0).unwrap();
    let mut pose = Isometry2::new(Vector2::new(0.0, 0.0), 0.0);
    let mut prev = PlanarTwist::ZERO;
    let mut peak_speed: f64 = 0.0;
    for k in 0..300 {
        let t = k as f64 * 0.1;
        let (tw, state) = mt.tick(t, Some(&pose));
        match state {
            MoveToState::Succeeded(p) => {
                assert!(p.error_goal_x_m.abs() <= 0.03 && p.error_goal_y_m.abs() <= 0.03, "{p:?}");
                assert!(p.yaw_error_rad.abs() <= 4f64.to_radians(), "{p:?}");
                assert_eq!(tw, PlanarTwist::ZERO);
                assert!(t < 8.0, "took {t} s for 1.08 m and 30 deg");
                assert!(peak_speed > 0.29, "never reached cruise: {peak_speed}");
                return;
            }
            MoveToState::Failed { reason, progress } => panic!("{reason:?} {progress:?}"),
            MoveToState::Running(_) => {}
        }
        assert!(tw.speed_m_per_s() <= cfg.max_speed_m_per_s + 1e-12, "{tw:?}");
        assert!(tw.wz_rad_per_s.abs() <= cfg.max_yaw_rate_rad_per_s + 1e-12, "{tw:?}");
        let dv = (tw.vx_m_per_s - prev.vx_m_per_s).hypot(tw.vy_m_per_s - prev.vy_m_per_s);
        assert!(dv <= cfg.max_accel_m_per_s2 * 0.1 + 1e-12, "tick {k}: dv {dv}");
        assert!((tw.wz_rad_per_s - prev.wz_rad_per_s).abs() <= cfg.max_yaw_accel_rad_per_s2 * 0.1 + 1e-12);
        peak_speed = peak_speed.max(tw.speed_m_per_s());
        prev = tw;
        pose = integrate(pose, &tw, 0.1, 1.0);
    }
    panic!("no success in 30 s; pose {pose:?}");
}

#[test]
fn move_to_with_wheel_slip_still_converges() {
    // The base achieves only 70 % of every command (a slipping base on VO).
    let goal = Isometry2::new(Vector2::new(-0.3, 0.5), -20f64.to_radians());
    let mut mt = MoveTo::new(MoveToConfig::default(), goal, 0.0).unwrap();
    let mut pose = Isometry2::identity();
    for k in 0..300 {
        let (tw, state) = mt.tick(k as f64 * 0.1, Some(&pose));
        if let MoveToState::Succeeded(_) = state {
            return;
        }
        assert!(!state.is_terminal(), "{state:?}");
        pose = integrate(pose, &tw, 0.1, 0.7);
    }
    panic!("no success; pose {pose:?}");
}

#[test]
fn a_stuck_base_fails_as_stalled_after_the_progress_window() {
    let goal = Isometry2::new(Vector2::new(1.0, 0.0), 0.0);
    let mut mt = MoveTo::new(MoveToConfig::default(), goal, 0.0).unwrap();
    let pose = Isometry2::identity();
    for k in 0..100 {
        let t = k as f64 * 0.1;
        let (tw, state) = mt.tick(t, Some(&pose));
        if let MoveToState::Failed { reason, progress } = state {
            assert_eq!(reason, MoveToFailure::Stalled);
            assert!(t > 5.0 && t < 5.3, "{t}");
            assert!((progress.unwrap().distance_m - 1.0).abs() < 1e-12);
            assert_eq!(tw, PlanarTwist::ZERO);
            return;
        }
    }
    panic!("never failed");
}

#[test]
fn without_a_pose_the_base_stops_and_the_goal_times_out() {
    let cfg = MoveToConfig { timeout_s: 2.0, ..MoveToConfig::default() };
    let mut mt = MoveTo::new(cfg, Isometry2::new(Vector2::new(1.0, 0.0), 0.0), 0.0).unwrap();
    let (tw, state) = mt.tick(1.0, None);
    assert_eq!((tw, state), (PlanarTwist::ZERO, MoveToState::Running(None)));
    let (tw, state) = mt.tick(2.1, None);
    assert_eq!(tw, PlanarTwist::ZERO);
    assert!(matches!(state, MoveToState::Failed { reason: MoveToFailure::Timeout, progress: None }), "{state:?}");
}

#[test]
fn the_first_command_after_a_pause_starts_from_rest() {
    let mut mt = MoveTo::new(MoveToConfig::default(), Isometry2::new(Vector2::new(1.0, 0.0), 0.0), 0.0).unwrap();
    let pose = Isometry2::identity();
    let (first, _) = mt.tick(0.0, Some(&pose));
    assert!((first.vx_m_per_s - 0.03).abs() < 1e-12, "{first:?}"); // 0.3 m/s^2 x 0.1 s
    let (second, _) = mt.tick(0.1, Some(&pose));
    assert!((second.vx_m_per_s - 0.06).abs() < 1e-12, "{second:?}");
    mt.tick(0.2, None);
    let (after, _) = mt.tick(0.3, Some(&pose));
    assert!((after.vx_m_per_s - 0.03).abs() < 1e-12, "{after:?}");
}

#[test]
fn base_controller_runs_a_move_to_stops_on_stale_odom_and_disables_itself_on_success() {
    let mut c = BaseController::new(BaseControllerConfig::default(), vec![common::rectangle()]).unwrap();
    let goal = Isometry2::new(Vector2::new(0.2, 0.0), 0.0);
    c.start_move_to(0.0, goal).unwrap();
    assert!(c.is_moving_to());
    let mut inp = common::inputs(0.0, [0.3, -0.2], [0.3, -0.2], 0.0);
    let mut pose = Isometry2::identity();
    // Stale odom: zero twist, the reason is the stale input.
    inp.odom_from_base = Some(Stamped::new(pose, -1.0));
    let cmd = c.tick(0.0, &inp);
    assert_eq!(cmd.twist, PlanarTwist::ZERO);
    assert!(matches!(cmd.status, BaseStatus::InputStale { input: Input::Odom, .. }), "{:?}", cmd.status);
    for k in 1..200 {
        let t = k as f64 * 0.1;
        inp.odom_from_base = Some(Stamped::new(pose, t));
        let cmd = c.tick(t, &inp);
        if let BaseStatus::MoveTo(MoveToState::Succeeded(_)) = cmd.status {
            assert!(!c.is_enabled());
            assert_eq!(c.tick(t + 0.1, &inp).status, BaseStatus::Disabled);
            return;
        }
        pose = integrate(pose, &cmd.twist, 0.1, 1.0);
    }
    panic!("no success");
}

#[test]
fn a_non_finite_goal_is_refused() {
    let mut c = BaseController::new(BaseControllerConfig::default(), vec![common::rectangle()]).unwrap();
    assert!(c.start_move_to(0.0, Isometry2::new(Vector2::new(f64::NAN, 0.0), 0.0)).is_err());
    assert!(!c.is_enabled());
}
