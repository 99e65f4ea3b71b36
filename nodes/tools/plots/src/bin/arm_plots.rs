//! `arm_plots`: the arm's two figures, from the in-process composition
//! ([`composition::ArmLoop`]: the simulated SEA arm under the 1 kHz joint impedance law of
//! paper sec. IV), drawn with `plots::canvas`:
//! - `arm_step_response.png`: joint angles J0..J4 (deg) against time (s) for two JEP steps
//!   (out and back), with the JEP, the step times and the 0.5 deg settling band
//!   test, and the error to the JEP on a zoomed axis;
//! - `arm_stiffness.png`: the static stiffness test: measured deflection of J0..J4 under a
//!   constant hook-tip force against the prediction tau_ext / Kp (tau_ext = J(q_settled)^T F),
//!   and the deflection's time course after the force is applied.
//!
//! `cargo run -p plots --bin arm_plots -- --out out/`

use std::path::{Path, PathBuf};

use anyhow::Context;
use arm_impedance_core::{DEFAULT_DAMPING_NMS_PER_RAD, NOMINAL_POSTURE_DEG, PAPER_STIFFNESS_NM_PER_RAD};
use composition::ArmLoop;
use mock_hardware_core::SimConfig;
use nalgebra::Vector3;
use plots::canvas::{Axes, Canvas, Rgb, BLACK, PALETTE};
use robot_model::{epc_arm_chain, frames};

/// Shading of the +-0.5 deg band.
const BAND: Rgb = [205, 235, 205];
/// Grey of predicted values and markers.
const MARK: Rgb = [110, 110, 110];
/// The settling band the step-response test uses (deg).
const BAND_DEG: f64 = 0.5;

/// Dashed straight segment in data coordinates (8 px on, 6 px off).
fn dashed(c: &mut Canvas, ax: &Axes, from: (f64, f64), to: (f64, f64), color: Rgb, width_px: i64) {
    let (a, b) = (ax.to_px(from.0, from.1), ax.to_px(to.0, to.1));
    let len = (((b.0 - a.0).pow(2) + (b.1 - a.1).pow(2)) as f64).sqrt().max(1.0);
    let mut s = 0.0;
    while s < len {
        let e = (s + 8.0).min(len);
        let p = |f: f64| {
            (
                (a.0 as f64 + (b.0 - a.0) as f64 * f / len).round() as i64,
                (a.1 as f64 + (b.1 - a.1) as f64 * f / len).round() as i64,
            )
        };
        let (p0, p1) = (p(s), p(e));
        for d in 0..width_px {
            if a.1 == b.1 {
                c.line(p0.0, p0.1 + d, p1.0, p1.1 + d, color);
            } else {
                c.line(p0.0 + d, p0.1, p1.0 + d, p1.1, color);
            }
        }
        s += 14.0;
    }
}

/// Shade the data-space band y in [lo, hi] over x in [x0, x1], clipped to the axes.
fn band(c: &mut Canvas, ax: &Axes, x0: f64, x1: f64, lo: f64, hi: f64, color: Rgb) {
    let cl = |y: f64| y.clamp(ax.y_range.0, ax.y_range.1);
    let (a, b) = (ax.to_px(x0.max(ax.x_range.0), cl(hi)), ax.to_px(x1.min(ax.x_range.1), cl(lo)));
    c.fill_rect(a.0, a.1, b.0, b.1, color);
}

/// A tick step giving about 4-8 ticks over `span`.
fn nice_tick(span: f64) -> f64 {
    plots::canvas::nice_tick(span, 5.0)
}

fn legend(c: &mut Canvas, x: i64, y: i64, items: &[(Rgb, bool, &str)]) {
    let mut cx = x;
    for (color, is_band, label) in items {
        if *is_band {
            c.fill_rect(cx, y - 6, cx + 30, y + 6, *color);
        } else {
            c.fill_rect(cx, y - 1, cx + 30, y + 1, *color);
        }
        c.text(cx + 38, y - 7, label, 2, BLACK);
        cx += 38 + Canvas::text_width(label, 2) + 40;
    }
}

/// One sample of the step response.
struct Sample {
    time_s: f64,
    q_rad: [f64; 7],
    jep_rad: [f64; 7],
}

fn step_response(out: &Path) -> anyhow::Result<()> {
    const STEP_DEG: [f64; 7] = [15.0, 15.0, 15.0, -15.0, 20.0, 10.0, -10.0];
    let steps_s = [0.5, 3.0];
    let end_s = 5.5;
    let mut arm = ArmLoop::with_defaults()?;
    let q0 = arm.ground_truth().position_rad;
    let q1: [f64; 7] = std::array::from_fn(|i| q0[i] + STEP_DEG[i].to_radians());
    arm.set_jep_position(q0)?;
    let mut samples = Vec::new();
    let mut record = |a: &ArmLoop, jep: [f64; 7]| {
        samples.push(Sample { time_s: a.time_s(), q_rad: a.ground_truth().position_rad, jep_rad: jep })
    };
    arm.run_for_with(steps_s[0], |a| record(a, q0))?;
    arm.set_jep_position(q1)?;
    arm.run_for_with(steps_s[1] - steps_s[0], |a| record(a, q1))?;
    arm.set_jep_position(q0)?;
    arm.run_for_with(end_s - steps_s[1], |a| record(a, q0))?;

    // Settling time per joint and step: last time outside the band before the next step.
    let settle_s = |joint: usize, from_s: f64, to_s: f64| {
        samples
            .iter()
            .filter(|s| {
                s.time_s > from_s
                    && s.time_s <= to_s
                    && (s.q_rad[joint] - s.jep_rad[joint]).abs().to_degrees() > BAND_DEG
            })
            .map(|s| s.time_s - from_s)
            .fold(0.0, f64::max)
    };

    let (w, h) = (1500, 1330);
    let mut c = Canvas::new(w, h);
    c.text(30, 18, "JEP step response of the simulated compliant arm (SEA + 1 kHz joint impedance)", 3, BLACK);
    c.text(
        30,
        52,
        &format!(
            "JEP steps at t = {:.1} s and {:.1} s; Kp = 20, 50, 15, 25, 2.5 Nm/rad; Kd = {} Nms/rad",
            steps_s[0],
            steps_s[1],
            DEFAULT_DAMPING_NMS_PER_RAD.map(|v| format!("{v}")).join(", ")
        ),
        2,
        BLACK,
    );
    legend(
        &mut c,
        30,
        88,
        &[
            (PALETTE[0], false, "joint angle (true)"),
            (BLACK, false, "JEP (dashed)"),
            (BAND, true, "JEP +-0.5 deg band"),
            (MARK, false, "JEP step (dashed)"),
        ],
    );
    c.text(110, 118, "Joint angle and JEP", 2, BLACK);
    c.text(850, 118, "Angle - JEP, zoomed to +-2 deg", 2, BLACK);
    let (top, panel_h, gap) = (170, 150, 80);
    for (joint, &color) in PALETTE.iter().enumerate().take(5) {
        let t = top + joint as i64 * (panel_h + gap);
        let b = t + panel_h;
        // Left: angle and JEP.
        let (lo, hi) = samples.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), s| {
            let (q, e) = (s.q_rad[joint].to_degrees(), s.jep_rad[joint].to_degrees());
            (lo.min(q).min(e), hi.max(q).max(e))
        });
        let pad = 0.12 * (hi - lo) + 1.0;
        let ax = Axes { px: (110, t, 720, b), x_range: (0.0, end_s), y_range: (lo - pad, hi + pad) };
        let jep_pts: Vec<(f64, f64)> = samples.iter().map(|s| (s.time_s, s.jep_rad[joint].to_degrees())).collect();
        for seg in jep_pts.chunk_by(|a, b| a.1 == b.1) {
            let (x0, x1, y) = (seg[0].0 - 1e-3, seg[seg.len() - 1].0, seg[0].1);
            band(&mut c, &ax, x0.max(0.0), x1, y - BAND_DEG, y + BAND_DEG, BAND);
        }
        let x_title = if joint == 4 { "time (s)" } else { "" };
        ax.draw_frame(&mut c, 0.5, nice_tick(ax.y_range.1 - ax.y_range.0), x_title, &format!("J{joint} angle (deg)"));
        for &ts in &steps_s {
            dashed(&mut c, &ax, (ts, ax.y_range.0), (ts, ax.y_range.1), MARK, 1);
        }
        let q_pts: Vec<(f64, f64)> = samples.iter().map(|s| (s.time_s, s.q_rad[joint].to_degrees())).collect();
        ax.polyline(&mut c, &q_pts, color, 2, true);
        for seg in jep_pts.chunk_by(|a, b| a.1 == b.1) {
            dashed(&mut c, &ax, (seg[0].0 - 1e-3, seg[0].1), (seg[seg.len() - 1].0, seg[0].1), BLACK, 2);
        }

        // Right: error to the JEP, zoomed, with the band.
        let ax = Axes { px: (850, t, 1460, b), x_range: (0.0, end_s), y_range: (-2.2, 2.2) };
        band(&mut c, &ax, 0.0, end_s, -BAND_DEG, BAND_DEG, BAND);
        ax.draw_frame(&mut c, 0.5, 1.0, x_title, &format!("J{joint} error (deg)"));
        for &ts in &steps_s {
            dashed(&mut c, &ax, (ts, ax.y_range.0), (ts, ax.y_range.1), MARK, 1);
        }
        let e_pts: Vec<(f64, f64)> =
            samples.iter().map(|s| (s.time_s, (s.q_rad[joint] - s.jep_rad[joint]).to_degrees())).collect();
        ax.polyline(&mut c, &e_pts, color, 2, true);
        let s1 = settle_s(joint, steps_s[0], steps_s[1]);
        let s2 = settle_s(joint, steps_s[1], end_s);
        let text = format!("in band {s1:.2} s / {s2:.2} s after step");
        c.text(1460 - Canvas::text_width(&text, 2), t - 20, &text, 2, MARK);
    }
    let path = out.join("arm_step_response.png");
    c.save_png(&path).with_context(|| format!("writing {}", path.display()))?;
    println!("wrote {}", path.display());
    Ok(())
}

fn stiffness(out: &Path) -> anyhow::Result<()> {
    let q_eq: [f64; 7] = NOMINAL_POSTURE_DEG.map(f64::to_radians);
    let force_world_n = Vector3::new(-3.0, 4.0, -6.0);
    let (force_on_s, settle_s, average_s) = (0.5, 3.5, 0.5);
    let cfg = SimConfig { initial_position_rad: q_eq, ..SimConfig::default() };
    let mut arm = ArmLoop::new(cfg, Default::default())?;
    arm.set_jep_position(q_eq)?;
    let mut course: Vec<(f64, [f64; 7])> = Vec::new();
    let mut record = |a: &ArmLoop| course.push((a.time_s(), a.ground_truth().position_rad));
    arm.run_for_with(force_on_s, &mut record)?;
    arm.sim_mut().apply_external_wrench(frames::HOOK_TIP, force_world_n, Vector3::zeros(), 0.0)?;
    arm.run_for_with(settle_s, &mut record)?;
    let n_avg = arm.steps_for(average_s)?;
    arm.run_for_with(average_s, &mut record)?;
    let tail = &course[course.len() - n_avg as usize..];
    let q_settled: [f64; 7] = std::array::from_fn(|i| tail.iter().map(|(_, q)| q[i]).sum::<f64>() / n_avg as f64);
    let chain = epc_arm_chain(arm.sim().model())?;
    // The torso frame (the Jacobian's root) is only translated from the world here.
    let jac = chain.jacobian(&q_settled)?;
    let tau_ext_nm: [f64; 5] = std::array::from_fn(|i| jac.column(i).fixed_rows::<3>(0).dot(&force_world_n));
    let predicted_deg: [f64; 5] = std::array::from_fn(|i| (tau_ext_nm[i] / PAPER_STIFFNESS_NM_PER_RAD[i]).to_degrees());
    let measured_deg: [f64; 5] = std::array::from_fn(|i| (q_settled[i] - q_eq[i]).to_degrees());

    let (w, h) = (1500, 900);
    let mut c = Canvas::new(w, h);
    c.text(30, 18, "Static stiffness of the simulated compliant arm under joint impedance", 3, BLACK);
    c.text(
        30,
        52,
        &format!(
            "Kp = 20, 50, 15, 25, 2.5 Nm/rad; force F = ({:.0}, {:.0}, {:.0}) N (world frame) at the hook tip from t = {force_on_s} s",
            force_world_n.x, force_world_n.y, force_world_n.z
        ),
        2,
        BLACK,
    );
    c.text(30, 76, "JEP = nominal pulling posture; predicted = tau_ext / Kp, tau_ext = J(q settled)^T F; measured = mean of the last 0.5 s", 2, BLACK);

    // Left: grouped bars per joint.
    let lim = predicted_deg.iter().chain(&measured_deg).fold(0.0f64, |m, v| m.max(v.abs())) * 1.25;
    let ax = Axes { px: (110, 150, 690, 640), x_range: (0.5, 5.5), y_range: (-lim, lim) };
    ax.draw_frame(&mut c, 1000.0, nice_tick(2.0 * lim), "", "deflection q - JEP (deg)");
    let (_, y0) = ax.to_px(0.0, 0.0);
    c.line(110, y0, 690, y0, BLACK);
    for i in 0..5 {
        let xc = (i + 1) as f64;
        for (k, (v, color)) in [(predicted_deg[i], MARK), (measured_deg[i], PALETTE[i])].into_iter().enumerate() {
            let x0 = xc - 0.36 + k as f64 * 0.38;
            let (a, b) = (ax.to_px(x0, v), ax.to_px(x0 + 0.34, 0.0));
            c.fill_rect(a.0, a.1, b.0, b.1, color);
            let label = format!("{v:+.2}");
            let ty = if v >= 0.0 { a.1 - 18 } else { a.1 + 6 };
            c.text((a.0 + b.0) / 2 - Canvas::text_width(&label, 1) / 2, ty, &label, 1, BLACK);
        }
        let (x, _) = ax.to_px(xc, 0.0);
        let label = format!("J{i}");
        c.text(x - Canvas::text_width(&label, 2) / 2, 648, &label, 2, BLACK);
    }
    legend(
        &mut c,
        110,
        690,
        &[(MARK, true, "predicted tau_ext/Kp"), (PALETTE[0], true, "measured (colour per joint)")],
    );
    for i in 0..5 {
        let line = format!(
            "J{i}: tau_ext {:+.3} Nm, predicted {:+.3} deg, measured {:+.3} deg, ratio {:.3}",
            tau_ext_nm[i],
            predicted_deg[i],
            measured_deg[i],
            measured_deg[i] / predicted_deg[i]
        );
        c.text(110, 730 + 28 * i as i64, &line, 2, BLACK);
    }

    // Right: time course of the deflection, predicted levels dashed.
    let end_s = force_on_s + settle_s + average_s;
    let ax = Axes { px: (860, 150, 1460, 640), x_range: (0.0, end_s), y_range: (-lim, lim) };
    ax.draw_frame(&mut c, 0.5, nice_tick(2.0 * lim), "time (s)", "deflection q - JEP (deg) after the force is applied");
    dashed(&mut c, &ax, (force_on_s, -lim), (force_on_s, lim), MARK, 1);
    let (fx, fy) = ax.to_px(force_on_s, lim);
    c.text(fx + 6, fy + 6, "force on", 2, MARK);
    band(&mut c, &ax, end_s - average_s, end_s, -lim, -lim + 0.04 * 2.0 * lim, MARK);
    let (ax0, ay0) = ax.to_px(end_s - average_s, -lim + 0.04 * 2.0 * lim);
    c.text(ax0 - Canvas::text_width("averaged", 2) - 6, ay0 - 2, "averaged", 2, MARK);
    for i in 0..5 {
        dashed(&mut c, &ax, (force_on_s, predicted_deg[i]), (end_s, predicted_deg[i]), PALETTE[i], 1);
        let pts: Vec<(f64, f64)> = course.iter().map(|(t, q)| (*t, (q[i] - q_eq[i]).to_degrees())).collect();
        ax.polyline(&mut c, &pts, PALETTE[i], 2, true);
        let (x, y) = ax.to_px(end_s, measured_deg[i]);
        c.text(x + 8, y - 7, &format!("J{i}"), 2, PALETTE[i]);
    }
    c.text(860, 690, "solid: measured; dashed: predicted tau_ext/Kp", 2, BLACK);
    let path = out.join("arm_stiffness.png");
    c.save_png(&path).with_context(|| format!("writing {}", path.display()))?;
    println!("wrote {}", path.display());
    for i in 0..5 {
        println!(
            "J{i}: tau_ext {:+.3} Nm, predicted {:+.3} deg, measured {:+.3} deg",
            tau_ext_nm[i], predicted_deg[i], measured_deg[i]
        );
    }
    Ok(())
}

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let out = match args.as_slice() {
        [] => PathBuf::from("out"),
        [flag, dir] if flag == "--out" => PathBuf::from(dir),
        _ => anyhow::bail!("usage: arm_plots [--out DIR]"),
    };
    std::fs::create_dir_all(&out).with_context(|| format!("creating {}", out.display()))?;
    step_response(&out)?;
    stiffness(&out)
}
