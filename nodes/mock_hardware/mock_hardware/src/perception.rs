//! The perception sensors (paper sec. II-A) as the robot's drivers would publish them: the
//! tilting laser's assembled sweeps on `tilt_laser/points` (sensor_msgs/PointCloud2, frame
//! `base_link`, stamped at the sweep's last scan) and the front camera on
//! `front_camera/image_raw` (sensor_msgs/Image, rgb8, frame `front_camera_optical_frame`) with
//! `front_camera/camera_info`, in sim time (`mock_hardware_core::perception`).
//!
//! The physics thread only keeps the schedules: on a scan or frame step it poses the scene (the
//! URDF visuals at their true poses, ~30 us) and queues it with the sensor pose; this module's
//! thread casts the rays and publishes. If the thread falls behind (queue of 64 full) the job is
//! dropped and counted: the physics never waits for a sensor. The noise streams are seeded from
//! the simulation's seed and consumed in job order, so a lock-step run is reproducible.

use std::sync::mpsc;
use std::time::{Duration, Instant};

use epc_msgs::sensor_msgs::msg::{CameraInfo, Image, PointCloud2};
use epc_ros::log::Logger;
use epc_ros::EpcNode;
use mock_hardware_core::perception::{
    FloorPattern, FrontCamera, FrontCameraConfig, ScanSchedule, Scene, SweepAssembler, TiltLaser, TiltLaserConfig,
};
use mock_hardware_core::Simulation;
use msg_conversions::{camera_info_msg, point_cloud2_xyz_msg, rgb8_image_msg, PinholeIntrinsics};
use nalgebra::Isometry3;
use robot_model::frames;

use crate::distribution;

/// Seeds of the sensors' noise streams, offset from the simulation's seed.
const LASER_SEED_OFFSET: u64 = 0x1a5e;
const CAMERA_SEED_OFFSET: u64 = 0xca3e;

/// What the sensor thread is asked to do.
enum Job {
    /// One laser scan from `world_from_laser`; `closes_sweep` publishes the cloud in `base_link`
    /// at `world_from_base`.
    Scan {
        scene: Scene,
        world_from_laser: Isometry3<f64>,
        world_from_base: Isometry3<f64>,
        stamp_ns: i64,
        closes_sweep: bool,
    },
    /// One front camera frame.
    Frame { scene: Scene, world_from_optical: Isometry3<f64>, stamp_ns: i64 },
    /// The simulation was reset: drop the sweep in progress.
    Reset,
}

/// Which sensors run.
#[derive(Debug, Clone, Copy)]
pub struct Enabled {
    /// The tilting laser.
    pub laser: Option<TiltLaserConfig>,
    /// The front camera.
    pub camera: Option<FrontCameraConfig>,
}

/// The physics thread's side: the schedules and the queue.
pub struct PerceptionFeed {
    laser: Option<ScanSchedule>,
    camera_period_steps: Option<u64>,
    tx: mpsc::SyncSender<Job>,
    /// The laser tilt of the last scan (rad), for `/tf`.
    pub tilt_rad: f64,
    dropped: u64,
    cost_us: Vec<f64>,
}

impl PerceptionFeed {
    /// At the state of `step` (since the reset; sim time `now_ns`): a scan and/or a frame queued
    /// when they are due.
    pub fn on_step(&mut self, sim: &Simulation, step: u64, now_ns: i64) {
        let tick = self.laser.and_then(|s| s.on_step(step));
        let frame = self.camera_period_steps.is_some_and(|p| step.is_multiple_of(p));
        if tick.is_none() && !frame {
            return;
        }
        let t0 = Instant::now();
        let scene = sim.scene(FloorPattern::default());
        if let Some(t) = tick {
            self.tilt_rad = t.tilt_rad;
            let poses = sim.world_from_laser_joint().and_then(|(j, axis)| {
                Ok((TiltLaser::world_from_laser(&j, &axis, t.tilt_rad), sim.world_from_link(frames::BASE)?))
            });
            if let Ok((world_from_laser, world_from_base)) = poses {
                let job = Job::Scan {
                    scene: scene.clone(),
                    world_from_laser,
                    world_from_base,
                    stamp_ns: now_ns,
                    closes_sweep: t.closes_sweep,
                };
                self.send(job);
            }
        }
        if frame {
            if let Ok(world_from_optical) = sim.world_from_link(frames::FRONT_CAMERA_OPTICAL) {
                self.send(Job::Frame { scene, world_from_optical, stamp_ns: now_ns });
            }
        }
        self.cost_us.push(t0.elapsed().as_secs_f64() * 1e6);
    }

    fn send(&mut self, job: Job) {
        if self.tx.try_send(job).is_err() {
            self.dropped += 1;
        }
    }

    /// The simulation was reset: the sweep in progress is dropped.
    pub fn clear(&mut self) {
        let _ = self.tx.try_send(Job::Reset);
    }

    /// `, perception: physics-thread cost p50 .. us, N jobs dropped` (emptied).
    pub fn report(&mut self) -> String {
        let cost = distribution("perception in the physics thread", &mut self.cost_us);
        match std::mem::take(&mut self.dropped) {
            0 => cost,
            n => format!("{cost}, {n} perception jobs dropped (sensor thread behind)"),
        }
    }
}

struct Outputs {
    cloud: ros2_client::Publisher<PointCloud2>,
    image: ros2_client::Publisher<Image>,
    info: ros2_client::Publisher<CameraInfo>,
}

/// Starts the sensor thread when a sensor is enabled.
pub fn start(
    node: &mut EpcNode<crate::Params>,
    enabled: Enabled,
    sim: &Simulation,
    report_period: Duration,
) -> anyhow::Result<Option<(PerceptionFeed, std::thread::JoinHandle<()>)>> {
    if enabled.laser.is_none() && enabled.camera.is_none() {
        return Ok(None);
    }
    let dt_s = sim.config().dt_s;
    let seed = sim.config().seed;
    let laser = match enabled.laser {
        Some(cfg) => {
            cfg.validate(sim.laser_tilt_limits_rad()?)?;
            Some((ScanSchedule::new(&cfg, dt_s)?, TiltLaser::new(cfg, seed.wrapping_add(LASER_SEED_OFFSET))))
        }
        None => None,
    };
    let camera = match enabled.camera {
        Some(cfg) => Some(FrontCamera::new(cfg, seed.wrapping_add(CAMERA_SEED_OFFSET))?),
        None => None,
    };
    let camera_period_steps = camera.as_ref().map(|c| ((1.0 / c.config().rate_hz) / dt_s).round().max(1.0) as u64);
    let outputs = Outputs {
        cloud: node.publisher("tilt_laser/points", epc_ros::qos::reliable_depth(2))?,
        image: node.publisher("front_camera/image_raw", epc_ros::qos::reliable_depth(2))?,
        info: node.publisher("front_camera/camera_info", epc_ros::qos::reliable_depth(2))?,
    };
    let (tx, rx) = mpsc::sync_channel::<Job>(64);
    let logger = node.logger();
    let schedule = laser.as_ref().map(|(s, _)| *s);
    let thread = std::thread::Builder::new()
        .name("perception".into())
        .spawn(move || sensor_thread(laser.map(|(_, l)| l), camera, outputs, rx, logger, report_period))?;
    let feed =
        PerceptionFeed { laser: schedule, camera_period_steps, tx, tilt_rad: 0.0, dropped: 0, cost_us: Vec::new() };
    Ok(Some((feed, thread)))
}

fn intrinsics(camera: &FrontCamera) -> PinholeIntrinsics {
    let p = camera.pinhole();
    PinholeIntrinsics {
        width_px: p.width_px,
        height_px: p.height_px,
        fx_px: p.f_px,
        fy_px: p.f_px,
        cx_px: p.cx_px,
        cy_px: p.cy_px,
    }
}

fn sensor_thread(
    mut laser: Option<TiltLaser>,
    mut camera: Option<FrontCamera>,
    outputs: Outputs,
    rx: mpsc::Receiver<Job>,
    logger: Logger,
    report_period: Duration,
) {
    let mut sweep = SweepAssembler::default();
    let (mut scan_us, mut frame_us, mut clouds, mut frames_out) = (Vec::new(), Vec::new(), 0u64, 0u64);
    let mut report_at = Instant::now() + report_period;
    loop {
        match rx.recv_timeout(Duration::from_millis(200)) {
            Ok(Job::Reset) => sweep.clear(),
            Ok(Job::Scan { scene, world_from_laser, world_from_base, stamp_ns, closes_sweep }) => {
                let Some(l) = laser.as_mut() else { continue };
                let t0 = Instant::now();
                sweep.push(l.scan(&scene, &world_from_laser));
                scan_us.push(t0.elapsed().as_secs_f64() * 1e6);
                if closes_sweep {
                    let cloud = sweep.finish(&world_from_base);
                    let msg = point_cloud2_xyz_msg(stamp_ns, frames::BASE, &cloud.points);
                    if let Err(e) = outputs.cloud.publish(msg) {
                        logger.warn_throttled("cloud_pub", &format!("cannot publish tilt_laser/points: {e:?}"));
                    }
                    clouds += 1;
                }
            }
            Ok(Job::Frame { scene, world_from_optical, stamp_ns }) => {
                let Some(c) = camera.as_mut() else { continue };
                let t0 = Instant::now();
                let img = c.render(&scene, &world_from_optical);
                frame_us.push(t0.elapsed().as_secs_f64() * 1e6);
                let frame = frames::FRONT_CAMERA_OPTICAL;
                if let Err(e) = outputs.image.publish(rgb8_image_msg(stamp_ns, frame, img.width, img.height, img.data))
                {
                    logger.warn_throttled("front_pub", &format!("cannot publish front_camera/image_raw: {e:?}"));
                }
                let _ = outputs.info.publish(camera_info_msg(stamp_ns, frame, &intrinsics(c)));
                frames_out += 1;
            }
            Err(mpsc::RecvTimeoutError::Timeout) => {}
            Err(mpsc::RecvTimeoutError::Disconnected) => break,
        }
        if Instant::now() >= report_at && (clouds > 0 || frames_out > 0 || !scan_us.is_empty()) {
            logger.info(&format!(
                "perception: {clouds} laser sweeps, {frames_out} front camera frames{}{}",
                distribution("laser scan", &mut scan_us),
                distribution("front camera render", &mut frame_us)
            ));
            (clouds, frames_out, report_at) = (0, 0, Instant::now() + report_period);
        }
    }
}
