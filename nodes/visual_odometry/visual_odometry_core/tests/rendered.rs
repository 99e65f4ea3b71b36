//! The visual odometry (paper sec. III) on images of the simulated floor camera
//! (`mock_hardware_core::floor_camera`, rendered from the true pose with blur and noise): known
//! motions recovered within stated tolerances by both methods, each kind of bad frame skipped
//! without a pose jump and counted, the covariance growing, gaps, reset.

use mock_hardware_core::floor_camera::{base_from_floor_camera, FloorCamera, FloorCameraConfig, MonoImage};
use nalgebra::{Isometry2, Isometry3, Translation3, UnitQuaternion};
use robot_model::RobotModel;
use visual_odometry_core::{
    CameraIntrinsics, Frame, FrameOutcome, Method, SkipReason, VisualOdometry, VoConfig, VoOutput,
};

struct Rig {
    camera: FloorCamera,
    base_from_camera: Isometry3<f64>,
    vo: VisualOdometry,
    t_s: f64,
    pose: (f64, f64, f64),
}

fn base_pose(x: f64, y: f64, yaw: f64) -> Isometry3<f64> {
    Isometry3::from_parts(Translation3::new(x, y, 0.0), UnitQuaternion::from_euler_angles(0.0, 0.0, yaw))
}

impl Rig {
    fn new(method: Method) -> Self {
        let cfg = FloorCameraConfig::default();
        let info = cfg.camera_info();
        let intrinsics = CameraIntrinsics::from_camera_info(info.width, info.height, &info.k).unwrap();
        let base_from_camera = base_from_floor_camera(&RobotModel::epc_robot().unwrap()).unwrap();
        let vo = VisualOdometry::new(VoConfig::with_method(method), intrinsics, base_from_camera).unwrap();
        // Start somewhere that is not special (away from the origin and the grout lines).
        Self { camera: FloorCamera::new(cfg).unwrap(), base_from_camera, vo, t_s: 0.0, pose: (0.77, -0.41, 0.3) }
    }

    fn render(&mut self, from: (f64, f64, f64), to: (f64, f64, f64)) -> MonoImage {
        let a = base_pose(from.0, from.1, from.2) * self.base_from_camera;
        let b = base_pose(to.0, to.1, to.2) * self.base_from_camera;
        self.camera.render(&a, &b, self.t_s).unwrap()
    }

    /// Moves the true base to `to` over `frames` frames at 20 Hz (straight line, constant yaw
    /// rate), feeding every frame to the VO; returns the last output.
    fn drive(&mut self, to: (f64, f64, f64), frames: usize) -> VoOutput {
        let from = self.pose;
        let mut out = None;
        for k in 1..=frames {
            let s = k as f64 / frames as f64;
            let p = (from.0 + (to.0 - from.0) * s, from.1 + (to.1 - from.1) * s, from.2 + (to.2 - from.2) * s);
            // Blur: the motion over the 4 ms exposure at this speed, centred on the frame's
            // pose (the stamp is the middle of the exposure).
            let e = 0.5 * 0.004 / (0.05 * frames as f64);
            let a = (p.0 - (to.0 - from.0) * e, p.1 - (to.1 - from.1) * e, p.2 - (to.2 - from.2) * e);
            let b = (p.0 + (to.0 - from.0) * e, p.1 + (to.1 - from.1) * e, p.2 + (to.2 - from.2) * e);
            self.t_s += 0.05;
            let img = self.render(a, b);
            out = Some(self.vo.process(&Frame::mono8(img.width, img.height, &img.data), self.t_s));
            self.pose = p;
        }
        out.unwrap()
    }

    fn still(&mut self) -> VoOutput {
        self.drive(self.pose, 1)
    }

    /// The true motion since `start` in the start's base frame (what the VO reports, its odom
    /// origin being the first frame).
    fn truth_from(&self, start: (f64, f64, f64)) -> Isometry2<f64> {
        let a = Isometry2::new(nalgebra::Vector2::new(start.0, start.1), start.2);
        let b = Isometry2::new(nalgebra::Vector2::new(self.pose.0, self.pose.1), self.pose.2);
        a.inverse() * b
    }

    fn feed(&mut self, frame: Frame<'_>, dt_s: f64) -> VoOutput {
        self.t_s += dt_s;
        self.vo.process(&frame, self.t_s)
    }
}

fn errors(out: &VoOutput, truth: &Isometry2<f64>) -> (f64, f64) {
    let e = truth.inverse() * out.odom_from_base;
    (e.translation.vector.norm(), e.rotation.angle().abs().to_degrees())
}

fn check_motion(method: Method, to: (f64, f64, f64), frames: usize, max_pos_m: f64, max_yaw_deg: f64) {
    let mut rig = Rig::new(method);
    let start = rig.pose;
    assert_eq!(rig.still().outcome, FrameOutcome::Initialised);
    let target = (start.0 + to.0, start.1 + to.1, start.2 + to.2);
    let out = rig.drive(target, frames);
    let (pos, yaw) = errors(&out, &rig.truth_from(start));
    // LK matches every frame; phase correlation loses up to a third of them on this floor
    // (measured: its global match is weak when the keyframe and the image overlap < ~80 %).
    let allowed = if method == Method::PhaseCorrelation { frames as u64 / 3 } else { 0 };
    assert!(out.skipped.total() <= allowed, "{method:?}: skipped {:?}", out.skipped);
    assert!(pos < max_pos_m && yaw < max_yaw_deg, "{method:?} {to:?}: error {:.2} mm, {yaw:.3} deg", pos * 1e3);
}

/// Checks a skip reason's kind.
type IsReason = fn(&SkipReason) -> bool;

const METHODS: [Method; 2] = [Method::LkFlow, Method::PhaseCorrelation];

#[test]
fn a_100_mm_straight_run_is_recovered_within_1_mm_and_0_1_deg() {
    // LK only: phase correlation loses frames at 10 mm per frame on this floor and then
    // under-reads the motion (30 mm short over 100 mm, measured; docs/visual_odometry.md).
    // 0.2 m/s forward along the base's heading (yaw 0.3 rad in the world).
    check_motion(Method::LkFlow, (0.1 * 0.3f64.cos(), 0.1 * 0.3f64.sin(), 0.0), 10, 0.001, 0.1);
}

#[test]
fn a_sub_millimetre_creep_is_recovered_within_0_2_mm() {
    for m in METHODS {
        // 0.6 mm over 0.5 s (1.2 mm/s): well below a pixel per frame.
        check_motion(m, (0.0004, -0.00045, 0.0), 10, 0.0002, 0.1);
    }
}

#[test]
fn a_50_mm_strafe_is_recovered_within_1_mm_and_0_2_deg() {
    for m in METHODS {
        check_motion(m, (-0.05 * 0.3f64.sin(), 0.05 * 0.3f64.cos(), 0.0), 8, 0.001, 0.2);
    }
}

#[test]
fn a_45_deg_turn_in_place_is_recovered_within_0_5_deg() {
    for m in METHODS {
        // 90 deg/s, the base's limit: 4.5 deg per frame. (Rotation is the weak axis of both
        // methods: 0.3-0.4 deg here, ~0.8 % of the turn, before LK's bias was removed; see
        // a_4_deg_turn_in_place_is_read_without_bias_under_the_light_ring.)
        check_motion(m, (0.0, 0.0, 45f64.to_radians()), 10, 0.001, 0.5);
    }
}

#[test]
fn an_arc_while_turning_is_recovered_within_2_mm_and_0_3_deg() {
    for m in METHODS {
        check_motion(m, (0.12, 0.05, -20f64.to_radians()), 16, 0.002, 0.3);
    }
}

/// Mean relative error of the rotation read from a keyframe and one image turned in place by
/// +-`deg` (no blur), over 16 places of the floor, through the whole odometry.
fn mean_rotation_error_fraction(cfg: FloorCameraConfig, deg: f64) -> f64 {
    let info = cfg.camera_info();
    let intrinsics = CameraIntrinsics::from_camera_info(info.width, info.height, &info.k).unwrap();
    let base_from_camera = base_from_floor_camera(&RobotModel::epc_robot().unwrap()).unwrap();
    let mut camera = FloorCamera::new(cfg).unwrap();
    let mut errors = Vec::new();
    for k in 0..16 {
        for sign in [-1.0, 1.0] {
            let (x, y, yaw) = (0.77 + 0.173 * f64::from(k), -0.41 + 0.091 * f64::from(k), 0.3 + 0.7 * f64::from(k));
            let turn = sign * deg.to_radians();
            let mut vo = VisualOdometry::new(VoConfig::default(), intrinsics, base_from_camera).unwrap();
            for (i, yaw) in [yaw, yaw + turn].into_iter().enumerate() {
                let pose = base_pose(x, y, yaw) * base_from_camera;
                let img = camera.render(&pose, &pose, 1.0).unwrap();
                let out = vo.process(&Frame::mono8(img.width, img.height, &img.data), 0.05 * i as f64);
                if i == 1 {
                    assert!(matches!(out.outcome, FrameOutcome::Tracked { .. }), "{:?}", out.outcome);
                    errors.push(out.odom_from_base.rotation.angle() / turn - 1.0);
                }
            }
        }
    }
    errors.iter().sum::<f64>() / errors.len() as f64
}

#[test]
fn a_4_deg_turn_in_place_is_read_without_bias_under_the_light_ring() {
    // Before the flat field and the LK border margin: -0.52 % (the light ring's fixed shading
    // pulled the windows towards no motion, and windows at the edge read the reflected border),
    // -0.41 % without the shading. Now within 0.1 %, with and without the shading.
    let shaded = mean_rotation_error_fraction(FloorCameraConfig::default(), 4.0);
    let flat = mean_rotation_error_fraction(
        FloorCameraConfig { vignetting_at_corner: 0.0, ..FloorCameraConfig::default() },
        4.0,
    );
    assert!(
        shaded.abs() < 0.001 && flat.abs() < 0.001,
        "rotation read {:+.3} % (shaded), {:+.3} % (flat)",
        shaded * 100.0,
        flat * 100.0
    );
}

/// Each bad frame: skipped with its reason, counted, the pose unchanged, the covariance wider;
/// tracking goes on afterwards.
#[test]
fn every_kind_of_bad_frame_is_skipped_counted_and_never_moves_the_pose() {
    for m in METHODS {
        let mut rig = Rig::new(m);
        let start = rig.pose;
        rig.still();
        let before = rig.drive((start.0 + 0.01, start.1, start.2), 2);
        let (w, h) = (160u32, 120u32);
        let good = rig.render(rig.pose, rig.pose);
        let black = vec![3u8; (w * h) as usize];
        let white = vec![255u8; (w * h) as usize];
        // A blank floor (grey with sensor-like noise, no texture).
        let blank: Vec<u8> = (0..w * h).map(|i| (128 + (i.wrapping_mul(2_654_435_761) >> 30) as i32) as u8).collect();
        let small = vec![128u8; 80 * 60];
        let cases: Vec<(Frame<'_>, IsReason)> = vec![
            (Frame { encoding: "rgb8", ..Frame::mono8(w, h, &good.data) }, |r| {
                matches!(r, SkipReason::WrongEncoding { .. })
            }),
            (Frame::mono8(80, 60, &small), |r| matches!(r, SkipReason::WrongSize { .. })),
            (Frame::mono8(w, h, &good.data[..100]), |r| matches!(r, SkipReason::WrongSize { .. })),
            (Frame::mono8(w, h, &black), |r| matches!(r, SkipReason::TooDark { .. })),
            (Frame::mono8(w, h, &white), |r| matches!(r, SkipReason::Saturated { .. })),
            (Frame::mono8(w, h, &blank), |r| matches!(r, SkipReason::Textureless { .. })),
        ];
        let mut last = before.clone();
        for (i, (frame, is_reason)) in cases.into_iter().enumerate() {
            let out = rig.feed(frame, 0.05);
            match &out.outcome {
                FrameOutcome::Skipped(r) => assert!(is_reason(r), "{m:?} case {i}: wrong reason {r:?}"),
                o => panic!("{m:?} case {i}: not skipped: {o:?}"),
            }
            assert_eq!(out.odom_from_base, before.odom_from_base, "{m:?} case {i}: the pose moved");
            assert_eq!(out.skipped.total(), last.skipped.total() + 1, "{m:?} case {i}: not counted");
            assert!(out.covariance[0] > last.covariance[0] && out.covariance[35] > last.covariance[35]);
            last = out;
        }
        // A stamp going backwards.
        let out = rig.feed(Frame::mono8(w, h, &good.data), -0.5);
        assert!(matches!(out.outcome, FrameOutcome::Skipped(SkipReason::StampNotIncreasing { .. })));
        assert_eq!(out.skipped.stamp_not_increasing, 1);
        // Move the stamp on (the rig's clock went backwards by 0.5 s) and jump 12 mm in 5 ms:
        // 2.4 m/s, beyond the 1.3 m/s limit (+25 % and 2 mm of slack: 10.1 mm).
        rig.t_s += 0.6;
        let jump =
            rig.render((rig.pose.0 + 0.012, rig.pose.1, rig.pose.2), (rig.pose.0 + 0.012, rig.pose.1, rig.pose.2));
        let before_jump = rig.feed(Frame::mono8(w, h, &good.data), 0.05);
        assert!(matches!(before_jump.outcome, FrameOutcome::Tracked { .. }), "{m:?}: {:?}", before_jump.outcome);
        let out = rig.feed(Frame::mono8(w, h, &jump.data), 0.005);
        assert!(
            matches!(out.outcome, FrameOutcome::Skipped(SkipReason::ExceedsMotionLimits { .. })),
            "{m:?}: {:?}",
            out.outcome
        );
        assert_eq!(out.odom_from_base, before_jump.odom_from_base);
        let s = out.skipped;
        assert_eq!(
            (s.wrong_encoding, s.wrong_size, s.too_dark, s.saturated, s.textureless, s.motion_limits),
            (1, 2, 1, 1, 1, 1)
        );
        // Tracking continues: 20 mm more, and the whole motion is right.
        let out = rig.drive((rig.pose.0 + 0.02, rig.pose.1, rig.pose.2), 2);
        let (pos, yaw) = errors(&out, &rig.truth_from(start));
        // Phase correlation's rotation is the noisier (~0.1 deg per match): 0.3 deg for both.
        assert!(pos < 0.001 && yaw < 0.3, "{m:?}: after the bad frames {:.2} mm, {yaw:.3} deg", pos * 1e3);
    }
}

#[test]
fn covariance_grows_with_distance_travelled() {
    let mut rig = Rig::new(Method::LkFlow);
    let start = rig.pose;
    let first = rig.still();
    let near = rig.drive((start.0 + 0.05, start.1, start.2), 5);
    let far = rig.drive((start.0 + 0.25, start.1, start.2), 20);
    for i in [0, 7, 35] {
        assert!(first.covariance[i] < near.covariance[i] && near.covariance[i] < far.covariance[i], "index {i}");
    }
    assert!((far.distance_m - 0.25).abs() < 0.002, "distance {}", far.distance_m);
    // Symmetric, z/roll/pitch fixed by the floor.
    assert_eq!(far.covariance[14], first.covariance[14]);
    assert_eq!(far.covariance[1], 0.0);
}

#[test]
fn a_long_gap_is_reported_and_a_lost_track_restarts_without_a_jump() {
    let mut rig = Rig::new(Method::LkFlow);
    rig.still();
    let tracked = rig.drive((rig.pose.0 + 0.02, rig.pose.1, rig.pose.2), 2);
    let black = vec![0u8; 160 * 120];
    let mut out = tracked.clone();
    for _ in 0..12 {
        out = rig.feed(Frame::mono8(160, 120, &black), 0.05);
    }
    assert!(out.in_gap && out.gaps == 1 && out.since_good_frame_s > 0.5, "{out:?}");
    // The base moved 0.23 m in the dark: the next image does not overlap the keyframe. (Not
    // 0.3 m: the vinyl print repeats every tile, and a jump of one tile would match.)
    rig.pose.1 += 0.23;
    let out = rig.still();
    assert!(matches!(out.outcome, FrameOutcome::Restarted { .. }), "{:?}", out.outcome);
    assert_eq!(out.odom_from_base, tracked.odom_from_base);
    assert_eq!((out.restarts, out.in_gap), (1, false));
    assert!(out.covariance[0] > tracked.covariance[0] + 0.009);
    // Tracking from there.
    let out = rig.drive((rig.pose.0 + 0.03, rig.pose.1, rig.pose.2), 3);
    assert!(matches!(out.outcome, FrameOutcome::Tracked { .. }));
    let moved = tracked.odom_from_base.inverse() * out.odom_from_base;
    assert!((moved.translation.vector.norm() - 0.03).abs() < 0.001, "{moved:?}");
}

#[test]
fn reset_starts_again_at_the_origin_with_clean_counters() {
    let mut rig = Rig::new(Method::PhaseCorrelation);
    rig.still();
    rig.drive((rig.pose.0 + 0.03, rig.pose.1, rig.pose.2 + 0.05), 3);
    let _ = rig.feed(Frame::mono8(160, 120, &vec![0u8; 160 * 120]), 0.05);
    rig.vo.reset();
    let out = rig.still();
    assert_eq!(out.outcome, FrameOutcome::Initialised);
    assert_eq!(out.odom_from_base, Isometry2::identity());
    assert_eq!((out.skipped.total(), out.distance_m), (0, 0.0));
    let start = rig.pose;
    let out = rig.drive((start.0 + 0.02, start.1, start.2), 2);
    let (pos, _) = errors(&out, &rig.truth_from(start));
    assert!(pos < 0.001);
}

#[test]
fn bad_config_and_a_camera_that_cannot_see_the_floor_are_refused() {
    let info = FloorCameraConfig::default().camera_info();
    let intr = CameraIntrinsics::from_camera_info(info.width, info.height, &info.k).unwrap();
    let up = Isometry3::from_parts(Translation3::new(0.0, 0.0, 0.12), UnitQuaternion::identity());
    assert!(VisualOdometry::new(VoConfig::default(), intr, up).is_err());
    let base_from_camera = base_from_floor_camera(&RobotModel::epc_robot().unwrap()).unwrap();
    let bad = VoConfig { lk_window_px: 14, ..VoConfig::default() };
    assert!(VisualOdometry::new(bad, intr, base_from_camera).is_err());
    let mut k = info.k;
    k[0] = f64::NAN;
    assert!(CameraIntrinsics::from_camera_info(info.width, info.height, &k).is_err());
    let yaml: Result<VoConfig, _> = serde_yaml::from_str("method: phase_correlation\nkeyframe_max_shift: 0.3\n");
    assert!(yaml.is_err(), "an unknown field must be refused");
}
