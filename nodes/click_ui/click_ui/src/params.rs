//! The node's parameters, declared once: the reference table in `docs/nodes/click_ui.md` is
//! generated from [`Params::declare`].

use click_ui_core::{PickMethod, PickParams};
use epc_ros::{NodeParams, ParamSpec, ParamValues};

/// The parameters of `click_ui`.
#[derive(Debug, Clone)]
pub struct Params {
    /// The pick (`click_ui_core::pick`).
    pub pick: PickParams,
    /// The front camera's optical frame (camera_info's `header.frame_id`).
    pub camera_frame: String,
    /// A cloud older than this (node clock minus its stamp) is stale (s).
    pub max_cloud_age_s: f64,
    /// A camera mount transform on `/tf` older than this is stale (s).
    pub max_tf_age_s: f64,
    /// The page shows an image older than this as stale (s).
    pub max_image_age_s: f64,
    /// The web page's address and port; port 0 = no page.
    pub http_address: String,
    /// The web page's port.
    pub http_port: u16,
}

fn method_name(m: PickMethod) -> &'static str {
    match m {
        PickMethod::Nearest => "nearest",
        PickMethod::RayMedian => "ray_median",
    }
}

impl NodeParams for Params {
    fn declare() -> Vec<ParamSpec> {
        let d = PickParams::default();
        vec![
            ParamSpec::string("camera_frame", "front_camera_optical_frame", "The front camera's optical frame: camera_info's header.frame_id; registered with the cloud through /tf and /tf_static.").read_only(),
            ParamSpec::string("pick_method", method_name(d.method), "ray_median (ours, measured better: the point on the ray at the median range of the k_nearest cloud points closest to it on the first surface the ray meets) or nearest (the paper: the cloud point closest to the ray)."),
            ParamSpec::integer("k_nearest", d.k_nearest as i64, "", "ray_median: how many of the cloud points closest to the ray vote.").range(1.0, 1000.0),
            ParamSpec::double("surface_depth_m", d.surface_depth_m, "m", "ray_median: only the first surface along the ray votes: the candidates within this distance along the ray of the middle of the nearest run of min_surface_points candidates spanning at most this depth (the laser also sees the panel behind a bar along the camera's ray).").range(0.001, 0.5),
            ParamSpec::integer("min_surface_points", d.min_surface_points as i64, "", "ray_median: the first surface has at least this many candidates within surface_depth_m (none such: all candidates vote).").range(1.0, 1000.0),
            ParamSpec::double("max_ray_distance_m", d.max_ray_distance_m, "m", "A cloud point farther than this from the ray (plus ray_distance_per_m x its range) is not a candidate.").range(0.0, 1.0),
            ParamSpec::double("ray_distance_per_m", d.ray_distance_per_m, "m/m", "The candidates' cone widens by this per metre of range (the cloud's spacing grows with range).").range(0.0, 0.5),
            ParamSpec::double("min_range_m", d.min_range_m, "m", "Cloud points nearer the camera than this are ignored (the robot's own body).").range(0.0, 10.0),
            ParamSpec::double("max_range_m", d.max_range_m, "m", "Cloud points farther along the ray than this are ignored: the far floor and walls are not handles.").range(0.5, 100.0),
            ParamSpec::double("max_cloud_age_s", 10.0, "s", "A cloud older than this (the node's clock minus its stamp) is stale: a pick is refused.").range(0.0, 3600.0),
            ParamSpec::double("max_image_age_s", 2.0, "s", "The page reports an image older than this as stale.").range(0.0, 3600.0),
            ParamSpec::string("http_address", "127.0.0.1", "Address the web page is served on (loopback by default: the page commands the robot and has no authentication).").read_only(),
            ParamSpec::integer("http_port", 8080, "", "Port of the web page; 0 = no page.").range(0.0, 65535.0).read_only(),
            ParamSpec::double("max_tf_age_s", 2.0, "s", "A /tf transform on the camera-cloud chain older than this is stale: a pick is refused (/tf_static never ages).").range(0.0, 3600.0),
        ]
    }

    fn from_values(v: &ParamValues) -> Result<Self, String> {
        let method = match v.string("pick_method")?.as_str() {
            "ray_median" => PickMethod::RayMedian,
            "nearest" => PickMethod::Nearest,
            other => return Err(format!("pick_method `{other}`: expected ray_median or nearest")),
        };
        let (min_range_m, max_range_m) = (v.f64("min_range_m")?, v.f64("max_range_m")?);
        if max_range_m <= min_range_m {
            return Err(format!("max_range_m {max_range_m} must exceed min_range_m {min_range_m}"));
        }
        Ok(Self {
            pick: PickParams {
                max_ray_distance_m: v.f64("max_ray_distance_m")?,
                ray_distance_per_m: v.f64("ray_distance_per_m")?,
                min_range_m,
                max_range_m,
                method,
                k_nearest: v.i64("k_nearest")? as usize,
                surface_depth_m: v.f64("surface_depth_m")?,
                min_surface_points: v.i64("min_surface_points")? as usize,
            },
            camera_frame: v.string("camera_frame")?,
            max_cloud_age_s: v.f64("max_cloud_age_s")?,
            max_tf_age_s: v.f64("max_tf_age_s")?,
            max_image_age_s: v.f64("max_image_age_s")?,
            http_address: v.string("http_address")?,
            http_port: v.i64("http_port")? as u16,
        })
    }
}
