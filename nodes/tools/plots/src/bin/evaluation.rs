//! `evaluation`: the paper's evaluation (sec. IX) reproduced end to end in one process
//! ([`composition::autonomy`]): every mechanism x the four target positions, each trial starting
//! about 1 m away with only a clicked handle pixel and the hook orientation, perceiving, driving
//! up, hooking and pulling, with the base fixed during the pull and with it moving. Prints Table I
//! for our system beside the paper's (mean and std of the opening and the radius estimate over
//! the four trials, successes) and writes `table.md`, `trials.csv` and a plot of each moving-base
//! pull that failed (`--all-plots`: of every moving-base pull).
//!
//! Usage: `evaluation [--out DIR] [--seed N] [--jobs N] [--targets 1,2,3,4] [--base both|fixed|moving] [--all-plots] [--dds] [PATH ...]`
//! (`--dds`: the same trials over DDS with the seven nodes, [`run_over_dds`]):
//! PATH = mechanism files (`.urdf`) or directories of them (default `urdf/mechanisms/`, the
//! paper's ten); `--jobs` trials at once (default 2; results do not depend on it). Default out
//! `docs/evaluation`, seed 1. Trial (mechanism m, target t) uses simulation seed `seed * 1000 +
//! 10 m + t`, the same for the fixed and the moving base.

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::time::Instant;

use anyhow::Context;
use composition::autonomy::{run_autonomous_trial, AutonomyConfig, AutonomyResult, Phase};
use composition::trial::{BaseSetup, OdometrySource};
use mock_hardware_core::mechanism::MechanismSpec;
use plots::trial::plot_trial;
use plots::{load_mechanisms, paper_row};
use robot_model::{HookOrientation, MechanismKind};

struct Args {
    out: PathBuf,
    seed: u64,
    jobs: usize,
    targets: Vec<usize>,
    fixed: bool,
    moving: bool,
    all_plots: bool,
    dds: bool,
    out_given: bool,
    paths: Vec<PathBuf>,
}

const USAGE: &str = "usage: evaluation [--out DIR] [--seed N] [--jobs N] [--targets 1,2,3,4] [--base both|fixed|moving] [--all-plots] [--dds] [PATH ...]";

fn parse_args() -> anyhow::Result<Option<Args>> {
    let mut a = Args {
        out: PathBuf::from("docs/evaluation"),
        seed: 1,
        jobs: 2,
        targets: vec![1, 2, 3, 4],
        fixed: true,
        moving: true,
        all_plots: false,
        dds: false,
        out_given: false,
        paths: Vec::new(),
    };
    let mut args = std::env::args().skip(1);
    while let Some(arg) = args.next() {
        match arg.as_str() {
            "--out" => {
                a.out = PathBuf::from(args.next().context("--out needs a directory")?);
                a.out_given = true;
            }
            "--dds" => a.dds = true,
            "--seed" => a.seed = args.next().context("--seed needs a number")?.parse().context("--seed")?,
            "--jobs" => a.jobs = args.next().context("--jobs needs a number")?.parse().context("--jobs")?,
            "--targets" => {
                a.targets = args
                    .next()
                    .context("--targets needs a list such as 1,2,3,4")?
                    .split(',')
                    .map(|t| t.trim().parse::<usize>().context("--targets"))
                    .collect::<anyhow::Result<_>>()?;
                anyhow::ensure!(a.targets.iter().all(|t| (1..=4).contains(t)), "--targets: the targets are 1 to 4");
            }
            "--base" => {
                (a.fixed, a.moving) = match args.next().context("--base needs both, fixed or moving")?.as_str() {
                    "both" => (true, true),
                    "fixed" => (true, false),
                    "moving" => (false, true),
                    other => anyhow::bail!("--base {other}: expected both, fixed or moving"),
                }
            }
            "--all-plots" => a.all_plots = true,
            "-h" | "--help" => {
                println!("{USAGE}");
                return Ok(None);
            }
            path if path.starts_with("--") => anyhow::bail!("unknown option {path}\n{USAGE}"),
            path => a.paths.push(PathBuf::from(path)),
        }
    }
    anyhow::ensure!(a.jobs >= 1, "--jobs must be >= 1");
    anyhow::ensure!(!a.targets.is_empty(), "--targets is empty");
    Ok(Some(a))
}

/// One trial to run: mechanism index, target, moving base.
#[derive(Debug, Clone, Copy)]
struct Job {
    mechanism: usize,
    target: usize,
    moving: bool,
}

type Timed = anyhow::Result<(AutonomyResult, f64)>;

fn run_all(specs: &[MechanismSpec], jobs: &[Job], seed: u64, threads: usize) -> Vec<Timed> {
    let run = |job: &Job| {
        let spec = &specs[job.mechanism];
        let mut cfg = AutonomyConfig { target_position: job.target, ..AutonomyConfig::default() };
        cfg.trial.sim.seed = seed * 1000 + 10 * job.mechanism as u64 + job.target as u64;
        if job.moving {
            cfg.trial.base = BaseSetup::moving(OdometrySource::Visual);
        }
        let r = run_autonomous_trial(spec.clone(), &cfg)
            .with_context(|| format!("trial {} target {}", spec.name, job.target));
        if let Ok(r) = r.as_ref() {
            eprintln!(
                "{} target {} {}: {} ({})",
                r.name,
                r.target_position,
                if job.moving { "moving" } else { "fixed" },
                if r.success { "success" } else { "FAILED" },
                r.failed.map_or(r.message.clone(), |p| format!("{}: {}", p.as_str(), r.message))
            );
        }
        r
    };
    plots::run_parallel(jobs, threads, run)
        .into_iter()
        .map(|r| match r {
            Some((r, wall_s)) => r.map(|r| (r, wall_s)),
            None => Err(anyhow::anyhow!("not run")),
        })
        .collect()
}

/// The opening in display units (deg, m).
fn opening(r: &AutonomyResult) -> f64 {
    match r.kind {
        MechanismKind::Rotary => r.opening_true.to_degrees(),
        MechanismKind::Prismatic => r.opening_true,
    }
}

fn mean_std(v: &[f64]) -> Option<(f64, f64)> {
    if v.is_empty() {
        return None;
    }
    let m = v.iter().sum::<f64>() / v.len() as f64;
    let var = v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / v.len() as f64;
    Some((m, var.sqrt()))
}

/// "mean (std)" of the openings, "successes/trials".
fn cell(rs: &[&AutonomyResult]) -> (String, String, String) {
    if rs.is_empty() {
        return ("-".into(), "-".into(), "-".into());
    }
    let rotary = rs[0].kind == MechanismKind::Rotary;
    let openings: Vec<f64> = rs.iter().map(|r| opening(r)).collect();
    let (m, s) = mean_std(&openings).unwrap_or((0.0, 0.0));
    let pulled = if rotary { format!("{m:.1} deg ({s:.1})") } else { format!("{m:.2} m ({s:.2})") };
    let radii: Vec<f64> = rs
        .iter()
        .filter_map(|r| r.pull.as_ref())
        .filter(|p| p.kind == MechanismKind::Rotary && p.radius_estimated_m > 0.0)
        .map(|p| p.radius_estimated_m)
        .collect();
    let radius = match (rotary, mean_std(&radii)) {
        (false, _) => "-".into(),
        (true, None) => "none".into(),
        (true, Some((m, s))) => format!("{m:.2} m ({s:.2}, n={})", radii.len()),
    };
    let ok = rs.iter().filter(|r| r.success).count();
    (pulled, radius, format!("{ok}/{}", rs.len()))
}

/// The robot's own verdict, the `open_mechanism` result's `success` (false when the trial ended
/// before the pull).
fn reported(r: &AutonomyResult) -> bool {
    r.pull.as_ref().is_some_and(|p| p.reported_success)
}

/// "n of m": how often the robot's own verdict matches the truth, per hook orientation.
fn verdicts(all: &[&AutonomyResult]) -> String {
    let mut parts = Vec::new();
    for hook in [HookOrientation::Left, HookOrientation::Up] {
        let rs: Vec<_> = all.iter().filter(|r| r.hook == hook).collect();
        if rs.is_empty() {
            continue;
        }
        let missed = rs.iter().filter(|r| r.success && !reported(r)).count();
        let false_claims = rs.iter().filter(|r| !r.success && reported(r)).count();
        let agree = rs.len() - missed - false_claims;
        parts.push(format!(
            "hook {}: {agree}/{} agree ({missed} open but reported failed, {false_claims} reported open but not)",
            hook.as_str(),
            rs.len()
        ));
    }
    parts.join("; ")
}

fn failure(r: &AutonomyResult) -> String {
    match r.failed {
        Some(p) => format!("{}: {}", p.as_str(), r.message),
        None if !r.success => format!("pull: {}", r.message),
        None => String::new(),
    }
}

fn csv_row(r: &AutonomyResult, moving: bool, wall_s: f64) -> String {
    let p = r.pull.as_ref();
    let radius_err = p
        .filter(|p| p.kind == MechanismKind::Rotary && p.radius_estimated_m > 0.0)
        .map_or(String::new(), |p| format!("{:.4}", p.radius_estimated_m - p.radius_true_m));
    format!(
        "{},{},{:?},{},{},{},{},{},{},{:.4},{},{:.4},{:.4},{:.2},{:.4},{:.2},{:.2},{:.4},{:.2},{:.4},{},{:.2},{:.2},\"{}\"\n",
        r.name,
        r.paper_name,
        r.kind,
        r.hook,
        r.target_position,
        if moving { "moving" } else { "fixed" },
        r.success,
        reported(r),
        r.failed.map_or("", |p| p.as_str()),
        opening(r),
        p.map_or(String::new(), |p| format!("{:.4}", p.radius_estimated_m)),
        p.map_or(0.0, |p| p.radius_true_m),
        r.start_distance_m,
        r.handle_error_m * 1e3,
        r.normal_error_deg,
        r.approach_error_m * 1e3,
        r.approach_s,
        r.hook_slid_m,
        r.hook_peak_force_n,
        p.map_or(0.0, |p| p.peak_force_over_threshold_n),
        radius_err,
        r.total_s,
        wall_s,
        failure(r).replace('"', "'")
    )
}

const CSV_HEADER: &str = "name,paper_name,kind,hook,target,base,success,reported_success,failed_phase,opening,radius_estimated_m,radius_true_m,start_distance_m,handle_error_mm,normal_error_deg,approach_error_mm,approach_s,hook_slid_m,hook_peak_force_n,pull_peak_force_over_threshold_n,radius_error_m,sim_s,wall_s,failure\n";

fn median_max(mut v: Vec<f64>) -> (f64, f64) {
    v.retain(|x| x.is_finite());
    if v.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    v.sort_by(f64::total_cmp);
    (benchmarks::percentile(&v, 0.5), v[v.len() - 1])
}

/// `--dds`: the same trials over DDS, all seven nodes on sim time, one fresh stack per trial
/// (`launch_scripts/evaluation_dds.py` in the loopback-only network namespace; the base moving;
/// the nodes built: `cargo build`). PATH: mechanism names of `urdf/mechanisms`.
fn run_over_dds(args: &Args) -> anyhow::Result<()> {
    let repo = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../..").canonicalize()?;
    let targets: Vec<String> = args.targets.iter().map(|t| t.to_string()).collect();
    let mut cmd = std::process::Command::new("bash");
    cmd.current_dir(&repo)
        .arg("launch_scripts/netns_run.sh")
        .arg("env")
        .arg(format!("AMENT_PREFIX_PATH={}", repo.join(".venv").display()))
        .arg(repo.join(".venv/bin/python"))
        .arg("launch_scripts/evaluation_dds.py")
        .args(["--targets", &targets.join(","), "--seed", &args.seed.to_string()]);
    if args.out_given {
        cmd.arg("--out").arg(std::env::current_dir()?.join(&args.out));
    }
    for p in &args.paths {
        let name = p.file_stem().and_then(|s| s.to_str()).context("a mechanism name")?;
        cmd.arg(name);
    }
    let status = cmd.status().context("running launch_scripts/evaluation_dds.py")?;
    anyhow::ensure!(status.success(), "evaluation over DDS: {status} (not every trial succeeded, or it could not run)");
    Ok(())
}

fn main() -> anyhow::Result<()> {
    let Some(args) = parse_args()? else { return Ok(()) };
    if args.dds {
        return run_over_dds(&args);
    }
    std::fs::create_dir_all(&args.out).with_context(|| format!("creating {}", args.out.display()))?;
    let specs = load_mechanisms(&args.paths)?;
    let mut jobs = Vec::new();
    for moving in [false, true] {
        if (moving && !args.moving) || (!moving && !args.fixed) {
            continue;
        }
        for mechanism in 0..specs.len() {
            for &target in &args.targets {
                jobs.push(Job { mechanism, target, moving });
            }
        }
    }
    let started = Instant::now();
    let results = run_all(&specs, &jobs, args.seed, args.jobs);
    let wall_total = started.elapsed().as_secs_f64();
    let mut csv = CSV_HEADER.to_string();
    let mut by: BTreeMap<(usize, bool), Vec<&AutonomyResult>> = BTreeMap::new();
    let mut errors = Vec::new();
    for (job, r) in jobs.iter().zip(&results) {
        match r {
            Ok((r, wall)) => {
                csv.push_str(&csv_row(r, job.moving, *wall));
                by.entry((job.mechanism, job.moving)).or_default().push(r);
                if job.moving && (args.all_plots || !r.success) {
                    if let Some(p) = r.pull.as_ref() {
                        let png = args.out.join(format!("{}_target_{}.png", r.name, r.target_position));
                        plot_trial(p, &png).with_context(|| format!("plotting {}", png.display()))?;
                    }
                }
            }
            Err(e) => errors.push(format!("{e:#}")),
        }
    }
    let mut md = String::from(
        "| mechanism | hook | paper: pulled | paper: est. radius | fixed: pulled | fixed: est. radius | fixed: success | moving: pulled | moving: est. radius | moving: success | true radius |\n|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    let (mut ok_fixed, mut ok_moving, mut n_fixed, mut n_moving) = (0, 0, 0, 0);
    for (i, spec) in specs.iter().enumerate() {
        let f = by.get(&(i, false)).cloned().unwrap_or_default();
        let m = by.get(&(i, true)).cloned().unwrap_or_default();
        let paper = paper_row(&spec.paper_name);
        let (pp, pr) = paper.map_or(("-".into(), "-".into()), |p| (p.pulled_text(), p.radius_text()));
        let (fp, fr, fs) = cell(&f);
        let (mp, mr, ms) = cell(&m);
        ok_fixed += f.iter().filter(|r| r.success).count();
        ok_moving += m.iter().filter(|r| r.success).count();
        n_fixed += f.len();
        n_moving += m.len();
        let true_r = f
            .iter()
            .chain(&m)
            .filter_map(|r| r.pull.as_ref())
            .find(|p| p.kind == MechanismKind::Rotary)
            .map_or("-".into(), |p| format!("{:.2} m", p.radius_true_m));
        let name = if spec.paper_name.is_empty() { &spec.name } else { &spec.paper_name };
        md.push_str(&format!(
            "| {name} | {} | {pp} | {pr} | {fp} | {fr} | {fs} | {mp} | {mr} | {ms} | {true_r} |\n",
            spec.hook.as_str()
        ));
    }
    md.push_str(&format!(
        "\n- **Base fixed during the pull: {ok_fixed}/{n_fixed}; base moving: {ok_moving}/{n_moving}** (the paper, base moving: 37/40).\n"
    ));
    let labelled: Vec<(&AutonomyResult, bool)> =
        by.iter().flat_map(|((_, moving), v)| v.iter().map(move |r| (*r, *moving))).collect();
    let all: Vec<&AutonomyResult> = labelled.iter().map(|(r, _)| *r).collect();
    let mut phases: BTreeMap<&str, usize> = BTreeMap::new();
    for r in all.iter().filter(|r| !r.success) {
        *phases.entry(r.failed.map_or("pull", |p: Phase| p.as_str())).or_default() += 1;
    }
    if !phases.is_empty() {
        let list: Vec<String> = phases.iter().map(|(p, n)| format!("{n} in {p}")).collect();
        md.push_str(&format!("- Failures by phase: {}.\n", list.join(", ")));
    }
    md.push_str(&format!(
        "- The action's own `success` (its estimate's opening) against the truth: {}.\n",
        verdicts(&all)
    ));
    let (hm, hx) = median_max(all.iter().map(|r| r.handle_error_m * 1e3).collect());
    let (nm, nx) = median_max(all.iter().map(|r| r.normal_error_deg).collect());
    let (am, ax) = median_max(all.iter().map(|r| r.approach_error_m * 1e3).collect());
    let (sm, sx) =
        median_max(all.iter().filter(|r| r.failed != Some(Phase::Perceive)).map(|r| r.hook_slid_m * 100.0).collect());
    md.push_str(&format!(
        "- Handle estimate (click + laser) error: median {hm:.1} mm, max {hx:.1} mm; surface normal: median {nm:.2} deg, max {nx:.2} deg; handle in the torso frame after the approach, off its target: median {am:.0} mm, max {ax:.0} mm; hooking slide: median {sm:.1} cm, max {sx:.1} cm.\n"
    ));
    let sim: f64 = all.iter().map(|r| r.total_s).sum();
    md.push_str(&format!(
        "\n{} mechanisms x targets {:?}, seed {}, {} trials: {sim:.0} s simulated in {wall_total:.0} s of wall time ({} at once) on {}.\n",
        specs.len(),
        args.targets,
        args.seed,
        all.len(),
        args.jobs,
        benchmarks::machine()
    ));
    for (r, moving) in labelled.iter().filter(|(r, _)| !r.success) {
        md.push_str(&format!(
            "- failed: {} target {} (base {}): {}\n",
            r.name,
            r.target_position,
            if *moving { "moving" } else { "fixed" },
            failure(r)
        ));
    }
    for e in &errors {
        md.push_str(&format!("- error: {e}\n"));
    }
    std::fs::write(args.out.join("table.md"), &md)?;
    std::fs::write(args.out.join("trials.csv"), &csv)?;
    println!("{md}\nwrote {}/table.md, trials.csv and a PNG per failed moving-base pull", args.out.display());
    anyhow::ensure!(errors.is_empty(), "{} trials could not run", errors.len());
    Ok(())
}
