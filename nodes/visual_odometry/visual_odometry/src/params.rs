//! The node's parameters, declared once: the reference table in `docs/nodes/visual_odometry.md`
//! is generated from [`Params::declare`]. The VO parameters are
//! `visual_odometry_core::VoConfig`, field for field with its defaults and units (nested fields
//! as `limits.*`, `quality.*`, `covariance.*`).

use epc_ros::{NodeParams, ParamSpec, ParamValues};
use visual_odometry_core::{CovarianceModel, Method, MotionLimits, QualityGates, VoConfig};

/// The parameters of `visual_odometry`.
#[derive(Debug, Clone)]
pub struct Params {
    /// The odometry: one node parameter per `VoConfig` field.
    pub vo: VoConfig,
    /// The floor-fixed frame of the output.
    pub odom_frame: String,
    /// The base frame (child of the output).
    pub base_frame: String,
    /// The camera's optical frame (camera_info's and the images' `header.frame_id`).
    pub camera_frame: String,
    /// Publish `odom -> base_link` on `/tf`.
    pub publish_tf: bool,
    /// The pose (x m, y m, yaw rad) the odometry starts at and `~/reset` returns to.
    pub initial_pose: [f64; 3],
    /// The robot's URDF (for `base_link -> camera_frame`); empty = the repository's.
    pub urdf_path: String,
    /// Period of the timing report in the log (s, wall time).
    pub report_period_s: f64,
}

fn method_name(m: Method) -> &'static str {
    match m {
        Method::LkFlow => "lk_flow",
        Method::PhaseCorrelation => "phase_correlation",
    }
}

impl NodeParams for Params {
    fn declare() -> Vec<ParamSpec> {
        let d = VoConfig::default();
        let (l, q, c) = (&d.limits, &d.quality, &d.covariance);
        vec![
            ParamSpec::string("odom_frame", "odom", "Frame fixed to the floor: header.frame_id of odom, of the transform and of the status.").read_only(),
            ParamSpec::string("base_frame", "base_link", "The base frame: child_frame_id of odom and of the transform.").read_only(),
            ParamSpec::string("camera_frame", "floor_camera_optical_frame", "The floor camera's optical frame: camera_info's and the images' header.frame_id; base_link -> it from the URDF.").read_only(),
            ParamSpec::bool("publish_tf", true, "Publish the odom -> base_link transform on /tf with every odom message."),
            ParamSpec::double("initial_x_m", 0.0, "m", "x of base_link in odom where the odometry starts and ~/reset returns to.").range(-1e4, 1e4),
            ParamSpec::double("initial_y_m", 0.0, "m", "y of base_link in odom where the odometry starts and ~/reset returns to.").range(-1e4, 1e4),
            ParamSpec::double("initial_yaw_rad", 0.0, "rad", "Heading of base_link in odom where the odometry starts and ~/reset returns to.").range(-std::f64::consts::PI, std::f64::consts::PI),
            ParamSpec::string("urdf_path", "", "URDF file of the robot (base_link -> camera_frame); empty = the repository's urdf/epc_robot.urdf (built in).").read_only(),
            ParamSpec::double("report_period_s", 10.0, "s", "Period of the timing report in the log (wall time): images, processing time, image age at receipt.").range(0.5, 3600.0),
            ParamSpec::string("method", method_name(d.method), "The image-to-image motion estimator: lk_flow (Shi-Tomasi corners + pyramidal Lucas-Kanade, measured better) or phase_correlation."),
            ParamSpec::double("keyframe_max_shift_fraction", d.keyframe_max_shift_fraction, "1", "New keyframe when the image has moved more than this fraction of the smaller image side from the keyframe (0 = frame to frame).").range(0.0, 0.6),
            ParamSpec::double("keyframe_max_rotation_rad", d.keyframe_max_rotation_rad, "rad", "... or turned more than this from the keyframe.").range(0.0, 3.2),
            ParamSpec::integer("keyframe_min_inliers", d.keyframe_min_inliers as i64, "", "... or fewer than this many inliers supported the match.").range(0.0, 10_000.0),
            ParamSpec::integer("min_inliers", d.min_inliers as i64, "", "A match with fewer inliers is refused (no match).").range(3.0, 10_000.0),
            ParamSpec::double("ransac_threshold_m", d.ransac_threshold_m, "m", "RANSAC inlier threshold on the floor.").range(0.0, 0.1),
            ParamSpec::double("max_scale_error", d.max_scale_error, "1", "A match whose fitted scale differs from 1 by more than this is refused.").range(0.0, 1.0),
            ParamSpec::double("min_phase_response", d.min_phase_response, "1", "Phase correlation: a response below this is refused.").range(0.0, 1.0),
            ParamSpec::double("max_gap_s", d.max_gap_s, "s", "No good image for longer than this is a gap (reported); a failed match after a gap restarts tracking at the held pose.").range(0.0, 3600.0),
            ParamSpec::integer("lk_max_corners", d.lk_max_corners as i64, "", "LK: corners detected per keyframe (>= min_inliers).").range(3.0, 10_000.0),
            ParamSpec::integer("lk_window_px", i64::from(d.lk_window_px), "px", "LK: window edge (odd).").range(5.0, 61.0),
            ParamSpec::integer("lk_pyramid_levels", i64::from(d.lk_pyramid_levels), "", "LK: pyramid levels above the base image.").range(0.0, 6.0),
            ParamSpec::integer("phase_patch_px", i64::from(d.phase_patch_px), "px", "Phase correlation: patch edge of the fine step.").range(16.0, 256.0),
            ParamSpec::double("limits.max_speed_m_per_s", l.max_speed_m_per_s, "m/s", "Largest planar speed of the base: an image implying more (plus the margin) is skipped.").range(1e-3, 100.0),
            ParamSpec::double("limits.max_yaw_rate_rad_per_s", l.max_yaw_rate_rad_per_s, "rad/s", "Largest yaw rate of the base.").range(1e-3, 100.0),
            ParamSpec::double("limits.margin_fraction", l.margin_fraction, "1", "Tolerance on top of the motion limits, as a fraction.").range(0.0, 10.0),
            ParamSpec::double("limits.slack_m", l.slack_m, "m", "Tolerance for estimation noise on one image: translation.").range(0.0, 1.0),
            ParamSpec::double("limits.slack_rad", l.slack_rad, "rad", "Tolerance for estimation noise on one image: rotation.").range(0.0, 1.0),
            ParamSpec::double("quality.min_mean_dn", q.min_mean_dn, "DN", "Mean grey value below this is too dark (skipped).").range(0.0, 255.0),
            ParamSpec::double("quality.max_saturated_fraction", q.max_saturated_fraction, "1", "Fraction of pixels >= 250 DN above this is saturated (skipped).").range(0.0, 1.0),
            ParamSpec::double("quality.min_texture_dn", q.min_texture_dn, "DN", "Std of the Laplacian of the half-size image below this is textureless (skipped).").range(0.0, 1000.0),
            ParamSpec::double("covariance.initial_position_std_m", c.initial_position_std_m, "m", "Position standard deviation at the start.").range(0.0, 100.0),
            ParamSpec::double("covariance.position_std_per_m", c.position_std_per_m, "1", "Position standard deviation growth per metre travelled.").range(0.0, 10.0),
            ParamSpec::double("covariance.initial_yaw_std_rad", c.initial_yaw_std_rad, "rad", "Heading standard deviation at the start.").range(0.0, 10.0),
            ParamSpec::double("covariance.yaw_std_per_rad", c.yaw_std_per_rad, "1", "Heading standard deviation growth per radian turned.").range(0.0, 10.0),
            ParamSpec::double("covariance.yaw_std_per_m", c.yaw_std_per_m, "rad/m", "Heading standard deviation growth per metre travelled.").range(0.0, 10.0),
            ParamSpec::double("covariance.position_var_per_bad_frame_m2", c.position_var_per_bad_frame_m2, "m^2", "Position variance added per skipped image.").range(0.0, 100.0),
            ParamSpec::double("covariance.yaw_var_per_bad_frame_rad2", c.yaw_var_per_bad_frame_rad2, "rad^2", "Heading variance added per skipped image.").range(0.0, 100.0),
            ParamSpec::double("covariance.position_var_per_loss_m2", c.position_var_per_loss_m2, "m^2", "Position variance added when tracking restarts after a gap.").range(0.0, 100.0),
            ParamSpec::double("covariance.yaw_var_per_loss_rad2", c.yaw_var_per_loss_rad2, "rad^2", "Heading variance added when tracking restarts after a gap.").range(0.0, 100.0),
            ParamSpec::double("covariance.planar_var", c.planar_var, "m^2, rad^2", "Variance of z, roll and pitch (fixed by the planar floor).").range(0.0, 100.0),
        ]
    }

    fn from_values(v: &ParamValues) -> Result<Self, String> {
        let method = match v.string("method")?.as_str() {
            "lk_flow" => Method::LkFlow,
            "phase_correlation" => Method::PhaseCorrelation,
            other => return Err(format!("method `{other}`: expected lk_flow or phase_correlation")),
        };
        let vo = VoConfig {
            method,
            keyframe_max_shift_fraction: v.f64("keyframe_max_shift_fraction")?,
            keyframe_max_rotation_rad: v.f64("keyframe_max_rotation_rad")?,
            keyframe_min_inliers: v.i64("keyframe_min_inliers")? as usize,
            min_inliers: v.i64("min_inliers")? as usize,
            ransac_threshold_m: v.f64("ransac_threshold_m")?,
            max_scale_error: v.f64("max_scale_error")?,
            min_phase_response: v.f64("min_phase_response")?,
            max_gap_s: v.f64("max_gap_s")?,
            lk_max_corners: v.i64("lk_max_corners")? as usize,
            lk_window_px: v.i64("lk_window_px")? as i32,
            lk_pyramid_levels: v.i64("lk_pyramid_levels")? as i32,
            phase_patch_px: v.i64("phase_patch_px")? as i32,
            limits: MotionLimits {
                max_speed_m_per_s: v.f64("limits.max_speed_m_per_s")?,
                max_yaw_rate_rad_per_s: v.f64("limits.max_yaw_rate_rad_per_s")?,
                margin_fraction: v.f64("limits.margin_fraction")?,
                slack_m: v.f64("limits.slack_m")?,
                slack_rad: v.f64("limits.slack_rad")?,
            },
            quality: QualityGates {
                min_mean_dn: v.f64("quality.min_mean_dn")?,
                max_saturated_fraction: v.f64("quality.max_saturated_fraction")?,
                min_texture_dn: v.f64("quality.min_texture_dn")?,
            },
            covariance: CovarianceModel {
                initial_position_std_m: v.f64("covariance.initial_position_std_m")?,
                position_std_per_m: v.f64("covariance.position_std_per_m")?,
                initial_yaw_std_rad: v.f64("covariance.initial_yaw_std_rad")?,
                yaw_std_per_rad: v.f64("covariance.yaw_std_per_rad")?,
                yaw_std_per_m: v.f64("covariance.yaw_std_per_m")?,
                position_var_per_bad_frame_m2: v.f64("covariance.position_var_per_bad_frame_m2")?,
                yaw_var_per_bad_frame_rad2: v.f64("covariance.yaw_var_per_bad_frame_rad2")?,
                position_var_per_loss_m2: v.f64("covariance.position_var_per_loss_m2")?,
                yaw_var_per_loss_rad2: v.f64("covariance.yaw_var_per_loss_rad2")?,
                planar_var: v.f64("covariance.planar_var")?,
            },
        };
        vo.validate().map_err(|e| e.to_string())?;
        Ok(Self {
            vo,
            odom_frame: v.string("odom_frame")?,
            base_frame: v.string("base_frame")?,
            camera_frame: v.string("camera_frame")?,
            publish_tf: v.bool("publish_tf")?,
            initial_pose: [v.f64("initial_x_m")?, v.f64("initial_y_m")?, v.f64("initial_yaw_rad")?],
            urdf_path: v.string("urdf_path")?,
            report_period_s: v.f64("report_period_s")?,
        })
    }
}
