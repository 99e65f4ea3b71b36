//! The figures are real PNG files with the content drawn where it belongs.

use plots::canvas::{Canvas, BLACK, WHITE};
use plots::workspace::plot_workspace;
use robot_model::workspace::{compute_workspace, WorkspaceParams};
use robot_model::{HookOrientation, RobotModel};

fn temp_png(name: &str) -> std::path::PathBuf {
    std::env::temp_dir().join(format!("epc_plots_test_{name}_{}.png", std::process::id()))
}

#[test]
fn a_coarse_workspace_figure_is_a_png_with_ink_on_it() {
    let model = RobotModel::epc_robot().unwrap();
    let params = WorkspaceParams {
        grid_step_m: 0.04,
        z_min_m: -0.30,
        z_max_m: -0.10,
        z_step_m: 0.10,
        orientations: vec![HookOrientation::Up],
        ..WorkspaceParams::default()
    };
    let report = compute_workspace(&model, &params, 2).unwrap();
    let png = temp_png("fig7");
    plot_workspace(&report, &png).unwrap();
    let bytes = std::fs::read(&png).unwrap();
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
    assert!(bytes.len() > 5_000, "{} bytes: an empty figure", bytes.len());
    let _ = std::fs::remove_file(&png);
}

#[test]
fn text_and_lines_land_on_the_pixels_they_name() {
    let mut c = Canvas::new(40, 20);
    assert_eq!(c.pixel(5, 5), Some(WHITE));
    c.line(0, 10, 39, 10, BLACK);
    assert_eq!(c.pixel(20, 10), Some(BLACK));
    c.text(1, 1, "A", 1, BLACK);
    assert!((1..7).any(|x| (1..8).any(|y| c.pixel(x, y) == Some(BLACK))));
    assert_eq!(c.pixel(40, 0), None);
}
