//! `base_table`: the paper's evaluation (sec. IX) side by side: every mechanism pulled open in
//! one process ([`composition::trial`]) with the base fixed and with the base moving (the omni
//! base, the base controller of sec. VI and the coordination of sec. VII, eq. (13)), beside the
//! paper's Table I. Writes `table.md`, `table.csv` and one plot per moving-base trial.
//!
//! Usage: `base_table [--out DIR] [--seed N] [--odometry wheel|visual|truth] [--jobs N] [--track-bar] [PATH ...]`
//! (`--track-bar`: the estimator tracks the bar's seat in the hook, `BAR_IN_CROOK_M`, not the hook tip):
//! PATH = mechanism files (`.urdf`) or directories of them in the format of
//! `urdf/mechanisms/` (default that directory); `--jobs` trials at once (default 2, the
//! machine's cores; results do not depend on it). Default out `docs/moving_base`, seed 1,
//! odometry `wheel` (the base's wheel odometry, drifting with its slip).

use std::path::{Path, PathBuf};

use anyhow::Context;
use composition::trial::{run_trial, BaseSetup, OdometrySource, TrialConfig, TrialResult};
use mock_hardware_core::mechanism::MechanismSpec;
use plots::load_mechanisms;
use plots::trial::plot_trial;
use robot_model::MechanismKind;

struct Args {
    out: PathBuf,
    seed: u64,
    odometry: OdometrySource,
    jobs: usize,
    paths: Vec<PathBuf>,
    track_bar: bool,
}

fn parse_args() -> anyhow::Result<Option<Args>> {
    let mut a = Args {
        out: PathBuf::from("docs/moving_base"),
        seed: 1,
        odometry: OdometrySource::Wheel,
        jobs: 2,
        paths: Vec::new(),
        track_bar: false,
    };
    let mut args = std::env::args().skip(1);
    while let Some(arg) = args.next() {
        match arg.as_str() {
            "--out" => a.out = PathBuf::from(args.next().context("--out needs a directory")?),
            "--seed" => a.seed = args.next().context("--seed needs a number")?.parse().context("--seed")?,
            "--jobs" => a.jobs = args.next().context("--jobs needs a number")?.parse().context("--jobs")?,
            "--odometry" => {
                a.odometry = match args.next().context("--odometry needs wheel, visual or truth")?.as_str() {
                    "wheel" => OdometrySource::Wheel,
                    "truth" => OdometrySource::GroundTruth,
                    "visual" => OdometrySource::Visual,
                    other => anyhow::bail!("--odometry {other}: expected wheel, visual or truth"),
                }
            }
            "--track-bar" => a.track_bar = true,
            "-h" | "--help" => {
                println!(
                    "usage: base_table [--out DIR] [--seed N] [--odometry wheel|visual|truth] [--jobs N] [--track-bar] [PATH ...]"
                );
                return Ok(None);
            }
            path => a.paths.push(PathBuf::from(path)),
        }
    }
    anyhow::ensure!(a.jobs >= 1, "--jobs must be >= 1");
    Ok(Some(a))
}

/// A trial's result and its wall time (s).
type Timed = anyhow::Result<(TrialResult, f64)>;

/// Run `specs` under `cfg` on `jobs` threads; results in the order of `specs`, each with its
/// wall time (s).
fn run_all(specs: &[MechanismSpec], cfg: &TrialConfig, jobs: usize) -> Vec<Timed> {
    plots::run_parallel(specs, jobs, |spec| {
        run_trial(spec.clone(), cfg).with_context(|| format!("trial {}", spec.name))
    })
    .into_iter()
    .map(|r| match r {
        Some((r, wall_s)) => r.map(|r| (r, wall_s)),
        None => Err(anyhow::anyhow!("not run")),
    })
    .collect()
}

fn opening(r: &TrialResult) -> String {
    match r.opening_display() {
        (v, "m") => format!("{v:.2} m"),
        (v, unit) => format!("{v:.1} {unit}"),
    }
}

fn radius(r: &TrialResult) -> (String, String) {
    if r.kind != MechanismKind::Rotary {
        return ("-".into(), "-".into());
    }
    if r.radius_estimated_m <= 0.0 {
        return (estimate_name(r), "-".into());
    }
    (format!("{:.3} m", r.radius_estimated_m), format!("{:+.3}", r.radius_estimated_m - r.radius_true_m))
}

fn estimate_name(r: &TrialResult) -> String {
    plots::estimate_name(r.estimated_kind).to_lowercase()
}

fn stop(r: &TrialResult) -> String {
    r.stop.map_or_else(|| "time limit".into(), |s| format!("{s:?}"))
}

fn yes(b: bool) -> &'static str {
    if b {
        "yes"
    } else {
        "no"
    }
}

const MD_HEADER: &str = "| mechanism | paper: pulled | paper: est. radius | fixed: opened | fixed: success | fixed: stop | fixed: radius (error) | moving: opened | moving: success | moving: stop | moving: radius (error) | true radius | base travelled | odometry drift | peak \\|F\\| - F_th |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
const CSV_HEADER: &str = "name,paper_name,kind,hook,fixed_opening,fixed_success,fixed_stop,fixed_radius_m,fixed_radius_error_m,moving_opening,moving_success,moving_stop,moving_radius_m,moving_radius_error_m,radius_true_m,base_distance_m,odom_drift_m,peak_force_over_threshold_n,peak_force_n,moving_sim_s,moving_wall_s\n";

fn row(f: &TrialResult, m: &TrialResult) -> (String, String) {
    let paper = plots::paper_row(&m.paper_name);
    let (pp, pr) = paper.map_or(("-".into(), "-".into()), |p| (p.pulled_text(), p.radius_text()));
    let name = if m.paper_name.is_empty() { &m.name } else { &m.paper_name };
    let (fr, fe) = radius(f);
    let (mr, me) = radius(m);
    let true_r = if m.kind == MechanismKind::Rotary { format!("{:.3} m", m.radius_true_m) } else { "-".into() };
    let md = format!(
        "| {name} | {pp} | {pr} | {} | {} | {} | {fr} ({fe}) | {} | {} | {} | {mr} ({me}) | {true_r} | {:.2} m | {:.3} m | {:+.1} N |\n",
        opening(f),
        yes(f.success),
        stop(f),
        opening(m),
        yes(m.success),
        stop(m),
        m.base_distance_m,
        m.odom_drift_m,
        m.peak_force_over_threshold_n
    );
    let num = |r: &TrialResult| match r.kind {
        MechanismKind::Rotary => r.opening_true.to_degrees(),
        MechanismKind::Prismatic => r.opening_true,
    };
    let err = |r: &TrialResult| {
        if r.kind == MechanismKind::Rotary && r.radius_estimated_m > 0.0 {
            format!("{:.4}", r.radius_estimated_m - r.radius_true_m)
        } else {
            String::new()
        }
    };
    let csv = format!(
        "{},{},{:?},{},{:.4},{},{},{:.4},{},{:.4},{},{},{:.4},{},{:.4},{:.4},{:.4},{:.2},{:.2},{:.2},{:.2}\n",
        m.name,
        m.paper_name,
        m.kind,
        m.hook,
        num(f),
        f.success,
        stop(f),
        f.radius_estimated_m,
        err(f),
        num(m),
        m.success,
        stop(m),
        m.radius_estimated_m,
        err(m),
        m.radius_true_m,
        m.base_distance_m,
        m.odom_drift_m,
        m.peak_force_over_threshold_n,
        m.peak_force_n,
        m.duration_s,
        0.0
    );
    (md, csv)
}

/// Median and max of |radius error| over the rotary trials with a radius (m), and their count.
fn radius_errors(rs: &[&TrialResult]) -> Option<(f64, f64, usize)> {
    let mut e: Vec<f64> = rs
        .iter()
        .filter(|r| r.kind == MechanismKind::Rotary && r.radius_estimated_m > 0.0)
        .map(|r| (r.radius_estimated_m - r.radius_true_m).abs())
        .collect();
    if e.is_empty() {
        return None;
    }
    e.sort_by(f64::total_cmp);
    Some((benchmarks::percentile(&e, 0.5), e[e.len() - 1], e.len()))
}

fn summary(label: &str, rs: &[&TrialResult]) -> String {
    let ok = rs.iter().filter(|r| r.success).count();
    let radius = radius_errors(rs).map_or("no rotary radius".into(), |(med, max, n)| {
        format!("|radius error| median {:.1} cm, max {:.1} cm over {n} doors", med * 100.0, max * 100.0)
    });
    format!("- **{label}: {ok}/{} past the paper's criteria** (60 deg, 0.30 m); {radius}.\n", rs.len())
}

fn write_outputs(
    args: &Args,
    specs: &[MechanismSpec],
    fixed: &[TrialResult],
    moving: &[(TrialResult, f64)],
) -> anyhow::Result<String> {
    let (mut md, mut csv) = (MD_HEADER.to_string(), CSV_HEADER.to_string());
    for (f, (m, wall)) in fixed.iter().zip(moving) {
        let (r, c) = row(f, m);
        md.push_str(&r);
        csv.push_str(&c.replacen(",0.00\n", &format!(",{wall:.2}\n"), 1));
        let png = args.out.join(format!("{}.png", m.name));
        plot_trial(m, &png).with_context(|| format!("plotting {}", png.display()))?;
    }
    let f_refs: Vec<&TrialResult> = fixed.iter().collect();
    let m_refs: Vec<&TrialResult> = moving.iter().map(|(m, _)| m).collect();
    md.push('\n');
    md.push_str(&summary("Base fixed", &f_refs));
    md.push_str(&summary("Base moving", &m_refs));
    let sim: f64 = moving.iter().map(|(m, _)| m.duration_s).sum();
    let wall: f64 = moving.iter().map(|(_, w)| w).sum();
    let odometry = match args.odometry {
        OdometrySource::Wheel => "the base's wheel odometry (drifting with its slip)",
        OdometrySource::GroundTruth => "the simulation's ground truth",
        OdometrySource::Visual => "visual odometry (the floor camera at 20 Hz, the VO core on every frame)",
    };
    md.push_str(&format!(
        "\n{} mechanisms, seed {}, hooked at target position 2 (the mechanism file's hook). Moving base: base pose from {odometry}. Moving-base trials: {sim:.1} s simulated in {wall:.1} s of wall time per trial summed ({:.1}x real time per trial, one core each, {} at once) on {}.\n",
        specs.len(),
        args.seed,
        sim / wall.max(1e-9),
        args.jobs,
        benchmarks::machine()
    ));
    std::fs::write(args.out.join("table.md"), &md)?;
    std::fs::write(args.out.join("table.csv"), &csv)?;
    Ok(md)
}

fn main() -> anyhow::Result<()> {
    let Some(args) = parse_args()? else { return Ok(()) };
    std::fs::create_dir_all(&args.out).with_context(|| format!("creating {}", args.out.display()))?;
    let specs = load_mechanisms(&args.paths)?;
    let mut cfg = TrialConfig::default();
    cfg.sim.seed = args.seed;
    if args.track_bar {
        cfg.estimator.tracked_point_in_hook_tip_m = kinematics_estimator_core::BAR_IN_CROOK_M;
    }
    let fixed: Vec<TrialResult> =
        run_all(&specs, &cfg, args.jobs).into_iter().map(|r| r.map(|(r, _)| r)).collect::<anyhow::Result<_>>()?;
    cfg.base = BaseSetup::moving(args.odometry);
    let moving: Vec<(TrialResult, f64)> =
        run_all(&specs, &cfg, args.jobs).into_iter().collect::<anyhow::Result<_>>()?;
    for (f, (m, wall)) in fixed.iter().zip(&moving) {
        println!(
            "{}: fixed {} ({}), moving {} ({}, {}), base {:.2} m, odometry drift {:.3} m, {:.1} s sim in {wall:.1} s",
            m.name,
            opening(f),
            stop(f),
            opening(m),
            stop(m),
            m.message,
            m.base_distance_m,
            m.odom_drift_m,
            m.duration_s
        );
    }
    let md = write_outputs(&args, &specs, &fixed, &moving)?;
    println!("\n{md}\nwrote {}/table.md, table.csv and one PNG per moving-base trial", Path::new(&args.out).display());
    Ok(())
}
