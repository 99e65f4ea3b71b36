//! The click-to-3D path of paper sec. II-A on the simulated sensors, in process: with the robot
//! standing 0.7 m back from each of the ten mechanisms, a click on the true handle's pixel in the
//! rendered front camera image picks, from one sweep of the tilting laser, a point within 2 cm of
//! the true grasp point (the paper's handle estimate), and the plane fitted around it has the
//! mechanism's front normal within 3 deg (the approach aligns the base with it, sec. III). The
//! paper's pick (the cloud point nearest the ray) is measured beside ours (the point on the ray at
//! the median range of the 5 nearest) and printed; ours is asserted.

use click_ui_core::{fit_plane_around, pick, PickMethod, PickParams};
use composition::autonomy::front_camera_intrinsics;
use mock_hardware_core::perception::{FloorPattern, FrontCameraConfig, TiltLaser, TiltLaserConfig};
use mock_hardware_core::{load_mechanism, standing_back_simulation, SimConfig, TargetPosition};
use nalgebra::{Point3, Vector3};
use robot_model::{frames, RobotModel};

use composition::PAPER_MECHANISMS as MECHANISMS;

#[test]
fn a_click_on_the_handle_picks_the_handle_within_2_cm_on_all_ten_mechanisms() {
    let model = RobotModel::epc_robot().unwrap();
    let mut worst = (0.0f64, "");
    let (mut errors, mut paper_errors) = (Vec::new(), Vec::new());
    for (i, name) in MECHANISMS.iter().enumerate() {
        let spec = load_mechanism(name).unwrap();
        let hook = spec.hook;
        let cfg = SimConfig { seed: 100 + i as u64, ..SimConfig::default() };
        let (sim, world_from_grasp) =
            standing_back_simulation(&model, &cfg, spec, hook, &TargetPosition::TARGET_2, 0.7).unwrap();
        let scene = sim.scene(FloorPattern::default());
        // One sweep of the laser with its noise and dropouts.
        let lcfg = TiltLaserConfig::default();
        let (world_from_joint, axis) = sim.world_from_laser_joint().unwrap();
        let world_from_base = sim.world_from_link(frames::BASE).unwrap();
        let cloud =
            TiltLaser::new(lcfg, cfg.seed).sweep(&scene, &world_from_joint, &axis, &world_from_base, cfg.dt_s).unwrap();
        // The camera, and the click: the pixel nearest the true grasp point's projection.
        let k = front_camera_intrinsics(&FrontCameraConfig::default());
        let world_from_optical = sim.world_from_link(frames::FRONT_CAMERA_OPTICAL).unwrap();
        let grasp_world = Point3::from(world_from_grasp.translation.vector);
        let (u, v) = k.project(&(world_from_optical.inverse() * grasp_world)).expect("handle in front of the camera");
        let base_from_optical = world_from_base.inverse() * world_from_optical;
        let picked = pick(u.round(), v.round(), &k, &base_from_optical, &cloud.points, &PickParams::default())
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        let paper = PickParams { method: PickMethod::Nearest, ..PickParams::default() };
        let nearest = pick(u.round(), v.round(), &k, &base_from_optical, &cloud.points, &paper)
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        let grasp = world_from_base.inverse() * grasp_world;
        let err = (picked.point - grasp).norm();
        let err_paper = (nearest.point - grasp).norm();
        paper_errors.push(err_paper);
        errors.push(err);
        // The front plane around the handle: its normal is the mechanism's -x (towards the robot).
        let plane = fit_plane_around(&cloud.points, &picked.point, 0.06, 0.20, &Point3::origin())
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        let true_normal = world_from_base.inverse().rotation * (world_from_grasp.rotation * -Vector3::x());
        let angle = plane.normal.angle(&true_normal).to_degrees();
        println!(
            "{name}: click ({u:.1}, {v:.1}) -> {:.1} mm from the grasp point (the paper's nearest point: {:.1} mm; median voter {:.1} mm off the ray, {} voters); plane normal {angle:.2} deg off, rms {:.1} mm over {} points",
            err * 1e3,
            err_paper * 1e3,
            picked.ray_distance_m * 1e3,
            picked.support,
            plane.rms_m * 1e3,
            plane.points
        );
        assert!(err < 0.02, "{name}: picked {:?}, true grasp {grasp:?}: {:.1} mm", picked.point, err * 1e3);
        assert!(angle < 3.0, "{name}: plane normal {angle:.2} deg off");
        if err > worst.0 {
            worst = (err, name);
        }
    }
    let median = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2] * 1e3
    };
    let max = |v: &[f64]| v.iter().cloned().fold(0.0, f64::max) * 1e3;
    println!(
        "ray median (ours): median {:.1} mm, max {:.1} mm ({}); nearest point (the paper): median {:.1} mm, max {:.1} mm",
        median(&mut errors),
        worst.0 * 1e3,
        worst.1,
        median(&mut paper_errors),
        max(&paper_errors)
    );
}
