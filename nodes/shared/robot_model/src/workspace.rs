//! The arm's planar Cartesian workspace (paper sec. VIII-A and Fig. 7): at a height z relative to the torso frame l and for a hook orientation, the set of
//! 1 cm grid points (x, y) whose hook pose (position (x, y, z), orientation
//! [`HookOrientation::target_rotation_in_torso`]) has an IK solution within the joint limits.
//! Its boundary (grid cells in the set with a 4-neighbour outside it) is `Bndry` of the base
//! controller (eqs. 9-12); its area (cells x cell area) is maximised over z to choose the torso
//! height relative to the handle.
//!
//! Computation: a flood fill over the grid from a reachable start cell; each cell is solved
//! warm-started from the solution of the neighbour that reached it (up to two neighbours), then
//! with a few seeded random restarts. A grid region not 4-connected to the start cell is not
//! found (documented limitation). IK runs without a time budget, so results do not depend on the
//! machine or on the thread count. Results are cached as JSON keyed by a hash of the URDF text,
//! the parameters and [`ALGORITHM_VERSION`].
//!
//! [`WorkspaceBoundary`] (built once per slice) answers the controllers' 10 Hz questions: the
//! signed distance of a point to the boundary, the nearest boundary point and outward direction,
//! the boundary points near a point (eqs. 10-11) and the workspace mean; its module docs state
//! the 1 cm discretisation error.

use std::collections::{HashMap, HashSet, VecDeque};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

use nalgebra::{Isometry3, Translation3};
use serde::{Deserialize, Serialize};

use crate::error::{KinematicsError, Result};
use crate::hook::HookOrientation;
use crate::ik::{IkBudget, IkConfig, IkMode, IkSolver};
use crate::model::{frames, RobotModel};

mod boundary;
pub use boundary::{BoundaryDistance, BoundaryEdge, WorkspaceBoundary};

/// Bumped whenever the computation changes, so old caches are not reused.
/// 2: the IK locks joints at their limits out of the step (joint clamping).
pub const ALGORITHM_VERSION: u32 = 2;

/// Parameters of a workspace sweep (all lengths in `torso_link`, m).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WorkspaceParams {
    /// Grid resolution (m). Default 0.01 (the paper's 1 cm).
    pub grid_step_m: f64,
    /// Lowest slice height relative to the torso frame (m). Default -0.70.
    pub z_min_m: f64,
    /// Highest slice height (m). Default 0.20.
    pub z_max_m: f64,
    /// Step between slice heights (m). Default 0.02.
    pub z_step_m: f64,
    /// Search box, x (forward) lower bound (m). Default -0.40.
    pub x_min_m: f64,
    /// Search box, x upper bound (m). Default 0.90.
    pub x_max_m: f64,
    /// Search box, y (left) lower bound (m). Default -1.00.
    pub y_min_m: f64,
    /// Search box, y upper bound (m). Default 0.60.
    pub y_max_m: f64,
    /// Random IK restarts per cell after the warm start fails. Default 10.
    pub restarts_per_cell: u32,
    /// Random IK restarts per candidate while looking for a start cell. Default 100.
    pub restarts_per_start_candidate: u32,
    /// IK solver settings (tolerances). Default [`IkConfig::default`].
    pub ik: IkConfig,
    /// Hook orientations to sweep. Default both.
    pub orientations: Vec<HookOrientation>,
}

impl Default for WorkspaceParams {
    fn default() -> Self {
        Self {
            grid_step_m: 0.01,
            z_min_m: -0.70,
            z_max_m: 0.20,
            z_step_m: 0.02,
            x_min_m: -0.40,
            x_max_m: 0.90,
            y_min_m: -1.00,
            y_max_m: 0.60,
            restarts_per_cell: 10,
            restarts_per_start_candidate: 100,
            ik: IkConfig::default(),
            orientations: HookOrientation::ALL.to_vec(),
        }
    }
}

impl WorkspaceParams {
    /// Check the values; says which one is wrong.
    pub fn validate(&self) -> Result<()> {
        let bad = |name: &str, v: f64, reason: &str| {
            Err(KinematicsError::InvalidParameter { name: name.into(), value: v.to_string(), reason: reason.into() })
        };
        for (name, v) in [("grid_step_m", self.grid_step_m), ("z_step_m", self.z_step_m)] {
            if !(v.is_finite() && v > 0.0) {
                return bad(name, v, "must be finite and > 0");
            }
        }
        for (name, lo, hi) in [
            ("z_max_m", self.z_min_m, self.z_max_m),
            ("x_max_m", self.x_min_m, self.x_max_m),
            ("y_max_m", self.y_min_m, self.y_max_m),
        ] {
            if !(lo.is_finite() && hi.is_finite() && lo <= hi) {
                return bad(name, hi, "must be finite and >= its lower bound");
            }
        }
        self.ik.validate()
    }

    /// The slice heights z (m), z_min .. z_max in z_step steps.
    pub fn heights_m(&self) -> Vec<f64> {
        let n = ((self.z_max_m - self.z_min_m) / self.z_step_m + 1e-9).floor() as usize;
        (0..=n).map(|i| round_mm(self.z_min_m + i as f64 * self.z_step_m)).collect()
    }
}

fn round_mm(v: f64) -> f64 {
    (v * 1e4).round() / 1e4
}

/// One slice: the reachable grid cells at one height for one hook orientation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WorkspaceSlice {
    /// Hook orientation.
    pub orientation: HookOrientation,
    /// Height of the slice relative to `torso_link` (m).
    pub z_m: f64,
    /// Grid step (m); cell (i, j) is centred at (i * step, j * step).
    pub grid_step_m: f64,
    /// Reachable cells (i, j), sorted.
    pub cells: Vec<[i32; 2]>,
    /// Reachable cells with a 4-neighbour outside the set, sorted.
    pub boundary: Vec<[i32; 2]>,
    /// Area = cells x step^2 (m^2).
    pub area_m2: f64,
    /// IK calls made for this slice.
    pub ik_calls: u64,
}

impl WorkspaceSlice {
    /// Cell centre (x, y) in `torso_link` (m).
    pub fn cell_center_m(&self, cell: [i32; 2]) -> [f64; 2] {
        [cell[0] as f64 * self.grid_step_m, cell[1] as f64 * self.grid_step_m]
    }

    /// Reachable points (x, y) in `torso_link` (m).
    pub fn points_m(&self) -> Vec<[f64; 2]> {
        self.cells.iter().map(|&c| self.cell_center_m(c)).collect()
    }

    /// Boundary points (x, y) in `torso_link` (m): `Bndry` of paper eqs. 9-12.
    pub fn boundary_points_m(&self) -> Vec<[f64; 2]> {
        self.boundary.iter().map(|&c| self.cell_center_m(c)).collect()
    }

    /// True if the grid cell nearest to (x, y) is in the workspace.
    pub fn contains_m(&self, x_m: f64, y_m: f64) -> bool {
        let c = [(x_m / self.grid_step_m).round() as i32, (y_m / self.grid_step_m).round() as i32];
        self.cells.binary_search(&c).is_ok()
    }
}

/// All slices of one orientation and the height of maximum area.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HeightSweep {
    /// Hook orientation.
    pub orientation: HookOrientation,
    /// Slices, by increasing z.
    pub slices: Vec<WorkspaceSlice>,
    /// Height with the largest area (m, relative to `torso_link`); the lowest such on ties.
    pub best_z_m: f64,
    /// That area (m^2).
    pub best_area_m2: f64,
}

impl HeightSweep {
    /// The slice of maximum area.
    pub fn best_slice(&self) -> Option<&WorkspaceSlice> {
        self.slices.iter().find(|s| s.z_m == self.best_z_m)
    }

    /// The slice nearest to height `z_m`.
    pub fn slice_near(&self, z_m: f64) -> Option<&WorkspaceSlice> {
        self.slices.iter().min_by(|a, b| (a.z_m - z_m).abs().total_cmp(&(b.z_m - z_m).abs()))
    }
}

/// A full workspace computation, as cached.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WorkspaceReport {
    /// [`ALGORITHM_VERSION`] that produced it.
    pub algorithm_version: u32,
    /// Cache key (hex).
    pub key: String,
    /// Parameters used.
    pub params: WorkspaceParams,
    /// One sweep per orientation.
    pub sweeps: Vec<HeightSweep>,
    /// Wall-clock time of the computation (s; informative only).
    pub compute_seconds: f64,
    /// Threads used (informative only).
    pub threads: usize,
}

impl WorkspaceReport {
    /// The sweep of one orientation.
    pub fn sweep(&self, orientation: HookOrientation) -> Option<&HeightSweep> {
        self.sweeps.iter().find(|s| s.orientation == orientation)
    }
}

/// 64-bit FNV-1a hash (stable across runs and platforms).
pub fn fnv1a64(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in bytes {
        h ^= *b as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// Cache key of (URDF text, parameters, algorithm version).
pub fn cache_key(urdf_text: &str, params: &WorkspaceParams) -> Result<String> {
    let p = serde_json::to_string(params)
        .map_err(|e| KinematicsError::Cache { path: PathBuf::new(), message: e.to_string() })?;
    let mut bytes = urdf_text.as_bytes().to_vec();
    bytes.extend_from_slice(p.as_bytes());
    bytes.extend_from_slice(&ALGORITHM_VERSION.to_le_bytes());
    Ok(format!("{:016x}", fnv1a64(&bytes)))
}

/// Cache file for a key in `cache_dir`.
pub fn cache_path(cache_dir: &Path, key: &str) -> PathBuf {
    cache_dir.join(format!("workspace_{key}.json"))
}

/// The grid of one slice: bounds (cell indices), and the IK target and restart seed of a cell.
struct SliceGrid<'a> {
    params: &'a WorkspaceParams,
    orientation: HookOrientation,
    z_m: f64,
    ix: (i32, i32),
    iy: (i32, i32),
}

impl SliceGrid<'_> {
    fn in_box(&self, c: [i32; 2]) -> bool {
        c[0] >= self.ix.0 && c[0] <= self.ix.1 && c[1] >= self.iy.0 && c[1] <= self.iy.1
    }

    fn target(&self, c: [i32; 2]) -> Isometry3<f64> {
        let step = self.params.grid_step_m;
        let t = Translation3::new(c[0] as f64 * step, c[1] as f64 * step, self.z_m);
        Isometry3::from_parts(t, self.orientation.target_rotation_in_torso())
    }

    fn budget(&self, c: [i32; 2], salt: u64, max_restarts: u32) -> IkBudget {
        let key =
            format!("{}:{}:{}:{}:{}", c[0], c[1], (self.z_m * 1e4).round() as i64, self.orientation.as_str(), salt);
        IkBudget { max_restarts, max_duration: None, rng_seed: fnv1a64(key.as_bytes()) }
    }

    /// Start cell candidates on a 5 cm lattice, nearest to a point in front of the shoulder first.
    fn start_candidates(&self) -> Vec<[i32; 2]> {
        let step = self.params.grid_step_m;
        let (sx, sy) = (0.40, -0.22);
        let lattice = ((0.05 / step).round() as i32).max(1);
        let mut candidates: Vec<[i32; 2]> = Vec::new();
        let mut i = self.ix.0;
        while i <= self.ix.1 {
            let mut j = self.iy.0;
            while j <= self.iy.1 {
                candidates.push([i, j]);
                j += lattice;
            }
            i += lattice;
        }
        let d2 = |c: &[i32; 2]| (c[0] as f64 * step - sx).powi(2) + (c[1] as f64 * step - sy).powi(2);
        candidates.sort_by(|a, b| d2(a).total_cmp(&d2(b)));
        candidates.truncate(40);
        candidates
    }
}

/// Compute one slice (see the module docs). `solver` must be the `torso_link` -> `hook_tip`
/// chain (or any chain whose root is the frame the grid is expressed in).
pub fn compute_slice(
    solver: &IkSolver,
    orientation: HookOrientation,
    z_m: f64,
    params: &WorkspaceParams,
) -> WorkspaceSlice {
    let step = params.grid_step_m;
    let grid = SliceGrid {
        params,
        orientation,
        z_m,
        ix: ((params.x_min_m / step).ceil() as i32, (params.x_max_m / step).floor() as i32),
        iy: ((params.y_min_m / step).ceil() as i32, (params.y_max_m / step).floor() as i32),
    };
    let mut ik_calls = 0u64;
    let mid = solver.chain().mid_range();
    let mut solved: HashMap<[i32; 2], Vec<f64>> = HashMap::new();
    let mut queue: VecDeque<([i32; 2], Vec<f64>)> = VecDeque::new();
    for c in grid.start_candidates() {
        ik_calls += 1;
        let budget = grid.budget(c, 0, params.restarts_per_start_candidate);
        if let Ok(sol) = solver.solve(&grid.target(c), &mid, IkMode::Pose, budget) {
            queue.extend(neighbours(c).into_iter().map(|n| (n, sol.q.clone())));
            solved.insert(c, sol.q);
            break;
        }
    }
    ik_calls += flood_fill(solver, &grid, &mut solved, queue);
    let set: HashSet<[i32; 2]> = solved.keys().copied().collect();
    let mut cells: Vec<[i32; 2]> = set.iter().copied().collect();
    cells.sort_unstable();
    let boundary: Vec<[i32; 2]> =
        cells.iter().copied().filter(|&c| neighbours(c).iter().any(|n| !set.contains(n))).collect();
    WorkspaceSlice {
        orientation,
        z_m,
        grid_step_m: step,
        area_m2: cells.len() as f64 * step * step,
        cells,
        boundary,
        ik_calls,
    }
}

/// Grows `solved` from the queued (cell, seed) pairs: each cell solved warm-started from the
/// neighbour that reached it (at most two tries per cell), its own neighbours queued. Returns
/// the IK calls made.
fn flood_fill(
    solver: &IkSolver,
    grid: &SliceGrid<'_>,
    solved: &mut HashMap<[i32; 2], Vec<f64>>,
    mut queue: VecDeque<([i32; 2], Vec<f64>)>,
) -> u64 {
    let mut ik_calls = 0;
    let mut tries: HashMap<[i32; 2], u8> = HashMap::new();
    while let Some((c, seed)) = queue.pop_front() {
        if !grid.in_box(c) || solved.contains_key(&c) {
            continue;
        }
        let t = tries.entry(c).or_insert(0);
        if *t >= 2 {
            continue;
        }
        *t += 1;
        ik_calls += 1;
        let budget = grid.budget(c, *t as u64, grid.params.restarts_per_cell);
        if let Ok(sol) = solver.solve(&grid.target(c), &seed, IkMode::Pose, budget) {
            for n in neighbours(c) {
                if !solved.contains_key(&n) {
                    queue.push_back((n, sol.q.clone()));
                }
            }
            solved.insert(c, sol.q);
        }
    }
    ik_calls
}

fn neighbours(c: [i32; 2]) -> [[i32; 2]; 4] {
    [[c[0] + 1, c[1]], [c[0] - 1, c[1]], [c[0], c[1] + 1], [c[0], c[1] - 1]]
}

/// Compute every slice of `params` on `threads` threads (results do not depend on `threads`).
pub fn compute_workspace(model: &RobotModel, params: &WorkspaceParams, threads: usize) -> Result<WorkspaceReport> {
    params.validate()?;
    let key = cache_key(model.urdf_text(), params)?;
    let solver = IkSolver::new(model.chain(frames::TORSO, frames::HOOK_TIP)?, params.ik)?;
    let heights = params.heights_m();
    let jobs: Vec<(HookOrientation, f64)> =
        params.orientations.iter().flat_map(|&o| heights.iter().map(move |&z| (o, z))).collect();
    let start = std::time::Instant::now();
    let next = AtomicUsize::new(0);
    let results: Mutex<Vec<Option<WorkspaceSlice>>> = Mutex::new(vec![None; jobs.len()]);
    let threads = threads.max(1);
    std::thread::scope(|s| {
        for _ in 0..threads {
            s.spawn(|| loop {
                let i = next.fetch_add(1, Ordering::Relaxed);
                let Some(&(o, z)) = jobs.get(i) else { break };
                let slice = compute_slice(&solver, o, z, params);
                if let Ok(mut r) = results.lock() {
                    r[i] = Some(slice);
                }
            });
        }
    });
    let slices: Vec<WorkspaceSlice> = results
        .into_inner()
        .map_err(|_| KinematicsError::WorkerFailed { what: "a worker thread panicked".into() })?
        .into_iter()
        .flatten()
        .collect();
    if slices.len() != jobs.len() {
        return Err(KinematicsError::WorkerFailed { what: "a worker thread panicked".into() });
    }
    let sweeps = params
        .orientations
        .iter()
        .map(|&o| {
            let s: Vec<WorkspaceSlice> = slices.iter().filter(|x| x.orientation == o).cloned().collect();
            let best = s.iter().fold(None::<&WorkspaceSlice>, |b, x| match b {
                Some(b) if b.area_m2 >= x.area_m2 => Some(b),
                _ => Some(x),
            });
            let (best_z_m, best_area_m2) = best.map(|b| (b.z_m, b.area_m2)).unwrap_or((f64::NAN, 0.0));
            HeightSweep { orientation: o, slices: s, best_z_m, best_area_m2 }
        })
        .collect();
    Ok(WorkspaceReport {
        algorithm_version: ALGORITHM_VERSION,
        key,
        params: params.clone(),
        sweeps,
        compute_seconds: start.elapsed().as_secs_f64(),
        threads,
    })
}

/// Load the cached report for (URDF, params) from `cache_dir`, or compute and store it.
/// Returns the report and whether it came from the cache.
pub fn load_or_compute(
    model: &RobotModel,
    params: &WorkspaceParams,
    cache_dir: &Path,
    threads: usize,
) -> Result<(WorkspaceReport, bool)> {
    let key = cache_key(model.urdf_text(), params)?;
    let path = cache_path(cache_dir, &key);
    if let Ok(text) = std::fs::read_to_string(&path) {
        match serde_json::from_str::<WorkspaceReport>(&text) {
            Ok(r) if r.key == key && r.algorithm_version == ALGORITHM_VERSION && &r.params == params => {
                return Ok((r, true))
            }
            _ => {} // stale or corrupt: recompute and overwrite
        }
    }
    let report = compute_workspace(model, params, threads)?;
    std::fs::create_dir_all(cache_dir)
        .map_err(|source| KinematicsError::Io { path: cache_dir.to_path_buf(), source })?;
    let text = serde_json::to_string(&report)
        .map_err(|e| KinematicsError::Cache { path: path.clone(), message: e.to_string() })?;
    std::fs::write(&path, text).map_err(|source| KinematicsError::Io { path: path.clone(), source })?;
    Ok((report, false))
}
