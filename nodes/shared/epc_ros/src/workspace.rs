//! The arm's planar workspace map (paper sec. VIII-A, Fig. 7) as the nodes load it: from the
//! cache in a directory shared by the nodes and `workspace_report`, or computed once and cached
//! there. The base controller (eqs. 9-12) and the CEP controller (eq. 13) load the same sweep, so
//! they agree on the boundary.

use std::path::PathBuf;
use std::time::Instant;

use robot_model::workspace::{compute_workspace, load_or_compute, WorkspaceParams, WorkspaceReport};
use robot_model::{KinematicsError, RobotModel};

/// The default cache directory: `$XDG_CACHE_HOME/epc`, else `$HOME/.cache/epc`, else the
/// system temporary directory's `epc`.
pub fn default_cache_dir() -> PathBuf {
    let env = |k: &str| std::env::var_os(k).filter(|v| !v.is_empty()).map(PathBuf::from);
    env("XDG_CACHE_HOME")
        .map(|d| d.join("epc"))
        .or_else(|| env("HOME").map(|h| h.join(".cache").join("epc")))
        .unwrap_or_else(|| std::env::temp_dir().join("epc"))
}

/// The sweep `params` from the cache in `cache_dir` (empty = [`default_cache_dir`]) or computed
/// on `threads` threads and cached (a cache that cannot be written is reported and the computed
/// sweep is used), with a line saying what happened.
pub fn load_workspace_report(
    model: &RobotModel,
    params: &WorkspaceParams,
    cache_dir: &str,
    threads: usize,
) -> anyhow::Result<(WorkspaceReport, String)> {
    let dir = if cache_dir.is_empty() { default_cache_dir() } else { PathBuf::from(cache_dir) };
    let t0 = Instant::now();
    let (report, how) = match load_or_compute(model, params, &dir, threads) {
        Ok((r, true)) => (r, format!("loaded from the cache in {}", dir.display())),
        Ok((r, false)) => {
            let how =
                format!("computed in {:.1} s on {} threads, cached in {}", r.compute_seconds, r.threads, dir.display());
            (r, how)
        }
        Err(KinematicsError::Io { path, source }) => {
            let r = compute_workspace(model, params, threads)?;
            let how = format!("computed in {:.1} s (cannot cache in {}: {source})", r.compute_seconds, path.display());
            (r, how)
        }
        Err(e) => return Err(e.into()),
    };
    let line = format!(
        "workspace z {:+.2} .. {:+.2} m {how}; {:.2} s",
        params.z_min_m,
        params.z_max_m,
        t0.elapsed().as_secs_f64()
    );
    Ok((report, line))
}
