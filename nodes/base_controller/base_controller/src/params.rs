//! The node's parameters, declared once: the reference table in `docs/nodes/base_controller.md`
//! is generated from [`Params::declare`]. The controller's are `base_controller_core`'s
//! `BaseControllerConfig` and `MoveToConfig` fields, same names (the move-to ones under
//! `move_to.`), units and defaults; their sources (paper equation or released-code function) are
//! in `base_controller_core::config`. A set applies from the next pull or `~/move_to` goal (the
//! controller of a running one keeps its configuration); `rate_hz` applies at once.

use base_controller_core::{BaseControllerConfig, MoveToConfig};
use epc_ros::{NodeParams, ParamSpec, ParamValues};
use robot_model::workspace::WorkspaceParams;

/// The parameters of `base_controller`.
#[derive(Debug, Clone)]
pub struct Params {
    /// The controller's constants (pull and move-to).
    pub controller: BaseControllerConfig,
    /// Control rate on the node clock (Hz).
    pub rate_hz: f64,
    /// A pull whose `cep` stream has been stale this long is ended (s).
    pub cep_lost_disable_s: f64,
    /// A move-to goal without a usable `odom` this long is aborted (s).
    pub move_to_odom_lost_s: f64,
    /// The floor-fixed frame of `odom`, `cep` and the move-to goals.
    pub odom_frame: String,
    /// The robot's URDF; empty = the repository's.
    pub urdf_path: String,
    /// Directory of the workspace cache; empty = `$XDG_CACHE_HOME/epc` or `~/.cache/epc`.
    pub workspace_cache_dir: String,
    /// Threads for computing the workspace slices at start.
    pub workspace_threads: usize,
    /// Slice heights: lowest (m, relative to `torso_link`).
    pub workspace_z_min_m: f64,
    /// Highest (m).
    pub workspace_z_max_m: f64,
    /// Step (m).
    pub workspace_z_step_m: f64,
}

impl Params {
    /// The workspace sweep these parameters ask for (the rest: `WorkspaceParams` defaults, as
    /// `cargo run -p plots --bin workspace_report` uses, so both share one cache file).
    pub fn workspace(&self) -> WorkspaceParams {
        WorkspaceParams {
            z_min_m: self.workspace_z_min_m,
            z_max_m: self.workspace_z_max_m,
            z_step_m: self.workspace_z_step_m,
            ..WorkspaceParams::default()
        }
    }
}

impl NodeParams for Params {
    fn declare() -> Vec<ParamSpec> {
        let d = BaseControllerConfig::default();
        let m = MoveToConfig::default();
        let w = WorkspaceParams::default();
        vec![
            ParamSpec::double("rate_hz", 10.0, "Hz", "Control rate on the node clock: cmd_vel (while active) and base_controller/state (paper: 10 Hz).").range(1.0, 100.0),
            ParamSpec::double("cep_lost_disable_s", 1.0, "s", "During a pull, a cep stream stale this long ends the pull coordination (zero twists until then, one more, then silence).").range(0.1, 60.0),
            ParamSpec::double("move_to_odom_lost_s", 2.0, "s", "A ~/move_to goal without a usable odom this long is aborted with REASON_ODOM_LOST (zero twists until then).").range(0.1, 60.0),
            ParamSpec::string("odom_frame", "odom", "Frame fixed to the floor: header.frame_id of odom, cep and ~/move_to goals.").read_only(),
            ParamSpec::string("urdf_path", "", "URDF file of the robot; empty = the repository's urdf/epc_robot.urdf (built in).").read_only(),
            ParamSpec::string("workspace_cache_dir", "", "Directory of the workspace-slice cache (workspace_<key>.json, keyed by URDF and sweep); empty = $XDG_CACHE_HOME/epc, else $HOME/.cache/epc.").read_only(),
            ParamSpec::integer("workspace_threads", 2, "", "Threads computing the workspace slices at start when the cache misses.").range(1.0, 64.0).read_only(),
            ParamSpec::double("workspace_z_min_m", w.z_min_m, "m", "Lowest workspace slice, relative to torso_link (robot_model::workspace).").range(-2.0, 2.0).read_only(),
            ParamSpec::double("workspace_z_max_m", w.z_max_m, "m", "Highest workspace slice, relative to torso_link.").range(-2.0, 2.0).read_only(),
            ParamSpec::double("workspace_z_step_m", w.z_step_m, "m", "Step between slice heights; the slice nearest min(CEP z, hook z) is used (released code).").range(0.005, 1.0).read_only(),
            ParamSpec::double("activation_distance_m", d.activation_distance_m, "m", "Eq. (12): the base moves only while x_close is at most this far inside the boundary (paper 5 cm).").range(0.001, 0.5),
            ParamSpec::double("repulsion_min_distance_m", d.repulsion_min_distance_m, "m", "Eq. (11): boundary points nearer than this are left out of the resultant (released code 2 mm).").range(0.0, 0.5),
            ParamSpec::double("repulsion_radius_m", d.repulsion_radius_m, "m", "Eq. (11): C = boundary points within this of x_close (paper 10 cm).").range(0.005, 1.0),
            ParamSpec::double("base_speed_m_per_s", d.base_speed_m_per_s, "m/s", "Eq. (12) speed along -r/|r| (released segway_motion_local 0.075; paper 0.15).").range(0.001, 1.0),
            ParamSpec::double("fallback_distance_m", d.fallback_distance_m, "m", "Within this of the boundary (either side) head for the workspace mean instead (released code 1 cm).").range(0.0, 0.5),
            ParamSpec::double("fallback_min_resultant_per_m", d.fallback_min_resultant_per_m, "1/m", "A resultant |r| below this is degenerate: head for the workspace mean (released code 0.01).").range(0.0, 1e6),
            ParamSpec::bool("compensate_rotation", d.compensate_rotation, "Add the translation that makes the yaw-hold rotation turn the base about the CEP (released segway_motion_local)."),
            ParamSpec::double("yaw_hold_gain_per_s", d.yaw_hold_gain_per_s, "1/s", "Yaw hold w_z = gain x (yaw - held yaw) (released code -0.05; must be <= 0).").range(-10.0, 0.0),
            ParamSpec::double("follow_hook_yaw_gain_per_s", d.follow_hook_yaw_gain_per_s, "1/s", "Turn the base with the hook: w_z = gain x the CEP hook yaw in the torso frame, in place of the yaw hold (our addition; 0 = the paper's yaw hold only).").range(0.0, 20.0),
            ParamSpec::double("max_follow_yaw_rate_rad_per_s", d.max_follow_yaw_rate_rad_per_s, "rad/s", "Largest yaw rate while following the hook (20 deg/s).").range(0.001, 1.0),
            ParamSpec::bool("follow_up_hooks", d.follow_up_hooks, "Follow an Up hook's yaw too (its horizontal bar slides along the hook rather than leaving it)."),
            ParamSpec::bool("forbid_motion_towards_mechanism", d.forbid_motion_towards_mechanism, "Clamp the pull command's forward (+x, towards the mechanism) component to 0 (released segway_motion_local)."),
            ParamSpec::double("max_speed_m_per_s", d.max_speed_m_per_s, "m/s", "Largest translation speed during a pull (released code's base limit 0.1).").range(0.001, 2.0),
            ParamSpec::double("max_yaw_rate_rad_per_s", d.max_yaw_rate_rad_per_s, "rad/s", "Largest yaw rate during a pull (released code 2.5 deg/s).").range(0.001, 5.0),
            ParamSpec::double("door_clearance_m", d.door_clearance_m, "m", "Door clearance (our addition): move the base away from a rotary estimate's panel, swept door_lookahead_rad ahead, that comes within this of the footprint; 0 = off.").range(0.0, 1.0),
            ParamSpec::double("door_panel_margin_m", d.door_panel_margin_m, "m", "The door panel reaches this far beyond the handle.").range(0.0, 1.0),
            ParamSpec::double("door_lookahead_rad", d.door_lookahead_rad, "rad", "How far ahead of its current angle the door panel is swept (15 deg).").range(0.001, 1.6),
            ParamSpec::double("standoff_gain_per_s", d.standoff_gain_per_s, "1/s", "Standoff (our addition): back the base away at this gain x how much more than standoff_slack_m the hook tip has come closer (base_link x) than at the pull's start; 0 = off.").range(0.0, 20.0),
            ParamSpec::double("standoff_slack_m", d.standoff_slack_m, "m", "Standoff: the hook tip may come this much closer than at the pull's start before the base backs away.").range(0.0, 1.0),
            ParamSpec::double_array("footprint_m", &d.footprint_m, "m", "The base's footprint in base_link, [x_min, x_max, y_min, y_max] (the URDF's body and wheels).").range(-2.0, 2.0),
            ParamSpec::double("mechanism_timeout_s", d.mechanism_timeout_s, "s", "mechanism/kinematics (5 Hz) older than this (arrival, node clock) gives no door clearance.").range(0.01, 60.0),
            ParamSpec::double("cep_timeout_s", d.cep_timeout_s, "s", "cep (10 Hz) older than this (arrival, node clock) is stale: zero twist.").range(0.01, 60.0),
            ParamSpec::double("joints_timeout_s", d.joints_timeout_s, "s", "/joint_states (100 Hz) older than this is stale: zero twist.").range(0.01, 60.0),
            ParamSpec::double("odom_timeout_s", d.odom_timeout_s, "s", "odom older than this is stale: zero twist (pull and move-to).").range(0.01, 60.0),
            ParamSpec::double("move_to.position_gain_per_s", m.position_gain_per_s, "1/s", "Move-to: proportional gain on the position error.").range(0.01, 10.0),
            ParamSpec::double("move_to.yaw_gain_per_s", m.yaw_gain_per_s, "1/s", "Move-to: proportional gain on the yaw error.").range(0.01, 10.0),
            ParamSpec::double("move_to.max_speed_m_per_s", m.max_speed_m_per_s, "m/s", "Move-to: largest translation speed (a quarter of the released base driver's 1.2 m/s).").range(0.01, 2.0),
            ParamSpec::double("move_to.max_yaw_rate_rad_per_s", m.max_yaw_rate_rad_per_s, "rad/s", "Move-to: largest yaw rate (20 deg/s).").range(0.01, 5.0),
            ParamSpec::double("move_to.max_accel_m_per_s2", m.max_accel_m_per_s2, "m/s^2", "Move-to: largest change of the commanded translation velocity; also the braking profile.").range(0.01, 10.0),
            ParamSpec::double("move_to.max_yaw_accel_rad_per_s2", m.max_yaw_accel_rad_per_s2, "rad/s^2", "Move-to: largest change of the commanded yaw rate.").range(0.01, 20.0),
            ParamSpec::double("move_to.min_speed_m_per_s", m.min_speed_m_per_s, "m/s", "Move-to: smallest translation speed while outside tolerance (<= max).").range(0.0, 2.0),
            ParamSpec::double("move_to.min_yaw_rate_rad_per_s", m.min_yaw_rate_rad_per_s, "rad/s", "Move-to: smallest yaw rate while outside tolerance (<= max).").range(0.0, 5.0),
            ParamSpec::double("move_to.tolerance_xy_m", m.tolerance_xy_m, "m", "Move-to: default position tolerance per goal axis (released reposition_robot 3 cm); a goal's nonzero tolerance_xy replaces it.").range(0.001, 1.0),
            ParamSpec::double("move_to.tolerance_yaw_rad", m.tolerance_yaw_rad, "rad", "Move-to: default yaw tolerance (released reposition_robot 4 deg); a goal's nonzero tolerance_yaw replaces it.").range(0.001, 1.0),
            ParamSpec::double("move_to.timeout_s", m.timeout_s, "s", "Move-to: a goal not reached within this fails (REASON_TIMEOUT).").range(0.1, 3600.0),
            ParamSpec::double("move_to.progress_window_s", m.progress_window_s, "s", "Move-to: no progress of progress_min_m within this fails (REASON_STALLED).").range(0.1, 3600.0),
            ParamSpec::double("move_to.progress_min_m", m.progress_min_m, "m", "Move-to: progress needed per window.").range(0.0, 1.0),
            ParamSpec::double("move_to.yaw_weight_m_per_rad", m.yaw_weight_m_per_rad, "m/rad", "Move-to: weight of the yaw error in the progress measure.").range(0.0, 10.0),
            ParamSpec::double("move_to.max_tick_gap_s", m.max_tick_gap_s, "s", "Move-to: a longer gap between ticks restarts the acceleration ramp from rest.").range(0.01, 10.0),
        ]
    }

    fn from_values(v: &ParamValues) -> Result<Self, String> {
        let move_to = MoveToConfig {
            position_gain_per_s: v.f64("move_to.position_gain_per_s")?,
            yaw_gain_per_s: v.f64("move_to.yaw_gain_per_s")?,
            max_speed_m_per_s: v.f64("move_to.max_speed_m_per_s")?,
            max_yaw_rate_rad_per_s: v.f64("move_to.max_yaw_rate_rad_per_s")?,
            max_accel_m_per_s2: v.f64("move_to.max_accel_m_per_s2")?,
            max_yaw_accel_rad_per_s2: v.f64("move_to.max_yaw_accel_rad_per_s2")?,
            min_speed_m_per_s: v.f64("move_to.min_speed_m_per_s")?,
            min_yaw_rate_rad_per_s: v.f64("move_to.min_yaw_rate_rad_per_s")?,
            tolerance_xy_m: v.f64("move_to.tolerance_xy_m")?,
            tolerance_yaw_rad: v.f64("move_to.tolerance_yaw_rad")?,
            timeout_s: v.f64("move_to.timeout_s")?,
            progress_window_s: v.f64("move_to.progress_window_s")?,
            progress_min_m: v.f64("move_to.progress_min_m")?,
            yaw_weight_m_per_rad: v.f64("move_to.yaw_weight_m_per_rad")?,
            max_tick_gap_s: v.f64("move_to.max_tick_gap_s")?,
        };
        let controller = BaseControllerConfig {
            activation_distance_m: v.f64("activation_distance_m")?,
            repulsion_min_distance_m: v.f64("repulsion_min_distance_m")?,
            repulsion_radius_m: v.f64("repulsion_radius_m")?,
            base_speed_m_per_s: v.f64("base_speed_m_per_s")?,
            fallback_distance_m: v.f64("fallback_distance_m")?,
            fallback_min_resultant_per_m: v.f64("fallback_min_resultant_per_m")?,
            compensate_rotation: v.bool("compensate_rotation")?,
            yaw_hold_gain_per_s: v.f64("yaw_hold_gain_per_s")?,
            follow_hook_yaw_gain_per_s: v.f64("follow_hook_yaw_gain_per_s")?,
            max_follow_yaw_rate_rad_per_s: v.f64("max_follow_yaw_rate_rad_per_s")?,
            follow_up_hooks: v.bool("follow_up_hooks")?,
            forbid_motion_towards_mechanism: v.bool("forbid_motion_towards_mechanism")?,
            max_speed_m_per_s: v.f64("max_speed_m_per_s")?,
            max_yaw_rate_rad_per_s: v.f64("max_yaw_rate_rad_per_s")?,
            cep_timeout_s: v.f64("cep_timeout_s")?,
            joints_timeout_s: v.f64("joints_timeout_s")?,
            odom_timeout_s: v.f64("odom_timeout_s")?,
            door_clearance_m: v.f64("door_clearance_m")?,
            door_panel_margin_m: v.f64("door_panel_margin_m")?,
            door_lookahead_rad: v.f64("door_lookahead_rad")?,
            footprint_m: v.f64_n("footprint_m")?,
            standoff_gain_per_s: v.f64("standoff_gain_per_s")?,
            standoff_slack_m: v.f64("standoff_slack_m")?,
            mechanism_timeout_s: v.f64("mechanism_timeout_s")?,
            move_to,
        };
        controller.validate().map_err(|e| e.to_string())?;
        let (z_min, z_max) = (v.f64("workspace_z_min_m")?, v.f64("workspace_z_max_m")?);
        if z_min > z_max {
            return Err(format!("workspace_z_min_m = {z_min} must be <= workspace_z_max_m = {z_max}"));
        }
        Ok(Self {
            controller,
            rate_hz: v.f64("rate_hz")?,
            cep_lost_disable_s: v.f64("cep_lost_disable_s")?,
            move_to_odom_lost_s: v.f64("move_to_odom_lost_s")?,
            odom_frame: v.string("odom_frame")?,
            urdf_path: v.string("urdf_path")?,
            workspace_cache_dir: v.string("workspace_cache_dir")?,
            workspace_threads: v.i64("workspace_threads")? as usize,
            workspace_z_min_m: z_min,
            workspace_z_max_m: z_max,
            workspace_z_step_m: v.f64("workspace_z_step_m")?,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use epc_ros::params::ParamValue;

    fn defaults() -> ParamValues {
        ParamValues(Params::declare().into_iter().map(|s| (s.name, s.default)).collect())
    }

    #[test]
    fn the_defaults_are_the_cores_and_the_workspace_sweep_the_shared_one() {
        let p = Params::from_values(&defaults()).unwrap();
        assert_eq!(p.controller, BaseControllerConfig::default());
        assert_eq!(p.workspace(), WorkspaceParams::default());
        assert_eq!(p.rate_hz, 10.0);
    }

    #[test]
    fn a_cross_field_violation_is_refused_with_the_cores_reason() {
        let mut v = defaults();
        v.0.insert("fallback_distance_m".into(), ParamValue::Double(0.2));
        let e = Params::from_values(&v).unwrap_err();
        assert!(e.contains("fallback_distance_m") && e.contains("activation_distance_m"), "{e}");
        let mut v = defaults();
        v.0.insert("workspace_z_min_m".into(), ParamValue::Double(0.5));
        assert!(Params::from_values(&v).unwrap_err().contains("workspace_z_min_m"));
    }
}
