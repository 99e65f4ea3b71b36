//! The omni base in the physics (paper sec. III, VI): it holds still on its wheels, follows
//! `cmd_vel` within its limits, brakes when the commands stop, slides under a pull beyond its
//! wheels' friction and not below it, and its wheel odometry drifts with the slip process.

use mock_hardware_core::{ArmCommand, BaseMode, PlanarTwist, SimConfig, Simulation};
use nalgebra::Vector3;

fn omni(seed: u64) -> Simulation {
    Simulation::new(SimConfig { base_mode: BaseMode::Omni, seed, ..SimConfig::default() }).unwrap()
}

fn run(sim: &mut Simulation, seconds: f64, mut each_step: impl FnMut(&mut Simulation)) {
    let steps = (seconds / sim.config().dt_s).round() as usize;
    for _ in 0..steps {
        each_step(sim);
        sim.step(&ArmCommand::hold());
    }
}

fn base_xy_yaw(sim: &Simulation) -> (f64, f64, f64) {
    let t = sim.ground_truth().world_from_base_link;
    (t.translation.x, t.translation.y, t.rotation.euler_angles().2)
}

fn twist(vx: f64, vy: f64, wz: f64) -> PlanarTwist {
    PlanarTwist { vx_m_per_s: vx, vy_m_per_s: vy, wz_rad_per_s: wz }
}

#[test]
fn base_at_rest_stands_level_on_four_loaded_wheels_and_does_not_creep() {
    let mut sim = omni(1);
    run(&mut sim, 2.0, |_| {});
    let (x, y, yaw) = base_xy_yaw(&sim);
    assert!(x.abs() < 5e-4 && y.abs() < 5e-4 && yaw.abs() < 1e-3, "crept to ({x}, {y}, {yaw})");
    let base = sim.omni_base().unwrap();
    let load: f64 = base.contacts().iter().map(|c| c.normal_n).sum();
    let mass: f64 = sim.model().links.iter().map(|l| l.inertial.mass_kg).sum();
    assert!((load - mass * 9.81).abs() < 0.01 * mass * 9.81, "wheels carry {load} N of {} N", mass * 9.81);
    assert!(base.contacts().iter().all(|c| c.normal_n > 0.1 * load / 4.0), "{:?}", base.contacts());
    let tilt = sim.ground_truth().world_from_base_link.rotation * Vector3::z();
    assert!(tilt.z > (0.2f64).to_radians().cos(), "tilted {tilt:?}");
}

#[test]
fn base_follows_cmd_vel_forward_strafe_and_turn_within_its_slip() {
    for (cmd, check) in [
        (twist(0.3, 0.0, 0.0), [0.3, 0.0, 0.0]),
        (twist(0.0, -0.2, 0.0), [0.0, -0.2, 0.0]),
        (twist(0.0, 0.0, 0.5), [0.0, 0.0, 0.5]),
    ] {
        let mut sim = omni(2);
        run(&mut sim, 2.0, |s| {
            s.command_base(cmd).unwrap();
        });
        let t = sim.ground_truth();
        let r = t.world_from_base_link.rotation.inverse();
        let v = r * t.base_linear_velocity_world_m_per_s;
        let w = t.base_angular_velocity_world_rad_per_s.z;
        for (got, want) in [v.x, v.y, w].iter().zip(check) {
            // The slip process loses 1-3 % of the motion (more in a burst).
            assert!((got - want).abs() < 0.1 * want.abs() + 0.01, "{cmd:?}: got {v:?} {w}");
        }
        let odom = sim.omni_base().unwrap().odometry().twist;
        let o = [odom.vx_m_per_s, odom.vy_m_per_s, odom.wz_rad_per_s];
        for (got, want) in o.iter().zip(check) {
            assert!((got - want).abs() < 0.02 * want.abs() + 0.01, "{cmd:?}: wheel odometry {odom:?}");
        }
    }
}

#[test]
fn base_ramps_at_its_acceleration_limit_and_brakes_when_commands_stop() {
    let mut sim = omni(3);
    let a = sim.config().base.max_linear_accel_m_per_s2;
    let timeout = sim.config().base.cmd_timeout_s;
    let decel = sim.config().base.brake_decel_m_per_s2;
    run(&mut sim, 0.2, |s| {
        s.command_base(twist(0.4, 0.0, 0.0)).unwrap();
    });
    let sp = sim.omni_base().unwrap().setpoint().vx_m_per_s;
    assert!((sp - a * 0.2).abs() < 2e-3, "set point {sp} after 0.2 s at {a} m/s^2");
    run(&mut sim, 1.0, |s| {
        s.command_base(twist(0.4, 0.0, 0.0)).unwrap();
    });
    // The last command; the base keeps it for the timeout, then brakes to zero.
    run(&mut sim, timeout - 0.01, |_| {});
    assert!(!sim.omni_base().unwrap().timed_out());
    assert!((sim.omni_base().unwrap().setpoint().vx_m_per_s - 0.4).abs() < 1e-9);
    run(&mut sim, 0.02, |_| {});
    assert!(sim.omni_base().unwrap().timed_out());
    run(&mut sim, 0.4 / decel + 0.3, |_| {});
    let v = sim.ground_truth().base_linear_velocity_world_m_per_s.norm();
    assert!(v < 0.005, "still moving at {v} m/s after braking");
}

#[test]
fn a_push_beyond_the_wheels_friction_slides_the_base_and_a_smaller_one_only_deflects_the_treads() {
    let mass: f64 = omni(1).model().links.iter().map(|l| l.inertial.mass_kg).sum();
    let grip = omni(1).config().base.floor_friction * mass * 9.81;
    for (push, slides) in [(0.3 * grip, false), (1.5 * grip, true)] {
        let mut sim = omni(4);
        run(&mut sim, 0.3, |_| {});
        // At the base's bumper height (0.25 m), forwards: low enough not to tip the robot.
        sim.apply_external_wrench("base_link", Vector3::new(push, 0.0, 0.0), Vector3::new(0.0, 0.25 * push, 0.0), 0.5)
            .unwrap();
        run(&mut sim, 0.5, |_| {});
        let (x, _, _) = base_xy_yaw(&sim);
        let sliding = sim.omni_base().unwrap().contacts().iter().filter(|c| c.sliding).count();
        if slides {
            assert!(x > 0.05, "{push:.0} N (grip {grip:.0} N) moved the base only {x} m");
        } else {
            assert!(x.abs() < 0.003, "{push:.0} N (grip {grip:.0} N) moved the base {x} m");
            assert_eq!(sliding, 0, "{push:.0} N");
        }
    }
}

/// A pull of `pull_n` at the hook, backwards (a stuck door), built up over 0.5 s as a door's
/// resistance builds up, then held for 0.5 s: the lowest wheel load (N) and the base's largest
/// planar shift (m).
fn pull_at_the_hook(pull_n: f64) -> (f64, f64) {
    let mut sim = omni(4);
    run(&mut sim, 0.3, |_| {});
    let start = sim.ground_truth().world_from_base_link.translation.vector;
    let mut min_load = f64::INFINITY;
    let mut max_shift: f64 = 0.0;
    let mut k = 0;
    run(&mut sim, 1.0, |s| {
        if k < 500 && k % 10 == 0 {
            let f = Vector3::new(-pull_n / 50.0, 0.0, 0.0);
            s.apply_external_wrench("hook_tip", f, Vector3::zeros(), 1.0 - k as f64 * 1e-3).unwrap();
        }
        k += 1;
        let c = s.omni_base().unwrap().contacts();
        min_load = c.iter().map(|c| c.normal_n).fold(min_load, f64::min);
        let p = s.ground_truth().world_from_base_link.translation.vector;
        max_shift = max_shift.max((p - start).xy().norm());
    });
    (min_load, max_shift)
}

#[test]
fn the_arms_pull_moves_the_base_through_the_physics_and_twice_the_force_threshold_does_not_tip_it() {
    // The paper's 80 N force limit (eq. 8) reaches the base: the treads deflect by millimetres.
    let (load, shift) = pull_at_the_hook(80.0);
    assert!(shift > 5e-4 && shift < 0.004, "80 N shifted the base {shift} m");
    assert!(load > 50.0, "80 N unloaded a wheel to {load} N");
    // Twice that unloads the front wheels but lifts none.
    let (load, _) = pull_at_the_hook(160.0);
    assert!(load > 5.0, "160 N lifted a wheel (load {load} N)");
}

#[test]
fn wheel_odometry_drifts_with_slip_while_the_truth_does_not_know_it() {
    let mut sim = omni(5);
    run(&mut sim, 8.0, |s| {
        s.command_base(twist(0.4, 0.1, 0.15)).unwrap();
    });
    let (x, y, yaw) = base_xy_yaw(&sim);
    let odom = sim.omni_base().unwrap().odometry();
    let err = (odom.pose.x_m - x).hypot(odom.pose.y_m - y);
    let dist = odom.distance_m;
    assert!(dist > 2.5, "travelled {dist} m");
    // The slip loses ~2 % of the motion: the odometry overestimates; it is not exact...
    assert!(err > 0.005 * dist, "odometry error {err} m over {dist} m: no drift");
    // ...and not absurd.
    assert!(err < 0.1 * dist, "odometry error {err} m over {dist} m");
    assert!(odom.position_std_m > 0.0 && (odom.pose.yaw_rad - yaw).abs() < 0.2);
}

#[test]
fn same_seed_same_base_trajectory_other_seed_other_slip() {
    let drive = |seed| {
        let mut sim = omni(seed);
        run(&mut sim, 3.0, |s| {
            s.command_base(twist(0.3, -0.1, 0.2)).unwrap();
        });
        (base_xy_yaw(&sim), sim.omni_base().unwrap().odometry().pose)
    };
    assert_eq!(drive(7), drive(7));
    assert_ne!(drive(7).0, drive(8).0);
}

#[test]
fn cmd_vel_is_refused_with_the_base_fixed_and_when_not_finite() {
    let mut fixed = Simulation::new(SimConfig::default()).unwrap();
    assert!(fixed.command_base(twist(0.1, 0.0, 0.0)).unwrap_err().to_string().contains("fixed"));
    let mut sim = omni(1);
    assert!(sim.command_base(twist(f64::NAN, 0.0, 0.0)).is_err());
    assert_eq!(sim.omni_base().unwrap().rejected_commands(), 1);
}
