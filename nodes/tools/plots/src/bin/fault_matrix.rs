//! `fault_matrix`: the paper's evaluation (sec. IX, base moving, visual odometry) run again
//! under injected faults, each at three levels, beside the fault-free run: the success rate per
//! fault and level, where it breaks and why (the failures by phase and stop), and the peak
//! force of every pull against the adaptive threshold (eq. 7, sec. VI-B: |F| - F_th, the
//! target is <= +10 N over all trials).
//!
//! The faults (issue 11, section 3), each a change to the in-process trial
//! ([`composition::autonomy`]) that a real robot could meet:
//! - `ft`: wrist F/T noise (per 1 kHz sample) and a bias that drifts after the tare
//!   (`SimConfig::ft_force_bias_drift_n_per_sqrt_s`, a random walk);
//! - `slip`: the omni base's wheel slip (`OmniBaseParams`: the mean slip, the rate and size of
//!   slip bursts), which the base controller sees only through the visual odometry;
//! - `vo_drops`: floor-camera frames lost before the VO (`TrialConfig::vo_frame_drop_probability`);
//! - `poor_floor`: texture-poor tiles (`FloorTextureConfig::plain_tile_fraction`, 5 % contrast
//!   left on them);
//! - `click`: the user's click off the handle (`AutonomyConfig::click_sigma_px`, Gaussian, px);
//! - `stiff`: a mechanism stiffer than its file says: the joint's friction multiplied and a
//!   closing spring added (doors Nm/rad, drawers N/m, rest at closed).
//!
//! DDS message loss and latency are not here: they need the nodes over DDS (the kernel of this
//! machine has no `netem`; see docs/reliability.md).
//!
//! Usage: `fault_matrix [--out DIR] [--seed N] [--jobs N] [--targets 1,2,3,4] [--faults ft,slip,...]
//! [--levels 1,2,3] [PATH ...]`. Default out `docs/faults`, seed 1, the paper's ten mechanisms,
//! all faults and levels (`--faults none`: the fault-free row alone). Trial (mechanism m, target t) uses simulation seed `seed * 1000 + 10 m
//! + t`, as `evaluation` does, so level 0 is `evaluation --base moving`'s run.

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::time::Instant;

use anyhow::Context;
use composition::autonomy::{run_autonomous_trial, AutonomyConfig, AutonomyResult};
use composition::trial::{BaseSetup, OdometrySource};
use mock_hardware_core::mechanism::MechanismSpec;
use plots::load_mechanisms;
use robot_model::MechanismKind;

/// One injected fault.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
enum Fault {
    Ft,
    Slip,
    VoDrops,
    PoorFloor,
    Click,
    Stiff,
}

const ALL: [Fault; 6] = [Fault::Ft, Fault::Slip, Fault::VoDrops, Fault::PoorFloor, Fault::Click, Fault::Stiff];

impl Fault {
    fn name(self) -> &'static str {
        match self {
            Fault::Ft => "ft",
            Fault::Slip => "slip",
            Fault::VoDrops => "vo_drops",
            Fault::PoorFloor => "poor_floor",
            Fault::Click => "click",
            Fault::Stiff => "stiff",
        }
    }

    fn parse(s: &str) -> anyhow::Result<Self> {
        ALL.into_iter()
            .find(|f| f.name() == s)
            .with_context(|| format!("unknown fault {s:?}; the faults: {}", ALL.map(Fault::name).join(", ")))
    }

    /// What level 1..=3 sets, in words (for the table).
    fn describe(self, level: usize) -> String {
        let i = level - 1;
        match self {
            Fault::Ft => format!(
                "F/T noise {} N per sample (default 0.06), bias drift {} N/sqrt(s)",
                [0.3, 1.0, 3.0][i],
                [0.1, 0.3, 1.0][i]
            ),
            Fault::Slip => format!(
                "wheel slip {} % mean, bursts {} /s of {} % (default 2 %, 0.2 /s, 25 %)",
                [5, 10, 20][i],
                [0.5, 1.0, 2.0][i],
                [35, 45, 55][i]
            ),
            Fault::VoDrops => format!("{} % of the floor-camera frames lost", [20, 50, 80][i]),
            Fault::PoorFloor => format!("{} % of the floor tiles texture-poor (5 % contrast)", [25, 50, 75][i]),
            Fault::Click => format!("click error {} px sigma (default 1.5)", [5, 10, 20][i]),
            Fault::Stiff => format!(
                "joint friction x{}, closing spring {} Nm/rad (doors) / {} N/m (drawers)",
                [2, 3, 5][i],
                [1, 3, 6][i],
                [10, 30, 60][i]
            ),
        }
    }

    /// Apply level 1..=3 to a trial's configuration and mechanism.
    fn apply(self, level: usize, cfg: &mut AutonomyConfig, spec: &mut MechanismSpec) {
        let i = level - 1;
        match self {
            Fault::Ft => {
                cfg.trial.sim.ft_force_noise_std_n = [0.3, 1.0, 3.0][i];
                cfg.trial.sim.ft_force_bias_drift_n_per_sqrt_s = [0.1, 0.3, 1.0][i];
            }
            Fault::Slip => {
                let b = &mut cfg.trial.sim.base;
                // Both fractions must stay below 0.6 (OmniBaseParams: their +-50 % spread < 1).
                b.slip_fraction = [0.05, 0.10, 0.20][i];
                b.slip_burst_rate_hz = [0.5, 1.0, 2.0][i];
                b.slip_burst_fraction = [0.35, 0.45, 0.55][i];
            }
            Fault::VoDrops => cfg.trial.vo_frame_drop_probability = [0.2, 0.5, 0.8][i],
            Fault::PoorFloor => cfg.trial.floor_camera.floor.plain_tile_fraction = [0.25, 0.5, 0.75][i],
            Fault::Click => cfg.click_sigma_px = [5.0, 10.0, 20.0][i],
            Fault::Stiff => {
                spec.friction *= [2.0, 3.0, 5.0][i];
                let k = match spec.kind {
                    MechanismKind::Rotary => [1.0, 3.0, 6.0][i],
                    MechanismKind::Prismatic => [10.0, 30.0, 60.0][i],
                };
                spec.spring = (spec.spring.0 + k, spec.limits.0);
            }
        }
    }
}

struct Args {
    out: PathBuf,
    seed: u64,
    jobs: usize,
    targets: Vec<usize>,
    faults: Vec<Fault>,
    levels: Vec<usize>,
    paths: Vec<PathBuf>,
}

const USAGE: &str = "usage: fault_matrix [--out DIR] [--seed N] [--jobs N] [--targets 1,2,3,4] [--faults none|ft,slip,vo_drops,poor_floor,click,stiff] [--levels 1,2,3] [PATH ...]";

fn list<T>(arg: Option<String>, what: &str, parse: impl Fn(&str) -> anyhow::Result<T>) -> anyhow::Result<Vec<T>> {
    let text = arg.with_context(|| format!("{what} needs a comma-separated list"))?;
    text.split(',').map(|s| parse(s.trim()).with_context(|| what.to_string())).collect()
}

fn parse_args() -> anyhow::Result<Option<Args>> {
    let mut a = Args {
        out: PathBuf::from("docs/faults"),
        seed: 1,
        jobs: 2,
        targets: vec![1, 2, 3, 4],
        faults: ALL.to_vec(),
        levels: vec![1, 2, 3],
        paths: Vec::new(),
    };
    let mut args = std::env::args().skip(1);
    while let Some(arg) = args.next() {
        match arg.as_str() {
            "--out" => a.out = PathBuf::from(args.next().context("--out needs a directory")?),
            "--seed" => a.seed = args.next().context("--seed needs a number")?.parse().context("--seed")?,
            "--jobs" => a.jobs = args.next().context("--jobs needs a number")?.parse().context("--jobs")?,
            "--targets" => a.targets = list(args.next(), "--targets", |s| Ok(s.parse::<usize>()?))?,
            "--faults" => {
                let text = args.next();
                a.faults =
                    if text.as_deref() == Some("none") { Vec::new() } else { list(text, "--faults", Fault::parse)? };
            }
            "--levels" => a.levels = list(args.next(), "--levels", |s| Ok(s.parse::<usize>()?))?,
            "-h" | "--help" => {
                println!("{USAGE}");
                return Ok(None);
            }
            other if other.starts_with("--") => anyhow::bail!("unknown option {other}\n{USAGE}"),
            path => a.paths.push(PathBuf::from(path)),
        }
    }
    anyhow::ensure!(a.jobs >= 1, "--jobs must be >= 1");
    anyhow::ensure!(!a.targets.is_empty() && a.targets.iter().all(|t| (1..=4).contains(t)), "--targets: 1 to 4");
    anyhow::ensure!(!a.levels.is_empty() && a.levels.iter().all(|l| (1..=3).contains(l)), "--levels: 1 to 3");
    Ok(Some(a))
}

/// One trial: the fault and level (level 0: none), mechanism index, target.
#[derive(Debug, Clone, Copy)]
struct Job {
    fault: Option<Fault>,
    level: usize,
    mechanism: usize,
    target: usize,
}

impl Job {
    fn label(&self) -> String {
        match self.fault {
            Some(f) => format!("{} L{}", f.name(), self.level),
            None => "none".into(),
        }
    }
}

/// The trials of each (fault, level) row.
type Rows<'a> = BTreeMap<(Option<Fault>, usize), Vec<(&'a Job, &'a AutonomyResult)>>;

/// The threshold margin the issue sets: |F| - F_th <= 10 N.
const PEAK_MARGIN_N: f64 = 10.0;

fn run(specs: &[MechanismSpec], job: &Job, seed: u64) -> anyhow::Result<AutonomyResult> {
    let mut spec = specs[job.mechanism].clone();
    let mut cfg = AutonomyConfig { target_position: job.target, ..AutonomyConfig::default() };
    cfg.trial.sim.seed = seed * 1000 + 10 * job.mechanism as u64 + job.target as u64;
    cfg.trial.base = BaseSetup::moving(OdometrySource::Visual);
    if let Some(f) = job.fault {
        f.apply(job.level, &mut cfg, &mut spec);
    }
    let name = spec.name.clone();
    let mut r = run_autonomous_trial(spec, &cfg)
        .with_context(|| format!("{} {name} target {}", job.label(), job.target))
        .inspect_err(|e| eprintln!("{}: {name} target {}: simulation error: {e:#}", job.label(), job.target))?;
    // Keep the figures, not the traces: hundreds of trials are held until the table is written.
    r.hook_trace = Vec::new();
    if let Some(p) = r.pull.as_mut() {
        p.samples = Vec::new();
        p.track_xy_m = Vec::new();
        p.render_us = Vec::new();
        p.vo_us = Vec::new();
        p.cep_tick_us = Vec::new();
        p.estimate_us = Vec::new();
    }
    eprintln!(
        "{}: {name} target {}: {}{}",
        job.label(),
        job.target,
        if r.success { "success" } else { "FAILED " },
        if r.success { String::new() } else { failure(&r) }
    );
    Ok(r)
}

fn failure(r: &AutonomyResult) -> String {
    match (r.failed, r.pull.as_ref()) {
        (Some(p), _) => format!("{}: {}", p.as_str(), r.message),
        (None, Some(p)) => format!("pull {:?}: {}", p.stop, r.message),
        (None, None) => r.message.clone(),
    }
}

/// Why a failure happened, short: the phase, or the pull's stop.
fn cause(r: &AutonomyResult) -> String {
    match (r.failed, r.pull.as_ref()) {
        (Some(p), _) => p.as_str().to_string(),
        (None, Some(p)) => format!("{:?}", p.stop),
        (None, None) => "?".into(),
    }
}

fn peak_over(r: &AutonomyResult) -> Option<f64> {
    r.pull.as_ref().map(|p| p.peak_force_over_threshold_n).filter(|v| v.is_finite())
}

fn main() -> anyhow::Result<()> {
    let Some(args) = parse_args()? else { return Ok(()) };
    std::fs::create_dir_all(&args.out).with_context(|| format!("creating {}", args.out.display()))?;
    let specs = load_mechanisms(&args.paths)?;
    let mut rows: Vec<(Option<Fault>, usize)> = vec![(None, 0)];
    for &f in &args.faults {
        for &l in &args.levels {
            rows.push((Some(f), l));
        }
    }
    let mut jobs = Vec::new();
    for &(fault, level) in &rows {
        for mechanism in 0..specs.len() {
            for &target in &args.targets {
                jobs.push(Job { fault, level, mechanism, target });
            }
        }
    }
    let started = Instant::now();
    let results = plots::run_parallel(&jobs, args.jobs, |job| run(&specs, job, args.seed));
    let wall_s = started.elapsed().as_secs_f64();

    let mut by: Rows<'_> = BTreeMap::new();
    let mut errors = Vec::new();
    let mut crashed: BTreeMap<(Option<Fault>, usize), Vec<String>> = BTreeMap::new();
    let mut csv = String::from(
        "fault,level,name,target,success,failed_phase,stop,opening,pull_peak_force_n,pull_peak_force_over_threshold_n,hook_peak_force_n,vo_frames_dropped,vo_skipped,base_drift_m,sim_s,wall_s,failure\n",
    );
    for (job, r) in jobs.iter().zip(&results) {
        match r {
            Some((Ok(r), wall)) => {
                let p = r.pull.as_ref();
                csv.push_str(&format!(
                    "{},{},{},{},{},{},{},{:.4},{:.2},{},{:.2},{},{},{},{:.2},{:.2},\"{}\"\n",
                    job.fault.map_or("none", Fault::name),
                    job.level,
                    r.name,
                    job.target,
                    r.success,
                    r.failed.map_or("", |p| p.as_str()),
                    p.map_or(String::new(), |p| format!("{:?}", p.stop)),
                    r.opening_true,
                    p.map_or(0.0, |p| p.peak_force_n),
                    peak_over(r).map_or(String::new(), |v| format!("{v:.2}")),
                    r.hook_peak_force_n,
                    p.map_or(0, |p| p.vo_frames_dropped),
                    p.map_or(0, |p| p.vo_skipped),
                    p.map_or(String::new(), |p| format!("{:.4}", p.odom_drift_m)),
                    r.total_s,
                    wall,
                    if r.success { String::new() } else { failure(r).replace('"', "'") }
                ));
                by.entry((job.fault, job.level)).or_default().push((job, r));
            }
            // A trial the simulation could not go on with (the base tipped, the floor left the
            // camera's view) failed; it is counted and named, and the matrix goes on.
            Some((Err(e), _)) => {
                let e = format!("{e:#}");
                csv.push_str(&format!(
                    "{},{},{},{},false,error,,,,,,,,,,,\"{}\"\n",
                    job.fault.map_or("none", Fault::name),
                    job.level,
                    specs[job.mechanism].name,
                    job.target,
                    e.replace('"', "'")
                ));
                crashed.entry((job.fault, job.level)).or_default().push(e);
            }
            None => {
                errors.push(format!("{} {} target {}: not run", job.label(), specs[job.mechanism].name, job.target))
            }
        }
    }

    let base_ok = by.get(&(None, 0)).map_or(0, |v| v.iter().filter(|(_, r)| r.success).count());
    let mut md = String::from(
        "| fault | level | what | success | vs fault-free | failures (phase or stop) | peak \\|F\\| - F_th | pulls over F_th + 10 N |\n|---|---|---|---|---|---|---|---|\n",
    );
    let mut over_all = Vec::new();
    for &(fault, level) in &rows {
        let v = by.get(&(fault, level)).cloned().unwrap_or_default();
        let errs = crashed.get(&(fault, level)).map_or(0, Vec::len);
        let ok = v.iter().filter(|(_, r)| r.success).count();
        let mut causes: BTreeMap<String, usize> = BTreeMap::new();
        if errs > 0 {
            causes.insert("simulation error".into(), errs);
        }
        for (_, r) in v.iter().filter(|(_, r)| !r.success) {
            *causes.entry(cause(r)).or_default() += 1;
        }
        let causes = if causes.is_empty() {
            "-".to_string()
        } else {
            causes.iter().map(|(c, n)| format!("{n} {c}")).collect::<Vec<_>>().join(", ")
        };
        let peak = v.iter().filter_map(|(_, r)| peak_over(r)).fold(f64::NEG_INFINITY, f64::max);
        let over: Vec<String> = v
            .iter()
            .filter_map(|(j, r)| {
                peak_over(r).filter(|p| *p > PEAK_MARGIN_N).map(|p| format!("{} t{} {p:+.1} N", r.name, j.target))
            })
            .collect();
        over_all.extend(
            over.iter().map(|o| format!("{}: {o}", fault.map_or("none".into(), |f| format!("{} L{level}", f.name())))),
        );
        let delta = ok as i64 - base_ok as i64;
        md.push_str(&format!(
            "| {} | {} | {} | {ok}/{} | {} | {causes} | {} | {} |\n",
            fault.map_or("none", Fault::name),
            if fault.is_some() { level.to_string() } else { "-".into() },
            fault.map_or("the evaluation's own noise".into(), |f| f.describe(level)),
            v.len() + errs,
            if fault.is_some() { format!("{delta:+}") } else { "-".into() },
            if peak.is_finite() { format!("{peak:+.1} N") } else { "-".into() },
            if over.is_empty() { "0".into() } else { format!("{}: {}", over.len(), over.join("; ")) }
        ));
    }
    let trials = jobs.len();
    md.push_str(&format!(
        "\n{} mechanisms x targets {:?}, base moving on visual odometry, seed {}: {trials} trials in {wall_s:.0} s of wall time ({} at once) on {}.\n",
        specs.len(),
        args.targets,
        args.seed,
        args.jobs,
        benchmarks::machine()
    ));
    md.push_str(&format!(
        "Peak force: {} of the pulls passed F_th + {PEAK_MARGIN_N} N{}\n",
        over_all.len(),
        if over_all.is_empty() { ".".to_string() } else { format!(": {}.", over_all.join("; ")) }
    ));
    for ((fault, level), es) in &crashed {
        for e in es {
            md.push_str(&format!(
                "- simulation error ({}): {e}\n",
                fault.map_or("none".into(), |f| format!("{} L{level}", f.name()))
            ));
        }
    }
    for e in &errors {
        md.push_str(&format!("- error: {e}\n"));
    }
    std::fs::write(args.out.join("table.md"), &md)?;
    std::fs::write(args.out.join("trials.csv"), &csv)?;
    println!("{md}\nwrote {}/table.md and trials.csv", args.out.display());
    anyhow::ensure!(errors.is_empty(), "{} trials could not run", errors.len());
    Ok(())
}
