//! Eqs. (9)-(12) of the paper's sec. VI and the released code's refinements, on synthetic
//! workspaces whose boundary is known exactly (tests/common).

mod common;

use base_controller_core::{
    base_direction, pull_command, repulsion_resultant_per_m, x_close, BaseControllerConfig, ClosePoint, RepulsionRule,
};
use common::{base_from_torso, close, rectangle, strip};
use nalgebra::{Point2, Point3, Vector2};

fn command_for(
    b: &base_controller_core::WorkspaceBoundary,
    cep: [f64; 2],
    tip: [f64; 2],
    cfg: &BaseControllerConfig,
) -> (base_controller_core::PlanarTwist, RepulsionRule, ClosePoint) {
    let x = x_close(b, &Point2::new(cep[0], cep[1]), &Point2::new(tip[0], tip[1])).unwrap();
    let rep = base_direction(b, &x, cfg);
    let (twist, _) =
        pull_command(rep.direction_l, &Point3::new(cep[0], cep[1], -0.2), &base_from_torso(), 0.0, None, |v| v, cfg);
    (twist, rep.rule, x.which)
}

#[test]
fn cep_3cm_inside_the_right_side_boundary_moves_the_base_right_at_7_5_cm_per_s() {
    // The boundary y = -0.405 is the robot's right; the CEP is 3 cm inside it, the hook tip deep
    // inside. The base must move right (-y), so the CEP, fixed in the world, moves left (+y)
    // in l, away from the boundary.
    let cfg = BaseControllerConfig::default();
    let (twist, rule, which) = command_for(&rectangle(), [0.30, -0.375], [0.30, -0.20], &cfg);
    assert_eq!((rule, which), (RepulsionRule::Repel, ClosePoint::Cep));
    assert!(close(twist.vx_m_per_s, 0.0, 1e-12), "{twist:?}");
    assert!(close(twist.vy_m_per_s, -0.075, 1e-12), "{twist:?}");
    assert_eq!(twist.wz_rad_per_s, 0.0);
}

#[test]
fn resultant_points_into_the_workspace_and_counts_the_boundary_points_within_10cm() {
    // 3 cm from the straight edge y = -0.405: edge midpoints x = 0.30 +- k cm with
    // 0.03^2 + (k cm)^2 < 0.1^2, i.e. |k| <= 9: 19 points, symmetric about x = 0.30.
    let b = rectangle();
    let x = Point2::new(0.30, -0.375);
    let (r, n) = repulsion_resultant_per_m(&b, &x, 0.002, 0.10);
    assert_eq!(n, 19);
    let expected_y: f64 = (-9..=9).map(|k| 0.03 / (0.03f64.powi(2) + (k as f64 * 0.01).powi(2))).sum();
    assert!(close(r.x, 0.0, 1e-9) && close(r.y, expected_y, 1e-9), "{r} vs {expected_y}");
}

#[test]
fn no_translation_beyond_the_5cm_activation_distance() {
    let cfg = BaseControllerConfig::default();
    let b = rectangle();
    let (far, rule, _) = command_for(&b, [0.30, -0.354], [0.30, -0.20], &cfg); // 5.1 cm inside
    assert_eq!(rule, RepulsionRule::Inactive);
    assert_eq!((far.vx_m_per_s, far.vy_m_per_s), (0.0, 0.0));
    let (near, rule, _) = command_for(&b, [0.30, -0.356], [0.30, -0.20], &cfg); // 4.9 cm inside
    assert_eq!(rule, RepulsionRule::Repel);
    assert!(close(near.vy_m_per_s, -0.075, 1e-12));
}

#[test]
fn no_translation_towards_the_mechanism_even_when_the_front_boundary_is_near() {
    // 3 cm inside the front edge x = 0.605: eq. (12) asks for +x (into the mechanism).
    let cfg = BaseControllerConfig::default();
    let (twist, rule, _) = command_for(&rectangle(), [0.575, -0.20], [0.30, -0.20], &cfg);
    assert_eq!(rule, RepulsionRule::Repel);
    assert!(twist.speed_m_per_s() < 1e-12, "{twist:?}");
    let unclamped = BaseControllerConfig { forbid_motion_towards_mechanism: false, ..cfg };
    let (twist, _, _) = command_for(&rectangle(), [0.575, -0.20], [0.30, -0.20], &unclamped);
    assert!(close(twist.vx_m_per_s, 0.075, 1e-12), "{twist:?}");
}

#[test]
fn x_close_is_the_point_with_the_smaller_signed_distance() {
    let b = rectangle();
    // Hook tip 2 cm from the right edge, CEP 4 cm: the hook tip.
    let x = x_close(&b, &Point2::new(0.30, -0.365), &Point2::new(0.30, -0.385)).unwrap();
    assert_eq!(x.which, ClosePoint::HookTip);
    assert!(close(x.boundary.signed_distance_m, 0.02, 1e-12));
    // A CEP outside (-2 cm) wins over a hook tip on the boundary side inside (+0.5 cm).
    let x = x_close(&b, &Point2::new(0.30, -0.425), &Point2::new(0.30, -0.40)).unwrap();
    assert_eq!(x.which, ClosePoint::Cep);
    assert!(close(x.boundary.signed_distance_m, -0.02, 1e-12));
    assert!(x_close(&b, &Point2::new(f64::NAN, 0.0), &Point2::new(0.3, -0.2)).is_none());
}

#[test]
fn a_cep_outside_the_boundary_reverses_the_direction_so_the_base_still_brings_it_back() {
    // 2 cm outside the right edge: r points further out (-y); reversed, the base moves -y and the
    // CEP moves +y in l, back inside.
    let cfg = BaseControllerConfig::default();
    let (twist, rule, _) = command_for(&rectangle(), [0.30, -0.425], [0.30, -0.20], &cfg);
    assert_eq!(rule, RepulsionRule::Repel);
    assert!(close(twist.vx_m_per_s, 0.0, 1e-12) && close(twist.vy_m_per_s, -0.075, 1e-12), "{twist:?}");
}

#[test]
fn within_1cm_of_the_boundary_the_base_carries_x_close_towards_the_workspace_mean() {
    // 5 mm inside the right edge at x = 0.10; the mean is (0.30, -0.20): the base moves along
    // x_close - mean = (-0.2, -0.2), i.e. diagonally back and right, at 7.5 cm/s.
    let cfg = BaseControllerConfig::default();
    let (twist, rule, _) = command_for(&rectangle(), [0.10, -0.40], [0.30, -0.20], &cfg);
    assert_eq!(rule, RepulsionRule::TowardsMean);
    let c = 0.075 * std::f64::consts::FRAC_1_SQRT_2;
    assert!(close(twist.vx_m_per_s, -c, 1e-12) && close(twist.vy_m_per_s, -c, 1e-12), "{twist:?}");
}

#[test]
fn far_outside_with_no_boundary_point_within_10cm_the_base_heads_for_the_mean_without_moving_forward() {
    // 19.5 cm outside the right edge: C is empty, r = 0. x_close - mean = (0.2, -0.4) has a
    // forward part, which the clamp removes; the lateral part stays.
    let cfg = BaseControllerConfig::default();
    let b = rectangle();
    let x = x_close(&b, &Point2::new(0.50, -0.60), &Point2::new(0.30, -0.20)).unwrap();
    let rep = base_direction(&b, &x, &cfg);
    assert_eq!((rep.rule, rep.points_in_c), (RepulsionRule::TowardsMean, 0));
    let (twist, detail) =
        pull_command(rep.direction_l, &Point3::new(0.5, -0.6, -0.2), &base_from_torso(), 0.0, None, |v| v, &cfg);
    assert!(detail.forward_clamped);
    assert_eq!(twist.vx_m_per_s, 0.0);
    assert!(close(twist.vy_m_per_s, -0.075 * 0.4 / 0.2f64.hypot(0.4), 1e-12), "{twist:?}");
}

#[test]
fn cancelling_boundary_points_on_both_sides_of_a_narrow_workspace_fall_back_to_the_mean() {
    // A strip 3 cm wide: on its centre line, 1.5 cm from both edges, r cancels to 0.
    let cfg = BaseControllerConfig::default();
    let b = strip();
    let x = x_close(&b, &Point2::new(0.10, 0.0), &Point2::new(0.10, 0.0)).unwrap();
    let rep = base_direction(&b, &x, &cfg);
    assert!(rep.resultant_per_m.norm() < 1e-9, "{}", rep.resultant_per_m);
    assert_eq!(rep.rule, RepulsionRule::TowardsMean);
    assert_eq!(rep.direction_l, Some(Vector2::new(-1.0, 0.0)));
}

#[test]
fn the_papers_15cm_per_s_is_cut_to_the_pulls_10cm_per_s_limit() {
    let cfg = BaseControllerConfig { base_speed_m_per_s: 0.15, ..BaseControllerConfig::default() };
    let (twist, _, _) = command_for(&rectangle(), [0.30, -0.375], [0.30, -0.20], &cfg);
    assert!(close(twist.vy_m_per_s, -0.10, 1e-12), "{twist:?}");
}
