//! The incremental `Estimator`: binning, reset, rejection of bad samples.

mod common;

use common::*;
use kinematics_estimator_core::*;
use nalgebra::{Vector2, Vector3};

fn estimator() -> Estimator {
    Estimator::new(EstimatorConfig::default()).unwrap()
}

#[test]
fn stationary_hook_does_not_pile_up_points() {
    let mut est = estimator();
    let mut rng = Rng::new(1);
    for _ in 0..2000 {
        assert!(est.push(Vector2::new(0.2, 0.1) + rng.noise(0.0003)));
    }
    println!("2000 stationary samples -> {} points", est.points().len());
    assert!(est.points().len() <= 3);
    assert_eq!(est.estimate().kind, None);
}

#[test]
fn streamed_door_gives_radius_within_1cm_after_30deg() {
    // Samples every 0.1 mm of arc (a 10 cm/s hook at 1 kHz), 1 mm noise each.
    for (radius, side) in [(0.3, 1.0), (0.5, -1.0), (0.9, 1.0)] {
        let door = Door { radius_m: radius, side };
        let theta = 30f64.to_radians();
        let n = (radius * theta / 1e-4) as usize;
        let mut est = estimator();
        let mut rng = Rng::new(21);
        for i in 0..n {
            est.push(door.handle(theta * i as f64 / (n - 1) as f64) + rng.noise(0.001));
        }
        let e = est.estimate();
        println!(
            "r {radius}: {n} samples -> {} points, radius {:.4} m (error {:.1} mm), rms {:.2} mm",
            e.num_points,
            e.radius_m,
            (e.radius_m - radius).abs() * 1e3,
            e.rms_residual_m * 1e3
        );
        assert_eq!(e.kind, Some(MechanismKind::Rotary));
        assert!((e.radius_m - radius).abs() < 0.01);
        assert_eq!(e.axis, Vector3::new(0.0, 0.0, door.axis_z()));
    }
}

#[test]
fn reset_forgets_every_point() {
    let mut est = estimator();
    let door = Door { radius_m: 0.4, side: 1.0 };
    for p in door.arc(1.0, 300, 0.0005, &mut Rng::new(2)) {
        est.push_world(&Vector3::new(p.x, p.y, 0.9));
    }
    assert_eq!(est.estimate().kind, Some(MechanismKind::Rotary));
    assert!((est.mean_z_m() - 0.9).abs() < 1e-12);
    est.reset();
    assert!(est.points().is_empty());
    assert_eq!(est.estimate().kind, None);
    assert_eq!(est.mean_z_m(), 0.0);
}

#[test]
fn non_finite_samples_are_rejected() {
    let mut est = estimator();
    assert!(!est.push(Vector2::new(f64::NAN, 0.0)));
    assert!(!est.push_world(&Vector3::new(0.0, 0.0, f64::INFINITY)));
    assert!(est.points().is_empty());
}

#[test]
fn long_streams_are_thinned_to_max_points() {
    let cfg = EstimatorConfig { max_points: 100, ..EstimatorConfig::default() };
    let mut est = Estimator::new(cfg).unwrap();
    let door = Door { radius_m: 0.5, side: -1.0 };
    let mut rng = Rng::new(3);
    for i in 0..5000 {
        est.push(door.handle(1.5 * i as f64 / 4999.0) + rng.noise(0.0005));
    }
    let e = est.estimate();
    println!("{} points, radius {:.4}", e.num_points, e.radius_m);
    assert!(e.num_points <= 101);
    assert_eq!(e.kind, Some(MechanismKind::Rotary));
    assert!((e.radius_m - 0.5).abs() < 0.01);
}

#[test]
fn invalid_config_is_refused_with_the_field() {
    let err = Estimator::new(EstimatorConfig { min_points: 2, ..EstimatorConfig::default() }).unwrap_err();
    assert!(err.to_string().contains("min_points"), "{err}");
}
