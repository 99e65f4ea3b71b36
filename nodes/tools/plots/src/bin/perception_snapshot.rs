//! `perception_snapshot`: what the click UI's sensors see (paper sec. II-A). The robot stands
//! 0.7 m (`--back`) back from the hooked start of target 2 in front of a mechanism; the front camera renders
//! one frame and the tilting laser sweeps once. Writes `<out>/<mechanism>_front_camera.png` (the
//! image, 2x) and `<out>/<mechanism>_laser_on_camera.png` (the sweep's points projected into the
//! image, coloured by range: the camera-laser registration through the URDF), and prints the
//! point counts, the points near the true handle and the times.
//!
//! Usage: `perception_snapshot [MECHANISM] [--out DIR] [--back M]` (default `right_door_1`,
//! `docs/perception`, 0.7 m; `--back 0` is the hooked start's base with the arm in its default
//! posture).

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use mock_hardware_core::perception::{FloorPattern, FrontCamera, FrontCameraConfig, TiltLaser, TiltLaserConfig};
use mock_hardware_core::{load_mechanism, standing_back_simulation, SimConfig, TargetPosition};
use nalgebra::Point3;
use plots::canvas::{Canvas, BLACK, RED, WHITE};
use robot_model::{frames, RobotModel};

fn run() -> anyhow::Result<()> {
    let mut mechanism = "right_door_1".to_string();
    let mut out = PathBuf::from("docs/perception");
    let mut back_m = 0.7;
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--out" => out = PathBuf::from(args.next().ok_or_else(|| anyhow::anyhow!("--out needs a directory"))?),
            "--back" => {
                let v = args.next().ok_or_else(|| anyhow::anyhow!("--back needs metres"))?;
                back_m = v.parse().map_err(|e| anyhow::anyhow!("--back {v}: {e}"))?;
            }
            "-h" | "--help" => {
                println!("usage: perception_snapshot [MECHANISM] [--out DIR] [--back M]");
                return Ok(());
            }
            m => mechanism = m.to_string(),
        }
    }
    std::fs::create_dir_all(&out)?;
    let model = RobotModel::epc_robot()?;
    let spec = load_mechanism(&mechanism)?;
    let (name, hook) = (spec.name.clone(), spec.hook);
    let (sim, world_from_grasp) =
        standing_back_simulation(&model, &SimConfig::default(), spec, hook, &TargetPosition::TARGET_2, back_m)?;
    let grasp = Point3::from(world_from_grasp.translation.vector);

    let t0 = Instant::now();
    let scene = sim.scene(FloorPattern::default());
    let scene_us = t0.elapsed().as_secs_f64() * 1e6;

    let mut camera = FrontCamera::new(FrontCameraConfig::default(), 1)?;
    let world_from_optical = sim.world_from_link(frames::FRONT_CAMERA_OPTICAL)?;
    let t0 = Instant::now();
    let image = camera.render(&scene, &world_from_optical);
    let render_ms = t0.elapsed().as_secs_f64() * 1e3;

    let cfg = TiltLaserConfig::default();
    let (world_from_joint, axis) = sim.world_from_laser_joint()?;
    let world_from_base = sim.world_from_link(frames::BASE)?;
    let t0 = Instant::now();
    let cloud = TiltLaser::new(cfg, 1).sweep(&scene, &world_from_joint, &axis, &world_from_base, sim.config().dt_s)?;
    let sweep_ms = t0.elapsed().as_secs_f64() * 1e3;

    let (w, h) = (image.width as i64, image.height as i64);
    let mut photo = Canvas::new(2 * w as u32, 2 * h as u32);
    let mut overlay = Canvas::new(2 * w as u32, 2 * h as u32);
    for y in 0..h {
        for x in 0..w {
            let i = ((y * w + x) * 3) as usize;
            let c = [image.data[i], image.data[i + 1], image.data[i + 2]];
            photo.fill_rect(2 * x, 2 * y, 2 * x + 1, 2 * y + 1, c);
            let g = ((c[0] as u32 + c[1] as u32 + c[2] as u32) / 6) as u8; // dimmed grey
            overlay.fill_rect(2 * x, 2 * y, 2 * x + 1, 2 * y + 1, [g, g, g]);
        }
    }
    let pinhole = camera.pinhole();
    let optical_from_base = world_from_optical.inverse() * world_from_base;
    let near_handle = cloud.points.iter().filter(|p| (world_from_base * p.cast::<f64>() - grasp).norm() < 0.02).count();
    for p in &cloud.points {
        let q = optical_from_base * p.cast::<f64>();
        if let Some((u, v)) = pinhole.project(&q) {
            let range = q.coords.norm();
            let f = ((range - 0.5) / 2.0).clamp(0.0, 1.0);
            let c = [(255.0 * (1.0 - f)) as u8, (80.0 + 100.0 * f) as u8, (255.0 * f) as u8];
            overlay.set((2.0 * u + 0.5) as i64, (2.0 * v + 0.5) as i64, c);
        }
    }
    if let Some((u, v)) = pinhole.project(&(world_from_optical.inverse() * grasp)) {
        let (x, y) = ((2.0 * u + 0.5) as i64, (2.0 * v + 0.5) as i64);
        for c in [&mut photo, &mut overlay] {
            c.rect(x - 6, y - 6, x + 6, y + 6, RED);
        }
    }
    photo.fill_rect(0, 0, 2 * w - 1, 14, BLACK);
    photo.text(
        4,
        4,
        &format!("{name}: front camera {}x{} (2x), true handle boxed", image.width, image.height),
        1,
        WHITE,
    );
    overlay.fill_rect(0, 0, 2 * w - 1, 14, BLACK);
    overlay.text(
        4,
        4,
        &format!("{} laser points of one sweep, by range 0.5 (red) - 2.5 m (blue)", cloud.points.len()),
        1,
        WHITE,
    );
    let stem = out.join(&mechanism);
    let (a, b) = (
        stem.with_file_name(format!("{mechanism}_front_camera.png")),
        stem.with_file_name(format!("{mechanism}_laser_on_camera.png")),
    );
    photo.save_png(&a)?;
    overlay.save_png(&b)?;
    println!(
        "{name}: scene of {} objects in {scene_us:.0} us; front camera {}x{} in {render_ms:.1} ms; laser sweep of {} scans: {} points ({} dropped) in {sweep_ms:.0} ms, {near_handle} within 2 cm of the true grasp point\nwrote {} and {}",
        scene.len(),
        image.width,
        image.height,
        cloud.scans,
        cloud.points.len(),
        cloud.dropped,
        a.display(),
        b.display()
    );
    Ok(())
}

fn main() -> ExitCode {
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("perception_snapshot: {e:#}");
            ExitCode::FAILURE
        }
    }
}
