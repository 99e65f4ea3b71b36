//! The perception sensors on the simulated scene (paper sec. II-A: the handle is clicked in the
//! front camera's image and its 3-D point taken from the tilting laser's cloud): with the robot
//! standing 1 m back from a door, the laser's sweep puts points on the handle bar and the
//! panel, and the camera shows the handle where the true handle projects.

use mock_hardware_core::perception::{FloorPattern, FrontCamera, FrontCameraConfig, TiltLaser, TiltLaserConfig};
use mock_hardware_core::{load_mechanism, standing_back_simulation, SimConfig, Simulation, TargetPosition};
use nalgebra::{Isometry3, Point3};
use robot_model::{frames, HookOrientation, RobotModel};

/// The robot 0.7 m further back than the hooked start of target 2 (the handle ~1.2 m from the
/// base), arm in its default posture; returns the simulation and the true grasp point (world).
fn standing_back(mechanism: &str, hook: HookOrientation) -> (Simulation, Point3<f64>) {
    let model = RobotModel::epc_robot().unwrap();
    let spec = load_mechanism(mechanism).unwrap();
    let (sim, world_from_grasp) =
        standing_back_simulation(&model, &SimConfig::default(), spec, hook, &TargetPosition::TARGET_2, 0.7).unwrap();
    (sim, Point3::from(world_from_grasp.translation.vector))
}

fn sweep(sim: &Simulation, cfg: TiltLaserConfig) -> Vec<Point3<f64>> {
    let scene = sim.scene(FloorPattern::default());
    let (world_from_joint, axis) = sim.world_from_laser_joint().unwrap();
    let world_from_base = sim.world_from_link(frames::BASE).unwrap();
    let cloud = TiltLaser::new(cfg, 11).sweep(&scene, &world_from_joint, &axis, &world_from_base, 0.001).unwrap();
    cloud.points.iter().map(|p| world_from_base * p.cast::<f64>()).collect()
}

#[test]
fn the_laser_sweep_puts_points_on_the_handle_and_the_panel() {
    for (name, hook) in [("right_door_1", HookOrientation::Left), ("drawer_1", HookOrientation::Up)] {
        let (sim, grasp) = standing_back(name, hook);
        let points = sweep(&sim, TiltLaserConfig::default());
        assert!(points.len() > 50_000, "{name}: {} points", points.len());
        // The handle bar (radius 8 mm around the grasp point): points on its front surface.
        let on_bar = points.iter().filter(|p| (*p - grasp).norm() < 0.03).count();
        assert!(on_bar >= 5, "{name}: {on_bar} points within 3 cm of the grasp point");
        // The panel behind it: points 3-15 cm around the handle, a few cm behind the bar.
        let around = points.iter().filter(|p| {
            let d = *p - grasp;
            d.x > 0.0 && d.x < 0.08 && (0.05..0.15).contains(&d.yz().norm())
        });
        assert!(around.count() > 50, "{name}: the panel around the handle");
        // The closed panel hides the cabinet's inside: nothing right behind the handle.
        let behind = points.iter().filter(|p| {
            let d = *p - grasp;
            d.x > 0.08 && d.yz().norm() < 0.04
        });
        assert_eq!(behind.count(), 0, "{name}: points behind the closed panel");
    }
}

#[test]
fn the_front_camera_shows_the_handle_where_it_projects() {
    let (sim, grasp) = standing_back("right_door_1", HookOrientation::Left);
    let scene = sim.scene(FloorPattern::default());
    let mut camera = FrontCamera::new(FrontCameraConfig { noise_std_dn: 0.0, ..Default::default() }, 1).unwrap();
    let world_from_optical: Isometry3<f64> = sim.world_from_link(frames::FRONT_CAMERA_OPTICAL).unwrap();
    let image = camera.render(&scene, &world_from_optical);
    let (u, v) = camera.pinhole().project(&(world_from_optical.inverse() * grasp)).expect("the handle is in front");
    let (w, h) = (image.width as f64, image.height as f64);
    assert!(u > 10.0 && u < w - 10.0 && v > 10.0 && v < h - 10.0, "the handle at ({u:.0}, {v:.0}) is in the image");
    let px = |u: f64, v: f64| {
        let i = (v.round() as usize * image.width as usize + u.round() as usize) * 3;
        [image.data[i] as i32, image.data[i + 1] as i32, image.data[i + 2] as i32]
    };
    // Brushed metal (grey) at the handle, painted wood (red > blue) on the panel beside it.
    let handle = px(u, v);
    assert!((handle[0] - handle[2]).abs() < 15, "handle pixel {handle:?}");
    let panel = px(u + 15.0, v);
    assert!(panel[0] - panel[2] > 30, "panel pixel {panel:?}");
}
