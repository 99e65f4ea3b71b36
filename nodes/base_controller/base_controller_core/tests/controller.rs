//! The [`BaseController`] state: enabling, the yaw hold with rotation compensation, the slice
//! choice, input checks that stop the base, and diagnostics (paper sec. VI-VII, released
//! `segway_motion_local`).

mod common;

use base_controller_core::{
    BaseController, BaseControllerConfig, BaseInputs, BaseStatus, ClosePoint, Input, Measurements, PlanarTwist,
    RepulsionRule, Stamped,
};
use common::{close, inputs, rectangle, rectangle_at};
use nalgebra::{Isometry2, Isometry3, Point3, Translation3, UnitQuaternion, Vector2, Vector3};

fn pulling() -> BaseController {
    let mut c = BaseController::new(BaseControllerConfig::default(), vec![rectangle()]).unwrap();
    c.enable_pull(Some(0.0));
    c
}

#[test]
fn a_new_controller_is_disabled_and_commands_zero_until_enabled() {
    let mut c = BaseController::new(BaseControllerConfig::default(), vec![rectangle()]).unwrap();
    let near_boundary = inputs(1.0, [0.30, -0.375], [0.30, -0.20], 0.0);
    let cmd = c.tick(1.0, &near_boundary);
    assert_eq!((cmd.twist, cmd.status), (PlanarTwist::ZERO, BaseStatus::Disabled));
    c.enable_pull(Some(0.0));
    let cmd = c.tick(1.1, &inputs(1.1, [0.30, -0.375], [0.30, -0.20], 0.0));
    assert_eq!(cmd.status, BaseStatus::Pull(RepulsionRule::Repel));
    assert!(close(cmd.twist.vy_m_per_s, -0.075, 1e-12));
    c.disable();
    assert_eq!(c.tick(1.2, &inputs(1.2, [0.30, -0.375], [0.30, -0.20], 0.0)).twist, PlanarTwist::ZERO);
}

#[test]
fn diagnostics_report_x_close_which_point_and_its_distance() {
    let mut c = pulling();
    let cmd = c.tick(1.0, &inputs(1.0, [0.30, -0.30], [0.30, -0.385], 0.0));
    let r = cmd.pull.unwrap();
    assert_eq!(r.which, ClosePoint::HookTip);
    assert!(close(r.signed_distance_m, 0.02, 1e-12));
    assert!(close(r.x_close_l_m.y, -0.385, 1e-12));
    assert!(close(r.nearest_boundary_l_m.y, -0.405, 1e-12));
    assert_eq!(r.outward_l, Vector2::new(0.0, -1.0));
    assert_eq!(r.slice_z_m, -0.2);
    assert_eq!(r.direction_l.map(|d| d.y.round()), Some(-1.0));
    assert_eq!(r.points_in_c, 19);
}

#[test]
fn yaw_hold_turns_the_base_back_at_0_05_per_s_and_translates_to_turn_about_the_cep() {
    // The base has turned 10 deg clockwise (yaw -10 deg) since the pull started; the CEP is at
    // (0.5, -0.2) in l, far from the boundary (no eq. (12) translation).
    let mut c = pulling();
    let yaw = -10f64.to_radians();
    let cmd = c.tick(1.0, &inputs(1.0, [0.5, -0.2], [0.5, -0.2], yaw));
    let wz = -0.05 * yaw;
    assert_eq!(cmd.status, BaseStatus::Pull(RepulsionRule::Inactive));
    assert!(close(cmd.twist.wz_rad_per_s, wz, 1e-15) && wz > 0.0);
    // v_rot = (wz p_y, -wz p_x)
    assert!(close(cmd.twist.vx_m_per_s, wz * -0.2, 1e-15), "{:?}", cmd.twist);
    assert!(close(cmd.twist.vy_m_per_s, -wz * 0.5, 1e-15), "{:?}", cmd.twist);
}

#[test]
fn following_the_hook_turns_the_base_at_4_per_s_of_its_yaw_limited_to_20_deg_per_s_and_10_cm_per_s_about_the_cep() {
    // The hook is yawed +1.5 deg in l: w_z = 4 x 1.5 deg, and the yaw hold (the base turned
    // -10 deg since the start) no longer acts; then +10 deg asks for more than 20 deg/s. (The
    // test workspace is an Up hook's: followed only with `follow_up_hooks`.)
    let follow_up = BaseControllerConfig { follow_up_hooks: true, ..Default::default() };
    let mut c = BaseController::new(follow_up, vec![rectangle()]).unwrap();
    c.enable_pull(Some(0.0));
    let yaw = -10f64.to_radians();
    let psi = 1.5f64.to_radians();
    let cmd = c.tick(1.0, &BaseInputs { hook_yaw_l_rad: Some(psi), ..inputs(1.0, [0.5, -0.2], [0.5, -0.2], yaw) });
    let wz = 4.0 * psi;
    assert!(close(cmd.twist.wz_rad_per_s, wz, 1e-15), "{:?}", cmd.twist);
    assert!(close(cmd.twist.vx_m_per_s, wz * -0.2, 1e-15), "{:?}", cmd.twist);
    assert!(close(cmd.twist.vy_m_per_s, -wz * 0.5, 1e-15), "{:?}", cmd.twist);
    let big = BaseInputs { hook_yaw_l_rad: Some(10f64.to_radians()), ..inputs(1.1, [0.5, -0.2], [0.5, -0.2], yaw) };
    let cmd = c.tick(1.1, &big);
    // 20 deg/s about the CEP 0.54 m out would take 19 cm/s of compensation: the whole twist is
    // scaled to the 10 cm/s limit, turn and translation alike, so it still turns about the CEP.
    let wz = 0.1 / 0.2f64.hypot(0.5);
    assert!(close(cmd.twist.wz_rad_per_s, wz, 1e-12), "{:?}", cmd.twist);
    assert!(close(cmd.twist.vx_m_per_s, wz * -0.2, 1e-12), "{:?}", cmd.twist);
    assert!(close(cmd.twist.vy_m_per_s, -wz * 0.5, 1e-12), "{:?}", cmd.twist);
    assert!(cmd.pull.unwrap().command.limited);
    // The hook's yaw lost: the yaw now held is the last one followed (no turn back to the start).
    let cmd = c.tick(1.2, &inputs(1.2, [0.5, -0.2], [0.5, -0.2], yaw));
    assert!(close(cmd.twist.wz_rad_per_s, 0.0, 1e-15), "{:?}", cmd.twist);
    // Gain 0, or an Up hook by default: the paper's yaw hold, whatever the hook does.
    let no_gain = BaseControllerConfig { follow_hook_yaw_gain_per_s: 0.0, follow_up_hooks: true, ..Default::default() };
    for cfg in [no_gain, BaseControllerConfig::default()] {
        let mut c = BaseController::new(cfg, vec![rectangle()]).unwrap();
        c.enable_pull(Some(0.0));
        let cmd = c.tick(1.0, &BaseInputs { hook_yaw_l_rad: Some(psi), ..inputs(1.0, [0.5, -0.2], [0.5, -0.2], yaw) });
        assert!(close(cmd.twist.wz_rad_per_s, -0.05 * yaw, 1e-15), "{:?}", cmd.twist);
    }
}

#[test]
fn yaw_rate_is_limited_to_2_5_deg_per_s() {
    let mut c = pulling();
    let cmd = c.tick(1.0, &inputs(1.0, [0.5, -0.2], [0.5, -0.2], -90f64.to_radians()));
    assert!(close(cmd.twist.wz_rad_per_s, 2.5f64.to_radians(), 1e-15), "{:?}", cmd.twist);
    assert!(cmd.pull.unwrap().command.limited);
}

#[test]
fn rotation_compensation_keeps_the_cep_where_it_is_in_the_torso_frame() {
    // Integrate the commanded twist for 2 s: a world-fixed CEP must stay at its l coordinates.
    // Without the compensation it would move by w_z |p| t = 0.0436 * 0.54 * 2 = 4.7 cm.
    for compensate in [true, false] {
        let cfg = BaseControllerConfig { compensate_rotation: compensate, ..BaseControllerConfig::default() };
        let mut c = BaseController::new(cfg, vec![rectangle()]).unwrap();
        c.enable_pull(Some(0.0));
        let mut pose = Isometry2::new(Vector2::zeros(), -60f64.to_radians());
        let cep_l_start = Vector2::new(0.5, -0.2);
        let cep_world = pose.transform_point(&cep_l_start.into());
        let dt = 0.001;
        let mut cep_l = cep_l_start;
        for k in 0..2000 {
            let t = k as f64 * dt;
            let mut inp = inputs(t, [cep_l.x, cep_l.y], [cep_l.x, cep_l.y], pose.rotation.angle());
            inp.odom_from_base = Some(Stamped::new(pose, t));
            let tw = c.tick(t, &inp).twist;
            assert!(tw.wz_rad_per_s > 0.04, "{tw:?}");
            let v_odom = pose.rotation * Vector2::new(tw.vx_m_per_s, tw.vy_m_per_s);
            pose = Isometry2::new(pose.translation.vector + v_odom * dt, pose.rotation.angle() + tw.wz_rad_per_s * dt);
            cep_l = pose.inverse_transform_point(&cep_world).coords;
        }
        let drift = (cep_l - cep_l_start).norm();
        if compensate {
            assert!(drift < 1e-4, "drift {drift}");
        } else {
            assert!(drift > 0.04, "drift {drift}");
        }
    }
}

#[test]
fn a_turn_the_speed_limit_cannot_compensate_is_slowed_and_keeps_the_cep_in_place_beside_a_translation() {
    // Following a hook yawed 10 deg (20 deg/s asked) with the CEP 3 cm inside the workspace's
    // right side (eq. (12): 7.5 cm/s to the right): 1 s of the commanded twist, integrated, moves
    // the world-fixed CEP in l only by the translation (away from the boundary, +y), not along
    // the turn. Scaling only the translation, as before, left the turn whole and swung the CEP
    // by ~6 cm in that second.
    let follow_up = BaseControllerConfig { follow_up_hooks: true, ..Default::default() };
    let mut c = BaseController::new(follow_up, vec![rectangle()]).unwrap();
    c.enable_pull(Some(0.0));
    let mut pose = Isometry2::new(Vector2::zeros(), 0.0);
    let cep_l_start = Vector2::new(0.30, -0.375);
    let cep_world = pose.transform_point(&cep_l_start.into());
    let dt = 0.01;
    let mut cep_l = cep_l_start;
    let mut turned = 0.0;
    for k in 0..100 {
        let t = k as f64 * dt;
        let mut inp = inputs(t, [cep_l.x, cep_l.y], [cep_l.x, -0.2], pose.rotation.angle());
        inp.odom_from_base = Some(Stamped::new(pose, t));
        inp.hook_yaw_l_rad = Some(10f64.to_radians());
        let tw = c.tick(t, &inp).twist;
        assert!(tw.speed_m_per_s() <= 0.1 + 1e-12, "{tw:?}");
        turned += tw.wz_rad_per_s * dt;
        let v_odom = pose.rotation * Vector2::new(tw.vx_m_per_s, tw.vy_m_per_s);
        pose = Isometry2::new(pose.translation.vector + v_odom * dt, pose.rotation.angle() + tw.wz_rad_per_s * dt);
        cep_l = pose.inverse_transform_point(&cep_world).coords;
    }
    assert!(turned > 5f64.to_radians(), "turned {} deg", turned.to_degrees());
    assert!((cep_l.x - cep_l_start.x).abs() < 0.005, "{cep_l} from {cep_l_start}");
    assert!(cep_l.y > cep_l_start.y + 0.01, "{cep_l} from {cep_l_start}");
}

#[test]
fn without_a_given_yaw_the_first_ticks_yaw_is_held() {
    let mut c = BaseController::new(BaseControllerConfig::default(), vec![rectangle()]).unwrap();
    c.enable_pull(None);
    let first = c.tick(1.0, &inputs(1.0, [0.3, -0.2], [0.3, -0.2], 0.3));
    assert_eq!(first.twist.wz_rad_per_s, 0.0);
    let second = c.tick(1.1, &inputs(1.1, [0.3, -0.2], [0.3, -0.2], 0.4));
    assert!(close(second.twist.wz_rad_per_s, -0.05 * 0.1, 1e-12));
    assert!(close(second.pull.unwrap().yaw_error_rad, 0.1, 1e-12));
}

#[test]
fn the_slice_nearest_the_lower_of_cep_and_hook_tip_is_used() {
    let cells_small = (0..=30).flat_map(|i| (-20..=0).map(move |j| [i, j])).collect();
    let small = base_controller_core::WorkspaceBoundary::new(&common::slice(cells_small, -0.10)).unwrap();
    let mut c = BaseController::new(BaseControllerConfig::default(), vec![small, rectangle_at(-0.30)]).unwrap();
    c.enable_pull(Some(0.0));
    let mut inp = inputs(1.0, [0.30, -0.20], [0.30, -0.20], 0.0);
    inp.cep_l_m = Some(Stamped::new(Point3::new(0.30, -0.20, -0.12), 1.0));
    inp.hook_tip_l_m = Some(Stamped::new(Point3::new(0.30, -0.20, -0.27), 1.0));
    let r = c.tick(1.0, &inp).pull.unwrap();
    assert_eq!(r.slice_z_m, -0.30);
    assert!(close(r.signed_distance_m, 0.205, 1e-12), "{r:?}"); // the big rectangle's
    inp.hook_tip_l_m = Some(Stamped::new(Point3::new(0.30, -0.20, -0.13), 1.0));
    let r = c.tick(1.0, &inp).pull.unwrap();
    assert_eq!(r.slice_z_m, -0.10);
    assert!(close(r.signed_distance_m, 0.005, 1e-12), "{r:?}"); // on the small one's corner side
}

#[test]
fn stale_missing_or_non_finite_inputs_stop_the_base_and_say_which() {
    let mut c = pulling();
    let now = 10.0;
    let moving = inputs(now, [0.30, -0.375], [0.30, -0.20], 0.0);
    assert!(c.tick(now, &moving).twist.speed_m_per_s() > 0.07);

    let mut old_cep = moving;
    old_cep.cep_l_m = Some(Stamped::new(Point3::new(0.30, -0.375, -0.2), now - 0.31));
    let cmd = c.tick(now, &old_cep);
    assert_eq!(cmd.twist, PlanarTwist::ZERO);
    assert!(matches!(cmd.status, BaseStatus::InputStale { input: Input::Cep, .. }), "{:?}", cmd.status);
    assert!(cmd.status.describe().contains("cep is 0.310 s old"), "{}", cmd.status.describe());

    let mut old_joints = moving;
    old_joints.hook_tip_l_m = Some(Stamped::new(Point3::new(0.30, -0.20, -0.2), now - 0.11));
    let cmd = c.tick(now, &old_joints);
    assert_eq!(cmd.twist, PlanarTwist::ZERO);
    assert!(matches!(cmd.status, BaseStatus::InputStale { input: Input::JointStates, .. }));

    let mut future_odom = moving;
    future_odom.odom_from_base = Some(Stamped::new(Isometry2::identity(), now + 1.0));
    assert!(matches!(c.tick(now, &future_odom).status, BaseStatus::InputStale { input: Input::Odom, .. }));

    let no_odom = BaseInputs { odom_from_base: None, ..moving };
    let cmd = c.tick(now, &no_odom);
    assert_eq!((cmd.twist, cmd.status), (PlanarTwist::ZERO, BaseStatus::InputMissing { input: Input::Odom }));

    let mut nan_cep = moving;
    nan_cep.cep_l_m = Some(Stamped::new(Point3::new(f64::NAN, -0.375, -0.2), now));
    let cmd = c.tick(now, &nan_cep);
    assert_eq!((cmd.twist, cmd.status), (PlanarTwist::ZERO, BaseStatus::InputNonFinite { input: Input::Cep }));

    let cmd = c.tick(f64::NAN, &moving);
    assert_eq!((cmd.twist, cmd.status), (PlanarTwist::ZERO, BaseStatus::InputNonFinite { input: Input::Clock }));

    // Fresh inputs again: the base moves again.
    assert!(c.tick(now, &moving).twist.speed_m_per_s() > 0.07);
}

#[test]
fn construction_refuses_no_boundary_and_mixed_hook_orientations() {
    assert!(matches!(
        BaseController::new(BaseControllerConfig::default(), Vec::new()),
        Err(base_controller_core::BaseControllerError::NoBoundary)
    ));
    let mut left = common::slice((0..=5).flat_map(|i| (0..=5).map(move |j| [i, j])).collect(), -0.2);
    left.orientation = robot_model::HookOrientation::Left;
    let left = base_controller_core::WorkspaceBoundary::new(&left).unwrap();
    assert!(matches!(
        BaseController::new(BaseControllerConfig::default(), vec![rectangle(), left]),
        Err(base_controller_core::BaseControllerError::MixedOrientations { .. })
    ));
}

#[test]
fn measurements_in_odom_become_the_cep_and_hook_tip_in_the_torso_frame() {
    let model = robot_model::RobotModel::epc_robot().unwrap();
    let kin = robot_model::RobotKinematics::new(&model).unwrap();
    let q = [1.2, 0.1, -0.2, 1.0, 0.3, 0.1, -0.1];
    let torso_m = 0.35;
    let odom_from_base = Isometry3::from_parts(
        Translation3::new(1.0, 2.0, 0.0),
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 0.5),
    );
    let cep_l = Point3::new(0.45, -0.25, -0.18);
    let odom_from_torso = kin.odom_from_torso(&odom_from_base, torso_m).unwrap();
    let m = Measurements {
        joints: Some(Stamped::new((q, torso_m), 3.0)),
        odom_from_base: Some(Stamped::new(odom_from_base, 3.05)),
        cep_odom_m: Some(Stamped::new(odom_from_torso * cep_l, 2.95)),
        // A hook yawed 0.3 rad in l (about z of l), then the Left orientation's roll.
        cep_odom_rotation: Some(
            odom_from_torso.rotation
                * UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 0.3)
                * robot_model::HookOrientation::Left.target_rotation_in_torso(),
        ),
        rotary_estimate: None,
    };
    let inp = BaseInputs::from_measurements(&kin, &m).unwrap();
    assert!((inp.hook_yaw_l_rad.unwrap() - 0.3).abs() < 1e-12, "{:?}", inp.hook_yaw_l_rad);
    let got = inp.cep_l_m.unwrap();
    assert!((got.value - cep_l).norm() < 1e-12 && got.stamp_s == 2.95);
    let tip = inp.hook_tip_l_m.unwrap().value;
    let fk = kin.arm().fk(&q).unwrap().translation.vector;
    assert!((tip.coords - fk).norm() < 1e-12);
    let o = inp.odom_from_base.unwrap().value;
    assert!(close(o.rotation.angle(), 0.5, 1e-12) && close(o.translation.x, 1.0, 1e-12));
    assert!(close(inp.base_from_torso.translation.z, 0.70 + torso_m, 1e-12));
}

#[test]
fn config_defaults_validate_and_bad_or_unknown_fields_are_refused_by_name() {
    BaseControllerConfig::default().validate().unwrap();
    let bad = BaseControllerConfig { yaw_hold_gain_per_s: 0.05, ..BaseControllerConfig::default() };
    let err = bad.validate().unwrap_err().to_string();
    assert!(err.contains("yaw_hold_gain_per_s"), "{err}");
    let mut bad = BaseControllerConfig::default();
    bad.move_to.max_speed_m_per_s = 0.0;
    let err = bad.validate().unwrap_err().to_string();
    assert!(err.contains("move_to.max_speed_m_per_s"), "{err}");
    let bad = BaseControllerConfig { fallback_distance_m: 0.06, ..BaseControllerConfig::default() };
    assert!(bad.validate().unwrap_err().to_string().contains("fallback_distance_m"));
    let mut json = serde_json::to_value(BaseControllerConfig::default()).unwrap();
    json["speed_cm_per_s"] = serde_json::json!(15.0);
    assert!(serde_json::from_value::<BaseControllerConfig>(json).is_err());
    let partial: BaseControllerConfig = serde_json::from_str(r#"{"base_speed_m_per_s": 0.15}"#).unwrap();
    assert_eq!(partial.base_speed_m_per_s, 0.15);
    assert_eq!(partial.activation_distance_m, 0.05);
}

#[test]
fn the_base_backs_away_as_the_hook_tip_comes_closer_than_at_the_pulls_start() {
    // The standoff (our addition): the tip's x in base_link at the first tick is kept, less
    // the 2 cm slack, at 2 /s of the excess within the 0.1 m/s limit. The CEP stays far from
    // the boundary (no eq. (12) translation) and the yaw is held (no rotation compensation).
    let mut c = pulling();
    let at = |c: &mut BaseController, t: f64, x: f64| c.tick(t, &inputs(t, [x, -0.2], [x, -0.2], 0.0)).twist;
    let start = at(&mut c, 1.0, 0.40);
    assert_eq!((start.vx_m_per_s, start.vy_m_per_s), (0.0, 0.0));
    // 1.5 cm closer: within the slack.
    assert_eq!(at(&mut c, 1.1, 0.385).vx_m_per_s, 0.0);
    // 3 cm closer: 1 cm beyond the slack, 2 cm/s back.
    let v = at(&mut c, 1.2, 0.37);
    assert!(close(v.vx_m_per_s, -0.02, 1e-12) && v.vy_m_per_s == 0.0, "{v:?}");
    // 10 cm closer: 16 cm/s asked, the pull's 0.1 m/s limit given.
    assert!(close(at(&mut c, 1.3, 0.30).vx_m_per_s, -0.1, 1e-12));
    // Further away than at the start: no motion towards the mechanism.
    assert_eq!(at(&mut c, 1.4, 0.45).vx_m_per_s, 0.0);
    // A new pull takes a new reference.
    c.enable_pull(Some(0.0));
    assert_eq!(at(&mut c, 1.5, 0.30).vx_m_per_s, 0.0);
    assert_eq!(at(&mut c, 1.6, 0.30).vx_m_per_s, 0.0);
    // Off with a gain of 0.
    let cfg = BaseControllerConfig { standoff_gain_per_s: 0.0, ..Default::default() };
    let mut off = BaseController::new(cfg, vec![rectangle()]).unwrap();
    off.enable_pull(Some(0.0));
    at(&mut off, 1.0, 0.40);
    assert_eq!(at(&mut off, 1.1, 0.30).vx_m_per_s, 0.0);
}
