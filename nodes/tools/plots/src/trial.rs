//! The picture of one pulling trial, like the paper's figures: left, a top view of the world
//! frame with the hook-tip trajectory, the CEP trajectory, the fitted circle and its centre, the
//! true hinge and, with the moving base, the base's true path and the odometry's; right, the wrist force magnitude over time with the threshold F_th of eqs.
//! (7)(8).

use std::path::Path;

use crate::canvas::{Axes, Canvas, Rgb, BLACK, PALETTE, RED};

use composition::trial::TrialResult;

const TIP: Rgb = PALETTE[0];
const CEP: Rgb = PALETTE[2];
const FIT: Rgb = PALETTE[1];
const BASE: Rgb = PALETTE[3];
const ODOM: Rgb = PALETTE[4];

/// About six ticks over `span`.
fn nice_tick(span: f64) -> f64 {
    crate::canvas::nice_tick(span, 6.0)
}

/// Write the trial's PNG.
pub fn plot_trial(r: &TrialResult, path: &Path) -> anyhow::Result<()> {
    let mut c = Canvas::new(1500, 760);
    let (open, unit) = r.opening_display();
    let title = format!(
        "{} (HOOK {}): OPENED {open:.2} {unit}, STOP {}, {}",
        if r.paper_name.is_empty() { &r.name } else { &r.paper_name },
        r.hook,
        r.stop.map_or_else(|| "TIME LIMIT".to_string(), |s| format!("{s:?}")),
        if r.base_moving { format!("MOVING BASE ({:.2} M)", r.base_distance_m) } else { "FIXED BASE".into() }
    );
    c.text(20, 14, &title.to_uppercase(), 2, BLACK);

    // Top view, equal scale: x (into the mechanism) horizontal, y (left) vertical.
    let mut pts: Vec<(f64, f64)> =
        r.samples.iter().flat_map(|s| [(s.hook_tip_m.x, s.hook_tip_m.y), (s.cep_m.x, s.cep_m.y)]).collect();
    if let Some(h) = r.hinge_true_m {
        pts.push((h.x, h.y));
    }
    if r.base_moving {
        pts.extend(r.samples.iter().map(|s| (s.base_true[0], s.base_true[1])));
    }
    if let Some(cc) = r.center_estimated_m {
        if (cc.x.abs() + cc.y.abs()) < 5.0 {
            pts.push((cc.x, cc.y));
        }
    }
    let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for (x, y) in &pts {
        x0 = x0.min(*x);
        x1 = x1.max(*x);
        y0 = y0.min(*y);
        y1 = y1.max(*y);
    }
    if pts.is_empty() {
        (x0, x1, y0, y1) = (0.0, 1.0, 0.0, 1.0);
    }
    let span = (x1 - x0).max(y1 - y0).max(0.2) * 1.15;
    let (cx, cy) = ((x0 + x1) / 2.0, (y0 + y1) / 2.0);
    let ax = Axes {
        px: (110, 90, 690, 670),
        x_range: (cx - span / 2.0, cx + span / 2.0),
        y_range: (cy - span / 2.0, cy + span / 2.0),
    };
    let tick = nice_tick(span);
    ax.draw_frame(&mut c, tick, tick, "X (M, WORLD: INTO THE MECHANISM)", "Y (M, WORLD: LEFT)");
    if let (Some(cc), true) = (r.center_estimated_m, r.radius_estimated_m > 0.0) {
        let circle: Vec<(f64, f64)> = (0..=360)
            .map(|k| {
                let a = (k as f64).to_radians();
                (cc.x + r.radius_estimated_m * a.cos(), cc.y + r.radius_estimated_m * a.sin())
            })
            .filter(|(x, y)| (x - cx).abs() < span / 2.0 && (y - cy).abs() < span / 2.0)
            .collect();
        for p in circle {
            let (x, y) = ax.to_px(p.0, p.1);
            c.disc(x, y, 1, FIT);
        }
        if (cc.x - cx).abs() < span / 2.0 && (cc.y - cy).abs() < span / 2.0 {
            let (x, y) = ax.to_px(cc.x, cc.y);
            c.disc(x, y, 6, FIT);
        }
    }
    if let Some(h) = r.hinge_true_m {
        let (x, y) = ax.to_px(h.x, h.y);
        c.disc(x, y, 5, RED);
    }
    let tip: Vec<(f64, f64)> = r.samples.iter().map(|s| (s.hook_tip_m.x, s.hook_tip_m.y)).collect();
    let cep: Vec<(f64, f64)> = r.samples.iter().map(|s| (s.cep_m.x, s.cep_m.y)).collect();
    ax.polyline(&mut c, &cep, CEP, 2, false);
    ax.polyline(&mut c, &tip, TIP, 2, false);
    let mut legend = vec![(TIP, "HOOK TIP"), (CEP, "CEP"), (FIT, "FITTED CIRCLE, CENTRE"), (RED, "TRUE HINGE")];
    if r.base_moving {
        let base: Vec<(f64, f64)> = r.samples.iter().map(|s| (s.base_true[0], s.base_true[1])).collect();
        let odom: Vec<(f64, f64)> = r.samples.iter().map(|s| (s.base_odom[0], s.base_odom[1])).collect();
        ax.polyline(&mut c, &odom, ODOM, 1, false);
        ax.polyline(&mut c, &base, BASE, 2, false);
        legend.extend([(BASE, "BASE (TRUTH)"), (ODOM, "BASE (ODOMETRY)")]);
    }
    for (i, (col, label)) in legend.iter().enumerate() {
        let y = 100 + 24 * i as i64;
        c.fill_rect(130, y, 150, y + 12, *col);
        c.text(158, y - 1, label, 2, BLACK);
    }
    let radius = if r.radius_estimated_m > 0.0 {
        format!("EST. RADIUS {:.3} M, TRUE {:.3} M", r.radius_estimated_m, r.radius_true_m)
    } else {
        format!("ESTIMATE: {}", crate::estimate_name(r.estimated_kind)).to_uppercase()
    };
    c.text(110, 736, &radius, 2, BLACK);

    // Force over time.
    let end = r.samples.last().map_or(1.0, |s| s.t_s).max(1.0);
    let fmax = r.samples.iter().map(|s| s.force_n.max(s.force_threshold_n)).fold(10.0, f64::max) * 1.05;
    let fx = Axes { px: (850, 90, 1460, 670), x_range: (0.0, end), y_range: (0.0, fmax) };
    fx.draw_frame(&mut c, nice_tick(end), nice_tick(fmax), "TIME (S)", "WRIST FORCE (N)");
    let f: Vec<(f64, f64)> = r.samples.iter().map(|s| (s.t_s, s.force_n)).collect();
    let th: Vec<(f64, f64)> = r.samples.iter().map(|s| (s.t_s, s.force_threshold_n)).collect();
    fx.polyline(&mut c, &th, RED, 2, false);
    fx.polyline(&mut c, &f, TIP, 2, false);
    for (i, (col, label)) in [(TIP, "|F|"), (RED, "F_TH, EQ. (7)(8)")].iter().enumerate() {
        let y = 100 + 24 * i as i64;
        c.fill_rect(1180, y, 1200, y + 12, *col);
        c.text(1208, y - 1, label, 2, BLACK);
    }
    c.save_png(path)?;
    Ok(())
}
