//! The node's parameters, declared once: the reference table in `docs/nodes/cep_controller.md`
//! is generated from [`Params::declare`]. Most are `cep_controller_core::CepConfig` fields, same
//! names, units and defaults.

use cep_controller_core::CepConfig;
use epc_ros::{NodeParams, ParamSpec, ParamValues};

/// The parameters of `cep_controller` (read at goal start).
#[derive(Debug, Clone)]
pub struct Params {
    /// The controller's constants (`CepConfig`, its defaults the paper's).
    pub cep: CepConfig,
    /// Control rate on the node clock (Hz).
    pub rate_hz: f64,
    /// Age of a required stream that ends the goal (s, node clock).
    pub sensor_timeout_s: f64,
    /// A watched node silent this long ends the pull with STOP_FAULT (s, node clock).
    pub node_timeout_s: f64,
    /// Wait for `kinematics_estimator/reset` at goal start (s, wall clock).
    pub reset_timeout_s: f64,
    /// Wall time without a control tick (the ROS clock stopped) that ends a goal (s).
    pub clock_timeout_s: f64,
    /// The base moves: apply eq. (13) against the arm's workspace boundary.
    pub coordinate_with_base: bool,
    /// Where the workspace map is cached (empty = `$XDG_CACHE_HOME/epc`, `~/.cache/epc`).
    pub workspace_cache_dir: String,
    /// Threads to compute the workspace map with when it is not cached.
    pub workspace_threads: usize,
    /// The paper's target position the approach ends at (1..=4).
    pub approach_target: usize,
    /// The approach's MoveBase tolerances (m, rad).
    pub approach_tolerance_xy_m: f64,
    /// See `approach_tolerance_xy_m`.
    pub approach_tolerance_yaw_rad: f64,
    /// Give up the approach after this (s, wall clock).
    pub approach_timeout_s: f64,
    /// Give up the hooking after this (s, node clock).
    pub hook_timeout_s: f64,
    /// The newest laser cloud may be this old at goal start (s, node clock).
    pub max_cloud_age_s: f64,
    /// The plane fit's ring around the handle: inner radius (m).
    pub plane_inner_m: f64,
    /// ... outer radius (m).
    pub plane_outer_m: f64,
    /// Move a handle point that missed the bar onto it.
    pub snap_to_handle: bool,
}

impl NodeParams for Params {
    fn declare() -> Vec<ParamSpec> {
        let d = CepConfig::default();
        vec![
            ParamSpec::double("rate_hz", 10.0, "Hz", "CEP update rate on the node clock (paper: 10 Hz).").range(1.0, 100.0),
            ParamSpec::double("sensor_timeout_s", d.sensor_timeout_s, "s", "A required stream (/joint_states, ft/wrench, odom) older than this ends the goal with STOP_SENSOR_TIMEOUT.").range(0.05, 10.0),
            ParamSpec::double("node_timeout_s", 0.4, "s", "A node heard at the pull's start (arm_impedance, kinematics_estimator, base_controller, visual_odometry) that then publishes nothing on its heartbeat topic for this long ends the goal with STOP_FAULT naming it. Keep it below sensor_timeout_s, so that a dead visual_odometry is named before its odom times out.").range(0.1, 10.0),
            ParamSpec::double("reset_timeout_s", 1.0, "s", "Wait this long for kinematics_estimator/reset at goal start; no answer ends the goal with STOP_FAULT.").range(0.0, 10.0),
            ParamSpec::double("clock_timeout_s", 5.0, "s", "Wall time without a control tick (the ROS clock stopped, e.g. /clock) that ends a goal with STOP_SENSOR_TIMEOUT.").range(0.5, 600.0),
            ParamSpec::double("step_m", d.step_m, "m", "Eq. (5): CEP step along v_tan per tick.").range(0.001, 0.05),
            ParamSpec::double("radial_force_target_n", d.radial_force_target_n, "N", "Eq. (6): radial force kept on the handle.").range(0.0, 40.0),
            ParamSpec::double("radial_gain_push_m_per_n", d.radial_gain_push_m_per_n, "m/N", "Eq. (6) gain when F_rad exceeds the target (paper 0.1 cm/N).").range(1e-5, 0.01),
            ParamSpec::double("radial_gain_slack_m_per_n", d.radial_gain_slack_m_per_n, "m/N", "Eq. (6) gain when F_rad is below the target (released code 0.2 cm/N).").range(1e-5, 0.01),
            ParamSpec::double("max_radial_step_m", d.max_radial_step_m, "m", "Cap on |h| of eq. (6) per tick (not in the paper).").range(0.001, 0.1),
            ParamSpec::double("lift_force_target_n", d.lift_force_target_n, "N", "Hook up only (not in the paper): upward force the hook keeps on a horizontal bar, for friction along the bar and |F| above the slip floor; 0 = none.").range(0.0, 20.0),
            ParamSpec::double("lift_gain_m_per_n", d.lift_gain_m_per_n, "m/N", "Gain of that lift regulation per tick (released code's 0.2 cm/N).").range(1e-5, 0.01),
            ParamSpec::double("max_lift_m", d.max_lift_m, "m", "Largest height of the CEP above its start for the lift.").range(0.0, 0.2),
            ParamSpec::double("max_force_n", d.max_force_n, "N", "Eq. (7): force threshold before t_mv and its upper bound after.").range(1.0, 300.0),
            ParamSpec::double("force_margin_n", d.force_margin_n, "N", "Eq. (7): threshold margin over |F(t_mv)|.").range(0.0, 300.0),
            ParamSpec::double("moved_distance_m", d.moved_distance_m, "m", "Eq. (8): hook-tip travel that defines t_mv.").range(0.005, 1.0),
            ParamSpec::integer("force_threshold_ticks", d.force_threshold_ticks as i64, "ticks", "Eq. (7) stops on this many ticks in a row above F_th, the CEP holding on the ticks before (our addition; 1 = the paper); above max_force_n at once.").range(1.0, 10.0),
            ParamSpec::double("force_stop_release", d.force_stop_release, "1", "On a force-threshold stop the CEP moves back towards the hook tip to this fraction of its offset, so the arm rests pressing with about this fraction of the stopping force (ours; 1 = the paper, hold the CEP).").range(0.0, 1.0),
            ParamSpec::double("slip_force_n", d.slip_force_n, "N", "|F| below this for slip_duration_s: the hook slipped.").range(0.0, 50.0),
            ParamSpec::double("slip_duration_s", d.slip_duration_s, "s", "How long |F| must stay below slip_force_n.").range(0.05, 30.0),
            ParamSpec::double("wrench_window_s", d.wrench_window_s, "s", "The slip stop judges the mean of the ft/wrench samples received in the last wrench_window_s (0.1 s: the tick's ten samples at 100 Hz; ours, the paper is silent); 0 = the newest sample. The force threshold and eq. (6) use the newest.").range(0.0, 2.0),
            ParamSpec::integer("ik_fail_limit", d.ik_fail_limit as i64, "ticks", "Consecutive ticks without a JEP for the CEP: it left the workspace.").range(1.0, 100.0),
            ParamSpec::integer("branch_wait_tick_limit", d.branch_wait_tick_limit as i64, "ticks", "Consecutive ticks the CEP is held where only another IK branch reaches it (the base moving on brings it back) before STOP_IK_FAILED; >= ik_fail_limit (our addition).").range(1.0, 100.0),
            ParamSpec::integer("min_estimate_points", d.min_estimate_points as i64, "points", "A rotary/prismatic estimate is used once fitted to this many points.").range(3.0, 100000.0),
            ParamSpec::double("max_hook_yaw_rad", d.max_hook_yaw_rad, "rad", "Largest turn of the hook about z_w to follow the task frame.").range(0.0, std::f64::consts::PI),
            ParamSpec::double("max_hook_yaw_step_rad", d.max_hook_yaw_step_rad, "rad", "Largest change of that turn per tick.").range(0.001, 0.5),
            ParamSpec::double("max_yaw_lead_rad", d.max_yaw_lead_rad, "rad", "Keep the hook yaw goal within this of twice the chord angle (the door's turn for a handle leaving the panel along its normal; our addition; 0 = no bound).").range(0.0, 3.2),
            ParamSpec::double("left_hook_yaw_deflection_gain", d.left_hook_yaw_deflection_gain, "1", "Hook LEFT with coordinate_with_base: reduce the yaw goal by this x the measured hook yaw minus the last command (the compliant arm yields in yaw; our addition; 0 = none).").range(0.0, 2.0),
            ParamSpec::double("max_jep_step_rad", d.max_jep_step_rad, "rad", "Largest change of any joint between JEPs (refuses IK branch jumps).").range(0.01, 1.0),
            ParamSpec::double("success_angle_rad", d.success_angle_rad, "rad", "Without an angle goal, a rotary mechanism past this is a success (paper: 60 deg).").range(0.01, 3.2),
            ParamSpec::double("success_distance_m", d.success_distance_m, "m", "Without a distance goal, a prismatic mechanism past this is a success (paper: 0.30 m).").range(0.01, 2.0),
            ParamSpec::double("max_opening_rad", d.max_opening_rad, "rad", "With no angle goal, a rotary estimate opened past this on max_opening_ticks ticks ends the pull (released code: 90 deg); 0 = never.").range(0.0, 3.2),
            ParamSpec::integer("max_opening_ticks", d.max_opening_ticks as i64, "ticks", "See max_opening_rad (released code: 3).").range(1.0, 100.0),
            ParamSpec::double("follow_motion_m", d.follow_motion_m, "m", "Without a rotary estimate, v_tan = the direction the hook tip moved over its last this much of path (our addition, after Niemeyer and Slotine 1997); 0 = -x_w or the prismatic direction, as in the paper.").range(0.0, 0.5),
            ParamSpec::double("max_opening_track_tolerance_rad", d.max_opening_track_tolerance_rad, "rad", "max_opening_rad ends a pull only when the hook's track turned (chord rule) at least max_opening_rad less this (our addition; pi = the estimate alone, as released).").range(0.0, 3.2),
            ParamSpec::integer("ik_restarts_from_table", d.ik_restarts_from_table as i64, "", "Seeded IK restarts from the seed table's posture after the previous JEP and the table seed both fail.").range(0.0, 1000.0),
            ParamSpec::bool("coordinate_with_base", false, "The base moves (a base_controller drives it): eq. (13) freezes m near the arm's workspace boundary. false = the base is fixed.").read_only(),
            ParamSpec::double("freeze_distance_m", d.freeze_distance_m, "m", "Eq. (13): x_close nearer the workspace boundary than this freezes m (paper sec. VII: 3 cm).").range(0.0, 0.5),
            ParamSpec::double("freeze_outward_distance_m", d.freeze_outward_distance_m, "m", "Eq. (13): ... or nearer than this while m points outward (released code: 4 cm).").range(0.0, 0.5),
            ParamSpec::double("freeze_outward_angle_rad", d.freeze_outward_angle_rad, "rad", "Eq. (13): m points outward when more than this from the inward direction (released code: 100 deg).").range(0.0, 3.2),
            ParamSpec::integer("frozen_tick_limit", d.frozen_tick_limit as i64, "ticks", "Eq. (13): consecutive frozen ticks that stop the pull with STOP_LEFT_WORKSPACE (released code: 20).").range(1.0, 10000.0),
            ParamSpec::string("workspace_cache_dir", "", "Directory of the workspace map cache shared with base_controller and workspace_report (empty = $XDG_CACHE_HOME/epc, else ~/.cache/epc).").read_only(),
            ParamSpec::integer("workspace_threads", 2, "", "Threads to compute the workspace map with when it is not cached (coordinate_with_base only).").range(1.0, 64.0).read_only(),
            ParamSpec::integer("approach_target", 2, "", "start_hooked = false: the paper's target position the approach ends at (1-4: the handle at (0.50, -0.10 | -0.20 | -0.30) m, or (0.40, -0.20) m, in the torso frame, 0.16 m below it; sec. IX).").range(1.0, 4.0),
            ParamSpec::double("approach_tolerance_xy_m", 0.015, "m", "The approach's base_controller/move_to tolerance along each axis of the goal pose (ours; the released code 0.03).").range(0.001, 0.2),
            ParamSpec::double("approach_tolerance_yaw_rad", 1.5f64.to_radians(), "rad", "... and in yaw (ours 1.5 deg; the released code 4 deg).").range(0.001, 0.5),
            ParamSpec::double("approach_timeout_s", 40.0, "s", "The approach (the base at its goal, the torso lift at its target) gives up after this much wall time: STOP_APPROACH_FAILED.").range(1.0, 600.0),
            ParamSpec::double("hook_timeout_s", 60.0, "s", "The hooking gives up after this (node clock): STOP_HOOK_FAILED.").range(1.0, 600.0),
            ParamSpec::double("max_cloud_age_s", 30.0, "s", "start_hooked = false: the newest tilt_laser/points cloud (for the surface around the handle) may be this old.").range(0.1, 3600.0),
            ParamSpec::double("plane_inner_m", 0.06, "m", "The surface's plane is fitted to the cloud points between plane_inner_m and plane_outer_m of the handle.").range(0.0, 0.5),
            ParamSpec::double("plane_outer_m", 0.20, "m", "See plane_inner_m.").range(0.02, 1.0),
            ParamSpec::bool("snap_to_handle", true, "Move a handle point that missed the bar (on the surface behind it) onto the bar standing out of the surface within 4 cm, or, with no bar there, onto the lip of a recessed handle whose pocket lies within 8 cm (ours; false = the point as given)."),
        ]
    }

    fn from_values(v: &ParamValues) -> Result<Self, String> {
        let rate_hz = v.f64("rate_hz")?;
        let sensor_timeout_s = v.f64("sensor_timeout_s")?;
        let cep = CepConfig {
            step_m: v.f64("step_m")?,
            radial_force_target_n: v.f64("radial_force_target_n")?,
            radial_gain_push_m_per_n: v.f64("radial_gain_push_m_per_n")?,
            radial_gain_slack_m_per_n: v.f64("radial_gain_slack_m_per_n")?,
            max_radial_step_m: v.f64("max_radial_step_m")?,
            lift_force_target_n: v.f64("lift_force_target_n")?,
            lift_gain_m_per_n: v.f64("lift_gain_m_per_n")?,
            max_lift_m: v.f64("max_lift_m")?,
            max_force_n: v.f64("max_force_n")?,
            force_margin_n: v.f64("force_margin_n")?,
            moved_distance_m: v.f64("moved_distance_m")?,
            force_threshold_ticks: v.i64("force_threshold_ticks")? as u32,
            force_stop_release: v.f64("force_stop_release")?,
            slip_force_n: v.f64("slip_force_n")?,
            slip_duration_s: v.f64("slip_duration_s")?,
            wrench_window_s: v.f64("wrench_window_s")?,
            ik_fail_limit: v.i64("ik_fail_limit")? as u32,
            branch_wait_tick_limit: v.i64("branch_wait_tick_limit")? as u32,
            sensor_timeout_s,
            tick_period_s: 1.0 / rate_hz,
            min_estimate_points: v.i64("min_estimate_points")? as u32,
            max_hook_yaw_rad: v.f64("max_hook_yaw_rad")?,
            max_hook_yaw_step_rad: v.f64("max_hook_yaw_step_rad")?,
            max_yaw_lead_rad: v.f64("max_yaw_lead_rad")?,
            left_hook_yaw_deflection_gain: v.f64("left_hook_yaw_deflection_gain")?,
            max_jep_step_rad: v.f64("max_jep_step_rad")?,
            success_angle_rad: v.f64("success_angle_rad")?,
            success_distance_m: v.f64("success_distance_m")?,
            max_opening_rad: v.f64("max_opening_rad")?,
            max_opening_ticks: v.i64("max_opening_ticks")? as u32,
            max_opening_track_tolerance_rad: v.f64("max_opening_track_tolerance_rad")?,
            follow_motion_m: v.f64("follow_motion_m")?,
            ik_restarts_from_table: v.i64("ik_restarts_from_table")? as u32,
            freeze_distance_m: v.f64("freeze_distance_m")?,
            freeze_outward_distance_m: v.f64("freeze_outward_distance_m")?,
            freeze_outward_angle_rad: v.f64("freeze_outward_angle_rad")?,
            frozen_tick_limit: v.i64("frozen_tick_limit")? as u32,
            ..CepConfig::default()
        };
        cep.validate().map_err(|e| e.to_string())?;
        let (plane_inner_m, plane_outer_m) = (v.f64("plane_inner_m")?, v.f64("plane_outer_m")?);
        if plane_inner_m >= plane_outer_m {
            return Err(format!("plane_inner_m = {plane_inner_m} must be below plane_outer_m = {plane_outer_m}"));
        }
        Ok(Self {
            cep,
            rate_hz,
            sensor_timeout_s,
            node_timeout_s: v.f64("node_timeout_s")?,
            reset_timeout_s: v.f64("reset_timeout_s")?,
            clock_timeout_s: v.f64("clock_timeout_s")?,
            coordinate_with_base: v.bool("coordinate_with_base")?,
            workspace_cache_dir: v.string("workspace_cache_dir")?,
            workspace_threads: v.i64("workspace_threads")? as usize,
            approach_target: v.i64("approach_target")? as usize,
            approach_tolerance_xy_m: v.f64("approach_tolerance_xy_m")?,
            approach_tolerance_yaw_rad: v.f64("approach_tolerance_yaw_rad")?,
            approach_timeout_s: v.f64("approach_timeout_s")?,
            hook_timeout_s: v.f64("hook_timeout_s")?,
            max_cloud_age_s: v.f64("max_cloud_age_s")?,
            plane_inner_m,
            plane_outer_m,
            snap_to_handle: v.bool("snap_to_handle")?,
        })
    }
}
