//! The node's parameters, declared once: the reference table in `docs/nodes/mock_hardware.md` is
//! generated from [`Params::declare`].

use epc_ros::{NodeParams, ParamSpec, ParamValues};
use mock_hardware_core::perception::{FrontCameraConfig, TiltLaserConfig};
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
    /// No `arm/command` for this long (wall clock): the arm holds (s).
    pub command_lost_s: f64,
    /// Rate of `/joint_states`, `ft/wrench` and the ground truth (Hz, sim time).
    pub joint_states_rate_hz: f64,
    /// The simulation's configuration (`sim_config_file`, then `seed` and the initial posture).
    pub sim: SimConfig,
    /// Period of the timing report in the log (s, wall time).
    pub report_period_s: f64,
    /// The mechanism to start hooked on; empty = none.
    pub mechanism: String,
    /// With a mechanism: 0 = hooked at target 2; > 0 = standing this far further back (m).
    pub start_back_m: f64,
    /// Publish the floor camera (with the omni base).
    pub floor_camera: bool,
    /// The tilting laser's sweeps on `tilt_laser/points`, if enabled.
    pub tilt_laser: Option<TiltLaserConfig>,
    /// The front camera on `front_camera/image_raw`, if enabled.
    pub front_camera: Option<FrontCameraConfig>,
}

impl NodeParams for Params {
    fn declare() -> Vec<ParamSpec> {
        let d = SimConfig::default();
        vec![
            ParamSpec::string("mode", "lockstep", "lockstep: each step waits for its command; realtime: paced by the wall clock.").read_only(),
            ParamSpec::double("command_timeout_s", 0.1, "s", "Lock step: wall time to wait for a step's command before reusing the last one (a missed deadline).").range(0.0001, 10.0),
            ParamSpec::double("command_lost_s", 0.05, "s", "No arm/command for this long (wall clock, once one has come): the arm holds (MODE_HOLD: every motor holds its angle, the springs carry the arm) until commands resume; in lock step the steps are then paced by the wall clock so /clock goes on.").range(0.002, 10.0),
            ParamSpec::double("joint_states_rate_hz", 100.0, "Hz", "Rate of /joint_states and the ground-truth topics (sim time).").range(1.0, 1000.0),
            ParamSpec::string("base_mode", "", "fixed: the base is fixed to the world; omni: the omni base on its Mecanum wheels, driven by cmd_vel; empty = as sim_config_file says (default fixed).").read_only(),
            ParamSpec::string("sim_config_file", "", "YAML file with mock_hardware_core's SimConfig fields (SEA parameters, noise, ...); empty = the documented model.").read_only(),
            ParamSpec::integer("seed", d.seed as i64, "", "Seed of the sensor noise; the same seed and commands give the same run.").range(0.0, 9.0e15).read_only(),
            ParamSpec::double_array("initial_position_deg", &d.initial_position_rad.map(f64::to_degrees), "deg", "Arm configuration J0..J6 at start.").read_only(),
            ParamSpec::double("initial_torso_m", d.initial_torso_position_m, "m", "Torso lift position at start (above its lower limit).").range(0.0, 0.8).read_only(),
            ParamSpec::double("report_period_s", 10.0, "s", "Period of the timing report in the log (wall time).").range(0.5, 3600.0),
            ParamSpec::bool("floor_camera", true, "With base_mode omni: render and publish the floor camera (floor_camera/image_raw, camera_info; 160 x 120 mono8 at 20 Hz sim time) in its own thread; false = no camera (no render cost).").read_only(),
            ParamSpec::bool("tilt_laser", true, "Sweep the tilting laser (Hokuyo UTM-30LX class: 1081 beams over 270 deg at 40 Hz, sigma 10 mm, 1 % dropouts) and publish each sweep's cloud on tilt_laser/points (base_link) in its own thread; false = no laser (no cost).").read_only(),
            ParamSpec::double("tilt_laser_sweep_s", TiltLaserConfig::default().sweep_duration_s, "s", "Duration of one laser sweep from -0.4 rad (up) to 0.8 rad (down) or back: one cloud per sweep.").range(0.5, 20.0).read_only(),
            ParamSpec::bool("front_camera", true, "Render and publish the front camera (front_camera/image_raw rgb8 and camera_info; 320 x 240, 60 deg horizontal field of view) in the laser's thread; false = no camera (no render cost).").read_only(),
            ParamSpec::double("front_camera_rate_hz", FrontCameraConfig::default().rate_hz, "Hz", "Front camera frame rate (sim time).").range(0.1, 30.0).read_only(),
            ParamSpec::string("mechanism", "", "Mechanism to start hooked on at target position 2: a name in urdf/mechanisms (e.g. right_door_1) or a URDF path; empty = none.").read_only(),
            ParamSpec::double("start_back_m", 0.0, "m", "With a mechanism (here or in ~/reset): 0 = start hooked at target position 2; > 0 = the base this far further back, the arm in initial_position_deg (the start of an approach).").range(0.0, 3.0).read_only(),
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
            command_lost_s: v.f64("command_lost_s")?,
            joint_states_rate_hz: v.f64("joint_states_rate_hz")?,
            sim,
            report_period_s: v.f64("report_period_s")?,
            mechanism: v.string("mechanism")?,
            start_back_m: v.f64("start_back_m")?,
            floor_camera: v.bool("floor_camera")?,
            tilt_laser: if v.bool("tilt_laser")? {
                Some(TiltLaserConfig { sweep_duration_s: v.f64("tilt_laser_sweep_s")?, ..TiltLaserConfig::default() })
            } else {
                None
            },
            front_camera: if v.bool("front_camera")? {
                let c = FrontCameraConfig { rate_hz: v.f64("front_camera_rate_hz")?, ..FrontCameraConfig::default() };
                c.validate().map_err(|e| e.to_string())?;
                Some(c)
            } else {
                None
            },
        })
    }
}
