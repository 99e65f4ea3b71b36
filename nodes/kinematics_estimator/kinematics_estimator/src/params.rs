//! The node's parameters, declared once: the reference table in
//! `docs/nodes/kinematics_estimator.md` is generated from [`Params::declare`]. The last ten are
//! `kinematics_estimator_core::EstimatorConfig`, field for field, with its defaults.

use epc_ros::{NodeParams, ParamSpec, ParamValues};
use kinematics_estimator_core::EstimatorConfig;

/// The parameters of `kinematics_estimator`.
#[derive(Debug, Clone)]
pub struct Params {
    /// The fit: one node parameter per `EstimatorConfig` field, same names and units.
    pub estimator: EstimatorConfig,
    /// Output rate (Hz).
    pub rate_hz: f64,
    /// Stale-stream age (s, steady clock).
    pub input_timeout_s: f64,
    /// Travel before anything but UNKNOWN is published (m).
    pub min_publish_travel_m: f64,
    /// The floor-fixed frame of the odometry and of the output.
    pub odom_frame: String,
    /// The robot's URDF; empty = the repository's.
    pub urdf_path: String,
}

impl NodeParams for Params {
    fn declare() -> Vec<ParamSpec> {
        let d = EstimatorConfig::default();
        vec![
            ParamSpec::double("rate_hz", 5.0, "Hz", "Rate of mechanism/kinematics on the ROS clock.").range(0.1, 100.0),
            ParamSpec::double("input_timeout_s", 0.5, "s", "A joint-state or odom stream older than this (steady clock) is stale: UNKNOWN is published.").range(0.01, 60.0),
            ParamSpec::double("min_publish_travel_m", 0.0, "m", "Publish UNKNOWN until the hook tip has moved this far from the track's first sample (released code: 0.15).").range(0.0, 2.0),
            ParamSpec::string("odom_frame", "odom", "Frame fixed to the floor: header.frame_id of the odometry and of the output.").read_only(),
            ParamSpec::string("urdf_path", "", "URDF file of the robot; empty = the repository's urdf/epc_robot.urdf (built in).").read_only(),
            ParamSpec::integer("min_points", d.min_points as i64, "", "Fewest fitted points for any estimate.").range(5.0, 100_000.0),
            ParamSpec::double("min_travel_m", d.min_travel_m, "m", "Shortest path (largest distance of a point from the first) for any estimate.").range(1e-4, 10.0),
            ParamSpec::double("min_travel_to_rms", d.min_travel_to_rms, "1", "Path length over RMS residual below which the data are noise only (UNKNOWN).").range(1.0, 1e6),
            ParamSpec::double("max_rms_residual_m", d.max_rms_residual_m, "m", "RMS residual of the chosen model above which the result is UNKNOWN.").range(1e-6, 1.0),
            ParamSpec::double("noise_floor_m", d.noise_floor_m, "m", "Expected hook-tip position noise (1 sigma per axis); the noise model never goes below it.").range(1e-6, 0.1),
            ParamSpec::double("min_bic_margin", d.min_bic_margin, "1", "BIC(line) - BIC(circle) needed to call the mechanism rotary (6 = strong evidence).").range(0.0, 1e6),
            ParamSpec::double("min_radius_m", d.min_radius_m, "m", "Smallest plausible hinge-to-handle radius; a significant tighter curve is UNKNOWN.").range(1e-3, 100.0),
            ParamSpec::double("max_radius_m", d.max_radius_m, "m", "Largest radius reported as rotary; a larger circle is a line (must be > min_radius_m).").range(1e-3, 1000.0),
            ParamSpec::double("min_spacing_m", d.min_spacing_m, "m", "Samples closer than this to the current bin's first are averaged into one point (applies from the next reset).").range(0.0, 1.0),
            ParamSpec::integer("max_points", d.max_points as i64, "", "Most stored points, then every other is dropped and the spacing doubled (>= 2 min_points; applies from the next reset).").range(10.0, 1_000_000.0),
            ParamSpec::double("max_discarded_fraction", d.max_discarded_fraction, "1", "A rotary fit may leave out up to this fraction of the oldest points (in quarters) when the rest fit a circle min_refit_improvement times better: the hook slid along a horizontal bar at the start; 0 = every point (the paper).").range(0.0, 0.75),
            ParamSpec::double("min_refit_improvement", d.min_refit_improvement, "1", "Factor by which the full fit's RMS residual must exceed the newest points' for the oldest to be left out.").range(1.0, 1e6),
            ParamSpec::double("min_refit_arc_rad", d.min_refit_arc_rad, "rad", "The newest points must span at least this arc about their circle's centre for the oldest to be left out.").range(1e-3, 3.2),
            ParamSpec::double("max_refit_slide_m", d.max_refit_slide_m, "m", "The newest points' circle radius may differ from its centre's distance to the first point by at most this (the slide along the bar).").range(1e-4, 1.0),
            ParamSpec::double_array("tracked_point_in_hook_tip_m", &d.tracked_point_in_hook_tip_m, "m", "The point of the hook that is tracked and fitted, in the hook_tip frame (x approach, z finger): the centre of a bar of 8 mm radius in the hook's crook; [0, 0, 0] = hook_tip (applies from the next reset).").range(-0.1, 0.1),
        ]
    }

    fn from_values(v: &ParamValues) -> Result<Self, String> {
        let estimator = EstimatorConfig {
            min_points: v.i64("min_points")? as usize,
            min_travel_m: v.f64("min_travel_m")?,
            min_travel_to_rms: v.f64("min_travel_to_rms")?,
            max_rms_residual_m: v.f64("max_rms_residual_m")?,
            noise_floor_m: v.f64("noise_floor_m")?,
            min_bic_margin: v.f64("min_bic_margin")?,
            min_radius_m: v.f64("min_radius_m")?,
            max_radius_m: v.f64("max_radius_m")?,
            min_spacing_m: v.f64("min_spacing_m")?,
            max_points: v.i64("max_points")? as usize,
            tracked_point_in_hook_tip_m: v.f64_n("tracked_point_in_hook_tip_m")?,
            max_discarded_fraction: v.f64("max_discarded_fraction")?,
            min_refit_improvement: v.f64("min_refit_improvement")?,
            min_refit_arc_rad: v.f64("min_refit_arc_rad")?,
            max_refit_slide_m: v.f64("max_refit_slide_m")?,
        };
        estimator.validate().map_err(|e| e.to_string())?;
        Ok(Self {
            estimator,
            rate_hz: v.f64("rate_hz")?,
            input_timeout_s: v.f64("input_timeout_s")?,
            min_publish_travel_m: v.f64("min_publish_travel_m")?,
            odom_frame: v.string("odom_frame")?,
            urdf_path: v.string("urdf_path")?,
        })
    }
}
