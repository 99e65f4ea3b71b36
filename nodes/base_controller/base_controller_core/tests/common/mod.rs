//! Synthetic workspaces with exactly known boundaries, and input builders.
#![allow(dead_code)]

use base_controller_core::{BaseInputs, Stamped, WorkspaceBoundary};
use nalgebra::{Isometry2, Isometry3, Point3, Vector2};
use robot_model::workspace::WorkspaceSlice;
use robot_model::HookOrientation;

pub fn slice(cells: Vec<[i32; 2]>, z_m: f64) -> WorkspaceSlice {
    WorkspaceSlice {
        orientation: HookOrientation::Up,
        z_m,
        grid_step_m: 0.01,
        area_m2: cells.len() as f64 * 1e-4,
        cells,
        boundary: Vec::new(),
        ik_calls: 0,
    }
}

/// Cells i in 0..=60, j in -40..=0 on a 1 cm grid: the workspace is the rectangle
/// x in [-0.005, 0.605], y in [-0.405, 0.005] (m, l); its mean is (0.30, -0.20).
pub fn rectangle() -> WorkspaceBoundary {
    rectangle_at(-0.2)
}

pub fn rectangle_at(z_m: f64) -> WorkspaceBoundary {
    let cells = (0..=60).flat_map(|i| (-40..=0).map(move |j| [i, j])).collect();
    WorkspaceBoundary::new(&slice(cells, z_m)).unwrap()
}

/// A strip three cells wide: x in [-0.005, 0.605], y in [-0.015, 0.015]; mean (0.30, 0).
pub fn strip() -> WorkspaceBoundary {
    let cells = (0..=60).flat_map(|i| (-1..=1).map(move |j| [i, j])).collect();
    WorkspaceBoundary::new(&slice(cells, -0.2)).unwrap()
}

/// `base_from_torso` of the robot (identity rotation, 0.70 m + lift up).
pub fn base_from_torso() -> Isometry3<f64> {
    Isometry3::translation(0.0, 0.0, 0.70 + 0.3)
}

/// Fresh inputs at `now_s`: CEP and hook tip in l (z = -0.2), base pose (x, y, yaw) in odom.
pub fn inputs(now_s: f64, cep_xy: [f64; 2], tip_xy: [f64; 2], yaw_rad: f64) -> BaseInputs {
    BaseInputs {
        cep_l_m: Some(Stamped::new(Point3::new(cep_xy[0], cep_xy[1], -0.2), now_s)),
        hook_tip_l_m: Some(Stamped::new(Point3::new(tip_xy[0], tip_xy[1], -0.2), now_s)),
        odom_from_base: Some(Stamped::new(Isometry2::new(Vector2::zeros(), yaw_rad), now_s)),
        base_from_torso: base_from_torso(),
        hook_yaw_l_rad: None,
        door_l: None,
    }
}

pub fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol
}
