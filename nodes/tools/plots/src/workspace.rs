//! The paper's Fig. 7 for our robot: the planar workspace of the hook tip at several heights,
//! and its area against the height (sec. VIII-A), from a [`WorkspaceReport`].

use std::path::Path;

use robot_model::workspace::WorkspaceReport;

use crate::canvas::{Axes, Canvas, BLACK, PALETTE, RED};
use crate::Result;

/// Draw a Fig. 7 style figure: one row per orientation; left, the reachable cells at a few
/// heights (the best height and +-0.1 m, +-0.2 m around it) in the x-y plane of the torso frame;
/// right, the area against height with the maximum marked in red. Writes a PNG at `path`.
pub fn plot_workspace(report: &WorkspaceReport, path: &Path) -> Result<()> {
    let row_h = 560i64;
    let w = 1500i64;
    let mut c = Canvas::new(w as u32, (row_h * report.sweeps.len().max(1) as i64 + 40) as u32);
    c.text(
        20,
        12,
        "PLANAR WORKSPACE OF THE HOOK TIP (1 CM GRID, TORSO FRAME) - CF. JAIN AND KEMP 2010 FIG. 7",
        2,
        BLACK,
    );
    let p = &report.params;
    for (r, sweep) in report.sweeps.iter().enumerate() {
        let top = 40 + r as i64 * row_h;
        // Left: slices.
        // Horizontal axis = y, +y (left) drawn to the left as seen from above; vertical = x forward.
        let ax = Axes { px: (110, top + 60, 110 + 560, top + 60 + 400), x_range: (0.5, -1.0), y_range: (-0.2, 1.0) };
        ax.draw_frame(&mut c, 0.2, 0.2, "Y (M, TORSO FRAME, LEFT = +Y)", "X (M, FORWARD)");
        let title = format!("HOOK {}: REACHABLE POINTS AT HEIGHTS Z (M)", sweep.orientation.as_str().to_uppercase());
        c.text(110, top + 8, &title, 2, BLACK);
        let best = sweep.best_z_m;
        let zs = [best - 0.2, best - 0.1, best, best + 0.1, best + 0.2];
        let mut legend_y = top + 60;
        for (k, z) in zs.iter().enumerate() {
            let Some(s) = sweep.slice_near(*z) else { continue };
            if (s.z_m - z).abs() > p.z_step_m {
                continue;
            }
            let col = if s.z_m == best { RED } else { PALETTE[k % PALETTE.len()] };
            // Draw only the boundary for non-best slices, so they stay readable when overlaid.
            let pts = if s.z_m == best { s.points_m() } else { s.boundary_points_m() };
            for pt in pts {
                let (px, py) = ax.to_px(pt[1], pt[0]);
                c.fill_rect(px - 1, py - 1, px, py, col);
            }
            let label = format!("Z={:+.2} A={:.3} M2", s.z_m, s.area_m2);
            c.fill_rect(690, legend_y + 2, 702, legend_y + 12, col);
            c.text(708, legend_y, &label, 2, BLACK);
            legend_y += 22;
        }
        c.text(690, legend_y + 4, "RED: BEST HEIGHT (FILLED)", 2, BLACK);
        c.text(690, legend_y + 26, "OTHERS: BOUNDARY ONLY", 2, BLACK);
        // Shoulder marker.
        let (sx, sy) = ax.to_px(-0.18493, 0.0);
        c.disc(sx, sy, 4, BLACK);
        // Right: area vs height.
        let max_area = sweep.slices.iter().map(|s| s.area_m2).fold(0.0, f64::max).max(0.01);
        let ax2 = Axes {
            px: (1100, top + 60, 1460, top + 60 + 400),
            x_range: (0.0, (max_area * 1.15 * 10.0).ceil() / 10.0),
            y_range: (p.z_min_m, p.z_max_m),
        };
        ax2.draw_frame(&mut c, if max_area > 0.3 { 0.1 } else { 0.05 }, 0.1, "AREA (M2)", "Z (M)");
        let mut prev: Option<(i64, i64)> = None;
        for s in &sweep.slices {
            let q = ax2.to_px(s.area_m2, s.z_m);
            if let Some(pp) = prev {
                c.line(pp.0, pp.1, q.0, q.1, PALETTE[0]);
            }
            c.disc(q.0, q.1, 2, PALETTE[0]);
            prev = Some(q);
        }
        let b = ax2.to_px(sweep.best_area_m2, best);
        c.disc(b.0, b.1, 6, RED);
        c.text(1040, top + 8, &format!("MAX: Z={:+.2} M, AREA {:.3} M2", best, sweep.best_area_m2), 2, RED);
    }
    c.save_png(path)
}
