//! `fixed_base_table`: every mechanism of `urdf/mechanisms/` pulled open with the base fixed
//! (paper sec. IX; [`composition::trial`]), in one process on the simulated clock. Writes
//! the table as markdown and CSV and one plot per trial.
//!
//! Usage: `fixed_base_table [--out DIR] [--seed N] [NAME ...]` (default out `docs/fixed_base`,
//! all mechanisms, seed 1).

use std::path::PathBuf;
use std::time::Instant;

use anyhow::Context;
use composition::trial::{run_trial, TrialConfig, TrialResult};
use plots::trial::plot_trial;
use mock_hardware_core::mechanism::load_directory;
use mock_hardware_core::MechanismKind;

const DIR: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../../urdf/mechanisms");

fn stop_name(r: &TrialResult) -> String {
    r.stop.map_or_else(|| "time limit".to_string(), |s| format!("{s:?}"))
}

/// "median .. us, p99 .. us, max .. us (n calls)".
fn percentiles(v: &mut [f64]) -> String {
    if v.is_empty() {
        return "no calls".into();
    }
    v.sort_by(f64::total_cmp);
    let q = |p: f64| v[((v.len() - 1) as f64 * p).round() as usize];
    format!("median {:.0} us, p99 {:.0} us, max {:.0} us ({} calls)", q(0.5), q(0.99), v[v.len() - 1], v.len())
}

fn main() -> anyhow::Result<()> {
    let mut out = PathBuf::from("docs/fixed_base");
    let mut seed = 1u64;
    let mut names = Vec::new();
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--out" => out = PathBuf::from(args.next().context("--out needs a directory")?),
            "--seed" => seed = args.next().context("--seed needs a number")?.parse().context("--seed")?,
            "-h" | "--help" => {
                println!("usage: fixed_base_table [--out DIR] [--seed N] [NAME ...]");
                return Ok(());
            }
            name => names.push(name.to_string()),
        }
    }
    std::fs::create_dir_all(&out).with_context(|| format!("creating {}", out.display()))?;
    let mut specs = load_directory(DIR)?;
    if !names.is_empty() {
        specs.retain(|s| names.contains(&s.name));
        anyhow::ensure!(!specs.is_empty(), "no mechanism named {names:?} in {DIR}");
    }
    let mut cfg = TrialConfig::default();
    cfg.sim.seed = seed;
    let mut md = String::from(
        "| mechanism | hook | opened | success | stop | hooked at stop | estimate | est. radius | true radius | radius error | sim time | wall time |\n|---|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    let mut csv = String::from("name,paper_name,kind,hook,opening,opening_unit,success,stop,hooked_at_stop,estimated_kind,radius_estimated_m,radius_true_m,radius_error_m,sim_time_s,wall_time_s\n");
    let (mut ticks, mut fits) = (Vec::new(), Vec::new());
    for spec in specs {
        let name = spec.name.clone();
        let t = Instant::now();
        let r = run_trial(spec, &cfg).with_context(|| format!("trial {name}"))?;
        let wall = t.elapsed().as_secs_f64();
        let (open, unit) = r.opening_display();
        let rotary = r.kind == MechanismKind::Rotary;
        let err = if rotary && r.radius_estimated_m > 0.0 {
            format!("{:+.3}", r.radius_estimated_m - r.radius_true_m)
        } else {
            "-".into()
        };
        let est_r = if r.radius_estimated_m > 0.0 { format!("{:.3} m", r.radius_estimated_m) } else { "-".into() };
        let true_r = if rotary { format!("{:.3} m", r.radius_true_m) } else { "-".into() };
        println!("{name}: opened {open:.2} {unit}, {}, stop {} ({}), estimate {:?} r {est_r} (true {true_r}), {:.1} s sim in {wall:.1} s", if r.success { "success" } else { "short" }, stop_name(&r), r.message, r.estimated_kind, r.duration_s);
        md.push_str(&format!(
            "| {} | {} | {open:.2} {unit} | {} | {} | {} | {:?} | {est_r} | {true_r} | {err} | {:.1} s | {wall:.1} s |\n",
            if r.paper_name.is_empty() { &r.name } else { &r.paper_name },
            r.hook,
            if r.success { "yes" } else { "no" },
            stop_name(&r),
            if r.hooked_at_stop { "yes" } else { "no" },
            r.estimated_kind,
            r.duration_s
        ));
        csv.push_str(&format!(
            "{},{},{:?},{},{:.4},{unit},{},{},{},{:?},{:.4},{:.4},{},{:.2},{wall:.2}\n",
            r.name,
            r.paper_name,
            r.kind,
            r.hook,
            open,
            r.success,
            stop_name(&r),
            r.hooked_at_stop,
            r.estimated_kind,
            r.radius_estimated_m,
            r.radius_true_m,
            if err == "-" { String::new() } else { err.clone() },
            r.duration_s
        ));
        ticks.extend_from_slice(&r.cep_tick_us);
        fits.extend_from_slice(&r.estimate_us);
        let png = out.join(format!("{name}.png"));
        plot_trial(&r, &png).with_context(|| format!("plotting {}", png.display()))?;
    }
    md.push_str(&format!(
        "\nWall time per call on this machine: CEP tick (IK included) {}; estimate (fit over the whole track) {}.\n",
        percentiles(&mut ticks),
        percentiles(&mut fits)
    ));
    std::fs::write(out.join("table.md"), &md)?;
    std::fs::write(out.join("table.csv"), &csv)?;
    println!("\n{md}\nwrote {}/table.md, table.csv and one PNG per trial", out.display());
    Ok(())
}
