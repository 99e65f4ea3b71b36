//! `trial_bench`: the real-time factor of one whole moving-base trial in process on one core
//! (paper sec. IX; [`composition::trial`]): the 1 kHz physics with the omni base and the door,
//! the impedance controller, the 10 Hz CEP controller with eq. (13), the 10 Hz base controller,
//! the 5 Hz estimator and, with `visual`, the floor camera at 20 Hz and the VO on every frame;
//! where the wall time goes. Not a timed test: run it by hand,
//! `cargo run -p benchmarks --bin trial_bench [MECHANISM] [visual|wheel|truth|fixed] [repeats]`
//! (default right_door_1 visual 3).

use std::time::Instant;

use anyhow::Context;
use composition::trial::{run_trial, BaseSetup, OdometrySource, TrialConfig};
use mock_hardware_core::load_mechanism;

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let name = args.first().map_or("right_door_1", String::as_str);
    let label = args.get(1).map_or("visual", String::as_str).to_string();
    let base = match label.as_str() {
        "visual" => BaseSetup::moving(OdometrySource::Visual),
        "wheel" => BaseSetup::moving(OdometrySource::Wheel),
        "truth" => BaseSetup::moving(OdometrySource::GroundTruth),
        "fixed" => BaseSetup::Fixed,
        other => anyhow::bail!("{other}: expected visual, wheel, truth or fixed"),
    };
    let repeats: usize = args.get(2).map_or(Ok(3), |v| v.parse()).context("repeats")?;
    println!("machine: {}", benchmarks::machine());
    let cfg = TrialConfig { base, ..TrialConfig::default() };
    // One trial first to warm the caches (the workspace slice, the floor texture's generator).
    run_trial(load_mechanism(name)?, &cfg)?;
    let mut rtf = Vec::new();
    for i in 0..repeats {
        let t = Instant::now();
        let r = run_trial(load_mechanism(name)?, &cfg)?;
        let wall = t.elapsed().as_secs_f64();
        let sum_ms = |v: &[f64]| v.iter().sum::<f64>() / 1e3;
        let (render, vo, cep, est) =
            (sum_ms(&r.render_us), sum_ms(&r.vo_us), sum_ms(&r.cep_tick_us), sum_ms(&r.estimate_us));
        let rest = wall * 1e3 - render - vo - cep - est;
        let (open, unit) = r.opening_display();
        println!(
            "run {i}: {name} ({label}) opened {open:.1} {unit}: {:.2} s simulated in {wall:.2} s = {:.1}x real time; wall: physics + impedance + base controller {rest:.0} ms ({:.0} us per 1 ms step), render {render:.0} ms ({} frames, median {:.2} ms), VO {vo:.0} ms (median {:.2} ms, {} skipped), CEP ticks {cep:.0} ms, estimates {est:.0} ms",
            r.duration_s,
            r.duration_s / wall,
            rest * 1e3 / (r.duration_s * 1e3 + cfg.settle_s * 1e3),
            r.render_us.len(),
            median(&r.render_us) / 1e3,
            median(&r.vo_us) / 1e3,
            r.vo_skipped,
        );
        rtf.push(r.duration_s / wall);
    }
    rtf.sort_by(f64::total_cmp);
    println!(
        "real-time factor: median {:.1}x over {repeats} runs (target >= 20x with the camera and VO)",
        benchmarks::percentile(&rtf, 0.5)
    );
    Ok(())
}

fn median(v: &[f64]) -> f64 {
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    if s.is_empty() {
        0.0
    } else {
        benchmarks::percentile(&s, 0.5)
    }
}
