//! `click_ui`: the handle click-to-3D interface of the paper (sec. II-A: "the user clicks on a
//! location in an image from the robot's camera; the 3D location is the point in the tilting
//! laser's point cloud closest to the ray through that pixel") as a ROS 2 node.
//!
//! It keeps the newest front camera intrinsics (`front_camera/camera_info`), the newest laser
//! cloud (`tilt_laser/points`) and the transform tree (`/tf`, `/tf_static`); `~/pixel_to_point`
//! (epc_msgs/PixelToPoint) turns a pixel into the cloud's point at its ray
//! (`click_ui_core::pick`: the camera's optical frame registered with the cloud's frame through
//! tf) and, when asked, publishes it on `clicked_point` (geometry_msgs/PointStamped, RViz's
//! convention); a point RViz's "Publish Point" tool sends on `/clicked_point` is taken as the
//! selected handle too and published on `clicked_point`. Interfaces and parameters:
//! `docs/nodes/click_ui.md`.
//!
//! Input policy: a camera_info the rule refuses (`msg_conversions::pinhole_intrinsics`), a cloud
//! the PointCloud2 rule refuses (`msg_conversions::xyz_points`), a transform the TF rule refuses
//! and a non-finite or frameless `/clicked_point` are logged (`rejected input: ...`) and dropped:
//! the last good ones stay. A pick is refused with the reason when there is no camera_info, no
//! cloud, a stale cloud (`max_cloud_age_s`) or a stale `/tf` transform on the chain
//! (`max_tf_age_s`), no chain between the camera and the cloud, a pixel outside the image or no
//! cloud point near the ray; nothing is published then.

// Product code: no bare unwrap() (an error carries its context); tests may unwrap.
#![cfg_attr(not(test), warn(clippy::unwrap_used))]

pub mod params;
mod web;

use std::sync::{Arc, Mutex};

use click_ui_core::{pick, Intrinsics, TransformTree};
use epc_msgs::epc_msgs::action::OpenMechanism;
use epc_msgs::epc_msgs::srv::{PixelToPoint, PixelToPointResponse};
use epc_msgs::geometry_msgs::msg::PointStamped;
use epc_msgs::sensor_msgs::msg::{CameraInfo, Image, PointCloud2};
use epc_msgs::tf2_msgs::msg::TFMessage;
use epc_ros::guard::InputGuard;
use epc_ros::log::Logger;
use epc_ros::{lock, qos, EpcNode, RosClock};
use futures::StreamExt;
use msg_conversions::time::{header, stamp_ns};
use msg_conversions::{first_non_finite, pinhole_intrinsics, point_msg, transform_from_msg, xyz_points};
use nalgebra::Point3;

pub use params::Params;

/// The newest cloud.
pub(crate) struct Cloud {
    pub(crate) points: Vec<Point3<f32>>,
    frame: String,
    pub(crate) stamp_ns: i64,
}

/// What the node knows.
#[derive(Default)]
pub(crate) struct State {
    pub(crate) intrinsics: Option<Intrinsics>,
    pub(crate) cloud: Option<Cloud>,
    tf: TransformTree,
    pub(crate) web: web::WebState,
}

/// A pick's answer, or why there is none.
pub(crate) fn answer(
    state: &State,
    params: &Params,
    now_ns: i64,
    u: f64,
    v: f64,
) -> Result<(PointStamped, click_ui_core::Pick), String> {
    let k = state.intrinsics.ok_or("no camera_info received yet on front_camera/camera_info")?;
    let cloud = state.cloud.as_ref().ok_or("no cloud received yet on tilt_laser/points")?;
    let age_s = (now_ns - cloud.stamp_ns) as f64 * 1e-9;
    if age_s > params.max_cloud_age_s {
        // Sim-time stamps against the wall clock differ by decades: say which setting is off.
        let hint = if age_s > 1e6 { " (its stamps are sim time: is use_sim_time set?)" } else { "" };
        return Err(format!("the cloud is stale: {age_s:.1} s old (max_cloud_age_s {}){hint}", params.max_cloud_age_s));
    }
    let l = state.tf.lookup(&cloud.frame, &params.camera_frame).map_err(|e| e.to_string())?;
    if let Some(stamp) = l.oldest_dynamic_stamp_ns {
        let tf_age_s = (now_ns - stamp) as f64 * 1e-9;
        if tf_age_s > params.max_tf_age_s {
            return Err(format!(
                "the transform {} -> {} is stale: {tf_age_s:.1} s old (max_tf_age_s {})",
                cloud.frame, params.camera_frame, params.max_tf_age_s
            ));
        }
    }
    let p = pick(u, v, &k, &l.target_from_source, &cloud.points, &params.pick).map_err(|e| e.to_string())?;
    Ok((PointStamped { header: header(cloud.stamp_ns, &cloud.frame), point: point_msg(&p.point) }, p))
}

fn spawn_camera_info(node: &mut EpcNode<Params>, state: Arc<Mutex<State>>) -> anyhow::Result<()> {
    let infos = node.subscription::<CameraInfo>("front_camera/camera_info", qos::sensor())?;
    let mut guard = InputGuard::new(&node.resolve("front_camera/camera_info")?.to_string());
    let (logger, frame) = (node.logger(), node.params().camera_frame.clone());
    tokio::spawn(async move {
        let mut stream = Box::pin(infos.async_stream());
        while let Some(sample) = stream.next().await {
            let Ok((msg, _)) = sample else {
                logger.warn_throttled("camera_info_rx", "front_camera/camera_info: cannot read sample");
                continue;
            };
            let Some(c) = guard.admit(pinhole_intrinsics(&msg, &frame), |t| {
                logger.warn(&format!("{t} (keeping the last intrinsics)"))
            }) else {
                continue;
            };
            let k = Intrinsics {
                width_px: c.width_px,
                height_px: c.height_px,
                fx_px: c.fx_px,
                fy_px: c.fy_px,
                cx_px: c.cx_px,
                cy_px: c.cy_px,
            };
            let first = lock(&state).intrinsics.replace(k).is_none();
            if first {
                logger.info(&format!(
                    "camera_info: {} x {} px, fx {:.2}, fy {:.2}",
                    k.width_px, k.height_px, k.fx_px, k.fy_px
                ));
            }
        }
    });
    Ok(())
}

/// `front_camera/image_raw` for the page: rgb8, tightly packed or padded rows.
fn spawn_image(node: &mut EpcNode<Params>, state: Arc<Mutex<State>>) -> anyhow::Result<()> {
    let images = node.subscription::<Image>("front_camera/image_raw", qos::sensor())?;
    let mut guard = InputGuard::new(&node.resolve("front_camera/image_raw")?.to_string());
    let logger = node.logger();
    tokio::spawn(async move {
        let mut stream = Box::pin(images.async_stream());
        while let Some(sample) = stream.next().await {
            let Ok((msg, _)) = sample else {
                logger.warn_throttled("image_rx", "front_camera/image_raw: cannot read sample");
                continue;
            };
            let Some(frame) = guard.admit(rgb8_pixels(&msg), |t| logger.warn(&format!("{t} (keeping the last image)")))
            else {
                continue;
            };
            lock(&state).web.image = Some(frame);
        }
    });
    Ok(())
}

/// The tightly packed pixels and stamp of an rgb8 image (its rows may be padded).
fn rgb8_pixels(msg: &Image) -> Result<(u32, u32, Vec<u8>, i64), String> {
    if msg.encoding != msg_conversions::RGB8 {
        return Err(format!("field `encoding` is `{}`; expected `rgb8`", msg.encoding));
    }
    let (w, h, step) = (msg.width as usize, msg.height as usize, msg.step as usize);
    if w == 0 || h == 0 || step < 3 * w || msg.data.len() != step * h {
        return Err(format!("{} x {} px, step {}, {} bytes: inconsistent sizes", w, h, step, msg.data.len()));
    }
    let stamp = stamp_ns(&msg.header).ok_or("field `header.stamp` is zero")?;
    let data = msg.data.chunks(step).flat_map(|row| row[..3 * w].iter().copied()).collect();
    Ok((msg.width, msg.height, data, stamp))
}

fn spawn_cloud(node: &mut EpcNode<Params>, state: Arc<Mutex<State>>) -> anyhow::Result<()> {
    let clouds = node.subscription::<PointCloud2>("tilt_laser/points", qos::reliable_depth(2))?;
    let mut guard = InputGuard::new(&node.resolve("tilt_laser/points")?.to_string());
    let logger = node.logger();
    tokio::spawn(async move {
        let mut stream = Box::pin(clouds.async_stream());
        let mut first = true;
        while let Some(sample) = stream.next().await {
            let Ok((msg, _)) = sample else {
                logger.warn_throttled("cloud_rx", "tilt_laser/points: cannot read sample");
                continue;
            };
            let read = xyz_points(&msg).and_then(|p| {
                stamp_ns(&msg.header).map(|s| (p, s)).ok_or(msg_conversions::InputError::WrongValue {
                    field: "header.stamp".into(),
                    got: format!("{:?}", msg.header.stamp),
                    expected: "a valid time".into(),
                })
            });
            let Some((points, stamp)) = guard.admit(read, |t| logger.warn(&format!("{t} (keeping the last cloud)")))
            else {
                continue;
            };
            let n = points.points.len();
            lock(&state).cloud =
                Some(Cloud { points: points.points, frame: msg.header.frame_id.clone(), stamp_ns: stamp });
            // Logged once the cloud is stored: a client that waits for this line may pick at once
            // (logged before, a loaded fresh-machine run's pick 'had no cloud yet').
            if first {
                logger.info(&format!("first cloud: {n} points in {}", msg.header.frame_id));
                first = false;
            }
        }
    });
    Ok(())
}

fn spawn_tf(
    node: &mut EpcNode<Params>,
    state: Arc<Mutex<State>>,
    topic: &'static str,
    is_static: bool,
) -> anyhow::Result<()> {
    let qos = if is_static { qos::latched() } else { qos::reliable_depth(100) };
    let sub = node.subscription::<TFMessage>(topic, qos)?;
    let mut guard = InputGuard::new(topic);
    let logger = node.logger();
    tokio::spawn(async move {
        let mut stream = Box::pin(sub.async_stream());
        while let Some(sample) = stream.next().await {
            let Ok((msg, _)) = sample else {
                logger.warn_throttled("tf_rx", &format!("{topic}: cannot read sample"));
                continue;
            };
            let mut s = lock(&state);
            for t in &msg.transforms {
                let Some(t) = guard.admit(transform_from_msg(t), |r| logger.warn(&format!("{r} (transform dropped)")))
                else {
                    continue;
                };
                if let Err(e) = s.tf.set(&t.parent, &t.child, t.parent_from_child, t.stamp_ns, is_static) {
                    logger.warn_throttled("tf_loop", &format!("{topic}: {e} (transform dropped)"));
                }
            }
        }
    });
    Ok(())
}

/// RViz's `/clicked_point` taken as the handle and published on `clicked_point`. In the root
/// namespace `clicked_point` is `/clicked_point` itself: the click is already there, and
/// republishing it would feed the node its own output without end (measured: 150,000 log lines
/// and a saturated DDS in a 30 s run), so it is only logged.
fn spawn_rviz_clicks(node: &mut EpcNode<Params>, out: Arc<ros2_client::Publisher<PointStamped>>) -> anyhow::Result<()> {
    let clicks = node.subscription::<PointStamped>("/clicked_point", qos::reliable())?;
    let mut guard = InputGuard::new("/clicked_point");
    let logger = node.logger();
    let same_topic = node.resolve("clicked_point")?.to_string() == "/clicked_point";
    if same_topic {
        logger.info("clicked_point is /clicked_point (root namespace): RViz clicks are not republished");
    }
    tokio::spawn(async move {
        let mut stream = Box::pin(clicks.async_stream());
        while let Some(sample) = stream.next().await {
            let Ok((msg, _)) = sample else {
                logger.warn_throttled("click_rx", "/clicked_point: cannot read sample");
                continue;
            };
            let checked = match (first_non_finite(&msg), msg.header.frame_id.is_empty()) {
                (Some((field, value)), _) => Err(format!("field `{field}` is {value} (not finite)")),
                (None, true) => Err("field `header.frame_id` is empty".to_string()),
                (None, false) => Ok(()),
            };
            if guard.admit(checked, |t| logger.warn(&format!("{t} (click dropped)"))).is_none() {
                continue;
            }
            let p = &msg.point;
            logger
                .info(&format!("handle from RViz: ({:.3}, {:.3}, {:.3}) m in {}", p.x, p.y, p.z, msg.header.frame_id));
            if same_topic {
                continue;
            }
            if let Err(e) = out.async_publish(msg).await {
                logger.warn_throttled("clicked_pub", &format!("cannot publish clicked_point: {e:?}"));
            }
        }
    });
    Ok(())
}

fn spawn_service(
    node: &mut EpcNode<Params>,
    state: Arc<Mutex<State>>,
    out: Arc<ros2_client::Publisher<PointStamped>>,
    clock: RosClock,
    logger: Logger,
) -> anyhow::Result<()> {
    let server = node.service_server::<PixelToPoint>("~/pixel_to_point")?;
    let store = node.param_store();
    tokio::spawn(epc_ros::service::serve::<PixelToPoint, _, _>(
        server,
        logger.clone(),
        "~/pixel_to_point".into(),
        move |req| {
            let (state, out, logger, params) = (Arc::clone(&state), Arc::clone(&out), logger.clone(), store.snapshot());
            let now = clock.now_ns();
            async move {
                let result = answer(&lock(&state), &params, now, req.u, req.v);
                match result {
                    Ok((point, p)) => {
                        let message = format!(
                        "pixel ({}, {}) -> ({:.3}, {:.3}, {:.3}) m in {}, {:.3} m away, {:.1} mm off the ray, {} points",
                        req.u, req.v, p.point.x, p.point.y, p.point.z, point.header.frame_id, p.range_m, p.ray_distance_m * 1e3, p.support
                    );
                        logger.info(&format!("~/pixel_to_point: {message}"));
                        if req.publish {
                            if let Err(e) = out.async_publish(point.clone()).await {
                                logger.warn_throttled("clicked_pub", &format!("cannot publish clicked_point: {e:?}"));
                            }
                        }
                        PixelToPointResponse {
                            success: true,
                            message,
                            point,
                            range: p.range_m,
                            ray_distance: p.ray_distance_m,
                            support: p.support as u32,
                        }
                    }
                    Err(message) => {
                        logger.warn(&format!("~/pixel_to_point: pixel ({}, {}) refused: {message}", req.u, req.v));
                        PixelToPointResponse { success: false, message, ..Default::default() }
                    }
                }
            }
        },
    ));
    Ok(())
}

/// Logs how many subscribers of `clicked_point` the node's DDS participant has discovered, at
/// start and whenever it changes (checked every 0.5 s). A pick is published once: a subscriber
/// not discovered yet does not get it, even when its side already lists our publisher.
fn spawn_subscriber_report(readers: epc_ros::reply::TopicReaders, logger: Logger) {
    tokio::spawn(async move {
        let mut last = None;
        let mut tick = tokio::time::interval(std::time::Duration::from_millis(500));
        loop {
            tick.tick().await;
            let n = readers.count();
            if last != Some(n) {
                logger.info(&format!("clicked_point: {n} subscriber(s) discovered"));
                last = Some(n);
            }
        }
    });
}

/// Runs the node until SIGINT or SIGTERM.
pub async fn run() -> anyhow::Result<()> {
    let mut node = EpcNode::<Params>::from_env("click_ui")?;
    let logger = node.logger();
    let state = Arc::new(Mutex::new(State::default()));
    let out = Arc::new(node.publisher::<PointStamped>("clicked_point", qos::reliable())?);
    spawn_subscriber_report(node.topic_readers("clicked_point")?, logger.clone());
    spawn_camera_info(&mut node, Arc::clone(&state))?;
    spawn_cloud(&mut node, Arc::clone(&state))?;
    spawn_tf(&mut node, Arc::clone(&state), "/tf", false)?;
    spawn_tf(&mut node, Arc::clone(&state), "/tf_static", true)?;
    spawn_rviz_clicks(&mut node, Arc::clone(&out))?;
    spawn_image(&mut node, Arc::clone(&state))?;
    let clock = node.clock();
    spawn_service(&mut node, Arc::clone(&state), Arc::clone(&out), clock.clone(), logger.clone())?;
    let params = node.params();
    let page = if params.http_port > 0 {
        let action = Arc::new(node.action_client::<OpenMechanism>("open_mechanism")?);
        let web = web::Web {
            state: Arc::clone(&state),
            store: node.param_store(),
            clock,
            out,
            action,
            logger: logger.clone(),
        };
        let addr = format!("{}:{}", params.http_address, params.http_port);
        let listener = tokio::net::TcpListener::bind(&addr)
            .await
            .map_err(|e| anyhow::anyhow!("http_address:http_port {addr}: cannot listen: {e}"))?;
        let (log, shutdown) = (logger.clone(), node.shutdown());
        tokio::spawn(async move {
            let served =
                axum::serve(listener, web::router(web)).with_graceful_shutdown(async move { shutdown.wait().await });
            if let Err(e) = served.await {
                log.error(&format!("web page server stopped: {e}"));
            }
        });
        format!("page http://{addr}/")
    } else {
        "no page (http_port 0)".to_string()
    };
    logger.info(&format!(
        "ready: {} (use_sim_time={}, camera {}, pick {:?}, {page})",
        node.fully_qualified_name(),
        node.clock().is_sim(),
        params.camera_frame,
        params.pick.method
    ));
    node.shutdown().wait().await;
    logger.info("shutting down");
    Ok(())
}
