//! `vo_bench`: the visual odometry (paper sec. III: "visual odometry from a floor-facing camera
//! with a light ring") against ground truth on a scripted >= 20 m path of mixed motion: straight
//! runs, strafing, turns in place, an arc, and the slow motions of a pull (2-5 cm/s). The true
//! base path is integrated at 1 ms from body velocities with acceleration limits; the floor
//! camera (`mock_hardware_core::floor_camera`) renders every frame at its rate from the true
//! pose over the exposure (motion blur), stamped at the middle of the exposure; every odometry
//! track sees the same frames. Prints per track: distance travelled (truth), final position
//! drift in % of it, final heading error, max position error, median and p99 frame time, the
//! skipped frames; the render time per frame; the machine. Writes the paths (truth and each
//! track, 5 Hz rows) as CSV. Not a timed test: run it by hand,
//! `cargo run -p benchmarks --bin vo_bench [-- --width 160 --height 120 --rate 20 --csv PATH
//! --methods lk_flow,phase_correlation --cv-threads N]`. Times are wall clock and the
//! thread's CPU time (the machine is shared: CPU time is the steadier figure; with
//! `--cv-threads 1` OpenCV works on the calling thread only, so CPU time is the whole cost on
//! one core).
//!
//! Another odometry (wheel odometry from the base simulation) is one more [`OdometryTrack`]:
//! it is handed each frame's stamp and true pose as well as the image.

use std::time::Instant;

use anyhow::{bail, Context};
use mock_hardware_core::floor_camera::{base_from_floor_camera, FloorCamera, FloorCameraConfig, MonoImage};
use nalgebra::{Isometry2, Isometry3, Translation3, UnitQuaternion, Vector2};
use robot_model::RobotModel;
use visual_odometry_core::{CameraIntrinsics, Frame, Method, SkipCounts, VisualOdometry, VoConfig};

/// Truth integration step (s).
const TRUTH_DT_S: f64 = 0.001;
/// Acceleration limits of the scripted base (m/s^2, rad/s^2).
const ACCEL_M_PER_S2: f64 = 0.5;
const ANGULAR_ACCEL_RAD_PER_S2: f64 = 3.0;

/// One scripted segment: body-frame velocity command held for a duration.
struct Segment {
    /// What it stands for (printed with the script).
    what: &'static str,
    duration_s: f64,
    vx_m_per_s: f64,
    vy_m_per_s: f64,
    wz_deg_per_s: f64,
}

const fn seg(what: &'static str, duration_s: f64, vx: f64, vy: f64, wz_deg: f64) -> Segment {
    Segment { what, duration_s, vx_m_per_s: vx, vy_m_per_s: vy, wz_deg_per_s: wz_deg }
}

/// The scripted path (about 21 m, 88 s).
const SCRIPT: &[Segment] = &[
    seg("stand", 1.0, 0.0, 0.0, 0.0),
    seg("straight 0.4 m/s", 10.0, 0.4, 0.0, 0.0),
    seg("turn in place +90 deg/s", 1.0, 0.0, 0.0, 90.0),
    seg("strafe left 0.3 m/s", 6.0, 0.0, 0.3, 0.0),
    seg("turn in place -60 deg/s", 1.5, 0.0, 0.0, -60.0),
    seg("straight 0.5 m/s", 8.0, 0.5, 0.0, 0.0),
    seg("arc 0.3 m/s, 20 deg/s", 9.0, 0.3, 0.0, 20.0),
    seg("pull back 3 cm/s", 10.0, -0.03, 0.0, 0.0),
    seg("pull sideways 5 cm/s, 2.5 deg/s", 6.0, -0.01, -0.05, 2.5),
    seg("turn in place 90 deg/s", 2.0, 0.0, 0.0, 90.0),
    seg("straight 0.6 m/s", 8.0, 0.6, 0.0, 0.0),
    seg("diagonal 0.3, -0.3 m/s", 6.0, 0.3, -0.3, 0.0),
    seg("strafe right 0.2 m/s, -10 deg/s", 6.0, 0.0, -0.2, -10.0),
    seg("creep 2 cm/s", 5.0, 0.02, 0.0, 0.0),
    seg("stand", 3.0, 0.0, 0.0, 0.0),
];

/// The true base path, odom_from_base every TRUTH_DT_S.
struct Truth {
    poses: Vec<Isometry2<f64>>,
    distance_m: Vec<f64>,
}

impl Truth {
    fn integrate(start: Isometry2<f64>) -> Self {
        let (mut v, mut pose, mut d) = ([0.0f64; 3], start, 0.0);
        let (mut poses, mut distance_m) = (vec![pose], vec![0.0]);
        for s in SCRIPT {
            let goal = [s.vx_m_per_s, s.vy_m_per_s, s.wz_deg_per_s.to_radians()];
            for _ in 0..(s.duration_s / TRUTH_DT_S).round() as usize {
                for (i, g) in goal.iter().enumerate() {
                    let a = if i < 2 { ACCEL_M_PER_S2 } else { ANGULAR_ACCEL_RAD_PER_S2 } * TRUTH_DT_S;
                    v[i] += (g - v[i]).clamp(-a, a);
                }
                let step = Isometry2::new(Vector2::new(v[0] * TRUTH_DT_S, v[1] * TRUTH_DT_S), v[2] * TRUTH_DT_S);
                d += step.translation.vector.norm();
                pose *= step;
                poses.push(pose);
                distance_m.push(d);
            }
        }
        Self { poses, distance_m }
    }

    fn duration_s(&self) -> f64 {
        (self.poses.len() - 1) as f64 * TRUTH_DT_S
    }

    /// The pose at `t_s`, interpolated between the 1 ms samples.
    fn at(&self, t_s: f64) -> Isometry2<f64> {
        let x = (t_s / TRUTH_DT_S).clamp(0.0, (self.poses.len() - 1) as f64);
        let i = (x.floor() as usize).min(self.poses.len() - 2);
        self.poses[i].lerp_slerp(&self.poses[i + 1], x - i as f64)
    }
}

fn to_3d(p: &Isometry2<f64>) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(p.translation.x, p.translation.y, 0.0),
        UnitQuaternion::from_euler_angles(0.0, 0.0, p.rotation.angle()),
    )
}

/// What every odometry track is handed per frame.
struct BenchFrame<'a> {
    image: &'a MonoImage,
    stamp_s: f64,
    /// The true pose at the stamp (for a simulated odometry that needs it, e.g. wheel slip).
    #[allow(dead_code)]
    truth: Isometry2<f64>,
}

/// One column of the comparison.
trait OdometryTrack {
    fn name(&self) -> String;
    /// The track's odom_from_base after this frame (its odom origin = the first frame's pose).
    fn update(&mut self, frame: &BenchFrame<'_>) -> Isometry2<f64>;
    /// Skipped frames, if the track has such a notion.
    fn skipped(&self) -> Option<SkipCounts> {
        None
    }
}

struct VoTrack {
    vo: VisualOdometry,
    last_skips: SkipCounts,
}

impl OdometryTrack for VoTrack {
    fn name(&self) -> String {
        self.vo.method_name().to_string()
    }

    fn update(&mut self, f: &BenchFrame<'_>) -> Isometry2<f64> {
        let out = self.vo.process(&Frame::mono8(f.image.width, f.image.height, &f.image.data), f.stamp_s);
        self.last_skips = out.skipped;
        out.odom_from_base
    }

    fn skipped(&self) -> Option<SkipCounts> {
        Some(self.last_skips)
    }
}

struct Column {
    track: Box<dyn OdometryTrack>,
    path: Vec<Isometry2<f64>>,
    frame_ms: Vec<f64>,
    frame_cpu_ms: Vec<f64>,
    max_error_m: f64,
}

struct Args {
    width: u32,
    height: u32,
    rate_hz: f64,
    csv: String,
    methods: Vec<Method>,
    cv_threads: Option<i32>,
}

/// CPU time of the calling thread (ms).
fn thread_cpu_ms() -> f64 {
    match nix::time::clock_gettime(nix::time::ClockId::CLOCK_THREAD_CPUTIME_ID) {
        Ok(ts) => ts.tv_sec() as f64 * 1e3 + ts.tv_nsec() as f64 * 1e-6,
        Err(_) => f64::NAN,
    }
}

fn parse_args() -> anyhow::Result<Args> {
    let mut a = Args {
        width: 160,
        height: 120,
        rate_hz: 20.0,
        csv: "docs/visual_odometry_paths.csv".into(),
        methods: vec![Method::LkFlow, Method::PhaseCorrelation],
        cv_threads: None,
    };
    let mut it = std::env::args().skip(1);
    while let Some(k) = it.next() {
        let v = it.next().with_context(|| format!("{k} needs a value"))?;
        match k.as_str() {
            "--width" => a.width = v.parse().with_context(|| format!("--width {v}"))?,
            "--height" => a.height = v.parse().with_context(|| format!("--height {v}"))?,
            "--rate" => a.rate_hz = v.parse().with_context(|| format!("--rate {v}"))?,
            "--csv" => a.csv = v,
            "--methods" => {
                a.methods = v
                    .split(',')
                    .map(|m| match m {
                        "lk_flow" => Ok(Method::LkFlow),
                        "phase_correlation" => Ok(Method::PhaseCorrelation),
                        other => bail!("--methods: unknown method {other} (lk_flow, phase_correlation)"),
                    })
                    .collect::<anyhow::Result<_>>()?
            }
            "--cv-threads" => a.cv_threads = Some(v.parse().with_context(|| format!("--cv-threads {v}"))?),
            _ => bail!("unknown argument {k} (--width, --height, --rate, --csv, --methods, --cv-threads)"),
        }
    }
    Ok(a)
}

fn median_p99(v: &[f64]) -> (f64, f64) {
    let mut s = v.to_vec();
    s.sort_by(|a, b| a.total_cmp(b));
    (benchmarks::percentile(&s, 0.5), benchmarks::percentile(&s, 0.99))
}

fn main() -> anyhow::Result<()> {
    let args = parse_args()?;
    println!("machine: {}", benchmarks::machine());
    if let Ok(load) = std::fs::read_to_string("/proc/loadavg") {
        println!("load average at start: {}", load.split_whitespace().take(3).collect::<Vec<_>>().join(" "));
    }
    if let Some(n) = args.cv_threads {
        opencv::core::set_num_threads(n).context("cv::setNumThreads")?;
    }
    println!("OpenCV threads: {}", opencv::core::get_num_threads().context("cv::getNumThreads")?);
    let mut cam_cfg = FloorCameraConfig::default().with_resolution(args.width, args.height);
    cam_cfg.rate_hz = args.rate_hz;
    let mut camera = FloorCamera::new(cam_cfg.clone()).context("floor camera")?;
    let info = cam_cfg.camera_info();
    let intrinsics = CameraIntrinsics::from_camera_info(info.width, info.height, &info.k)?;
    let base_from_camera = base_from_floor_camera(&RobotModel::epc_robot()?)?;
    let mut columns: Vec<Column> = Vec::new();
    for &method in &args.methods {
        let vo = VisualOdometry::new(VoConfig::with_method(method), intrinsics, base_from_camera)?;
        let track: Box<dyn OdometryTrack> = Box::new(VoTrack { vo, last_skips: SkipCounts::default() });
        columns.push(Column {
            track,
            path: Vec::new(),
            frame_ms: Vec::new(),
            frame_cpu_ms: Vec::new(),
            max_error_m: 0.0,
        });
    }
    let start = Isometry2::new(Vector2::new(1.37, -0.61), 0.2);
    let truth = Truth::integrate(start);
    println!(
        "camera: {} x {} px, fx {:.1} px, {} Hz, exposure {} ms, floor {:?}; path: {:.2} m, {:.1} s, {} segments",
        cam_cfg.width_px,
        cam_cfg.height_px,
        cam_cfg.fx_px,
        cam_cfg.rate_hz,
        cam_cfg.exposure_s * 1e3,
        cam_cfg.floor.style,
        truth.distance_m.last().copied().unwrap_or(0.0),
        truth.duration_s(),
        SCRIPT.len()
    );
    for s in SCRIPT {
        println!("  {:4.1} s  {}", s.duration_s, s.what);
    }
    let period = cam_cfg.period_s();
    let half_exposure = 0.5 * cam_cfg.exposure_s;
    let frames = ((truth.duration_s() - half_exposure) / period).floor() as usize;
    let (mut render_ms, mut render_cpu_ms, mut truth_path, mut stamps) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for k in 0..frames {
        let t = half_exposure + k as f64 * period;
        let a = to_3d(&truth.at(t - half_exposure)) * base_from_camera;
        let b = to_3d(&truth.at(t + half_exposure)) * base_from_camera;
        let (t0, c0) = (Instant::now(), thread_cpu_ms());
        let image = camera.render(&a, &b, t - half_exposure).with_context(|| format!("frame {k}"))?;
        render_ms.push(t0.elapsed().as_secs_f64() * 1e3);
        render_cpu_ms.push(thread_cpu_ms() - c0);
        let truth_now = truth.at(t);
        let frame = BenchFrame { image: &image, stamp_s: t, truth: truth_now };
        let truth_rel = truth.at(half_exposure).inverse() * truth_now;
        for c in &mut columns {
            let (t0, c0) = (Instant::now(), thread_cpu_ms());
            let pose = c.track.update(&frame);
            c.frame_ms.push(t0.elapsed().as_secs_f64() * 1e3);
            c.frame_cpu_ms.push(thread_cpu_ms() - c0);
            c.max_error_m = c.max_error_m.max((truth_rel.inverse() * pose).translation.vector.norm());
            c.path.push(pose);
        }
        truth_path.push(truth_rel);
        stamps.push(t);
    }
    let distance = truth.distance_m.last().copied().unwrap_or(0.0);
    let (r_med, r_p99) = median_p99(&render_ms);
    println!(
        "render: median {r_med:.3} ms, p99 {r_p99:.3} ms, mean {:.3} ms per frame ({frames} frames, {} floor chunks generated, {} cached)",
        render_ms.iter().sum::<f64>() / frames.max(1) as f64,
        camera.texture().generated_chunks(),
        camera.texture().cached_chunks()
    );
    let (rc_med, rc_p99) = median_p99(&render_cpu_ms);
    println!(
        "render CPU time: median {rc_med:.3} ms, p99 {rc_p99:.3} ms, mean {:.3} ms",
        render_cpu_ms.iter().sum::<f64>() / frames.max(1) as f64
    );
    println!("| track | distance | final drift | drift % of distance | final heading error | max position error | frame median | frame p99 | frame CPU median | frame CPU p99 | render + track CPU per sim s | skipped |");
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|");
    let (Some(last_truth), Some(first_stamp)) = (truth_path.last().copied(), stamps.first().copied()) else {
        bail!("no frames rendered");
    };
    for c in &columns {
        let Some(last) = c.path.last() else { continue };
        let e = last_truth.inverse() * last;
        let (med, p99) = median_p99(&c.frame_ms);
        let (cpu_med, cpu_p99) = median_p99(&c.frame_cpu_ms);
        let mean = c.frame_cpu_ms.iter().sum::<f64>() / c.frame_cpu_ms.len().max(1) as f64;
        let render_mean = render_cpu_ms.iter().sum::<f64>() / render_cpu_ms.len().max(1) as f64;
        let skipped = c.track.skipped().map(|s| format!("{} ({:?})", s.total(), s)).unwrap_or_else(|| "-".into());
        println!(
            "| {} | {distance:.2} m | {:.1} mm | {:.3} % | {:.3} deg | {:.1} mm | {med:.3} ms | {p99:.3} ms | {cpu_med:.3} ms | {cpu_p99:.3} ms | {:.1} ms | {skipped} |",
            c.track.name(),
            e.translation.vector.norm() * 1e3,
            100.0 * e.translation.vector.norm() / distance,
            e.rotation.angle().to_degrees().abs(),
            c.max_error_m * 1e3,
            (render_mean + mean) * cam_cfg.rate_hz,
        );
    }
    // Paths, 5 Hz rows.
    let every = ((0.2 / period).round() as usize).max(1);
    let mut csv = String::from("t_s,truth_x_m,truth_y_m,truth_yaw_rad");
    for c in &columns {
        let n = c.track.name();
        csv.push_str(&format!(",{n}_x_m,{n}_y_m,{n}_yaw_rad"));
    }
    csv.push('\n');
    for (i, t) in stamps.iter().enumerate().step_by(every) {
        let p = truth_path[i];
        csv.push_str(&format!(
            "{:.3},{:.5},{:.5},{:.5}",
            t - first_stamp,
            p.translation.x,
            p.translation.y,
            p.rotation.angle()
        ));
        for c in &columns {
            let q = c.path[i];
            csv.push_str(&format!(",{:.5},{:.5},{:.5}", q.translation.x, q.translation.y, q.rotation.angle()));
        }
        csv.push('\n');
    }
    std::fs::write(&args.csv, csv).with_context(|| format!("writing {}", args.csv))?;
    println!("paths (truth and every track, in the start pose's frame, 5 Hz): {}", args.csv);
    Ok(())
}
