//! `rtf_bench`: the in-process real-time factor of the compliant arm (paper sec. IV): the
//! simulation (`mock_hardware_core`) and the 1 kHz impedance controller (`arm_impedance_core`, paper sec. IV)
//! composed by [`composition::ArmLoop`], over `duration_s` of simulated time (default 30)
//! with the JEP moved every 0.1 s as the CEP controller would (a slow sweep of every joint).
//! Prints steps/s, the wall time of one combined step (controller + physics, median and p99),
//! the real-time factor and the machine. Not a timed test: run it by hand,
//! `cargo run -p benchmarks --bin rtf_bench [duration_s]`.

use std::time::Instant;

use anyhow::Context;
use composition::ArmLoop;

/// JEP update period of the CEP controller (s): 10 Hz.
const JEP_PERIOD_S: f64 = 0.1;

fn main() -> anyhow::Result<()> {
    let duration_s: f64 = match std::env::args().nth(1) {
        Some(a) => a.parse().with_context(|| format!("duration_s `{a}` is not a number"))?,
        None => 30.0,
    };
    let mut arm = ArmLoop::with_defaults().context("building the arm loop")?;
    let q0 = arm.ground_truth().position_rad;
    let steps_per_jep = arm.steps_for(JEP_PERIOD_S)?;
    let jeps = (duration_s / JEP_PERIOD_S).round() as u64;
    let mut step_us = Vec::with_capacity((jeps * steps_per_jep) as usize);
    let t_all = Instant::now();
    for k in 0..jeps {
        // A sweep of +-10 deg per joint at 0.2-0.5 Hz, sampled at 10 Hz.
        let t_s = k as f64 * JEP_PERIOD_S;
        let jep: [f64; 7] = std::array::from_fn(|i| {
            q0[i] + 10f64.to_radians() * (2.0 * std::f64::consts::PI * (0.2 + 0.05 * i as f64) * t_s).sin()
        });
        arm.set_jep_position(jep).context("JEP")?;
        for _ in 0..steps_per_jep {
            let t0 = Instant::now();
            arm.step();
            step_us.push(t0.elapsed().as_secs_f64() * 1e6);
        }
    }
    let wall_s = t_all.elapsed().as_secs_f64();
    let steps = step_us.len();
    let sim_s = arm.time_s();
    step_us.sort_by(f64::total_cmp);
    let q = |p: f64| benchmarks::percentile(&step_us, p);
    let mean = step_us.iter().sum::<f64>() / steps as f64;
    println!("machine: {}", benchmarks::machine());
    println!("in-process sim + impedance (ArmLoop), JEP every {JEP_PERIOD_S} s: {steps} steps, {sim_s:.1} s simulated in {wall_s:.2} s wall");
    println!("steps/s: {:.0}", steps as f64 / wall_s);
    println!(
        "combined step (controller + physics): median {:.1} us, p99 {:.1} us, max {:.1} us, mean {mean:.1} us",
        q(0.5),
        q(0.99),
        step_us[steps - 1]
    );
    println!("real-time factor: {:.1}x (target >= 20x)", sim_s / wall_s);
    println!("hold commands (non-finite states): {}", arm.hold_commands());
    Ok(())
}
