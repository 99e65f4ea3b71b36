//! Probe of the LK correspondences on rendered floor images: a known base motion (rotation in
//! place, or a translation), keyframe and current image rendered by the floor camera, corners
//! tracked with `calcOpticalFlowPyrLK` from the exact prediction, and per point the error along
//! the true flow relative to the flow (a bias here is a bias of the odometry), plus the
//! rotation and translation of the RANSAC similarity fit. Conditions switch off parts of the
//! sensor model (noise, vignetting, gain) to find which one biases the estimate.
//! `cargo run -p visual_odometry_core --example rotation_probe -- [MOTION]` with MOTION
//! `rot:DEG` (default `rot:4`), `tx:MM` or `ty:MM`; environment: WIN (LK window, 15), LEVELS
//! (3), MARGIN (px: drop points whose window leaves the image), PRE (`none`, `flat`: the VO's
//! flat-field normalisation), BLUR (1: render the exposure of the motion at 90 deg/s or 0.5 m/s).

use mock_hardware_core::floor_camera::{base_from_floor_camera, FloorCamera, FloorCameraConfig};
use nalgebra::{Isometry2, Isometry3, Translation3, UnitQuaternion, Vector2};
use opencv::core::{Mat, Point2f, Scalar, Size, TermCriteria, Vector, CV_8UC1};
use opencv::prelude::*;
use robot_model::RobotModel;
use visual_odometry_core::{CameraIntrinsics, FloorCameraModel};

fn base_pose(p: &Isometry2<f64>) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(p.translation.x, p.translation.y, 0.0),
        UnitQuaternion::from_euler_angles(0.0, 0.0, p.rotation.angle()),
    )
}

fn to_mat(data: &[u8], w: i32, h: i32) -> Mat {
    let mut m = Mat::new_rows_cols_with_default(h, w, CV_8UC1, Scalar::all(0.0)).unwrap();
    m.data_bytes_mut().unwrap().copy_from_slice(data);
    m
}

fn env_or<T: std::str::FromStr>(k: &str, d: T) -> T {
    std::env::var(k).ok().and_then(|v| v.parse().ok()).unwrap_or(d)
}

type Tweak = Box<dyn Fn(&mut FloorCameraConfig)>;

fn main() {
    let motion = std::env::args().nth(1).unwrap_or_else(|| "rot:4".into());
    let (kind, amount) = motion.split_once(':').expect("MOTION kind:amount");
    let amount: f64 = amount.parse().expect("amount");
    let step = match kind {
        "rot" => Isometry2::new(Vector2::zeros(), amount.to_radians()),
        "tx" => Isometry2::new(Vector2::new(amount * 1e-3, 0.0), 0.0),
        "ty" => Isometry2::new(Vector2::new(0.0, amount * 1e-3), 0.0),
        _ => panic!("motion kind rot, tx or ty"),
    };
    let quiet = |c: &mut FloorCameraConfig| {
        c.shot_noise_dn2_per_dn = 0.0;
        c.read_noise_dn = 0.0;
    };
    let conds: Vec<(&str, Tweak)> = vec![
        ("default", Box::new(|_c| {})),
        ("no noise", Box::new(quiet)),
        ("no vignette", Box::new(|c| c.vignetting_at_corner = 0.0)),
        (
            "no noise/vign/gain",
            Box::new(move |c| {
                quiet(c);
                c.vignetting_at_corner = 0.0;
                c.gain_drift_fraction = 0.0;
            }),
        ),
    ];
    let base_from_camera = base_from_floor_camera(&RobotModel::epc_robot().unwrap()).unwrap();
    let blur = env_or("BLUR", 0) == 1;
    for (name, f) in &conds {
        let mut cfg = FloorCameraConfig::default();
        f(&mut cfg);
        let info = cfg.camera_info();
        let intr = CameraIntrinsics::from_camera_info(info.width, info.height, &info.k).unwrap();
        let model = FloorCameraModel::new(intr, base_from_camera).unwrap();
        let mut cam = FloorCamera::new(cfg.clone()).unwrap();
        let (w, h) = (cfg.width_px as i32, cfg.height_px as i32);
        let (mut along, mut across, mut np) = (0.0, 0.0, 0);
        let (mut rot_rel, mut t_rel, mut nf) = (Vec::new(), Vec::new(), 0);
        for k in 0..30 {
            let key =
                Isometry2::new(Vector2::new(0.77 + 0.173 * k as f64, -0.41 + 0.091 * k as f64), 0.3 + 0.7 * k as f64);
            let cur = key * step;
            // Blur: the exposure (4 ms) of this motion done at 90 deg/s or 0.5 m/s, centred.
            let half = if blur {
                let secs = if kind == "rot" { amount.abs() / 90.0 } else { amount.abs() * 1e-3 / 0.5 };
                0.002 / secs
            } else {
                0.0
            };
            let render = |cam: &mut FloorCamera, p: &Isometry2<f64>| {
                let a = key.lerp_slerp(&cur, 0.0); // placeholder for type
                let _ = a;
                let d = Isometry2::new(step.translation.vector * half, step.rotation.angle() * half);
                let s = base_pose(&(p * d.inverse())) * base_from_camera;
                let e = base_pose(&(p * d)) * base_from_camera;
                cam.render(&s, &e, 1.0).unwrap()
            };
            let ia = render(&mut cam, &key);
            let ib = render(&mut cam, &cur);
            let c = lk(&prepare(&to_mat(&ia.data, w, h)), &prepare(&to_mat(&ib.data, w, h)), &model, &step);
            let mut fk = Vector::<Point2f>::new();
            let mut fc = Vector::<Point2f>::new();
            for (kp, cp) in c.iter() {
                let f = model.floor_from_pixel(kp[0], kp[1]).unwrap();
                let truth = model.pixel_from_floor(&(step.inverse() * f));
                let flow = Vector2::new(truth.x - kp[0], truth.y - kp[1]);
                let e = Vector2::new(cp[0] - truth.x, cp[1] - truth.y);
                let fc_ = model.floor_from_pixel(cp[0], cp[1]).unwrap();
                fk.push(Point2f::new((f.x * 1e3) as f32, (f.y * 1e3) as f32));
                fc.push(Point2f::new((fc_.x * 1e3) as f32, (fc_.y * 1e3) as f32));
                if flow.norm() < 1.0 {
                    continue;
                }
                let u = flow / flow.norm();
                along += e.dot(&u) / flow.norm();
                across += e.dot(&Vector2::new(-u.y, u.x));
                np += 1;
            }
            let mut mask = Vector::<u8>::new();
            let m = opencv::calib3d::estimate_affine_partial_2d(
                &fc,
                &fk,
                &mut mask,
                opencv::calib3d::RANSAC,
                1.5,
                2000,
                0.995,
                10,
            )
            .unwrap();
            if m.empty() {
                continue;
            }
            let a = *m.at_2d::<f64>(0, 0).unwrap();
            let b = *m.at_2d::<f64>(1, 0).unwrap();
            let t = Vector2::new(*m.at_2d::<f64>(0, 2).unwrap(), *m.at_2d::<f64>(1, 2).unwrap()) * 1e-3;
            let th = b.atan2(a);
            if kind == "rot" {
                rot_rel.push(th / step.rotation.angle() - 1.0);
            } else {
                let tv = step.translation.vector;
                t_rel.push((t - tv).dot(&tv) / tv.norm_squared());
                rot_rel.push(th.to_degrees());
            }
            nf += 1;
        }
        let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len().max(1) as f64;
        println!(
            "{name:20} {motion}: points: along-flow rel {:+.4}, across {:+.4} px (n {np}); fit ({nf}): {} {:+.4}{}",
            along / np as f64,
            across / np as f64,
            if kind == "rot" { "rotation rel" } else { "rotation deg" },
            mean(&rot_rel),
            if kind == "rot" { String::new() } else { format!(", translation rel {:+.4}", mean(&t_rel)) }
        );
    }
}

/// The preprocessing under test (PRE).
fn prepare(m: &Mat) -> Mat {
    match std::env::var("PRE").unwrap_or_default().as_str() {
        "" | "none" => m.clone(),
        "flat" => {
            // A fresh estimate per image pair is enough here: a single frame's fit.
            let mut ff = visual_odometry_core::flat_field::FlatField::default();
            let mut out = Mat::default();
            ff.apply(m, 79.5, 59.5, &mut out).unwrap();
            out
        }
        other => {
            let (kind, size) = other.split_once(':').unwrap_or((other, "31"));
            let size: i32 = size.parse().unwrap();
            let mut local = Mat::default();
            opencv::imgproc::box_filter(
                m,
                &mut local,
                opencv::core::CV_32F,
                Size::new(size, size),
                opencv::core::Point::new(-1, -1),
                true,
                opencv::core::BORDER_REFLECT_101,
            )
            .unwrap();
            let mut f = Mat::default();
            m.convert_to(&mut f, opencv::core::CV_32F, 1.0, 0.0).unwrap();
            let mut out = Mat::default();
            match kind {
                "sub" => {
                    let mut d = Mat::default();
                    opencv::core::subtract(&f, &local, &mut d, &opencv::core::no_array(), -1).unwrap();
                    d.convert_to(&mut out, CV_8UC1, 1.0, 128.0).unwrap();
                }
                "div" => {
                    let mut d = Mat::default();
                    opencv::core::divide2(&f, &local, &mut d, 96.0, -1).unwrap();
                    d.convert_to(&mut out, CV_8UC1, 1.0, 0.0).unwrap();
                }
                _ => panic!("PRE none, sub:N, div:N"),
            }
            out
        }
    }
}

fn lk(a: &Mat, b: &Mat, model: &FloorCameraModel, key_from_cur: &Isometry2<f64>) -> Vec<([f64; 2], [f64; 2])> {
    let levels: i32 = env_or("LEVELS", 3);
    let win: i32 = env_or("WIN", 15);
    let margin: f32 = env_or("MARGIN", 0.0);
    let mut corners = Vector::<Point2f>::new();
    opencv::imgproc::good_features_to_track(a, &mut corners, 120, 0.01, 6.0, &opencv::core::no_array(), 5, false, 0.04)
        .unwrap();
    let mut guess = Vector::<Point2f>::new();
    for p in &corners {
        let f = model.floor_from_pixel(f64::from(p.x), f64::from(p.y)).unwrap();
        let q = model.pixel_from_floor(&(key_from_cur.inverse() * f));
        guess.push(Point2f::new(q.x as f32, q.y as f32));
    }
    let mut status = Vector::<u8>::new();
    let mut err = Vector::<f32>::new();
    let criteria =
        TermCriteria::new(opencv::core::TermCriteria_COUNT + opencv::core::TermCriteria_EPS, 20, 0.01).unwrap();
    opencv::video::calc_optical_flow_pyr_lk(
        a,
        b,
        &corners,
        &mut guess,
        &mut status,
        &mut err,
        Size::new(win, win),
        levels,
        criteria,
        opencv::video::OPTFLOW_USE_INITIAL_FLOW,
        1e-4,
    )
    .unwrap();
    let (wm, hm) = (a.cols() as f32 - 1.0 - margin, a.rows() as f32 - 1.0 - margin);
    let inside = |p: &Point2f| p.x >= margin && p.y >= margin && p.x <= wm && p.y <= hm;
    corners
        .iter()
        .zip(guess.iter())
        .zip(status.iter())
        .filter(|((k, c), s)| *s == 1 && inside(k) && inside(c))
        .map(|((k, c), _)| ([f64::from(k.x), f64::from(k.y)], [f64::from(c.x), f64::from(c.y)]))
        .collect()
}
