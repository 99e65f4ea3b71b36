//! The floor camera (paper sec. III: a floor-facing camera with a light ring under the base) as
//! the robot's camera driver would publish it: `floor_camera/image_raw` (sensor_msgs/Image,
//! mono8, frame `floor_camera_optical_frame`, stamped at the middle of the exposure) and
//! `floor_camera/camera_info` (the same stamp), at the camera's rate in sim time.
//!
//! The physics thread only keeps the schedule ([`ExposureSchedule`]): on the two steps of an
//! exposure (its start and its end) it reads the true pose of `base_link` and sends the pair to
//! this module's thread, which renders the image from those true poses
//! (`mock_hardware_core::floor_camera::FloorCamera`: supersampled, motion blur over the
//! exposure, vignetting, gain drift, noise) and publishes it. So a render (1-3 ms) never delays
//! a 1 ms physics step. If the thread falls behind (queue of 2 full), the frame is dropped and
//! counted: the physics never waits for the camera. Rendering is deterministic given the poses
//! (the sensor noise is one seeded stream, consumed in frame order).

use std::sync::mpsc;
use std::time::{Duration, Instant};

use epc_msgs::sensor_msgs::msg::{CameraInfo, Image};
use epc_ros::log::Logger;
use epc_ros::EpcNode;
use mock_hardware_core::floor_camera::{Exposure, ExposureSchedule, FloorCamera, FloorCameraConfig};
use msg_conversions::{camera_info_msg, mono8_image_msg, PinholeIntrinsics};
use nalgebra::Isometry3;
use robot_model::frames;

use crate::{distribution, Params};

/// What the physics thread keeps of the camera: the schedule and the queue to the camera thread.
pub struct CameraFeed {
    schedule: ExposureSchedule,
    base_from_camera: Isometry3<f64>,
    tx: mpsc::SyncSender<Exposure>,
    /// Frames dropped because the camera thread was behind.
    pub dropped: u64,
    /// Physics-thread cost of the camera on its two steps per frame (us).
    pub cost_us: Vec<f64>,
}

impl CameraFeed {
    /// At the state of `step` (sim time `now_ns`): the pose on an exposure's start and end steps,
    /// and the finished exposure queued for rendering. `world_from_base` reads the true pose.
    pub fn on_step(&mut self, step: u64, now_ns: i64, world_from_base: impl FnOnce() -> Option<Isometry3<f64>>) {
        let phase = step % self.schedule.period_steps();
        if phase != 0 && phase != self.schedule.exposure_steps() {
            return;
        }
        let t0 = Instant::now();
        let base_from_camera = self.base_from_camera;
        let exposure =
            self.schedule.on_step(step, now_ns as f64 * 1e-9, || world_from_base().map(|b| b * base_from_camera));
        if let Some(e) = exposure {
            if self.tx.try_send(e).is_err() {
                self.dropped += 1;
            }
        }
        self.cost_us.push(t0.elapsed().as_secs_f64() * 1e6);
    }

    /// Drops the exposure in progress (the simulation was reset).
    pub fn clear(&mut self) {
        self.schedule.clear();
    }

    /// `, floor camera: physics-thread cost p50 .. p99 .. max .. us, N dropped` (emptied).
    pub fn report(&mut self) -> String {
        let cost = distribution("floor camera in the physics thread", &mut self.cost_us);
        let dropped = std::mem::take(&mut self.dropped);
        if dropped > 0 {
            format!("{cost}, {dropped} camera frames dropped (camera thread behind)")
        } else {
            cost
        }
    }
}

/// The camera's publishers.
struct CameraOutputs {
    image: ros2_client::Publisher<Image>,
    info: ros2_client::Publisher<CameraInfo>,
}

/// Starts the camera thread; returns the physics thread's side and the thread. The image and
/// camera_info are published reliable, keep last 5: a reliable writer matches rclpy's default
/// (reliable) subscriptions and best-effort `qos_profile_sensor_data` ones alike.
pub fn start(
    node: &mut EpcNode<Params>,
    cfg: FloorCameraConfig,
    base_from_camera: Isometry3<f64>,
    dt_s: f64,
    report_period: Duration,
) -> anyhow::Result<(CameraFeed, std::thread::JoinHandle<()>)> {
    let schedule = ExposureSchedule::new(&cfg, dt_s)?;
    let camera = FloorCamera::new(cfg)?;
    let outputs = CameraOutputs {
        image: node.publisher("floor_camera/image_raw", epc_ros::qos::reliable_depth(5))?,
        info: node.publisher("floor_camera/camera_info", epc_ros::qos::reliable_depth(5))?,
    };
    let (tx, rx) = mpsc::sync_channel::<Exposure>(2);
    let logger = node.logger();
    let thread = std::thread::Builder::new()
        .name("floor_camera".into())
        .spawn(move || camera_thread(camera, outputs, rx, logger, report_period))?;
    Ok((CameraFeed { schedule, base_from_camera, tx, dropped: 0, cost_us: Vec::new() }, thread))
}

/// The camera's pose source for [`CameraFeed::on_step`].
pub fn world_from_base(sim: &mock_hardware_core::Simulation) -> Option<Isometry3<f64>> {
    sim.world_from_link(frames::BASE).ok()
}

fn camera_thread(
    mut camera: FloorCamera,
    outputs: CameraOutputs,
    rx: mpsc::Receiver<Exposure>,
    logger: Logger,
    report_period: Duration,
) {
    let c = camera.config().camera_info();
    let intrinsics = PinholeIntrinsics {
        width_px: c.width,
        height_px: c.height,
        fx_px: c.k[0],
        fy_px: c.k[4],
        cx_px: c.k[2],
        cy_px: c.k[5],
    };
    let (mut render_us, mut publish_us, mut frames) = (Vec::new(), Vec::new(), 0u64);
    let (mut since, mut report_at) = (Instant::now(), Instant::now() + report_period);
    loop {
        match rx.recv_timeout(Duration::from_millis(200)) {
            Ok(e) => {
                let t0 = Instant::now();
                let rendered = camera.render(&e.world_from_camera_at_start, &e.world_from_camera_at_end, e.start_s);
                let t1 = Instant::now();
                match rendered {
                    Ok(img) => {
                        let stamp_ns = (e.mid_s * 1e9).round() as i64;
                        let image =
                            mono8_image_msg(stamp_ns, frames::FLOOR_CAMERA_OPTICAL, img.width, img.height, img.data);
                        if let Err(err) = outputs.image.publish(image) {
                            logger.warn_throttled(
                                "image_pub",
                                &format!("cannot publish floor_camera/image_raw: {err:?}"),
                            );
                        }
                        let info = camera_info_msg(stamp_ns, frames::FLOOR_CAMERA_OPTICAL, &intrinsics);
                        if let Err(err) = outputs.info.publish(info) {
                            logger.warn_throttled(
                                "info_pub",
                                &format!("cannot publish floor_camera/camera_info: {err:?}"),
                            );
                        }
                        render_us.push((t1 - t0).as_secs_f64() * 1e6);
                        publish_us.push(t1.elapsed().as_secs_f64() * 1e6);
                        frames += 1;
                    }
                    Err(err) => logger.warn_throttled("render", &format!("floor camera frame not rendered: {err}")),
                }
            }
            Err(mpsc::RecvTimeoutError::Timeout) => {}
            Err(mpsc::RecvTimeoutError::Disconnected) => break,
        }
        if Instant::now() >= report_at && frames > 0 {
            logger.info(&format!(
                "floor camera: {frames} frames in {:.1} s wall{}{}",
                since.elapsed().as_secs_f64(),
                distribution("render", &mut render_us),
                distribution("publish (image + camera_info)", &mut publish_us),
            ));
            frames = 0;
            (since, report_at) = (Instant::now(), Instant::now() + report_period);
        }
    }
}
