//! One autonomous trial, printed: `cargo run -p composition --example autonomy_probe -- MECH [TARGET] [SEED] [moving|fixed]`.
//! Environment: TRACE=1 (the hooking, per tick), TRACE_PULL=1 (the pull; TRACE_STEP=N every Nth),
//! WRENCH_WINDOW_S, FORCE_TICKS, STOP_RELEASE, FRICTION_RATIO, APPROACH_CLEARANCE_M and
//! PICK_MIN_SURFACE_POINTS override `CepConfig::wrench_window_s`, `force_threshold_ticks`,
//! `force_stop_release`, `HookingParams::max_friction_ratio`,
//! `HookArmParams::approach_clearance_m` and `PickParams::min_surface_points` (to compare with
//! and without them; a clearance of 0: no approach posture; a huge count: all candidates vote).
use composition::autonomy::{run_autonomous_trial, AutonomyConfig};
use composition::trial::{BaseSetup, OdometrySource};
use mock_hardware_core::load_mechanism;

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let name = args.first().map_or("right_door_1", String::as_str);
    let mut cfg = AutonomyConfig { target_position: args.get(1).map_or(Ok(2), |s| s.parse())?, ..Default::default() };
    cfg.trial.sim.seed = args.get(2).map_or(Ok(1), |s| s.parse())?;
    if let Some(w) = std::env::var("WRENCH_WINDOW_S").ok().and_then(|v| v.parse().ok()) {
        cfg.trial.cep.wrench_window_s = w;
    }
    if let Some(n) = std::env::var("FORCE_TICKS").ok().and_then(|v| v.parse().ok()) {
        cfg.trial.cep.force_threshold_ticks = n;
    }
    if let Some(r) = std::env::var("STOP_RELEASE").ok().and_then(|v| v.parse().ok()) {
        cfg.trial.cep.force_stop_release = r;
    }
    if let Some(r) = std::env::var("FRICTION_RATIO").ok().and_then(|v| v.parse().ok()) {
        cfg.hook_arm.hooking.max_friction_ratio = r;
    }
    if let Some(n) = std::env::var("PICK_MIN_SURFACE_POINTS").ok().and_then(|v| v.parse().ok()) {
        cfg.pick.min_surface_points = n;
    }
    if let Some(c) = std::env::var("APPROACH_CLEARANCE_M").ok().and_then(|v| v.parse().ok()) {
        cfg.hook_arm.approach_clearance_m = c;
    }
    if args.get(3).is_none_or(|s| s == "moving") {
        cfg.trial.base = BaseSetup::moving(OdometrySource::Visual);
    }
    let t = std::time::Instant::now();
    let r = run_autonomous_trial(load_mechanism(name)?, &cfg)?;
    let pull = r.pull.as_ref();
    println!(
        "{name} target {} ({:?}): success {} failed {:?}: {}\n  start {:.2} m, snapped {} recess {}, handle err {:.1} mm (n/h/v {:?} mm), normal {:.2} deg, approach {:.1} s err {:.1} mm, hook {:.1} s slid {:.1} cm peak {:.1} N, opening {:.3}, radius {:.3}/{:.3}, total {:.1} s sim, {:.1} s wall",
        r.target_position,
        r.hook,
        r.success,
        r.failed,
        r.message,
        r.start_distance_m,
        r.snapped,
        r.recess_snapped,
        r.handle_error_m * 1e3,
        r.handle_error_nhv_m.map(|v| (v * 1e3).round()),
        r.normal_error_deg,
        r.approach_s,
        r.approach_error_m * 1e3,
        r.hook_s,
        r.hook_slid_m * 100.0,
        r.hook_peak_force_n,
        r.opening_true,
        pull.map_or(0.0, |p| p.radius_estimated_m),
        pull.map_or(0.0, |p| p.radius_true_m),
        r.total_s,
        t.elapsed().as_secs_f64()
    );
    if std::env::var_os("TRACE").is_some() {
        for (t, phase, v) in &r.hook_trace {
            println!(
                "  {t:5.1} {phase:10} depth {:+.3} slid {:.3} F.n {:+5.1} contacts {:.0} tip-grasp {:.3}",
                v[0], v[1], v[2], v[3], v[4]
            );
        }
    }
    if let Some(p) = r.pull.as_ref() {
        println!("  estimated kind {:?} radius {:.3}", p.estimated_kind, p.radius_estimated_m);
    }
    if std::env::var_os("TRACE_PULL").is_some() {
        for s in r
            .pull
            .iter()
            .flat_map(|p| p.samples.iter())
            .step_by(std::env::var("TRACE_STEP").ok().and_then(|v| v.parse().ok()).unwrap_or(1))
        {
            let local = s
                .world_from_grasp_true
                .map_or(nalgebra::Vector3::zeros(), |g| g.inverse_transform_point(&s.hook_tip_m).coords);
            println!(
                "  pull {:4.1} |F| {:5.1} F_th {:5.1} contacts {} tip in grasp frame ({:+.3}, {:+.3}, {:+.3}) opening {:.3} radius est {:.3} tip ({:+.3}, {:+.3}) base ({:+.3}, {:+.3}, {:+.2}) cmd ({:+.2}, {:+.2}, {:+.2})",
                s.t_s, s.force_n, s.force_threshold_n, s.hook_contact_points, local.x, local.y, local.z, s.opening_true, s.radius_estimated_m,
                s.hook_tip_m.x, s.hook_tip_m.y, s.base_true[0], s.base_true[1], s.base_true[2], s.base_cmd[0], s.base_cmd[1], s.base_cmd[2]
            );
        }
    }
    Ok(())
}
