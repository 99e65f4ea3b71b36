//! The IK look-up table of eq. (4) ("the first time from a look-up table"): a coarse grid of
//! precomputed joint solutions for one hook orientation at one height of the torso frame,
//! queried by nearest neighbour. Here the first JEP is the measured posture (the arm is already
//! hooked), so the table is the fallback seed when the solve seeded with the previous JEP fails.
//!
//! Built by a flood fill from a known solution (the start posture): each cell is solved in
//! `Pose` mode seeded with the solution of the neighbour that reached it, without random
//! restarts, so every entry lies on the same IK branch as the start posture and the build is
//! deterministic (a few thousand LM iterations, a few ms).

use std::collections::{HashMap, VecDeque};

use nalgebra::{Isometry3, Translation3, UnitQuaternion};
use robot_model::{IkBudget, IkMode, IkSolver};

/// Grid of the table, in the IK chain's root frame (`torso_link`), metres.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SeedGrid {
    /// Cell size (m).
    pub step_m: f64,
    /// x range (m).
    pub x_m: [f64; 2],
    /// y range (m).
    pub y_m: [f64; 2],
    /// Height of the plane (m).
    pub z_m: f64,
}

/// Nearest-neighbour IK seeds on a planar grid (see the module docs).
#[derive(Debug, Clone)]
pub struct SeedTable {
    grid: SeedGrid,
    cells: HashMap<[i32; 2], Vec<f64>>,
}

impl SeedTable {
    /// Flood-fill the grid for hook orientation `rotation` (in the chain's root frame), starting
    /// from the cell nearest to `start_xy_m` seeded with `start_q`.
    pub fn build(
        solver: &IkSolver,
        rotation: &UnitQuaternion<f64>,
        grid: SeedGrid,
        start_xy_m: [f64; 2],
        start_q: &[f64],
    ) -> Self {
        let s = grid.step_m;
        let lo = [(grid.x_m[0] / s).ceil() as i32, (grid.y_m[0] / s).ceil() as i32];
        let hi = [(grid.x_m[1] / s).floor() as i32, (grid.y_m[1] / s).floor() as i32];
        let inside = |c: [i32; 2]| c[0] >= lo[0] && c[0] <= hi[0] && c[1] >= lo[1] && c[1] <= hi[1];
        let target = |c: [i32; 2]| {
            Isometry3::from_parts(Translation3::new(c[0] as f64 * s, c[1] as f64 * s, grid.z_m), *rotation)
        };
        let budget = IkBudget::deterministic(0);
        let start = [
            ((start_xy_m[0] / s).round() as i32).clamp(lo[0], hi[0]),
            ((start_xy_m[1] / s).round() as i32).clamp(lo[1], hi[1]),
        ];
        let mut cells: HashMap<[i32; 2], Vec<f64>> = HashMap::new();
        let mut tried: HashMap<[i32; 2], u8> = HashMap::new();
        let mut queue = VecDeque::from([(start, start_q.to_vec())]);
        while let Some((c, seed)) = queue.pop_front() {
            if !inside(c) || cells.contains_key(&c) {
                continue;
            }
            let t = tried.entry(c).or_insert(0);
            if *t >= 2 {
                continue;
            }
            *t += 1;
            if let Ok(sol) = solver.solve(&target(c), &seed, IkMode::Pose, budget) {
                for n in [[c[0] + 1, c[1]], [c[0] - 1, c[1]], [c[0], c[1] + 1], [c[0], c[1] - 1]] {
                    if !cells.contains_key(&n) {
                        queue.push_back((n, sol.q.clone()));
                    }
                }
                cells.insert(c, sol.q);
            }
        }
        Self { grid, cells }
    }

    /// The grid.
    pub fn grid(&self) -> &SeedGrid {
        &self.grid
    }

    /// Number of solved cells.
    pub fn len(&self) -> usize {
        self.cells.len()
    }

    /// True if no cell was solved.
    pub fn is_empty(&self) -> bool {
        self.cells.is_empty()
    }

    /// The solution of the solved cell nearest to (x, y) (the height is ignored), with that
    /// cell's centre; `None` if the table is empty or the point is not finite.
    pub fn nearest(&self, x_m: f64, y_m: f64) -> Option<([f64; 2], &[f64])> {
        if !(x_m.is_finite() && y_m.is_finite()) {
            return None;
        }
        let s = self.grid.step_m;
        self.cells
            .iter()
            .map(|(c, q)| ([c[0] as f64 * s, c[1] as f64 * s], q))
            .min_by(|a, b| {
                let da = (a.0[0] - x_m).powi(2) + (a.0[1] - y_m).powi(2);
                let db = (b.0[0] - x_m).powi(2) + (b.0[1] - y_m).powi(2);
                da.total_cmp(&db).then(a.0[0].total_cmp(&b.0[0])).then(a.0[1].total_cmp(&b.0[1]))
            })
            .map(|(c, q)| (c, q.as_slice()))
    }
}
