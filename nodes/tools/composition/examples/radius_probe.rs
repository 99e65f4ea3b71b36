//! `radius_probe`: where the fixed-base radius error comes from (issue 9, sec. 5). For every door
//! of `urdf/mechanisms/`, one fixed-base trial ([`composition::trial`]), then from its 10 Hz
//! record: the true grasp point (bar centre) relative to the hook tip in the hook frame and in the
//! door's radial/tangential frame, the hook's yaw against the door angle, and circle fits to the
//! measured hook-tip track, the true grasp-point track and the estimator's own track.
//!
//! Usage: `[SEED=N] [BAR=1] [SUMMARY=1] [MOVING=1] cargo run -p composition --example radius_probe [NAME ...]`
//! (BAR=1: the estimator tracks `BAR_IN_CROOK_M`; SUMMARY=1: one line per door; DIR=path: the
//! mechanisms of another directory; MOVING=1: the
//! moving base on visual odometry).

use composition::trial::{run_trial, TrialConfig};
use kinematics_estimator_core::fit_circle;
use mock_hardware_core::mechanism::{load_directory, REPOSITORY_MECHANISM_DIR};
use nalgebra::{Vector2, Vector3};
use robot_model::MechanismKind;

fn fit(points: &[Vector2<f64>], hinge: Vector2<f64>) -> String {
    match fit_circle(points) {
        Some(c) => format!("r {:.3} (centre off {:.3})", c.radius_m, (c.center_m - hinge).norm()),
        None => "no fit".into(),
    }
}

/// The circle through the first point whose centre lies on the line through it along `dir`
/// (the surface at the start): a 1-D search of the signed distance s.
fn fit_on_line(points: &[Vector2<f64>], dir: Vector2<f64>, hinge: Vector2<f64>) -> String {
    let p0 = points[0];
    let cost = |s: f64| {
        let c = p0 + dir * s;
        points.iter().map(|p| ((p - c).norm() - s.abs()).powi(2)).sum::<f64>()
    };
    let mut best = (f64::INFINITY, 0.0);
    for sign in [1.0, -1.0] {
        for i in 1..=3000 {
            let s = sign * 0.001 * i as f64;
            let c = cost(s);
            if c < best.0 {
                best = (c, s);
            }
        }
    }
    let c = p0 + dir * best.1;
    format!("r {:.3} (centre off {:.3})", best.1.abs(), (c - hinge).norm())
}

fn main() -> anyhow::Result<()> {
    let names: Vec<String> = std::env::args().skip(1).collect();
    // DIR=path: mechanisms from another directory in the same format.
    let dir = std::env::var("DIR").unwrap_or_else(|_| REPOSITORY_MECHANISM_DIR.to_string());
    let mut specs = load_directory(&dir)?;
    specs.retain(|s| s.kind == MechanismKind::Rotary && (names.is_empty() || names.contains(&s.name)));
    let mut cfg = TrialConfig::default();
    if std::env::var("MOVING").is_ok() {
        cfg.base = composition::trial::BaseSetup::moving(composition::trial::OdometrySource::Visual);
    }
    if let Ok(seed) = std::env::var("SEED") {
        cfg.sim.seed = seed.parse()?;
    }
    // BAR=1: the estimator tracks the bar's centre in the crook instead of hook_tip.
    if std::env::var("BAR").is_ok() {
        cfg.estimator.tracked_point_in_hook_tip_m = kinematics_estimator_core::BAR_IN_CROOK_M;
    }
    let summary = std::env::var("SUMMARY").is_ok();
    for spec in specs {
        let r = run_trial(spec, &cfg)?;
        let hinge = r.hinge_true_m.map(|h| h.coords.xy()).unwrap_or_default();
        let s0 = &r.samples[0];
        let g0 = s0.world_from_grasp_true.map(|g| g.translation.vector).unwrap_or_default();
        let r_grasp0 = (g0.xy() - hinge).norm();
        let skip = |mm: f64| {
            let p0 = r.track_xy_m[0];
            let pts: Vec<_> = r.track_xy_m.iter().copied().filter(|p| (p - p0).norm() >= mm * 1e-3).collect();
            fit_circle(&pts).map_or(0.0, |c| c.radius_m - r_grasp0)
        };
        let skips =
            format!("skip 2/5/10/20 mm: {:+.3} {:+.3} {:+.3} {:+.3}", skip(2.0), skip(5.0), skip(10.0), skip(20.0));
        if summary {
            println!(
                "{:13} opened {:5.1} deg {:7} est r {:.3} err vs tip0 {:+.3} vs grasp0 {:+.3} ({:?}) {skips}",
                r.name,
                r.opening_true.to_degrees(),
                if r.success { "success" } else { "short" },
                r.radius_estimated_m,
                r.radius_estimated_m - r.radius_true_m,
                r.radius_estimated_m - r_grasp0,
                r.stop
            );
            continue;
        }
        println!(
            "\n== {} ({}, hook {}): opened {:.1} deg, est r {:.3}, true r (tip0) {:.3}, grasp r {:.3}, err {:+.3}",
            r.name,
            r.paper_name,
            r.hook,
            r.opening_true.to_degrees(),
            r.radius_estimated_m,
            r.radius_true_m,
            r_grasp0,
            r.radius_estimated_m - r.radius_true_m
        );
        println!("  stop {:?}: {}; estimate {:?}", r.stop, r.message, r.estimated_kind);
        println!(
            "  t_s   door_deg hyaw_deg | grasp-tip in hook frame x,y,z mm | tip-grasp radial,tang mm | |tip-c| |meas-c| mm | meas-true mm"
        );
        let (mut tips, mut trues, mut grasps, mut bars) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        // Where the bar sits in the hook frame at the start (the scenario's placement).
        let bar_in_hook = Vector3::from(kinematics_estimator_core::BAR_IN_CROOK_M);
        for (i, s) in r.samples.iter().enumerate() {
            let Some(g) = s.world_from_grasp_true else { continue };
            let tip = s.world_from_hook_tip_true.translation.vector;
            let gp = g.translation.vector;
            let in_hook = s.world_from_hook_tip_true.rotation.inverse() * (gp - tip);
            let u = (gp.xy() - hinge).normalize();
            let u3 = Vector3::new(u.x, u.y, 0.0);
            let tan = Vector3::z().cross(&u3);
            let d = tip - gp;
            let meas = s.hook_tip_measured_m.coords;
            tips.push(meas.xy());
            trues.push(tip.xy());
            grasps.push(gp.xy());
            bars.push((s.world_from_hook_tip_true * nalgebra::Point3::from(bar_in_hook)).coords.xy());
            if i % 3 == 0 || i + 1 == r.samples.len() {
                println!(
                    "  {:4.1} {:7.2} {:7.2} {:7.2} {:5.3} {:5.1} | {:6.1} {:6.1} {:6.1} | {:6.1} {:6.1} | {:6.1} {:6.1} | {:5.1} | tracked-c {:6.1} | base yaw {:6.1} wz {:6.1} v {:5.3} {:5.3} d {:?}",
                    s.t_s,
                    s.opening_true.to_degrees(),
                    s.hook_yaw_true_rad.to_degrees(),
                    s.hook_yaw_cmd_rad.to_degrees(),
                    s.radius_estimated_m,
                    s.force_radial_n,
                    1e3 * in_hook.x,
                    1e3 * in_hook.y,
                    1e3 * in_hook.z,
                    1e3 * d.dot(&u3),
                    1e3 * d.dot(&tan),
                    1e3 * (tip.xy() - hinge).norm(),
                    1e3 * (meas.xy() - hinge).norm(),
                    1e3 * (meas - tip).norm(),
                    1e3 * (bars[bars.len() - 1] - hinge).norm(),
                    s.base_true[2].to_degrees(),
                    s.base_cmd[2].to_degrees(),
                    s.base_cmd[0],
                    s.base_cmd[1],
                    s.boundary_distance_m.map(|d| (d * 1e3).round())
                );
            }
        }
        println!("  fits (10 Hz): measured tip {}", fit(&tips, hinge));
        println!("                true tip     {}", fit(&trues, hinge));
        println!("                grasp point  {}", fit(&grasps, hinge));
        println!("                tracked point (true hook pose) {}", fit(&bars, hinge));
        println!("  fit of the estimator's track ({} points): {}", r.track_xy_m.len(), fit(&r.track_xy_m, hinge));
        let surface = s0.world_from_grasp_true.map(|g| (g.rotation * Vector3::y()).xy()).unwrap_or_default();
        println!(
            "  centre on the surface line: estimator's track {}, 10 Hz tip {}, grasp {}",
            fit_on_line(&r.track_xy_m, surface, hinge),
            fit_on_line(&tips, surface, hinge),
            fit_on_line(&grasps, surface, hinge)
        );
    }
    Ok(())
}
