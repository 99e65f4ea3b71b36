//! `sim_bench`: microseconds per `Simulation::step` (median, p99) over 20,000 steps with a
//! gravity-compensating command computed in the loop (as an impedance controller would), the
//! resulting real-time factor, and the machine. Not a timed test: run it by hand,
//! `cargo run -p benchmarks --bin sim_bench [steps] [solver_iterations] [colliders 0|1] [fixed|omni]`
//! (`omni`: the omni base's free root on its wheel contacts, driven at 0.2 m/s forward).

use std::time::Instant;

use mock_hardware_core::{ArmCommand, BaseMode, PlanarTwist, SimConfig, Simulation, TORQUE_DOF};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let steps: usize = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(20_000);
    let mut cfg = SimConfig::default();
    if let Some(it) = args.get(2).and_then(|s| s.parse().ok()) {
        cfg.solver_iterations = it;
    }
    if let Some(c) = args.get(3) {
        cfg.robot_colliders = c != "0";
    }
    if args.get(4).map(String::as_str) == Some("omni") {
        cfg.base_mode = BaseMode::Omni;
    }
    println!("machine: {}", benchmarks::machine());
    println!(
        "config: dt {} s, solver_iterations {}, robot_colliders {}, base {:?}",
        cfg.dt_s, cfg.solver_iterations, cfg.robot_colliders, cfg.base_mode
    );
    let mut sim = match Simulation::new(cfg.clone()) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("sim_bench: {e}");
            std::process::exit(1);
        }
    };
    let q0 = sim.ground_truth().position_rad;
    let mut s = sim.state();
    let mut step_us = Vec::with_capacity(steps);
    let mut loop_us = Vec::with_capacity(steps);
    let t_all = Instant::now();
    for _ in 0..steps {
        let t0 = Instant::now();
        let g = sim.gravity_torques_nm(&s.position_rad);
        let mut e = [0.0; TORQUE_DOF];
        for i in 0..TORQUE_DOF {
            e[i] = -g[i] - 2.0 * s.velocity_rad_per_s[i];
        }
        let cmd = ArmCommand::effort(e, [q0[5], q0[6]]);
        if cfg.base_mode == BaseMode::Omni {
            let _ = sim.command_base(PlanarTwist { vx_m_per_s: 0.2, ..PlanarTwist::ZERO });
        }
        let t1 = Instant::now();
        s = sim.step(&cmd);
        let t2 = Instant::now();
        step_us.push((t2 - t1).as_secs_f64() * 1e6);
        loop_us.push((t2 - t0).as_secs_f64() * 1e6);
    }
    let wall = t_all.elapsed().as_secs_f64();
    let stats = |v: &mut Vec<f64>| {
        v.sort_by(|a, b| a.total_cmp(b));
        (benchmarks::percentile(v, 0.5), benchmarks::percentile(v, 0.99), v.iter().sum::<f64>() / v.len() as f64)
    };
    let (m, p99, mean) = stats(&mut step_us);
    let (lm, lp99, lmean) = stats(&mut loop_us);
    println!("Simulation::step: median {m:.1} us, p99 {p99:.1} us, mean {mean:.1} us");
    println!("step + gravity-comp command: median {lm:.1} us, p99 {lp99:.1} us, mean {lmean:.1} us");
    let sim_time = steps as f64 * cfg.dt_s;
    println!(
        "real-time factor: {:.1}x ({steps} steps, {sim_time:.1} s simulated in {wall:.3} s wall)",
        sim_time / wall
    );
    let drift = q0.iter().zip(sim.ground_truth().position_rad).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
    println!("max joint drift over the run: {:.4} deg", drift.to_degrees());
}
