//! Behaviour of the planar workspace (coarse grids so the tests stay fast).

use std::collections::HashSet;

use nalgebra::Point2;
use nalgebra::Vector3;
use robot_model::workspace::{cache_key, compute_slice, load_or_compute, WorkspaceBoundary, WorkspaceParams};
use robot_model::{epc_arm_chain, HookOrientation, IkConfig, IkSolver, RobotModel};

fn coarse_params() -> WorkspaceParams {
    WorkspaceParams {
        grid_step_m: 0.04,
        z_min_m: -0.30,
        z_max_m: -0.10,
        z_step_m: 0.10,
        orientations: vec![HookOrientation::Up],
        ..WorkspaceParams::default()
    }
}

fn temp_dir(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("robot_model_test_{name}_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

#[test]
fn every_workspace_cell_has_a_hook_pose_solution_and_the_boundary_touches_the_outside() {
    let model = RobotModel::epc_robot().unwrap();
    let solver = IkSolver::new(epc_arm_chain(&model).unwrap(), IkConfig::default()).unwrap();
    let params = coarse_params();
    for o in HookOrientation::ALL {
        let slice = compute_slice(&solver, o, -0.2, &params);
        assert!(slice.cells.len() > 50, "{o}: {} cells", slice.cells.len());
        assert!((slice.area_m2 - slice.cells.len() as f64 * 0.04 * 0.04).abs() < 1e-12);
        let set: HashSet<[i32; 2]> = slice.cells.iter().copied().collect();
        let nbrs = |c: [i32; 2]| [[c[0] + 1, c[1]], [c[0] - 1, c[1]], [c[0], c[1] + 1], [c[0], c[1] - 1]];
        for c in &slice.cells {
            let on_boundary = nbrs(*c).iter().any(|n| !set.contains(n));
            assert_eq!(on_boundary, slice.boundary.binary_search(c).is_ok(), "cell {c:?}");
        }
        assert!(!slice.boundary.is_empty() && slice.boundary.len() < slice.cells.len());
        // The hook tip can reach its workspace: check a few cells with an independent solve + FK.
        let rot = o.target_rotation_in_torso();
        for p in slice.points_m().iter().step_by(17) {
            let target = nalgebra::Isometry3::from_parts(nalgebra::Translation3::new(p[0], p[1], -0.2), rot);
            let sol = solver
                .solve(
                    &target,
                    &solver.chain().mid_range(),
                    robot_model::IkMode::Pose,
                    robot_model::IkBudget::deterministic(300),
                )
                .expect("workspace cell solvable");
            let reached = solver.chain().fk(&sol.q).unwrap();
            assert!((reached.translation.vector - Vector3::new(p[0], p[1], -0.2)).norm() < 1e-3);
        }
        // Well beyond the arm's reach (0.69 m from the shoulder) nothing is in the workspace.
        assert!(!slice.contains_m(0.85, -0.2));
        assert!(slice.points_m().iter().all(|p| (p[0].powi(2) + (p[1] + 0.18493).powi(2)).sqrt() < 0.75));
    }
}

#[test]
fn a_slice_above_the_arms_reach_is_empty() {
    let model = RobotModel::epc_robot().unwrap();
    let solver = IkSolver::new(epc_arm_chain(&model).unwrap(), IkConfig::default()).unwrap();
    let params = WorkspaceParams { restarts_per_start_candidate: 5, restarts_per_cell: 2, ..coarse_params() };
    let slice = compute_slice(&solver, HookOrientation::Up, 0.9, &params);
    assert!(slice.cells.is_empty());
    assert_eq!(slice.area_m2, 0.0);
}

#[test]
fn second_workspace_call_loads_the_cache_and_parameters_change_the_key() {
    let model = RobotModel::epc_robot().unwrap();
    let dir = temp_dir("cache");
    let params = coarse_params();
    let (first, cached) = load_or_compute(&model, &params, &dir, 2).unwrap();
    assert!(!cached);
    let (second, cached) = load_or_compute(&model, &params, &dir, 1).unwrap();
    assert!(cached);
    assert_eq!(first.sweeps, second.sweeps);
    let sweep = second.sweep(HookOrientation::Up).unwrap();
    assert_eq!(sweep.slices.len(), 3);
    assert!(sweep.best_area_m2 > 0.0);
    assert_eq!(sweep.best_slice().unwrap().area_m2, sweep.best_area_m2);
    let other = WorkspaceParams { grid_step_m: 0.05, ..params.clone() };
    assert_ne!(cache_key(model.urdf_text(), &params).unwrap(), cache_key(model.urdf_text(), &other).unwrap());
    assert_ne!(
        cache_key(model.urdf_text(), &params).unwrap(),
        cache_key(&format!("{} ", model.urdf_text()), &params).unwrap()
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn workspace_params_reject_unknown_fields_and_bad_values() {
    let mut json = serde_json::to_value(WorkspaceParams::default()).unwrap();
    json["grid_step_cm"] = serde_json::json!(1.0);
    assert!(serde_json::from_value::<WorkspaceParams>(json).is_err());
    let bad = WorkspaceParams { z_step_m: 0.0, ..WorkspaceParams::default() };
    match bad.validate() {
        Err(robot_model::KinematicsError::InvalidParameter { name, .. }) => assert_eq!(name, "z_step_m"),
        other => panic!("{other:?}"),
    }
    assert_eq!(WorkspaceParams::default().heights_m().len(), 46);
}

#[test]
fn boundary_of_a_computed_slice_agrees_with_its_cells_and_boundary_cells() {
    let model = RobotModel::epc_robot().unwrap();
    let solver = IkSolver::new(epc_arm_chain(&model).unwrap(), IkConfig::default()).unwrap();
    let params = coarse_params();
    let slice = compute_slice(&solver, HookOrientation::Up, -0.2, &params);
    let b = WorkspaceBoundary::new(&slice).unwrap();
    let step = slice.grid_step_m;
    // Every reachable cell centre is inside, at least half a step from the boundary; the
    // boundary cells are exactly half a step from it.
    for c in &slice.cells {
        let p = Point2::from(slice.cell_center_m(*c));
        let d = b.distance(&p).unwrap().signed_distance_m;
        let on_boundary = slice.boundary.binary_search(c).is_ok();
        assert!(d >= step / 2.0 - 1e-12, "{c:?}: {d}");
        assert_eq!(on_boundary, (d - step / 2.0).abs() < 1e-12, "{c:?}: {d}");
    }
    // Inside and outside agree with the slice's own test on a grid offset from the cell centres.
    for i in -40..=90 {
        for j in -100..=60 {
            let (x, y) = (i as f64 * 0.01 + 0.003, j as f64 * 0.01 - 0.004);
            let d = b.distance(&Point2::new(x, y)).unwrap();
            assert_eq!(d.is_inside(), slice.contains_m(x, y), "({x}, {y}): {d:?}");
        }
    }
    // Each boundary point is half a step from the centre of a boundary cell.
    for p in b.boundary_points_l_m() {
        let near = slice.boundary.iter().any(|c| {
            let q = Point2::from(slice.cell_center_m(*c));
            ((q - p).norm() - step / 2.0).abs() < 1e-12
        });
        assert!(near, "{p}");
    }
}
