//! `estimate` on synthetic doors, drawers and degenerate data (1 mm Gaussian noise unless said).

mod common;

use common::*;
use kinematics_estimator_core::*;
use nalgebra::Vector2;

const SIGMA_M: f64 = 0.001;

fn deg(d: f64) -> f64 {
    d.to_radians()
}

fn cfg() -> EstimatorConfig {
    EstimatorConfig::default()
}

/// Both senses of opening: hinge on +Y (clockwise) and on -Y (counter-clockwise).
fn doors(radius_m: f64) -> [Door; 2] {
    [Door { radius_m, side: 1.0 }, Door { radius_m, side: -1.0 }]
}

#[test]
fn hinge_radius_within_1cm_after_30deg_of_arc_for_both_senses() {
    // 1000 samples over the arc (the radius' standard deviation is ~0.098 m / sqrt(n) at
    // 30 deg and 1 mm whatever the radius, so 1 cm needs a few hundred samples; see lib docs).
    let mut worst: f64 = 0.0;
    for radius in [0.3, 0.5, 0.9] {
        for door in doors(radius) {
            for seed in 1..=4 {
                let pts = door.arc(deg(30.0), 1000, SIGMA_M, &mut Rng::new(seed));
                let e = estimate(&pts, &cfg());
                assert_eq!(e.kind, Some(MechanismKind::Rotary), "r {radius} side {} seed {seed}: {e:?}", door.side);
                let err = (e.radius_m - radius).abs();
                println!(
                    "r {radius} side {:+} seed {seed}: radius {:.4} m, error {:.1} mm, rms {:.2} mm, opening {:.2} deg",
                    door.side,
                    e.radius_m,
                    err * 1e3,
                    e.rms_residual_m * 1e3,
                    e.opening.to_degrees()
                );
                assert!(err < 0.01, "r {radius} side {} seed {seed}: radius {}", door.side, e.radius_m);
                assert_eq!(e.axis.z, door.axis_z(), "axis right-handed with the opening");
                assert!((e.opening - deg(30.0)).abs() < deg(1.0), "opening {}", e.opening.to_degrees());
                worst = worst.max(err);
            }
        }
    }
    println!("worst radius error: {:.1} mm", worst * 1e3);
}

#[test]
fn radius_error_is_at_the_cramer_rao_bound_on_a_30deg_arc() {
    let (n, trials, radius) = (200, 60, 0.5);
    let mut sq = 0.0;
    for seed in 0..trials {
        let door = Door { radius_m: radius, side: if seed % 2 == 0 { 1.0 } else { -1.0 } };
        let e = estimate(&door.arc(deg(30.0), n, SIGMA_M, &mut Rng::new(100 + seed)), &cfg());
        assert_eq!(e.kind, Some(MechanismKind::Rotary));
        sq += (e.radius_m - radius).powi(2);
    }
    let rmse = (sq / trials as f64).sqrt();
    let bound = (720.0 / n as f64).sqrt() * SIGMA_M / deg(30.0).powi(2);
    println!("n {n}: radius RMS error {:.2} mm, small-arc bound {:.2} mm", rmse * 1e3, bound * 1e3);
    assert!(rmse < 1.3 * bound, "rmse {rmse} vs bound {bound}");
}

#[test]
fn hinge_centre_within_1cm_after_60deg_of_arc() {
    for radius in [0.3, 0.5, 0.9] {
        for door in doors(radius) {
            let pts = door.arc(deg(60.0), 300, SIGMA_M, &mut Rng::new(7));
            let e = estimate(&pts, &cfg());
            assert_eq!(e.kind, Some(MechanismKind::Rotary));
            let err = (e.center_m - door.center()).norm();
            println!(
                "r {radius} side {:+}: centre error {:.1} mm, radius error {:.1} mm",
                door.side,
                err * 1e3,
                (e.radius_m - radius).abs() * 1e3
            );
            assert!(err < 0.01, "centre {:?} vs {:?}", e.center_m, door.center());
        }
    }
}

#[test]
fn tangent_at_the_last_point_points_along_the_motion_and_radial_points_out() {
    for door in doors(0.45) {
        let theta = deg(40.0);
        let e = estimate(&door.arc(theta, 200, SIGMA_M, &mut Rng::new(3)), &cfg());
        assert_eq!(e.kind, Some(MechanismKind::Rotary));
        let motion = (door.handle(theta + 1e-4) - door.handle(theta)).normalize();
        let radial = (door.handle(theta) - door.center()).normalize();
        println!(
            "side {:+}: tangent . motion = {:.5}, radial . true = {:.5}",
            door.side,
            e.tangent_xy.dot(&motion),
            e.radial_xy.dot(&radial)
        );
        assert!(e.tangent_xy.dot(&motion) > 0.999);
        assert!(e.radial_xy.dot(&radial) > 0.999);
        assert!((e.tangent_xy.norm() - 1.0).abs() < 1e-12 && e.tangent_xy.dot(&e.radial_xy).abs() < 1e-12);
    }
}

#[test]
fn straight_30cm_pull_is_prismatic_along_the_motion() {
    for (seed, dir) in [(1, Vector2::new(-1.0, 0.0)), (2, Vector2::new(-0.8, 0.6)), (3, Vector2::new(0.0, 1.0))] {
        let dir: Vector2<f64> = dir.normalize();
        let e = estimate(&line(Vector2::zeros(), dir, 0.30, 150, SIGMA_M, &mut Rng::new(seed)), &cfg());
        println!(
            "dir {:?}: {:?}, axis error {:.3} deg, opening {:.4} m, rms {:.2} mm, BIC line {:.1} circle {:.1}",
            dir.as_slice(),
            e.kind,
            e.axis.xy().dot(&dir).clamp(-1.0, 1.0).acos().to_degrees(),
            e.opening,
            e.rms_residual_m * 1e3,
            e.bic_prismatic,
            e.bic_rotary
        );
        assert_eq!(e.kind, Some(MechanismKind::Prismatic), "{e:?}");
        assert!(e.axis.xy().dot(&dir) > 0.9999 && e.axis.z == 0.0);
        assert!(e.tangent_xy.dot(&dir) > 0.9999);
        assert!((e.opening - 0.30).abs() < 0.005);
        assert_eq!(e.radius_m, 0.0);
    }
}

#[test]
fn straight_lines_are_prismatic_for_many_seeds() {
    let prismatic = (0..40)
        .filter(|&s| {
            estimate(
                &line(Vector2::zeros(), Vector2::new(-1.0, 0.1), 0.30, 150, SIGMA_M, &mut Rng::new(500 + s)),
                &cfg(),
            )
            .kind
                == Some(MechanismKind::Prismatic)
        })
        .count();
    println!("prismatic in {prismatic}/40");
    assert_eq!(prismatic, 40);
}

#[test]
fn circle_much_larger_than_the_cap_over_a_short_arc_is_prismatic_not_a_wild_radius() {
    let door = Door { radius_m: 8.0, side: 1.0 };
    let e = estimate(&door.arc(0.30 / 8.0, 150, SIGMA_M, &mut Rng::new(9)), &cfg());
    assert_eq!(e.kind, Some(MechanismKind::Prismatic), "{e:?}");
}

#[test]
fn one_cm_of_travel_stays_unknown() {
    for door in doors(0.5) {
        let e = estimate(&door.arc(0.01 / 0.5, 100, SIGMA_M, &mut Rng::new(4)), &cfg());
        assert_eq!((e.kind, e.reason), (None, Reason::TooShort));
        assert_eq!(e.axis.norm() + e.tangent_xy.norm() + e.radius_m, 0.0);
    }
}

#[test]
fn noise_only_stays_unknown() {
    let mut rng = Rng::new(5);
    let still: Vec<_> = (0..300).map(|_| rng.noise(SIGMA_M)).collect();
    assert_eq!(estimate(&still, &cfg()).kind, None);
    // 1 cm noise on a 5 cm path: too noisy to tell anything.
    let noisy = line(Vector2::zeros(), Vector2::new(-1.0, 0.0), 0.05, 200, 0.01, &mut Rng::new(6));
    let e = estimate(&noisy, &cfg());
    println!("noisy 5 cm: {:?} rms {:.1} mm", e.reason, e.rms_residual_m * 1e3);
    assert_eq!(e.kind, None);
}

#[test]
fn tight_curve_is_unknown_not_a_door() {
    let e = estimate(&Door { radius_m: 0.04, side: 1.0 }.arc(deg(120.0), 200, 0.0002, &mut Rng::new(8)), &cfg());
    assert_eq!((e.kind, e.reason), (None, Reason::TooTightCurve));
}

#[test]
fn degenerate_inputs_never_panic_and_give_unknown() {
    let p = Vector2::new(0.1, -0.2);
    let nan = Vector2::new(f64::NAN, 0.0);
    let inf = Vector2::new(0.0, f64::INFINITY);
    let cases: Vec<(&str, Vec<Vector2<f64>>)> = vec![
        ("empty", vec![]),
        ("one", vec![p]),
        ("two", vec![p, p + Vector2::new(0.1, 0.0)]),
        ("identical", vec![p; 500]),
        ("nan only", vec![nan; 50]),
        ("inf only", vec![inf; 50]),
        ("two + nans", vec![p, nan, p + Vector2::new(0.2, 0.0), nan]),
        ("huge", vec![Vector2::new(1e300, 1e300), Vector2::new(-1e300, 1e300), Vector2::new(1e300, -1e300)]),
    ];
    for (name, pts) in cases {
        let e = estimate(&pts, &cfg());
        assert_eq!(e.kind, None, "{name}: {e:?}");
        assert!(e.num_points <= pts.len() && e.center_m.iter().all(|v| v.is_finite()), "{name}");
    }
    // Finite points spanning many orders of magnitude, collinear, etc. never panic.
    let _ = estimate(
        &[Vector2::new(1e-300, 0.0), Vector2::new(1e300, 0.0), Vector2::new(0.0, 1e-300), Vector2::zeros()].repeat(5),
        &cfg(),
    );
}

#[test]
fn nan_points_are_rejected_and_do_not_change_the_fit() {
    let door = Door { radius_m: 0.5, side: -1.0 };
    let clean = door.arc(deg(45.0), 300, SIGMA_M, &mut Rng::new(11));
    let mut dirty = clean.clone();
    dirty.insert(100, Vector2::new(f64::NAN, 0.3));
    dirty.push(Vector2::new(0.0, f64::NEG_INFINITY));
    let (a, b) = (estimate(&clean, &cfg()), estimate(&dirty, &cfg()));
    assert_eq!(a.kind, Some(MechanismKind::Rotary));
    assert_eq!(a, b);
    assert_eq!(b.num_points, 300);
}

#[test]
fn invalid_config_gives_unknown_and_a_reason() {
    let bad = EstimatorConfig { max_radius_m: 0.05, ..cfg() };
    assert!(matches!(bad.validate(), Err(EstimatorError::BadConfig { field: "max_radius_m", .. })));
    let door = Door { radius_m: 0.5, side: 1.0 };
    let e = estimate(&door.arc(deg(45.0), 100, SIGMA_M, &mut Rng::new(1)), &bad);
    assert_eq!((e.kind, e.reason), (None, Reason::BadConfig));
}

#[test]
fn config_reads_partial_yaml_like_json_and_rejects_unknown_fields() {
    let c: EstimatorConfig = serde_json::from_str(r#"{"max_radius_m": 3.0}"#).unwrap();
    assert_eq!(c, EstimatorConfig { max_radius_m: 3.0, ..cfg() });
    assert!(serde_json::from_str::<EstimatorConfig>(r#"{"max_radius": 3.0}"#).is_err());
    assert!(cfg().validate().is_ok());
}

/// The refit of the newest points (on by default, with every guard).
fn refit() -> EstimatorConfig {
    EstimatorConfig { max_discarded_fraction: 0.5, ..cfg() }
}

/// The Up hook's track on a horizontal bar (docs/nodes/kinematics_estimator.md): during the
/// first 25 deg the hook slides 37 mm outwards along the bar, then the bar's post holds it and
/// it turns with the door to 90 deg. The full fit is pulled off the hinge; leaving out the
/// oldest points recovers it, and the radius is measured to where the pull began.
#[test]
fn a_slide_along_the_bar_at_the_start_is_left_out_of_the_fit() {
    for door in doors(0.33) {
        let (slide_m, slide_until) = (0.037, deg(25.0));
        let mut rng = Rng::new(11);
        let pts: Vec<Vector2<f64>> = (0..400)
            .map(|i| {
                let theta = deg(90.0) * i as f64 / 399.0;
                let s = slide_m * (theta / slide_until).min(1.0);
                let outward = (door.handle(theta) - door.center()).normalize();
                door.handle(theta) + s * outward + rng.noise(SIGMA_M)
            })
            .collect();
        let full = estimate(&pts, &EstimatorConfig { max_discarded_fraction: 0.0, ..cfg() });
        let e = estimate(&pts, &refit());
        let centre_err = |e: &Estimate| (e.center_m - door.center()).norm();
        println!(
            "side {:+}: every point: r {:.3} m, centre off {:.1} mm, opening {:.1} deg; newest: {} points left out, r {:.3} m, centre off {:.1} mm, opening {:.1} deg",
            door.side,
            full.radius_m,
            centre_err(&full) * 1e3,
            full.opening.to_degrees(),
            e.discarded_points,
            e.radius_m,
            centre_err(&e) * 1e3,
            e.opening.to_degrees()
        );
        assert_eq!(full.discarded_points, 0);
        assert!(centre_err(&full) > 0.01, "the slide bends the full fit: {full:?}");
        assert_eq!(e.kind, Some(MechanismKind::Rotary));
        assert!(e.discarded_points >= 100, "{e:?}");
        assert!(centre_err(&e) < 0.005, "centre {:?} vs {:?}", e.center_m, door.center());
        assert!((e.radius_m - 0.33).abs() < 0.005, "radius to the first point {}", e.radius_m);
        assert!((e.opening - deg(90.0)).abs() < deg(2.0), "opening {}", e.opening.to_degrees());
        assert_eq!(e.axis.z, door.axis_z());
    }
}

/// Right Door 2 with the Up hook (autonomy_probe, seed 3): the hook slid 19 cm along the bar
/// while the straight pull of the first 40 deg cut across the door's arc, until it met the post;
/// the fit of every point was too rough for the noise test (25 mm RMS), the newest half a clean
/// circle (3.5 mm) whose radius is 8.6 cm more than the first point's distance to its centre.
/// Modelled: a straight track from the start (0.46 m from the hinge) to where the post meets the
/// 0.55 m circle at 40 deg, then that circle to 110 deg.
#[test]
fn a_track_too_rough_as_a_whole_is_fitted_on_its_newest_points() {
    for door in doors(0.55) {
        let mut rng = Rng::new(7);
        let start = door.center() + 0.46 / 0.55 * (door.handle(0.0) - door.center());
        let post = door.handle(deg(40.0));
        let pts: Vec<Vector2<f64>> = (0..400)
            .map(|i| {
                let theta = deg(110.0) * i as f64 / 399.0;
                let p =
                    if theta < deg(40.0) { start + (post - start) * (theta / deg(40.0)) } else { door.handle(theta) };
                p + rng.noise(SIGMA_M)
            })
            .collect();
        let full = estimate(&pts, &EstimatorConfig { max_discarded_fraction: 0.0, ..cfg() });
        assert!(full.rms_residual_m > cfg().max_rms_residual_m, "the slide makes every point too rough: {full:?}");
        let e = estimate(&pts, &refit());
        assert_eq!(e.kind, Some(MechanismKind::Rotary), "{e:?}");
        assert!(e.discarded_points >= 100, "{e:?}");
        assert!((e.center_m - door.center()).norm() < 0.01, "centre {:?} vs {:?}", e.center_m, door.center());
        assert_eq!(e.axis.z, door.axis_z());
        // Without the cut the track stays unknown (too noisy), as it did before.
        assert_eq!((full.kind, full.reason), (None, Reason::TooNoisy), "{full:?}");
    }
}

/// A clean arc is never cut, however long: its full fit is at the noise.
#[test]
fn a_clean_arc_keeps_every_point() {
    for radius in [0.3, 0.5, 0.9] {
        for door in doors(radius) {
            for (arc, seed) in [(30.0, 1), (60.0, 2), (100.0, 3)] {
                let e = estimate(&door.arc(deg(arc), 300, SIGMA_M, &mut Rng::new(seed)), &refit());
                assert_eq!(e.kind, Some(MechanismKind::Rotary));
                assert_eq!(e.discarded_points, 0, "r {radius} arc {arc}: {e:?}");
            }
        }
    }
}

/// The cut's guards: newest points on too short an arc, or a circle whose radius is far from its
/// centre's distance to the first point (a longer slide than any bar), keep every point.
#[test]
fn a_cut_on_a_short_arc_or_past_any_bar_is_refused() {
    let door = Door { radius_m: 0.33, side: 1.0 };
    let track = |slide_m: f64, arc: f64| -> Vec<Vector2<f64>> {
        let mut rng = Rng::new(5);
        (0..400)
            .map(|i| {
                let theta = deg(arc) * i as f64 / 399.0;
                let s = slide_m * (theta / (0.28 * deg(arc))).min(1.0);
                let outward = (door.handle(theta) - door.center()).normalize();
                door.handle(theta) + s * outward + rng.noise(SIGMA_M)
            })
            .collect()
    };
    // 30 deg in all: the newest three quarters span 22.5 deg, under the 25 deg minimum.
    let short = estimate(&track(0.02, 30.0), &refit());
    assert_eq!(short.discarded_points, 0, "{short:?}");
    // An 8 cm slide on a 90 deg arc, over a 6 cm limit (the default is 10 cm).
    let strict = EstimatorConfig { max_refit_slide_m: 0.06, ..refit() };
    let long = estimate(&track(0.08, 90.0), &strict);
    assert_eq!(long.kind, Some(MechanismKind::Rotary), "{long:?}");
    assert_eq!(long.discarded_points, 0, "{long:?}");
    // The same slide passes with the default limit.
    let raised = estimate(&track(0.08, 90.0), &refit());
    assert!(raised.discarded_points > 0, "{raised:?}");
    for (field, bad) in [
        ("min_refit_arc_rad", EstimatorConfig { min_refit_arc_rad: 0.0, ..cfg() }),
        ("max_refit_slide_m", EstimatorConfig { max_refit_slide_m: f64::NAN, ..cfg() }),
        ("max_discarded_fraction", EstimatorConfig { max_discarded_fraction: 0.8, ..cfg() }),
        ("min_refit_improvement", EstimatorConfig { min_refit_improvement: 0.5, ..cfg() }),
    ] {
        assert!(matches!(bad.validate(), Err(EstimatorError::BadConfig { field: f, .. }) if f == field), "{field}");
    }
}
