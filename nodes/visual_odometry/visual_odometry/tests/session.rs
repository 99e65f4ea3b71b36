//! The node's odometry state without DDS: refusal before camera_info, a refused image counted
//! with the pose held, a rebuild without a jump, reset to a pose, the covariance in `odom`.

use msg_conversions::{ImageView, PinholeIntrinsics};
use nalgebra::{Isometry2, Isometry3, Vector2};
use visual_odometry::session::rotate_covariance;
use visual_odometry::{Outcome, Session};
use visual_odometry_core::VoConfig;

const W: usize = 160;
const H: usize = 120;

/// A 600 x 400 random texture of 2 x 2 px blocks (a xorshift, seeded).
fn texture() -> Vec<u8> {
    let (tw, th) = (600, 400);
    let mut s = 0x2545_F491_4F6C_DD1Du64;
    let blocks: Vec<u8> = (0..(tw / 2) * (th / 2))
        .map(|_| {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            40 + (s % 180) as u8
        })
        .collect();
    (0..th).flat_map(|y| (0..tw).map(move |x| (y, x))).map(|(y, x)| blocks[(y / 2) * (tw / 2) + x / 2]).collect()
}

fn crop(t: &[u8], x0: usize, y0: usize) -> Vec<u8> {
    (0..H).flat_map(|r| t[(y0 + r) * 600 + x0..(y0 + r) * 600 + x0 + W].iter().copied()).collect()
}

fn intrinsics(cx: f64) -> PinholeIntrinsics {
    PinholeIntrinsics { width_px: 160, height_px: 120, fx_px: 120.0, fy_px: 120.0, cx_px: cx, cy_px: 59.5 }
}

/// The floor camera's mount, from the URDF.
fn base_from_camera() -> Isometry3<f64> {
    let model = robot_model::RobotModel::epc_robot().unwrap();
    model.chain(robot_model::frames::BASE, robot_model::frames::FLOOR_CAMERA_OPTICAL).unwrap().fk(&[]).unwrap()
}

fn view(data: &[u8]) -> ImageView<'_> {
    ImageView { width: W as u32, height: H as u32, encoding: "mono8", step: W as u32, data }
}

fn session(initial: Isometry2<f64>) -> Session {
    Session::new(VoConfig::default(), base_from_camera(), initial).unwrap()
}

/// Feeds `n` crops each moved `dx` px right, from x0; returns the last x0 and stamp.
fn drive(s: &mut Session, t: &[u8], mut x0: usize, n: usize, dx: usize, mut stamp: f64) -> (usize, f64) {
    for _ in 0..n {
        x0 += dx;
        stamp += 0.05;
        let img = crop(t, x0, 100);
        let r = s.on_image(&view(&img), stamp);
        assert!(matches!(r.outcome, Outcome::Tracked | Outcome::Initialised), "{r:?}");
    }
    (x0, stamp)
}

#[test]
fn images_before_camera_info_are_refused_at_the_initial_pose() {
    let mut s = session(Isometry2::new(Vector2::new(0.5, 0.0), 0.0));
    let t = texture();
    let img = crop(&t, 100, 100);
    let r = s.on_image(&view(&img), 1.0);
    assert_eq!(r.outcome, Outcome::Refused);
    assert_eq!(r.reason, "no camera_info yet");
    assert_eq!(r.odom_from_base.translation.vector, Vector2::new(0.5, 0.0));
    assert!(r.covariance[0] > 0.0, "the initial uncertainty, not zero");
}

#[test]
fn a_refused_image_is_skipped_counted_and_the_pose_held_with_a_wider_covariance() {
    let mut s = session(Isometry2::identity());
    s.set_intrinsics(intrinsics(79.5)).unwrap();
    let t = texture();
    let (_, stamp) = drive(&mut s, &t, 100, 10, 2, 1.0);
    let before = s.on_image(&view(&crop(&t, 120, 100)), stamp + 0.05);
    let rgb = vec![0u8; W * H * 3];
    let bad = ImageView { encoding: "rgb8", step: (W * 3) as u32, ..view(&rgb) };
    let r = s.on_image(&bad, stamp + 0.1);
    assert_eq!(r.outcome, Outcome::Skipped);
    assert!(r.reason.starts_with("wrong encoding `rgb8`"), "{}", r.reason);
    assert_eq!(r.skipped.wrong_encoding, 1);
    assert_eq!(r.odom_from_base, before.odom_from_base);
    assert!(r.covariance[0] > before.covariance[0]);
    assert_eq!(r.twist_in_base.vx_m_per_s, 0.0);
}

#[test]
fn a_camera_info_change_rebuilds_at_the_current_pose_without_a_jump() {
    let mut s = session(Isometry2::identity());
    assert!(s.set_intrinsics(intrinsics(79.5)).unwrap());
    assert!(!s.set_intrinsics(intrinsics(79.5)).unwrap(), "the same intrinsics change nothing");
    let t = texture();
    let (x0, stamp) = drive(&mut s, &t, 100, 20, 2, 1.0);
    let here = s.pose();
    let moved = here.translation.vector.norm();
    assert!((moved - 0.040).abs() < 0.004, "20 x 2 px at 1 mm/px: {moved}");
    assert!(here.translation.y < -0.035, "image right is base right (-y): {here:?}");
    let cov_before = s.on_image(&view(&crop(&t, x0, 100)), stamp + 0.05).covariance;
    assert!(s.set_intrinsics(intrinsics(80.0)).unwrap());
    let r = s.on_image(&view(&crop(&t, x0, 100)), stamp + 0.1);
    assert_eq!(r.outcome, Outcome::Initialised);
    assert!((r.odom_from_base.translation.vector - here.translation.vector).norm() < 1e-3, "no jump");
    assert!(r.covariance[0] >= cov_before[0], "the covariance so far is carried");
    let (_, _) = drive(&mut s, &t, x0, 10, 2, stamp + 0.1);
    let after = s.pose().translation.vector.norm();
    assert!((after - 0.060).abs() < 0.006, "tracking goes on from there: {after}");
}

#[test]
fn reset_returns_to_the_given_pose_with_the_counts_cleared() {
    let mut s = session(Isometry2::identity());
    s.set_intrinsics(intrinsics(79.5)).unwrap();
    let t = texture();
    let (x0, stamp) = drive(&mut s, &t, 100, 10, 2, 1.0);
    let dark = vec![0u8; W * H];
    assert_eq!(s.on_image(&view(&dark), stamp + 0.05).skipped.too_dark, 1);
    let home = Isometry2::new(Vector2::new(1.0, 2.0), 0.5);
    s.reset(home);
    assert_eq!(s.pose(), home);
    let r = s.on_image(&view(&crop(&t, x0, 100)), stamp + 0.1);
    assert_eq!(r.outcome, Outcome::Initialised);
    assert!((r.odom_from_base.translation.vector - home.translation.vector).norm() < 1e-9);
    assert_eq!(r.skipped.total(), 0);
    assert!(r.covariance[0] < 2e-6, "back to the initial 1 mm: {}", r.covariance[0]);
    // Motion after the reset is turned by the initial heading.
    let (_, _) = drive(&mut s, &t, x0, 10, 2, stamp + 0.1);
    let d = home.inverse() * s.pose();
    assert!((d.translation.y + 0.020).abs() < 0.003, "{d:?}");
}

#[test]
fn the_covariance_is_turned_into_odom() {
    let mut c = [0.0; 36];
    c[0] = 4.0;
    c[7] = 1.0;
    c[35] = 0.1;
    let r = rotate_covariance(&c, std::f64::consts::FRAC_PI_2);
    assert!((r[0] - 1.0).abs() < 1e-12 && (r[7] - 4.0).abs() < 1e-12, "x and y swap at 90 deg");
    assert!((r[35] - 0.1).abs() < 1e-12, "yaw is unchanged");
    let mut m = [0.0; 36];
    (m[0], m[7]) = (1.0, 1.0);
    let iso = rotate_covariance(&m, 0.7);
    assert!((iso[0] - 1.0).abs() < 1e-12 && (iso[7] - 1.0).abs() < 1e-12 && iso[1].abs() < 1e-12);
}
