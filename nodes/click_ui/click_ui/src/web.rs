//! The click UI's web page (paper sec. II-A: the user clicks the handle in the camera image and
//! chooses the hook orientation), served by the node with axum on `http_address:http_port`.
//!
//! Routes (JSON in and out; the page is `web/index.html`, built into the binary):
//! - `GET /`: the page.
//! - `GET /api/image.png`: the newest front camera image as PNG (503 with the reason before one).
//! - `POST /api/click` `{"u": px, "v": px}`: the pick at that pixel (the same as
//!   `~/pixel_to_point` with `publish: true`); the answer becomes the selected handle.
//! - `POST /api/open` `{"hook": "up"|"left", "start_hooked": bool}`: sends `open_mechanism` with
//!   the selected handle; refused without one, or while a goal runs.
//! - `POST /api/cancel`: cancels the running goal.
//! - `GET /api/status`: the image's and the cloud's ages, the selection, the goal (phase,
//!   opening, force, threshold, estimate, result), the last error.
//!
//! The server binds loopback by default (`http_address` 127.0.0.1): the page commands the robot
//! and has no authentication, so it is not exposed beyond the machine unless asked.

use std::sync::{Arc, Mutex};

use axum::extract::State as AxState;
use axum::http::{header, StatusCode};
use axum::response::{Html, IntoResponse, Response};
use axum::routing::{get, post};
use axum::{Json, Router};
use epc_msgs::epc_msgs::action::{OpenMechanism, OpenMechanismFeedback, OpenMechanismGoal, OpenMechanismResult};
use epc_msgs::geometry_msgs::msg::PointStamped;
use epc_ros::log::Logger;
use epc_ros::node::ActionClient;
use epc_ros::params::ParamStore;
use epc_ros::{lock, RosClock};
use futures::StreamExt;
use serde::{Deserialize, Serialize};

use crate::{answer, Params, State};

/// The page.
const INDEX_HTML: &str = include_str!("../web/index.html");

/// What the page shows of a goal.
#[derive(Debug, Clone, Default, Serialize)]
pub struct GoalView {
    /// `sending`, `accepted`, `refused`, `succeeded`, `aborted`, `canceled`, `failed`.
    pub state: String,
    /// `approach`, `hook`, `pull` (feedback).
    pub phase: String,
    /// Opened so far (deg for a door, m for a drawer) and its unit.
    pub opening: f64,
    /// The opening's unit.
    pub unit: String,
    /// |F| and F_th (N).
    pub force_n: f64,
    /// F_th (N).
    pub threshold_n: f64,
    /// The estimate in words.
    pub estimate: String,
    /// The result's message, or why the goal failed.
    pub message: String,
    /// The result's success.
    pub success: bool,
}

/// The web side of the node's state.
#[derive(Debug, Clone, Default)]
pub struct WebState {
    /// The selected handle.
    pub selection: Option<PointStamped>,
    /// The newest image (rgb8, tightly packed) and its stamp.
    pub image: Option<(u32, u32, Vec<u8>, i64)>,
    /// The goal shown.
    pub goal: Option<GoalView>,
    /// The running goal's id.
    pub goal_id: Option<ros2_client::action::GoalId>,
    /// The last error shown.
    pub error: String,
}

/// Everything a handler needs.
#[derive(Clone)]
pub struct Web {
    /// The node's state (intrinsics, cloud, tf, web state).
    pub state: Arc<Mutex<State>>,
    /// The parameters.
    pub store: Arc<ParamStore<Params>>,
    /// The node's clock.
    pub clock: RosClock,
    /// `clicked_point`.
    pub out: Arc<ros2_client::Publisher<PointStamped>>,
    /// `open_mechanism`.
    pub action: Arc<ActionClient<OpenMechanism>>,
    /// The log.
    pub logger: Logger,
}

/// The routes.
pub fn router(web: Web) -> Router {
    Router::new()
        .route("/", get(|| async { Html(INDEX_HTML) }))
        .route("/api/image.png", get(image))
        .route("/api/click", post(click))
        .route("/api/open", post(open))
        .route("/api/cancel", post(cancel))
        .route("/api/status", get(status))
        .with_state(web)
}

async fn image(AxState(web): AxState<Web>) -> Response {
    let frame = lock(&web.state).web.image.clone();
    let Some((w, h, data, _)) = frame else {
        return (StatusCode::SERVICE_UNAVAILABLE, "no image received yet on front_camera/image_raw").into_response();
    };
    let mut png_bytes = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut png_bytes, w, h);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        let written = enc.write_header().and_then(|mut wr| wr.write_image_data(&data));
        if let Err(e) = written {
            return (StatusCode::INTERNAL_SERVER_ERROR, format!("png: {e}")).into_response();
        }
    }
    ([(header::CONTENT_TYPE, "image/png"), (header::CACHE_CONTROL, "no-store")], png_bytes).into_response()
}

#[derive(Debug, Deserialize)]
struct ClickRequest {
    u: f64,
    v: f64,
}

#[derive(Debug, Serialize)]
struct ClickResponse {
    success: bool,
    message: String,
    frame: String,
    x: f64,
    y: f64,
    z: f64,
    range_m: f64,
}

async fn click(AxState(web): AxState<Web>, Json(req): Json<ClickRequest>) -> Json<ClickResponse> {
    let params = web.store.snapshot();
    let now = web.clock.now_ns();
    let result = answer(&lock(&web.state), &params, now, req.u, req.v);
    match result {
        Ok((point, p)) => {
            let message = format!(
                "handle at {:.2} m ({:.1} mm off the ray, {} points)",
                p.range_m,
                p.ray_distance_m * 1e3,
                p.support
            );
            web.logger.info(&format!(
                "page click ({}, {}) -> ({:.3}, {:.3}, {:.3}) m in {}: {message}",
                req.u, req.v, p.point.x, p.point.y, p.point.z, point.header.frame_id
            ));
            if let Err(e) = web.out.async_publish(point.clone()).await {
                web.logger.warn_throttled("clicked_pub", &format!("cannot publish clicked_point: {e:?}"));
            }
            let frame = point.header.frame_id.clone();
            {
                let mut s = lock(&web.state);
                s.web.selection = Some(point);
                s.web.error.clear();
            }
            Json(ClickResponse {
                success: true,
                message,
                frame,
                x: p.point.x,
                y: p.point.y,
                z: p.point.z,
                range_m: p.range_m,
            })
        }
        Err(message) => {
            web.logger.warn(&format!("page click ({}, {}) refused: {message}", req.u, req.v));
            lock(&web.state).web.error = message.clone();
            Json(ClickResponse { success: false, message, frame: String::new(), x: 0.0, y: 0.0, z: 0.0, range_m: 0.0 })
        }
    }
}

#[derive(Debug, Deserialize)]
struct OpenRequest {
    hook: String,
    #[serde(default)]
    start_hooked: bool,
}

#[derive(Debug, Serialize)]
struct Reply {
    success: bool,
    message: String,
}

fn reply(web: &Web, success: bool, message: String) -> Json<Reply> {
    if !success {
        web.logger.warn(&format!("page: {message}"));
        lock(&web.state).web.error = message.clone();
    }
    Json(Reply { success, message })
}

async fn open(AxState(web): AxState<Web>, Json(req): Json<OpenRequest>) -> Json<Reply> {
    let hook = match req.hook.as_str() {
        "up" => OpenMechanismGoal::HOOK_UP,
        "left" => OpenMechanismGoal::HOOK_LEFT,
        other => return reply(&web, false, format!("hook `{other}`: choose up or left")),
    };
    let selection = {
        let s = lock(&web.state);
        if s.web.goal_id.is_some() {
            return reply(&web, false, "a goal is running: cancel it first".into());
        }
        s.web.selection.clone()
    };
    let Some(handle) = selection else {
        return reply(&web, false, "no handle selected: click the handle in the image first".into());
    };
    let goal = OpenMechanismGoal {
        handle,
        hook_orientation: hook,
        goal_angle: 0.0,
        goal_distance: 0.0,
        start_hooked: req.start_hooked,
    };
    lock(&web.state).web.goal = Some(GoalView { state: "sending".into(), ..Default::default() });
    let sent = web.action.async_send_goal(goal).await;
    let (goal_id, response) = match sent {
        Ok(r) => r,
        Err(e) => {
            lock(&web.state).web.goal =
                Some(GoalView { state: "failed".into(), message: format!("{e:?}"), ..Default::default() });
            return reply(&web, false, format!("open_mechanism could not be sent: {e:?}"));
        }
    };
    if !response.accepted {
        lock(&web.state).web.goal = Some(GoalView {
            state: "refused".into(),
            message: "the goal was refused (see cep_controller's log)".into(),
            ..Default::default()
        });
        return reply(&web, false, "open_mechanism refused the goal (see cep_controller's log)".into());
    }
    {
        let mut s = lock(&web.state);
        s.web.goal_id = Some(goal_id);
        s.web.goal = Some(GoalView { state: "accepted".into(), ..Default::default() });
    }
    web.logger.info(&format!("page: open_mechanism sent (hook {}, start_hooked {})", req.hook, req.start_hooked));
    tokio::spawn(follow(web.clone(), goal_id));
    Json(Reply { success: true, message: "goal accepted".into() })
}

/// Feedback into the view until the result arrives.
async fn follow(web: Web, goal_id: ros2_client::action::GoalId) {
    let feedback = {
        let (web, action) = (web.clone(), Arc::clone(&web.action));
        async move {
            let mut stream = Box::pin(action.feedback_stream(goal_id));
            while let Some(f) = stream.next().await {
                if let Ok(f) = f {
                    show_feedback(&web, &f);
                }
            }
        }
    };
    let result = web.action.async_request_result(goal_id);
    tokio::pin!(feedback);
    let outcome = tokio::select! {
        r = result => r,
        _ = &mut feedback => return,
    };
    let mut s = lock(&web.state);
    s.web.goal_id = None;
    let view = s.web.goal.get_or_insert_with(GoalView::default);
    match outcome {
        Ok((status, r)) => show_result(view, status, &r),
        Err(e) => {
            view.state = "failed".into();
            view.message = format!("no result: {e:?}");
        }
    }
}

/// The opening in the page's units: deg for a door, m for a drawer, nothing while unknown.
fn unit_and_value(kind: u8, opening: f64) -> (String, f64) {
    use epc_msgs::epc_msgs::msg::MechanismKinematics as K;
    match kind {
        K::KIND_ROTARY => ("deg".into(), opening.to_degrees()),
        K::KIND_PRISMATIC => ("m".into(), opening),
        _ => (String::new(), 0.0),
    }
}

fn show_feedback(web: &Web, f: &OpenMechanismFeedback) {
    let mut s = lock(&web.state);
    let view = s.web.goal.get_or_insert_with(GoalView::default);
    view.state = "running".into();
    view.phase = match f.phase {
        OpenMechanismFeedback::PHASE_APPROACH => "approach",
        OpenMechanismFeedback::PHASE_HOOK => "hook",
        _ => "pull",
    }
    .into();
    (view.unit, view.opening) = unit_and_value(f.estimate.kind, f.opening);
    view.force_n = f.force_magnitude;
    view.threshold_n = f.force_threshold;
    view.estimate = estimate_text(&f.estimate);
}

fn estimate_text(e: &epc_msgs::epc_msgs::msg::MechanismKinematics) -> String {
    use epc_msgs::epc_msgs::msg::MechanismKinematics as K;
    match e.kind {
        K::KIND_ROTARY => format!("rotary, radius {:.3} m", e.radius),
        K::KIND_PRISMATIC => "prismatic".into(),
        _ => "unknown yet".into(),
    }
}

fn show_result(view: &mut GoalView, status: ros2_client::action_msgs::GoalStatusEnum, r: &OpenMechanismResult) {
    use ros2_client::action_msgs::GoalStatusEnum as G;
    view.state = match status {
        G::Succeeded => "succeeded",
        G::Canceled => "canceled",
        G::Aborted => "aborted",
        _ => "ended",
    }
    .into();
    view.success = r.success;
    view.message = r.message.clone();
    (view.unit, view.opening) = unit_and_value(r.final_kinematics.kind, r.final_opening);
    view.estimate = estimate_text(&r.final_kinematics);
}

async fn cancel(AxState(web): AxState<Web>) -> Json<Reply> {
    let Some(goal_id) = lock(&web.state).web.goal_id else {
        return reply(&web, false, "no goal is running".into());
    };
    match web.action.async_cancel_goal(goal_id, ros2_client::builtin_interfaces::Time::ZERO).await {
        Ok(_) => {
            web.logger.info("page: cancel requested");
            Json(Reply { success: true, message: "cancel requested".into() })
        }
        Err(e) => reply(&web, false, format!("cancel failed: {e:?}")),
    }
}

#[derive(Debug, Serialize)]
struct Status {
    image_age_s: Option<f64>,
    image_stamp_ns: Option<i64>,
    cloud_age_s: Option<f64>,
    cloud_points: usize,
    has_camera_info: bool,
    stale: Vec<String>,
    selection: Option<[f64; 3]>,
    selection_frame: String,
    goal: Option<GoalView>,
    error: String,
}

async fn status(AxState(web): AxState<Web>) -> Json<Status> {
    let params = web.store.snapshot();
    let now = web.clock.now_ns();
    let s = lock(&web.state);
    let age = |stamp: i64| (now - stamp) as f64 * 1e-9;
    let image_age_s = s.web.image.as_ref().map(|i| age(i.3));
    let cloud_age_s = s.cloud.as_ref().map(|c| age(c.stamp_ns));
    let mut stale = Vec::new();
    if image_age_s.is_some_and(|a| a > params.max_image_age_s) {
        stale.push(format!("the camera image is {:.1} s old", image_age_s.unwrap_or_default()));
    }
    if cloud_age_s.is_some_and(|a| a > params.max_cloud_age_s) {
        stale.push(format!("the laser cloud is {:.1} s old", cloud_age_s.unwrap_or_default()));
    }
    Json(Status {
        image_age_s,
        image_stamp_ns: s.web.image.as_ref().map(|i| i.3),
        cloud_age_s,
        cloud_points: s.cloud.as_ref().map_or(0, |c| c.points.len()),
        has_camera_info: s.intrinsics.is_some(),
        stale,
        selection: s.web.selection.as_ref().map(|p| [p.point.x, p.point.y, p.point.z]),
        selection_frame: s.web.selection.as_ref().map(|p| p.header.frame_id.clone()).unwrap_or_default(),
        goal: s.web.goal.clone(),
        error: s.web.error.clone(),
    })
}
