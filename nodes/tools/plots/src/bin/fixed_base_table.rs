//! `fixed_base_table`: every mechanism of `urdf/mechanisms/` pulled open with the base fixed
//! (paper sec. IX; [`composition::trial`]), in one process on the simulated clock. Writes the
//! table as markdown and CSV and one plot per trial, with each trial's trajectory digest (equal
//! digests = bit-identical runs).
//!
//! Usage: `fixed_base_table [--out DIR] [--seed N] [NAME ...]` (default out `docs/fixed_base`,
//! all mechanisms, seed 1).

use std::path::PathBuf;
use std::time::Instant;

use anyhow::Context;
use composition::trial::{run_trial, BaseSetup, OdometrySource, TrialConfig, TrialResult};
use mock_hardware_core::mechanism::{load_directory, REPOSITORY_MECHANISM_DIR};
use plots::estimate_name;
use plots::trial::plot_trial;
use robot_model::MechanismKind;

const MD_HEADER: &str = "| mechanism | hook | opened | success | stop | hooked at stop | estimate | est. radius | true radius | radius error | sim time | wall time |\n|---|---|---|---|---|---|---|---|---|---|---|---|\n";
const CSV_HEADER: &str = "name,paper_name,kind,hook,opening,opening_unit,success,stop,hooked_at_stop,estimated_kind,radius_estimated_m,radius_true_m,radius_error_m,sim_time_s,wall_time_s\n";

struct Args {
    out: PathBuf,
    seed: u64,
    names: Vec<String>,
    base: BaseSetup,
}

fn parse_args() -> anyhow::Result<Option<Args>> {
    let mut a = Args { out: PathBuf::from("docs/fixed_base"), seed: 1, names: Vec::new(), base: BaseSetup::Fixed };
    let mut args = std::env::args().skip(1);
    while let Some(arg) = args.next() {
        match arg.as_str() {
            "--out" => a.out = PathBuf::from(args.next().context("--out needs a directory")?),
            "--seed" => a.seed = args.next().context("--seed needs a number")?.parse().context("--seed")?,
            "--base" => {
                a.base = match args.next().context("--base needs fixed, truth, wheel or visual")?.as_str() {
                    "fixed" => BaseSetup::Fixed,
                    "truth" => BaseSetup::moving(OdometrySource::GroundTruth),
                    "wheel" => BaseSetup::moving(OdometrySource::Wheel),
                    "visual" => BaseSetup::moving(OdometrySource::Visual),
                    other => anyhow::bail!("--base {other}: expected fixed, truth, wheel or visual"),
                }
            }
            "-h" | "--help" => {
                println!("usage: fixed_base_table [--out DIR] [--seed N] [NAME ...]");
                return Ok(None);
            }
            name => a.names.push(name.to_string()),
        }
    }
    Ok(Some(a))
}

fn stop_name(r: &TrialResult) -> String {
    r.stop.map_or_else(|| "time limit".to_string(), |s| format!("{s:?}"))
}

/// "median .. us, p99 .. us, max .. us (n calls)".
fn percentiles(v: &mut [f64]) -> String {
    if v.is_empty() {
        return "no calls".into();
    }
    v.sort_by(f64::total_cmp);
    let q = |p: f64| benchmarks::percentile(v, p);
    format!("median {:.0} us, p99 {:.0} us, max {:.0} us ({} calls)", q(0.5), q(0.99), v[v.len() - 1], v.len())
}

/// The trial's markdown row, CSV line and console line.
fn rows(r: &TrialResult, wall_s: f64) -> (String, String, String) {
    let (open, unit) = r.opening_display();
    let rotary = r.kind == MechanismKind::Rotary;
    let err = if rotary && r.radius_estimated_m > 0.0 {
        format!("{:+.3}", r.radius_estimated_m - r.radius_true_m)
    } else {
        "-".into()
    };
    let est_r = if r.radius_estimated_m > 0.0 { format!("{:.3} m", r.radius_estimated_m) } else { "-".into() };
    let true_r = if rotary { format!("{:.3} m", r.radius_true_m) } else { "-".into() };
    let yes = |b: bool| if b { "yes" } else { "no" };
    let estimate = estimate_name(r.estimated_kind);
    let md = format!(
        "| {} | {} | {open:.2} {unit} | {} | {} | {} | {estimate} | {est_r} | {true_r} | {err} | {:.1} s | {wall_s:.1} s |\n",
        if r.paper_name.is_empty() { &r.name } else { &r.paper_name },
        r.hook,
        yes(r.success),
        stop_name(r),
        yes(r.hooked_at_stop),
        r.duration_s
    );
    let csv = format!(
        "{},{},{:?},{},{open:.4},{unit},{},{},{},{estimate},{:.4},{:.4},{},{:.2},{wall_s:.2}\n",
        r.name,
        r.paper_name,
        r.kind,
        r.hook,
        r.success,
        stop_name(r),
        r.hooked_at_stop,
        r.radius_estimated_m,
        r.radius_true_m,
        if err == "-" { String::new() } else { err },
        r.duration_s
    );
    let line = format!(
        "{}: opened {open:.2} {unit}, {}, stop {} ({}), estimate {estimate} r {est_r} (true {true_r}), {:.1} s sim in {wall_s:.1} s, base moved {:.2} m, odom drift {:.3} m, peak |F| {:.1} N ({:+.1} N over F_th)",
        r.name,
        if r.success { "success" } else { "short" },
        stop_name(r),
        r.message,
        r.duration_s,
        r.base_distance_m,
        r.odom_drift_m,
        r.peak_force_n,
        r.peak_force_over_threshold_n
    );
    (md, csv, line)
}

fn main() -> anyhow::Result<()> {
    let Some(args) = parse_args()? else { return Ok(()) };
    std::fs::create_dir_all(&args.out).with_context(|| format!("creating {}", args.out.display()))?;
    let mut specs = load_directory(REPOSITORY_MECHANISM_DIR)?;
    if !args.names.is_empty() {
        specs.retain(|s| args.names.contains(&s.name));
        anyhow::ensure!(!specs.is_empty(), "no mechanism named {:?} in {REPOSITORY_MECHANISM_DIR}", args.names);
    }
    let mut cfg = TrialConfig::default();
    cfg.sim.seed = args.seed;
    cfg.base = args.base.clone();
    let (mut md, mut csv) = (MD_HEADER.to_string(), CSV_HEADER.to_string());
    let (mut ticks, mut fits, mut digests, mut limited) = (Vec::new(), Vec::new(), Vec::new(), 0);
    for spec in specs {
        let name = spec.name.clone();
        let t = Instant::now();
        let r = run_trial(spec, &cfg).with_context(|| format!("trial {name}"))?;
        let (row, line, console) = rows(&r, t.elapsed().as_secs_f64());
        println!("{console}");
        md.push_str(&row);
        csv.push_str(&line);
        ticks.extend_from_slice(&r.cep_tick_us);
        fits.extend_from_slice(&r.estimate_us);
        digests.push(format!("`{name}` {:016x}", r.digest()));
        limited += r.jep_slew_limited_periods;
        let png = args.out.join(format!("{name}.png"));
        plot_trial(&r, &png).with_context(|| format!("plotting {}", png.display()))?;
    }
    md.push_str(&format!(
        "\nWall time (the table's column and per call) on {}: CEP tick (IK included) {}; estimate (fit over the whole track) {}.\n",
        benchmarks::machine(),
        percentiles(&mut ticks),
        percentiles(&mut fits)
    ));
    md.push_str(&format!(
        "\nSeed {}. Control periods in which the JEP slew limit held a joint back: {limited}. Trajectory digests (FNV-1a over every sample's bits; equal digests = bit-identical runs): {}.\n",
        args.seed,
        digests.join(", ")
    ));
    std::fs::write(args.out.join("table.md"), &md)?;
    std::fs::write(args.out.join("table.csv"), &csv)?;
    println!("\n{md}\nwrote {}/table.md, table.csv and one PNG per trial", args.out.display());
    Ok(())
}
