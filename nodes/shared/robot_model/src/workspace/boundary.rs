//! [`WorkspaceBoundary`]: the boundary `Bndry` of one planar workspace slice as the base
//! controller (paper sec. VI, eqs. (9)-(12)) and the CEP controller's coordination (sec. VII,
//! eq. (13)) query it at 10 Hz: signed distance of a point to the boundary, the nearest boundary
//! point and the outward direction there, the boundary points near a point, and the workspace
//! mean. Built once from a [`WorkspaceSlice`]; every query is a scan over the boundary edges
//! (a few hundred for the arm's slices), no allocation.
//!
//! # Geometry
//! Every reachable grid cell (i, j) stands for the square of side `grid_step_m` centred at
//! (i, j) * step in the torso frame l (x forward, y left; the slice's height z is implicit).
//! The workspace is the union of these squares. Its boundary is the set of **boundary edges**:
//! the sides shared by a reachable cell and an unreachable 4-neighbour (holes included).
//! - `signed_distance_m(p)` = + the Euclidean distance from p to the nearest boundary edge when
//!   p lies in the union (the cell nearest to p is reachable), - that distance when it does not
//!   (the released code's sign convention, `segway_motion_calc.py`, `dist_from_boundary`:
//!   "-ve if outside the boundary"). It is exact for the union of squares, continuous, and 0 on
//!   the boundary.
//! - The nearest boundary point is the nearest point of that edge; the outward direction is the
//!   unit vector from p to it when p is inside, from it to p when outside (the direction in
//!   which the signed distance decreases fastest), or the edge's outward normal when p is on it.
//! - The **boundary points** (`Bndry` of eqs. (10)-(11)) are the midpoints of the boundary
//!   edges: points on the workspace boundary, one per boundary edge (1 cm apart along a straight
//!   boundary on the 1 cm grid).
//!
//! # Discretisation error (1 cm grid)
//! A cell is in the workspace when its centre has an IK solution, so the true edge of the
//! reachable set lies somewhere between the centre of a reachable boundary cell and the centre of
//! its unreachable neighbour; the square edge halfway between them is within half a step (5 mm)
//! of it where the boundary runs along a grid axis, and within half a cell diagonal
//! (step * sqrt(2) / 2 = 7.1 mm) elsewhere (the staircase of a slanted boundary). Every distance
//! here carries that error (tested on a disc below); thresholds of a few cm (the 3 cm freeze of
//! eq. (13), the 5 cm activation of eq. (12)) are accurate to it. A region thinner than one cell
//! or joined only at a corner is represented as the squares are, not as the arm's true reach.
//!
//! The outward direction is the exact one of the staircase, not of the smooth edge it
//! approximates: on a disc of 20 cm radius it is up to 30 deg off the true normal 3 cm from the
//! edge, and within a cell of a slanted edge it can point along it (at a step's corner). A caller
//! that needs a direction averaged over the boundary nearby should use the repulsion resultant
//! of eq. (10) over [`WorkspaceBoundary::points_near`] (the base controller does).
//!
//! # Compared with the released code
//! `segway_motion_calc.py` takes `Bndry` as the centres of the reachable cells removed by one
//! 3x3 erosion of the occupancy image, measures the distance to the nearest such centre, and
//! calls a point outside when its nearest reachable cell is no nearer than that boundary centre;
//! that test is unreliable within about a cell of the boundary, which is why its base controller
//! falls back to the workspace mean there. Here the distance is to the cell edges, half a step
//! (5 mm) further out than the released boundary centres along a grid axis, and the sign comes
//! from the cell that contains the point, so it is right everywhere.

use nalgebra::{Point2, Vector2};

use crate::error::{KinematicsError, Result};
use crate::hook::HookOrientation;
use crate::workspace::WorkspaceSlice;

/// One boundary edge: the side shared by a reachable cell and an unreachable 4-neighbour.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BoundaryEdge {
    /// One end of the edge in the torso frame l (m).
    pub start_l_m: Point2<f64>,
    /// The other end (m, l).
    pub end_l_m: Point2<f64>,
    /// Unit normal pointing out of the workspace (towards the unreachable cell), l.
    pub outward_l: Vector2<f64>,
}

impl BoundaryEdge {
    /// The midpoint (m, l): a boundary point of eqs. (10)-(11).
    pub fn midpoint_l_m(&self) -> Point2<f64> {
        nalgebra::center(&self.start_l_m, &self.end_l_m)
    }

    /// The point of the edge nearest to `p_l_m` (m, l).
    pub fn nearest_point_l_m(&self, p_l_m: &Point2<f64>) -> Point2<f64> {
        let d = self.end_l_m - self.start_l_m;
        let len2 = d.norm_squared();
        if len2 <= 0.0 {
            return self.start_l_m;
        }
        let t = ((p_l_m - self.start_l_m).dot(&d) / len2).clamp(0.0, 1.0);
        self.start_l_m + d * t
    }
}

/// The answer to "where is this point relative to the workspace boundary?"
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BoundaryDistance {
    /// Signed distance to the boundary (m): positive inside the workspace, negative outside,
    /// 0 on the boundary.
    pub signed_distance_m: f64,
    /// The nearest point of the boundary (m, l).
    pub nearest_l_m: Point2<f64>,
    /// Unit vector pointing out of the workspace at `nearest_l_m` (l): from the query point
    /// towards the boundary when inside, from the boundary towards the point when outside.
    pub outward_l: Vector2<f64>,
}

impl BoundaryDistance {
    /// True when the query point is inside the workspace (signed distance > 0).
    pub fn is_inside(&self) -> bool {
        self.signed_distance_m > 0.0
    }
}

/// The boundary of one workspace slice, ready for 10 Hz queries (see the module docs).
#[derive(Debug, Clone, PartialEq)]
pub struct WorkspaceBoundary {
    orientation: HookOrientation,
    z_m: f64,
    grid_step_m: f64,
    /// Reachable cells, sorted (binary search for the inside test).
    cells: Vec<[i32; 2]>,
    edges: Vec<BoundaryEdge>,
    points_l_m: Vec<Point2<f64>>,
    mean_l_m: Point2<f64>,
}

const NEIGHBOURS: [[i32; 2]; 4] = [[1, 0], [-1, 0], [0, 1], [0, -1]];

impl WorkspaceBoundary {
    /// Builds the boundary of `slice`. Fails for an empty slice (no boundary to measure from) or
    /// a grid step that is not finite and > 0.
    pub fn new(slice: &WorkspaceSlice) -> Result<Self> {
        let step = slice.grid_step_m;
        if !(step.is_finite() && step > 0.0) {
            return Err(KinematicsError::InvalidParameter {
                name: "grid_step_m".into(),
                value: step.to_string(),
                reason: "must be finite and > 0".into(),
            });
        }
        if slice.cells.is_empty() {
            return Err(KinematicsError::EmptyWorkspace { orientation: slice.orientation, z_m: slice.z_m });
        }
        let mut cells = slice.cells.clone();
        cells.sort_unstable();
        cells.dedup();
        let reachable = |c: [i32; 2]| cells.binary_search(&c).is_ok();
        let half = step / 2.0;
        let mut edges = Vec::new();
        for &c in &cells {
            let centre = Point2::new(c[0] as f64 * step, c[1] as f64 * step);
            for d in NEIGHBOURS {
                if reachable([c[0] + d[0], c[1] + d[1]]) {
                    continue;
                }
                let outward = Vector2::new(d[0] as f64, d[1] as f64);
                let along = Vector2::new(-outward.y, outward.x);
                let mid = centre + outward * half;
                edges.push(BoundaryEdge {
                    start_l_m: mid - along * half,
                    end_l_m: mid + along * half,
                    outward_l: outward,
                });
            }
        }
        let points_l_m = edges.iter().map(BoundaryEdge::midpoint_l_m).collect();
        let n = cells.len() as f64;
        let sum = cells.iter().fold(Vector2::zeros(), |s, c| s + Vector2::new(c[0] as f64, c[1] as f64));
        let mean_l_m = Point2::from(sum * (step / n));
        Ok(Self {
            orientation: slice.orientation,
            z_m: slice.z_m,
            grid_step_m: step,
            cells,
            edges,
            points_l_m,
            mean_l_m,
        })
    }

    /// Builds the boundary of every slice (by increasing z, as in the sweep); empty slices are
    /// skipped.
    pub fn of_slices<'a>(slices: impl IntoIterator<Item = &'a WorkspaceSlice>) -> Vec<Self> {
        slices.into_iter().filter_map(|s| Self::new(s).ok()).collect()
    }

    /// Hook orientation of the slice.
    pub fn orientation(&self) -> HookOrientation {
        self.orientation
    }

    /// Height of the slice relative to `torso_link` (m).
    pub fn z_m(&self) -> f64 {
        self.z_m
    }

    /// Grid step (m).
    pub fn grid_step_m(&self) -> f64 {
        self.grid_step_m
    }

    /// The boundary edges.
    pub fn edges(&self) -> &[BoundaryEdge] {
        &self.edges
    }

    /// The boundary points `Bndry` of eqs. (10)-(11): the boundary edges' midpoints (m, l).
    pub fn boundary_points_l_m(&self) -> &[Point2<f64>] {
        &self.points_l_m
    }

    /// The workspace mean: the centroid of the reachable cells' centres (m, l). The released
    /// code's `all_pts.mean(1)`: where `reposition_robot` puts the handle before a pull, and
    /// where the base controller's degenerate-resultant fallback carries x_close.
    pub fn mean_l_m(&self) -> Point2<f64> {
        self.mean_l_m
    }

    /// True when `p_l_m` lies in the workspace (the cell nearest to it is reachable).
    pub fn contains(&self, p_l_m: &Point2<f64>) -> bool {
        let c = [(p_l_m.x / self.grid_step_m).round(), (p_l_m.y / self.grid_step_m).round()];
        if !(c[0].abs() < i32::MAX as f64 && c[1].abs() < i32::MAX as f64) {
            return false; // non-finite or absurdly far: outside
        }
        self.cells.binary_search(&[c[0] as i32, c[1] as i32]).is_ok()
    }

    /// Signed distance of `p_l_m` to the boundary, the nearest boundary point and the outward
    /// direction there (see the module docs). `None` only when `p_l_m` is not finite.
    pub fn distance(&self, p_l_m: &Point2<f64>) -> Option<BoundaryDistance> {
        if !(p_l_m.x.is_finite() && p_l_m.y.is_finite()) {
            return None;
        }
        let mut best: Option<(f64, Point2<f64>, &BoundaryEdge)> = None;
        for e in &self.edges {
            let q = e.nearest_point_l_m(p_l_m);
            let d2 = (q - p_l_m).norm_squared();
            if best.as_ref().is_none_or(|b| d2 < b.0) {
                best = Some((d2, q, e));
            }
        }
        // A non-empty slice has at least the four edges of one cell.
        let (d2, nearest, edge) = best?;
        let distance = d2.sqrt();
        let inside = self.contains(p_l_m);
        let outward_l = if distance > 1e-12 {
            let to_nearest = (nearest - p_l_m) / distance;
            if inside {
                to_nearest
            } else {
                -to_nearest
            }
        } else {
            edge.outward_l
        };
        let signed_distance_m = if inside { distance } else { -distance };
        Some(BoundaryDistance { signed_distance_m, nearest_l_m: nearest, outward_l })
    }

    /// The boundary points whose distance to `p_l_m` is in (`min_m`, `max_m`) (m, l): the set C of
    /// eq. (11) with `min_m` = 0 (the released code excludes points nearer than 2 mm).
    pub fn points_near<'a>(
        &'a self,
        p_l_m: &'a Point2<f64>,
        min_m: f64,
        max_m: f64,
    ) -> impl Iterator<Item = &'a Point2<f64>> + 'a {
        self.points_l_m.iter().filter(move |q| {
            let d = (*q - p_l_m).norm();
            d > min_m && d < max_m
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn slice_of(cells: Vec<[i32; 2]>, step: f64) -> WorkspaceSlice {
        WorkspaceSlice {
            orientation: HookOrientation::Up,
            z_m: -0.2,
            grid_step_m: step,
            area_m2: cells.len() as f64 * step * step,
            cells,
            boundary: Vec::new(),
            ik_calls: 0,
        }
    }

    /// Cells i in 0..=9, j in 0..=4 on a 1 cm grid: the union spans x in [-0.005, 0.095],
    /// y in [-0.005, 0.045].
    fn rectangle() -> WorkspaceBoundary {
        let cells = (0..=9).flat_map(|i| (0..=4).map(move |j| [i, j])).collect();
        WorkspaceBoundary::new(&slice_of(cells, 0.01)).unwrap()
    }

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() < 1e-12
    }

    #[test]
    fn rectangle_has_one_edge_per_exposed_cell_side_and_its_centroid_as_mean() {
        let b = rectangle();
        assert_eq!(b.edges().len(), 2 * 10 + 2 * 5);
        assert_eq!(b.boundary_points_l_m().len(), 30);
        assert!(close(b.mean_l_m().x, 0.045) && close(b.mean_l_m().y, 0.02));
        // Every boundary point is on the rectangle's outline.
        for p in b.boundary_points_l_m() {
            let on_x = close(p.x, -0.005) || close(p.x, 0.095);
            let on_y = close(p.y, -0.005) || close(p.y, 0.045);
            assert!(on_x || on_y, "{p}");
        }
    }

    #[test]
    fn point_inside_the_rectangle_is_its_distance_to_the_nearest_side_and_points_there() {
        let b = rectangle();
        let d = b.distance(&Point2::new(0.03, 0.02)).unwrap();
        // Sides at distances: left 0.035, right 0.065, bottom 0.025, top 0.025.
        assert!(close(d.signed_distance_m, 0.025), "{d:?}");
        assert!(d.is_inside());
        assert!(close(d.outward_l.norm(), 1.0));
        assert!(close(d.outward_l.x, 0.0) && close(d.outward_l.y.abs(), 1.0));
        assert!(close((d.nearest_l_m - Point2::new(0.03, 0.02)).norm(), 0.025));
        // Near the right side.
        let d = b.distance(&Point2::new(0.08, 0.02)).unwrap();
        assert!(close(d.signed_distance_m, 0.015));
        assert_eq!(d.outward_l, Vector2::new(1.0, 0.0));
        assert!(close(d.nearest_l_m.x, 0.095) && close(d.nearest_l_m.y, 0.02));
    }

    #[test]
    fn point_outside_the_rectangle_has_negative_distance_and_outward_direction_away_from_it() {
        let b = rectangle();
        let d = b.distance(&Point2::new(0.12, 0.02)).unwrap();
        assert!(close(d.signed_distance_m, -0.025), "{d:?}");
        assert!(!d.is_inside());
        assert_eq!(d.outward_l, Vector2::new(1.0, 0.0));
        // Beyond a corner: the distance is to the corner.
        let d = b.distance(&Point2::new(0.105, 0.055)).unwrap();
        assert!(close(d.signed_distance_m, -(0.01f64.hypot(0.01))));
        assert!(close(d.nearest_l_m.x, 0.095) && close(d.nearest_l_m.y, 0.045));
        let s = std::f64::consts::FRAC_1_SQRT_2;
        assert!(close(d.outward_l.x, s) && close(d.outward_l.y, s));
    }

    #[test]
    fn signed_distance_is_continuous_across_the_boundary_and_zero_on_it() {
        let b = rectangle();
        let on = b.distance(&Point2::new(0.095, 0.02)).unwrap();
        assert!(close(on.signed_distance_m, 0.0));
        assert_eq!(on.outward_l, Vector2::new(1.0, 0.0));
        let inside = b.distance(&Point2::new(0.0949, 0.02)).unwrap().signed_distance_m;
        let outside = b.distance(&Point2::new(0.0951, 0.02)).unwrap().signed_distance_m;
        assert!((inside - 1e-4).abs() < 1e-9 && (outside + 1e-4).abs() < 1e-9, "{inside} {outside}");
    }

    #[test]
    fn a_hole_in_the_workspace_is_boundary_too() {
        let cells: Vec<[i32; 2]> =
            (-5..=5).flat_map(|i| (-5..=5).map(move |j| [i, j])).filter(|c| *c != [0, 0]).collect();
        let b = WorkspaceBoundary::new(&slice_of(cells, 0.01)).unwrap();
        let d = b.distance(&Point2::new(0.0, 0.0)).unwrap();
        assert!(close(d.signed_distance_m, -0.005), "{d:?}");
        let d = b.distance(&Point2::new(0.0, 0.02)).unwrap();
        // 1.5 cm from the hole's top edge, 3.5 cm from the outer edge.
        assert!(close(d.signed_distance_m, 0.015));
        assert_eq!(d.outward_l, Vector2::new(0.0, -1.0));
    }

    #[test]
    fn disc_distances_are_within_the_documented_discretisation_error() {
        // Reachable = cell centres within 0.20 m of the origin (the true edge is that circle).
        let step = 0.01;
        let cells: Vec<[i32; 2]> = (-25..=25)
            .flat_map(|i| (-25..=25).map(move |j| [i, j]))
            .filter(|c| ((c[0] * c[0] + c[1] * c[1]) as f64).sqrt() * step <= 0.20 + 1e-12)
            .collect();
        let b = WorkspaceBoundary::new(&slice_of(cells, step)).unwrap();
        let bound = step * std::f64::consts::SQRT_2 / 2.0;
        let mut worst: f64 = 0.0;
        let mut worst_cos: f64 = 1.0;
        for k in 0..72 {
            let a = (k as f64 * 5.0).to_radians();
            for r in [0.05, 0.12, 0.17, 0.19, 0.21, 0.24] {
                let p = Point2::new(r * a.cos(), r * a.sin());
                let d = b.distance(&p).unwrap();
                let err = d.signed_distance_m - (0.20 - r);
                worst = worst.max(err.abs());
                assert!(err.abs() <= bound + 1e-12, "r {r} angle {a}: {d:?}");
                // A few cm from the boundary the outward direction is radial to within the
                // staircase's slope; within a cell of it, it follows the staircase (module docs).
                let radial = Vector2::new(a.cos(), a.sin());
                if (0.20 - r).abs() >= 0.03 {
                    worst_cos = worst_cos.min(d.outward_l.dot(&radial));
                }
            }
        }
        // The bound is not vacuous: along the axes the cell edge is 5 mm beyond the circle.
        assert!(worst >= 0.005 - 1e-12, "{worst}");
        // Measured: 30.3 deg at 3 cm from the circle (the module docs quote it).
        assert!(worst_cos > 35f64.to_radians().cos(), "{} deg", worst_cos.acos().to_degrees());
        assert!(close(b.mean_l_m().x, 0.0) && close(b.mean_l_m().y, 0.0));
    }

    #[test]
    fn points_near_selects_the_boundary_points_in_the_annulus() {
        let b = rectangle();
        let p = Point2::new(0.03, 0.02);
        let near: Vec<_> = b.points_near(&p, 0.002, 0.03).collect();
        // The bottom and top sides' midpoints within 3 cm: x = 0.03 at 2.5 cm, x = 0.02 and 0.04
        // at 2.69 cm; x = 0.01 and 0.05 are at sqrt(0.02^2 + 0.025^2) = 3.2 cm (excluded).
        assert_eq!(near.len(), 6, "{near:?}");
        assert!(near.iter().all(|q| (*q - p).norm() < 0.03));
    }

    #[test]
    fn empty_slice_and_bad_step_are_refused_and_non_finite_points_have_no_distance() {
        let err = WorkspaceBoundary::new(&slice_of(Vec::new(), 0.01)).unwrap_err();
        assert!(matches!(err, KinematicsError::EmptyWorkspace { .. }), "{err}");
        let err = WorkspaceBoundary::new(&slice_of(vec![[0, 0]], f64::NAN)).unwrap_err();
        assert!(matches!(err, KinematicsError::InvalidParameter { .. }), "{err}");
        let b = rectangle();
        assert!(b.distance(&Point2::new(f64::NAN, 0.0)).is_none());
        assert!(!b.contains(&Point2::new(f64::INFINITY, 0.0)));
        let far = b.distance(&Point2::new(1e12, 0.0)).unwrap();
        assert!(far.signed_distance_m < 0.0);
    }
}
