//! `uphook_probe`: where an Up hook loses a horizontal bar. For each mechanism file, one trial
//! ([`composition::trial`], moving base on wheel odometry unless FIXED=1), then from its 10 Hz
//! record: the hook tip and the CEP in the handle's grasp frame (y along a horizontal bar, so
//! `tip y` is how far the bar has slid through the hook), the hook's contacts, |F|, F_rad, the
//! estimated radius, the door angle, the hook's yaw, the base command and the boundary distance.
//!
//! Usage: `[FIXED=1] [SEED=N] [EVERY=k] [LIFT_N=f] [LIFT_MAX_M=f] [LIFT_GAIN=f] cargo run -p composition --example uphook_probe FILE ...`

use composition::trial::{run_trial, BaseSetup, OdometrySource, TrialConfig};
use mock_hardware_core::mechanism::MechanismSpec;

fn main() -> anyhow::Result<()> {
    let mut cfg = TrialConfig::default();
    if std::env::var("FIXED").is_err() {
        cfg.base = BaseSetup::moving(OdometrySource::Wheel);
    }
    if let Ok(seed) = std::env::var("SEED") {
        cfg.sim.seed = seed.parse()?;
    }
    // LIFT_N, LIFT_MAX_M: override `lift_force_target_n` and `max_lift_m`.
    if let Ok(v) = std::env::var("LIFT_N") {
        cfg.cep.lift_force_target_n = v.parse()?;
    }
    if let Ok(v) = std::env::var("LIFT_MAX_M") {
        cfg.cep.max_lift_m = v.parse()?;
    }
    if let Ok(v) = std::env::var("LIFT_GAIN") {
        cfg.cep.lift_gain_m_per_n = v.parse()?;
    }
    let every: usize = std::env::var("EVERY").ok().and_then(|s| s.parse().ok()).unwrap_or(5);
    for path in std::env::args().skip(1) {
        let spec = MechanismSpec::from_file(&path)?;
        let r = run_trial(spec, &cfg)?;
        let hinge = r.hinge_true_m.map(|h| h.coords.xy()).unwrap_or_default();
        println!(
            "\n== {} (hook {}): opened {:.1} deg, stop {:?}: {}; est r {:.3} true r {:.3}, base {:.2} m",
            r.name,
            r.hook,
            r.opening_true.to_degrees(),
            r.stop,
            r.message,
            r.radius_estimated_m,
            r.radius_true_m,
            r.base_distance_m
        );
        println!("  t_s  door  hyaw | tip in grasp x y z mm | cep in grasp x y z mm | cont  |F|  F_rad | est_r | base cmd vx vy | bndry");
        for (i, s) in r.samples.iter().enumerate() {
            if i % every != 0 && i + 1 != r.samples.len() {
                continue;
            }
            let Some(g) = s.world_from_grasp_true else { continue };
            let tip = g.inverse() * nalgebra::Point3::from(s.world_from_hook_tip_true.translation.vector);
            let cep = g.inverse() * s.cep_m;
            let _ = hinge;
            println!(
                "  {:4.1} {:5.1} {:5.1} | {:6.1} {:6.1} {:6.1} | {:6.1} {:6.1} {:6.1} | {:3} {:5.1} {:5.1} | {:5.2} | {:+.3} {:+.3} | {:6.3}{}",
                s.t_s,
                s.opening_true.to_degrees(),
                s.hook_yaw_true_rad.to_degrees(),
                tip.x * 1e3,
                tip.y * 1e3,
                tip.z * 1e3,
                cep.x * 1e3,
                cep.y * 1e3,
                cep.z * 1e3,
                s.hook_contact_points,
                s.force_n,
                s.force_radial_n,
                s.radius_estimated_m,
                s.base_cmd[0],
                s.base_cmd[1],
                s.boundary_distance_m.unwrap_or(f64::NAN),
                if s.cep_frozen { " F" } else { "" }
            );
        }
    }
    Ok(())
}
