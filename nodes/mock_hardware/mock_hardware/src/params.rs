//! The node's parameters, declared once: the reference table in `docs/nodes/mock_hardware.md` is
//! generated from [`Params::declare`].

use epc_ros::{NodeParams, ParamSpec, ParamValues};
use mock_hardware_core::{BaseMode, SimConfig};

/// How the simulation is paced.
#[derive(Debug, Clone, PartialEq)]
pub enum Mode {
    /// Each step waits for the command answering the previous state.
    Lockstep,
    /// Paced by the wall clock (1 ms per step), commands zero-order held.
    Realtime,
}

/// The parameters of `mock_hardware`.
#[derive(Debug, Clone)]
pub struct Params {
    /// Lock step or real time.
    pub mode: Mode,
    /// Lock step: wall time to wait for a step's command (s).
    pub command_timeout_s: f64,
    /// Rate of `/joint_states`, `ft/wrench` and the ground truth (Hz, sim time).
    pub joint_states_rate_hz: f64,
    /// The simulation's configuration (`sim_config_file`, then `seed` and the initial posture).
    pub sim: SimConfig,
    /// Period of the timing report in the log (s, wall time).
    pub report_period_s: f64,
    /// The mechanism to start hooked on; empty = none.
    pub mechanism: String,
    /// Publish the floor camera (with the omni base).
    pub floor_camera: bool,
}

impl NodeParams for Params {
    fn declare() -> Vec<ParamSpec> {
        let d = SimConfig::default();
        vec![
            ParamSpec::string("mode", "lockstep", "lockstep: each step waits for its command; realtime: paced by the wall clock.").read_only(),
            ParamSpec::double("command_timeout_s", 0.1, "s", "Lock step: wall time to wait for a step's command before reusing the last one (a missed deadline).").range(0.0001, 10.0),
            ParamSpec::double("joint_states_rate_hz", 100.0, "Hz", "Rate of /joint_states and the ground-truth topics (sim time).").range(1.0, 1000.0),
            ParamSpec::string("base_mode", "", "fixed: the base is fixed to the world; omni: the omni base on its Mecanum wheels, driven by cmd_vel; empty = as sim_config_file says (default fixed).").read_only(),
            ParamSpec::string("sim_config_file", "", "YAML file with mock_hardware_core's SimConfig fields (SEA parameters, noise, ...); empty = the documented model.").read_only(),
            ParamSpec::integer("seed", d.seed as i64, "", "Seed of the sensor noise; the same seed and commands give the same run.").range(0.0, 9.0e15).read_only(),
            ParamSpec::double_array("initial_position_deg", &d.initial_position_rad.map(f64::to_degrees), "deg", "Arm configuration J0..J6 at start.").read_only(),
            ParamSpec::double("initial_torso_m", d.initial_torso_position_m, "m", "Torso lift position at start (above its lower limit).").range(0.0, 0.8).read_only(),
            ParamSpec::double("report_period_s", 10.0, "s", "Period of the timing report in the log (wall time).").range(0.5, 3600.0),
            ParamSpec::bool("floor_camera", true, "With base_mode omni: render and publish the floor camera (floor_camera/image_raw, camera_info; 160 x 120 mono8 at 20 Hz sim time) in its own thread; false = no camera (no render cost).").read_only(),
            ParamSpec::string("mechanism", "", "Mechanism to start hooked on at target position 2: a name in urdf/mechanisms (e.g. right_door_1) or a URDF path; empty = none.").read_only(),
        ]
    }

    fn from_values(v: &ParamValues) -> Result<Self, String> {
        let mode = match v.string("mode")?.as_str() {
            "lockstep" => Mode::Lockstep,
            "realtime" => Mode::Realtime,
            other => return Err(format!("mode `{other}`: expected lockstep or realtime")),
        };
        let file = v.string("sim_config_file")?;
        let mut sim: SimConfig = if file.is_empty() {
            SimConfig::default()
        } else {
            let text = std::fs::read_to_string(&file).map_err(|e| format!("sim_config_file {file}: {e}"))?;
            serde_yaml::from_str(&text).map_err(|e| format!("sim_config_file {file}: {e}"))?
        };
        sim.base_mode = match v.string("base_mode")?.as_str() {
            "" => sim.base_mode,
            "fixed" => BaseMode::Fixed,
            "omni" => BaseMode::Omni,
            other => return Err(format!("base_mode `{other}`: expected fixed, omni or empty")),
        };
        sim.seed = v.i64("seed")? as u64;
        let q = v.f64_n::<7>("initial_position_deg")?;
        sim.initial_position_rad = q.map(f64::to_radians);
        sim.initial_torso_position_m = v.f64("initial_torso_m")?;
        sim.validate().map_err(|e| e.to_string())?;
        Ok(Self {
            mode,
            command_timeout_s: v.f64("command_timeout_s")?,
            joint_states_rate_hz: v.f64("joint_states_rate_hz")?,
            sim,
            report_period_s: v.f64("report_period_s")?,
            mechanism: v.string("mechanism")?,
            floor_camera: v.bool("floor_camera")?,
        })
    }
}
