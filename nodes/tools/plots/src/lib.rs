//! `plots`: every figure and table the repository shows, drawn from the in-process runs of
//! [`composition`] and the workspace of [`robot_model`] (no ROS):
//!
//! - [`canvas`]: the PNG canvas with a built-in 5x7 font;
//! - [`workspace`]: the paper's Fig. 7 for our robot (`workspace_report`);
//! - [`trial`]: one picture per pulling trial (`fixed_base_table`);
//! - `arm_plots`: the arm's JEP step response and static stiffness (sec. IV).

pub mod canvas;
pub mod trial;
pub mod workspace;

use std::path::PathBuf;

use anyhow::Context;
use mock_hardware_core::mechanism::{load_directory, MechanismSpec, REPOSITORY_MECHANISM_DIR};

use robot_model::MechanismKind;

/// An estimate's kind as tables and figures name it: `Rotary`, `Prismatic`, `Unknown`.
pub fn estimate_name(kind: Option<MechanismKind>) -> &'static str {
    match kind {
        Some(MechanismKind::Rotary) => "Rotary",
        Some(MechanismKind::Prismatic) => "Prismatic",
        None => "Unknown",
    }
}

/// One row of the paper's Table I (mean and standard deviation over its 4 trials per
/// mechanism): the opening pulled (deg for doors, m for drawers) and the estimated radius (m;
/// doors only).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PaperRow {
    /// The paper's name.
    pub name: &'static str,
    /// Mean, std of the opening pulled (deg or m).
    pub pulled: (f64, f64),
    /// Mean, std of the estimated radius (m), doors only.
    pub radius_m: Option<(f64, f64)>,
}

impl PaperRow {
    /// The opening as the paper prints it: "85.0 deg (11.2)", "0.44 m (0.0)".
    pub fn pulled_text(&self) -> String {
        match self.radius_m {
            Some(_) => format!("{:.1} deg ({:.1})", self.pulled.0, self.pulled.1),
            None => format!("{:.2} m ({:.1})", self.pulled.0, self.pulled.1),
        }
    }

    /// The radius as the paper prints it, "-" for drawers.
    pub fn radius_text(&self) -> String {
        self.radius_m.map_or("-".into(), |(m, s)| format!("{m:.2} m ({s:.2})"))
    }
}

/// The paper's Table I (sec. IX), 37 successes in 40 trials.
pub const PAPER_TABLE_I: [PaperRow; 10] = [
    PaperRow { name: "Right Door 1", pulled: (85.0, 11.2), radius_m: Some((0.37, 0.01)) },
    PaperRow { name: "Right Door 2", pulled: (67.5, 17.9), radius_m: Some((1.77, 1.63)) },
    PaperRow { name: "Right Door 3", pulled: (75.0, 3.5), radius_m: Some((0.58, 0.03)) },
    PaperRow { name: "Right Door 4", pulled: (85.0, 8.7), radius_m: Some((0.40, 0.04)) },
    PaperRow { name: "Left Door 1", pulled: (83.8, 8.2), radius_m: Some((0.33, 0.02)) },
    PaperRow { name: "Left Door 2", pulled: (103.8, 8.2), radius_m: Some((0.47, 0.02)) },
    PaperRow { name: "Left Door 3", pulled: (93.3, 2.4), radius_m: Some((0.33, 0.05)) },
    PaperRow { name: "Drawer 1", pulled: (0.44, 0.0), radius_m: None },
    PaperRow { name: "Drawer 2", pulled: (0.48, 0.0), radius_m: None },
    PaperRow { name: "Drawer 3", pulled: (0.39, 0.0), radius_m: None },
];

/// The paper's row for `paper_name`, if it is one of its ten.
pub fn paper_row(paper_name: &str) -> Option<&'static PaperRow> {
    PAPER_TABLE_I.iter().find(|r| r.name == paper_name)
}

/// The mechanisms of `paths` (files or directories), or of the repository's directory.
pub fn load_mechanisms(paths: &[PathBuf]) -> anyhow::Result<Vec<MechanismSpec>> {
    if paths.is_empty() {
        return Ok(load_directory(REPOSITORY_MECHANISM_DIR)?);
    }
    let mut specs = Vec::new();
    for p in paths {
        if p.is_dir() {
            specs.extend(load_directory(p).with_context(|| format!("mechanisms in {}", p.display()))?);
        } else {
            specs.push(MechanismSpec::from_file(p).with_context(|| format!("mechanism {}", p.display()))?);
        }
    }
    anyhow::ensure!(!specs.is_empty(), "no mechanism in {paths:?}");
    Ok(specs)
}

/// `f` on every job, on `threads` threads taking the next job as they finish (results do not
/// depend on the count), each result with its wall time (s), in the order of `jobs`. `None`:
/// the job was not run (a worker panicked or a lock was poisoned).
pub fn run_parallel<J: Sync, R: Send>(jobs: &[J], threads: usize, f: impl Fn(&J) -> R + Sync) -> Vec<Option<(R, f64)>> {
    let next = std::sync::Mutex::new(0usize);
    let results: std::sync::Mutex<Vec<Option<(R, f64)>>> =
        std::sync::Mutex::new((0..jobs.len()).map(|_| None).collect());
    std::thread::scope(|scope| {
        for _ in 0..threads.max(1).min(jobs.len()) {
            scope.spawn(|| loop {
                let i = {
                    let Ok(mut n) = next.lock() else { return };
                    let i = *n;
                    *n += 1;
                    i
                };
                let Some(job) = jobs.get(i) else { return };
                let t = std::time::Instant::now();
                let r = f(job);
                let wall_s = t.elapsed().as_secs_f64();
                if let Ok(mut all) = results.lock() {
                    all[i] = Some((r, wall_s));
                }
            });
        }
    });
    results.into_inner().unwrap_or_default()
}

/// Why a figure could not be written.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// Creating the output file failed.
    #[error("cannot write {path}: {source}")]
    Io {
        /// The output file.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// The PNG encoder failed.
    #[error("cannot encode PNG {path}: {message}")]
    Png {
        /// The output file.
        path: PathBuf,
        /// The encoder's message.
        message: String,
    },
}

/// Result alias of this crate.
pub type Result<T> = std::result::Result<T, PlotError>;
