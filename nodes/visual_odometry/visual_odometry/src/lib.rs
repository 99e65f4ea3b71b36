//! `visual_odometry`: the visual odometry block of the paper's Fig. 5 (sec. III: the base pose o
//! from a floor-facing camera with a light ring) as a ROS 2 node. Every image on
//! `floor_camera/image_raw` (with the intrinsics of `floor_camera/camera_info` and the URDF's
//! `base_link -> floor_camera_optical_frame`) goes through `visual_odometry_core`
//! (OpenCV: LK flow or phase correlation, RANSAC, keyframes, motion limits, covariance), and the
//! pose is published on `odom` (nav_msgs/Odometry, `odom` -> `base_link`, with the core's
//! covariance), on `/tf` (the `odom -> base_link` transform) and with what happened to the image
//! on `visual_odometry/status` (epc_msgs/VisualOdometryStatus). Everything is stamped with the
//! image's stamp (the middle of its exposure). Interfaces, parameters and behaviour:
//! `docs/nodes/visual_odometry.md`.
//!
//! Input policy: an image the message rule refuses (not mono8, not the camera_info's size, a bad
//! step or data length: `msg_conversions::mono8_image`) is reported as `rejected input: ...` and
//! still handed to the core, which skips it, counts it by reason and widens the covariance; a
//! black, saturated or textureless image, one with a stamp not after the last, and one whose match
//! implies motion beyond the base's limits are skipped the same way. A skipped image never moves
//! the pose. No good image for `max_gap_s` is reported as a gap, during which `odom` and `/tf`
//! are not published (the status is): the pose is held, not known, and the consumers' staleness
//! checks must see that (the base stops, the pull ends). Images before the first valid
//! camera_info are refused (status OUTCOME_REFUSED). A camera_info or parameter change rebuilds the
//! core at the current pose (no jump; the covariance so far is carried). `~/reset` (std_srvs/Trigger)
//! puts the pose back at `initial_x_m`, `initial_y_m`, `initial_yaw_rad`.

// Product code: no bare unwrap() (an error carries its context); tests may unwrap.
#![cfg_attr(not(test), warn(clippy::unwrap_used))]

pub mod params;
pub mod session;

use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use epc_msgs::epc_msgs::msg::VisualOdometryStatus;
use epc_msgs::nav_msgs::msg::Odometry;
use epc_msgs::sensor_msgs::msg::{CameraInfo, Image};
use epc_msgs::std_srvs::srv::{Trigger, TriggerResponse};
use epc_msgs::tf2_msgs::msg::TFMessage;
use epc_ros::guard::InputGuard;
use epc_ros::log::Logger;
use epc_ros::params::ParamStore;
use epc_ros::{lock, qos, EpcNode, RosClock};
use futures::StreamExt;
use msg_conversions::time::{header, stamp_ns};
use msg_conversions::{
    image_view, mono8_image, odometry_sample_msg, pinhole_intrinsics, tf_message, transform_stamped_msg, OdometrySample,
};
use nalgebra::{Isometry2, Isometry3, Vector2, Vector3};
use robot_model::RobotModel;

pub use params::Params;
pub use session::{describe, Outcome, Report, Session};

/// Twist standard deviations published with `odom` (m/s, rad/s): the core does not estimate the
/// velocity's uncertainty; these are the wheel odometry's figures, documented as fixed.
pub const TWIST_STD: [f64; 2] = [0.01, 0.02];

/// `(x, y, yaw)` as a planar pose.
pub fn planar_pose(p: [f64; 3]) -> Isometry2<f64> {
    Isometry2::new(Vector2::new(p[0], p[1]), p[2])
}

/// A planar pose as an isometry in 3-D (z = 0, a rotation about z).
pub fn isometry3(p: &Isometry2<f64>) -> Isometry3<f64> {
    Isometry3::new(Vector3::new(p.translation.x, p.translation.y, 0.0), Vector3::z() * p.rotation.angle())
}

/// The Odometry of a report: `base_frame` in `odom_frame`, the core's pose covariance, the twist
/// in `base_frame` with [`TWIST_STD`].
pub fn odometry_of(report: &Report, stamp_ns: i64, odom_frame: &str, base_frame: &str, planar_var: f64) -> Odometry {
    let t = &report.twist_in_base;
    let mut twist_covariance = [0.0; 36];
    let [v, w] = TWIST_STD;
    for (i, var) in [v * v, v * v, planar_var, planar_var, planar_var, w * w].into_iter().enumerate() {
        twist_covariance[i * 7] = var;
    }
    let sample = OdometrySample {
        frame_from_child: isometry3(&report.odom_from_base),
        linear_child_m_per_s: Vector3::new(t.vx_m_per_s, t.vy_m_per_s, 0.0),
        angular_child_rad_per_s: Vector3::new(0.0, 0.0, t.wz_rad_per_s),
        pose_covariance: report.covariance,
        twist_covariance,
    };
    odometry_sample_msg(stamp_ns, odom_frame, base_frame, &sample)
}

/// The status message of a report.
pub fn status_of(
    report: &Report,
    stamp_ns: i64,
    odom_frame: &str,
    method: &str,
    images: u64,
    refused: u64,
) -> VisualOdometryStatus {
    let s = &report.skipped;
    let (position_std_m, yaw_std_rad) = report.std_xy_yaw();
    VisualOdometryStatus {
        header: header(stamp_ns, odom_frame),
        method: method.into(),
        outcome: match report.outcome {
            Outcome::Initialised => VisualOdometryStatus::OUTCOME_INITIALISED,
            Outcome::Tracked => VisualOdometryStatus::OUTCOME_TRACKED,
            Outcome::Skipped => VisualOdometryStatus::OUTCOME_SKIPPED,
            Outcome::Restarted => VisualOdometryStatus::OUTCOME_RESTARTED,
            Outcome::Refused => VisualOdometryStatus::OUTCOME_REFUSED,
        },
        reason: report.reason.clone(),
        inliers: report.inliers,
        in_gap: report.in_gap,
        since_good_image_s: report.since_good_image_s,
        images,
        refused,
        skipped_total: s.total(),
        skipped_wrong_encoding: s.wrong_encoding,
        skipped_wrong_size: s.wrong_size,
        skipped_too_dark: s.too_dark,
        skipped_saturated: s.saturated,
        skipped_textureless: s.textureless,
        skipped_stamp_not_increasing: s.stamp_not_increasing,
        skipped_no_match: s.no_match,
        skipped_motion_limits: s.motion_limits,
        skipped_internal: s.internal,
        gaps: report.gaps,
        restarts: report.restarts,
        distance_m: report.distance_m,
        turned_rad: report.turned_rad,
        position_std_m,
        yaw_std_rad,
    }
}

struct Outputs {
    odom: ros2_client::Publisher<Odometry>,
    tf: ros2_client::Publisher<TFMessage>,
    status: ros2_client::Publisher<VisualOdometryStatus>,
}

/// Turns each image into a report and publishes it.
struct ImageInput {
    session: Arc<Mutex<Session>>,
    guard: InputGuard,
    logger: Logger,
    store: Arc<ParamStore<Params>>,
    clock: RosClock,
    outputs: Outputs,
    topics: (String, String),
    images: u64,
    refused: u64,
    in_gap: bool,
    timing: Timing,
}

/// The timing report: per image, the wall time from receipt to the last publish, and the image's
/// age at receipt on the ROS clock (in lock step: how far the odometry lags the simulation).
struct Timing {
    process_us: Vec<f64>,
    age_ms: Vec<f64>,
    since: Instant,
}

impl Timing {
    fn new() -> Self {
        Self { process_us: Vec::new(), age_ms: Vec::new(), since: Instant::now() }
    }

    /// `p50 .. p99 .. max ..` of the samples (emptied).
    fn quantiles(v: &mut Vec<f64>, unit: &str) -> String {
        let mut v = std::mem::take(v);
        if v.is_empty() {
            return "none".into();
        }
        v.sort_by(f64::total_cmp);
        let q = |p: f64| v[((v.len() - 1) as f64 * p) as usize];
        format!("p50 {:.1} {unit} p99 {:.1} {unit} max {:.1} {unit}", q(0.5), q(0.99), v[v.len() - 1])
    }

    /// The report line once `period` has passed, else nothing.
    fn report(&mut self, period: Duration) -> Option<String> {
        let elapsed = self.since.elapsed();
        if elapsed < period || self.process_us.is_empty() {
            return None;
        }
        let n = self.process_us.len();
        let line = format!(
            "{n} images in {:.1} s wall: processing (receipt to the last publish) {}; image age at receipt (ROS clock - stamp) {}",
            elapsed.as_secs_f64(),
            Self::quantiles(&mut self.process_us, "us"),
            Self::quantiles(&mut self.age_ms, "ms"),
        );
        self.since = Instant::now();
        Some(line)
    }
}

impl ImageInput {
    async fn on_image(&mut self, msg: &Image) {
        let received = Instant::now();
        let p = self.store.snapshot();
        self.images += 1;
        let now_ns = self.clock.now_ns();
        let stamp = stamp_ns(&msg.header).unwrap_or(now_ns);
        self.timing.age_ms.push((now_ns - stamp) as f64 * 1e-6);
        let (report, method, rule_refused) = {
            let mut s = lock(&self.session);
            let size = s.intrinsics().map(|i| (i.width_px, i.height_px));
            let mut rule_refused = false;
            let view = match size {
                None => image_view(msg),
                Some((w, h)) => {
                    let logger = &self.logger;
                    match self.guard.admit(mono8_image(msg, w, h), |t| {
                        logger.warn(&format!("{t}; skipped (counted, the pose holds, the covariance widens)"))
                    }) {
                        Some(v) => v,
                        None => {
                            rule_refused = true;
                            image_view(msg)
                        }
                    }
                }
            };
            (s.on_image(&view, stamp as f64 * 1e-9), s.method_name(), rule_refused)
        };
        self.refused += u64::from(rule_refused);
        self.log(&report, rule_refused);
        // In a gap the pose is not known, only held: no odom and no /tf, so that every consumer's
        // staleness check fires (base_controller `odom_timeout_s` stops the base, cep_controller
        // `sensor_timeout_s` ends the pull) instead of driving on a frozen pose.
        if !report.in_gap {
            self.publish_pose(&report, stamp, &p).await;
        }
        let status = status_of(&report, stamp, &p.odom_frame, method, self.images, self.refused);
        if let Err(e) = self.outputs.status.async_publish(status).await {
            self.logger.warn_throttled("status_pub", &format!("cannot publish visual_odometry/status: {e:?}"));
        }
        self.timing.process_us.push(received.elapsed().as_secs_f64() * 1e6);
        if let Some(line) = self.timing.report(Duration::from_secs_f64(p.report_period_s)) {
            self.logger.info(&line);
        }
    }

    /// `odom` and (with `publish_tf`) the `odom -> base_link` transform of `report`.
    async fn publish_pose(&self, report: &Report, stamp: i64, p: &Params) {
        if let Err(e) = self
            .outputs
            .odom
            .async_publish(odometry_of(report, stamp, &p.odom_frame, &p.base_frame, p.vo.covariance.planar_var))
            .await
        {
            self.logger.warn_throttled("odom_pub", &format!("cannot publish odom: {e:?}"));
        }
        if p.publish_tf {
            let t = transform_stamped_msg(stamp, &p.odom_frame, &p.base_frame, &isometry3(&report.odom_from_base));
            if let Err(e) = self.outputs.tf.async_publish(tf_message(t)).await {
                self.logger.warn_throttled("tf_pub", &format!("cannot publish /tf: {e:?}"));
            }
        }
    }

    fn log(&mut self, r: &Report, rule_refused: bool) {
        let pose = |p: &Isometry2<f64>| {
            format!("({:.3}, {:.3}) m, {:.1} deg", p.translation.x, p.translation.y, p.rotation.angle().to_degrees())
        };
        match r.outcome {
            Outcome::Initialised => self.logger.info(&format!("tracking from {}", pose(&r.odom_from_base))),
            Outcome::Refused => self.logger.warn_throttled(
                "no_camera_info",
                &format!(
                    "image on {} before a valid camera_info on {}: not processed, the pose holds",
                    self.topics.0, self.topics.1
                ),
            ),
            Outcome::Skipped if !rule_refused => self.logger.warn_throttled(
                "skipped",
                &format!("image skipped: {}; the pose holds ({} skipped so far)", r.reason, r.skipped.total()),
            ),
            Outcome::Restarted => self.logger.warn(&format!(
                "tracking restarted after a gap ({}): the motion during the gap is lost, the covariance widens; at {}",
                r.reason,
                pose(&r.odom_from_base)
            )),
            _ => {}
        }
        if r.gap_started {
            self.logger.warn(&format!(
                "gap: no good image for {:.2} s (> max_gap_s); the pose holds at {} and odom and /tf are not published until tracking resumes ({} gaps so far)",
                r.since_good_image_s,
                pose(&r.odom_from_base),
                r.gaps
            ));
        }
        if self.in_gap && !r.in_gap {
            self.logger.info(&format!("tracking again after the gap, at {}", pose(&r.odom_from_base)));
        }
        self.in_gap = r.in_gap;
    }
}

fn spawn_images(node: &mut EpcNode<Params>, session: Arc<Mutex<Session>>) -> anyhow::Result<()> {
    let images = node.subscription::<Image>("floor_camera/image_raw", qos::sensor())?;
    let topics =
        (node.resolve("floor_camera/image_raw")?.to_string(), node.resolve("floor_camera/camera_info")?.to_string());
    let outputs = Outputs {
        odom: node.publisher("odom", qos::reliable())?,
        tf: node.publisher("/tf", qos::reliable_depth(100))?,
        status: node.publisher("visual_odometry/status", qos::reliable())?,
    };
    let mut input = ImageInput {
        session,
        guard: InputGuard::new(&topics.0),
        logger: node.logger(),
        store: node.param_store(),
        clock: node.clock(),
        outputs,
        topics,
        images: 0,
        refused: 0,
        in_gap: false,
        timing: Timing::new(),
    };
    tokio::spawn(async move {
        let mut stream = Box::pin(images.async_stream());
        while let Some(sample) = stream.next().await {
            match sample {
                Ok((msg, _)) => input.on_image(&msg).await,
                Err(e) => input
                    .logger
                    .warn_throttled("image_rx", &format!("floor_camera/image_raw: cannot read sample: {e:?}")),
            }
        }
    });
    Ok(())
}

fn spawn_camera_info(node: &mut EpcNode<Params>, session: Arc<Mutex<Session>>) -> anyhow::Result<()> {
    let infos = node.subscription::<CameraInfo>("floor_camera/camera_info", qos::sensor())?;
    let mut guard = InputGuard::new(&node.resolve("floor_camera/camera_info")?.to_string());
    let (logger, frame) = (node.logger(), node.params().camera_frame.clone());
    tokio::spawn(async move {
        let mut stream = Box::pin(infos.async_stream());
        while let Some(sample) = stream.next().await {
            let Ok((msg, _)) = sample else {
                logger.warn_throttled("camera_info_rx", "floor_camera/camera_info: cannot read sample");
                continue;
            };
            let Some(intrinsics) = guard.admit(pinhole_intrinsics(&msg, &frame), |t| {
                logger.warn(&format!("{t} (keeping the last intrinsics)"))
            }) else {
                continue;
            };
            let changed = lock(&session).set_intrinsics(intrinsics);
            match changed {
                Ok(true) => logger.info(&format!(
                    "camera_info: {} x {} px, fx {} fy {} cx {} cy {}: odometry built at the current pose",
                    intrinsics.width_px,
                    intrinsics.height_px,
                    intrinsics.fx_px,
                    intrinsics.fy_px,
                    intrinsics.cx_px,
                    intrinsics.cy_px
                )),
                Ok(false) => {}
                Err(e) => logger.warn_throttled(
                    "camera_info_vo",
                    &format!("camera_info refused by the odometry: {e} (keeping the last intrinsics)"),
                ),
            }
        }
    });
    Ok(())
}

fn spawn_reset(node: &mut EpcNode<Params>, session: Arc<Mutex<Session>>) -> anyhow::Result<()> {
    let reset = node.service_server::<Trigger>("~/reset")?;
    let (logger, store) = (node.logger(), node.param_store());
    tokio::spawn(epc_ros::service::serve::<Trigger, _, _>(reset, logger.clone(), "~/reset".into(), move |_| {
        let p = store.snapshot().initial_pose;
        lock(&session).reset(planar_pose(p));
        let message = format!(
            "odometry reset to ({}, {}) m, {} rad: counts and covariance cleared; the next good image starts tracking there",
            p[0], p[1], p[2]
        );
        logger.info(&format!("~/reset: {message}"));
        std::future::ready(TriggerResponse { success: true, message })
    }));
    Ok(())
}

/// Rebuilds the core at the current pose when the VO parameters change.
fn spawn_params(node: &mut EpcNode<Params>, session: Arc<Mutex<Session>>) {
    let (mut watch, logger, shutdown) = (node.params_watch(), node.logger(), node.shutdown());
    tokio::spawn(async move {
        loop {
            tokio::select! {
                changed = watch.changed() => if changed.is_err() { return },
                _ = shutdown.wait() => return,
            }
            let cfg = watch.borrow_and_update().vo.clone();
            match lock(&session).set_config(cfg) {
                Ok(true) => logger.info("odometry parameters changed: the odometry is rebuilt at the current pose"),
                Ok(false) => {}
                Err(e) => logger.warn(&format!("odometry parameters not applied: {e}")),
            }
        }
    });
}

/// Runs the node until SIGINT or SIGTERM.
pub async fn run() -> anyhow::Result<()> {
    let mut node = EpcNode::<Params>::from_env("visual_odometry")?;
    let logger = node.logger();
    let params = node.params();
    let model = if params.urdf_path.is_empty() {
        RobotModel::epc_robot()?
    } else {
        RobotModel::from_urdf_file(&params.urdf_path)?
    };
    let base_from_camera = model.chain(&params.base_frame, &params.camera_frame)?.fk(&[])?;
    let session = Session::new(params.vo.clone(), base_from_camera, planar_pose(params.initial_pose))?;
    let session = Arc::new(Mutex::new(session));
    spawn_camera_info(&mut node, Arc::clone(&session))?;
    spawn_images(&mut node, Arc::clone(&session))?;
    spawn_reset(&mut node, Arc::clone(&session))?;
    spawn_params(&mut node, Arc::clone(&session));
    let t = base_from_camera.translation;
    logger.info(&format!(
        "ready: {} (use_sim_time={}, method {}, camera {} at ({:.3}, {:.3}, {:.3}) m in {}, waiting for camera_info)",
        node.fully_qualified_name(),
        node.clock().is_sim(),
        lock(&session).method_name(),
        params.camera_frame,
        t.x,
        t.y,
        t.z,
        params.base_frame
    ));
    node.shutdown().wait().await;
    logger.info("shutting down");
    Ok(())
}
