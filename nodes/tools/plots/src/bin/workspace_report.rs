//! `workspace_report`: load the URDF, compute (or load from cache) the arm's planar
//! workspace for both hook orientations (paper sec. VIII-A, Fig. 7), write the PNG figure and
//! print a short report with an IK sanity check.
//!
//! Usage: `workspace_report [--urdf PATH] [--out DIR] [--cache-dir DIR] [--threads N]
//!         [--z-step-m M] [--grid-step-m M]`
//! Defaults: `--urdf urdf/epc_robot.urdf` (the embedded copy if that file does not exist),
//! `--out out/`, `--cache-dir <out>/cache`, threads = available cores, z step 0.02 m, grid 0.01 m.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use nalgebra::{Isometry3, Translation3};
use plots::workspace::plot_workspace;
use robot_model::workspace::{cache_path, load_or_compute, WorkspaceParams};
use robot_model::{epc_arm_chain, IkBudget, IkConfig, IkMode, IkSolver, RobotModel};

struct Args {
    urdf: Option<PathBuf>,
    out: PathBuf,
    cache_dir: Option<PathBuf>,
    threads: usize,
    params: WorkspaceParams,
}

fn parse_args() -> Result<Args, String> {
    let mut a = Args {
        urdf: None,
        out: PathBuf::from("out"),
        cache_dir: None,
        threads: std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1),
        params: WorkspaceParams::default(),
    };
    let mut it = std::env::args().skip(1);
    while let Some(flag) = it.next() {
        let mut value = || it.next().ok_or_else(|| format!("{flag} needs a value"));
        let num = |s: String| s.parse::<f64>().map_err(|e| format!("bad number `{s}`: {e}"));
        match flag.as_str() {
            "--urdf" => a.urdf = Some(PathBuf::from(value()?)),
            "--out" => a.out = PathBuf::from(value()?),
            "--cache-dir" => a.cache_dir = Some(PathBuf::from(value()?)),
            "--threads" => a.threads = value()?.parse().map_err(|e| format!("bad --threads: {e}"))?,
            "--z-step-m" => a.params.z_step_m = num(value()?)?,
            "--grid-step-m" => a.params.grid_step_m = num(value()?)?,
            "-h" | "--help" => {
                println!("usage: workspace_report [--urdf PATH] [--out DIR] [--cache-dir DIR] [--threads N] [--z-step-m M] [--grid-step-m M]");
                std::process::exit(0);
            }
            other => return Err(format!("unknown argument `{other}` (try --help)")),
        }
    }
    Ok(a)
}

fn run() -> Result<(), String> {
    let args = parse_args()?;
    let (model, urdf_source) = match &args.urdf {
        Some(p) => (RobotModel::from_urdf_file(p).map_err(|e| e.to_string())?, p.display().to_string()),
        None if std::path::Path::new("urdf/epc_robot.urdf").exists() => (
            RobotModel::from_urdf_file("urdf/epc_robot.urdf").map_err(|e| e.to_string())?,
            "urdf/epc_robot.urdf".to_string(),
        ),
        None => (RobotModel::epc_robot().map_err(|e| e.to_string())?, "embedded urdf/epc_robot.urdf".to_string()),
    };
    let cache_dir = args.cache_dir.clone().unwrap_or_else(|| args.out.join("cache"));
    std::fs::create_dir_all(&args.out).map_err(|e| format!("cannot create {}: {e}", args.out.display()))?;
    println!("EPC workspace report (Jain & Kemp ICRA 2010, sec. VIII-A / Fig. 7)");
    println!("URDF: {urdf_source} ({} links, {} joints)", model.links.len(), model.joints.len());
    let t0 = Instant::now();
    let (report, cached) =
        load_or_compute(&model, &args.params, &cache_dir, args.threads).map_err(|e| e.to_string())?;
    let cache_file = cache_path(&cache_dir, &report.key);
    if cached {
        println!("workspace: loaded from cache {} in {:.2} s", cache_file.display(), t0.elapsed().as_secs_f64());
    } else {
        println!(
            "workspace: computed in {:.1} s on {} threads, cached to {}",
            report.compute_seconds,
            report.threads,
            cache_file.display()
        );
    }
    let p = &report.params;
    println!(
        "grid {} m, heights {:+.2} .. {:+.2} m step {} m relative to torso_link",
        p.grid_step_m, p.z_min_m, p.z_max_m, p.z_step_m
    );
    println!("(paper Fig. 7: maxima at -0.30 m and -0.18 m for its two hook orientations)");
    println!("| hook | best z (m) | area (m^2) | cells | boundary points | IK calls |");
    println!("|------|------------|------------|-------|-----------------|----------|");
    for s in &report.sweeps {
        if let Some(b) = s.best_slice() {
            let calls: u64 = s.slices.iter().map(|x| x.ik_calls).sum();
            println!(
                "| {:<4} | {:>+10.2} | {:>10.4} | {:>5} | {:>15} | {:>8} |",
                s.orientation.as_str(),
                s.best_z_m,
                s.best_area_m2,
                b.cells.len(),
                b.boundary.len(),
                calls
            );
        }
    }
    let png = args.out.join("workspace_fig7.png");
    plot_workspace(&report, &png).map_err(|e| e.to_string())?;
    println!("figure: {}", png.display());

    // IK sanity check: a hook pose in the middle of each best slice, from the mid-range seed.
    let chain = epc_arm_chain(&model).map_err(|e| e.to_string())?;
    let solver = IkSolver::new(chain, IkConfig::default()).map_err(|e| e.to_string())?;
    let seed = solver.chain().mid_range();
    for s in &report.sweeps {
        let Some(b) = s.best_slice() else { continue };
        let pts = b.points_m();
        if pts.is_empty() {
            println!("IK check {}: empty workspace", s.orientation);
            continue;
        }
        let n = pts.len() as f64;
        let (cx, cy) = pts.iter().fold((0.0, 0.0), |a, p| (a.0 + p[0] / n, a.1 + p[1] / n));
        let (cx, cy) = if b.contains_m(cx, cy) { (cx, cy) } else { (pts[pts.len() / 2][0], pts[pts.len() / 2][1]) };
        let target =
            Isometry3::from_parts(Translation3::new(cx, cy, s.best_z_m), s.orientation.target_rotation_in_torso());
        let t = Instant::now();
        let r = solver.solve(&target, &seed, IkMode::Pose, IkBudget::default());
        let us = t.elapsed().as_secs_f64() * 1e6;
        match r {
            Ok(sol) => {
                let deg: Vec<String> = sol.q.iter().map(|v| format!("{:.1}", v.to_degrees())).collect();
                println!(
                    "IK check hook {} at ({cx:.2}, {cy:.2}, {:+.2}) m: ok in {us:.0} us, {} restarts, error {:.1e} m / {:.1e} rad, q = [{}] deg",
                    s.orientation,
                    s.best_z_m,
                    sol.restarts,
                    sol.position_error_m,
                    sol.rotation_error_rad,
                    deg.join(", ")
                );
            }
            Err(e) => println!("IK check hook {}: FAILED: {e}", s.orientation),
        }
    }
    Ok(())
}

fn main() -> ExitCode {
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("workspace_report: {e}");
            ExitCode::FAILURE
        }
    }
}
