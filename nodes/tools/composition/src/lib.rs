//! `composition`: the compliant arm of A. Jain and C. C. Kemp, "Pulling Open Doors and
//! Drawers: Coordinating an Omni-directional Base and a Compliant Arm with Equilibrium Point
//! Control", ICRA 2010, sec. IV (series elastic actuators, 1 kHz joint impedance control with
//! gravity compensation), composed in one process on the simulated clock: no ROS, no DDS.
//!
//! [`ArmLoop`] wires [`mock_hardware_core::Simulation`] (what the `mock_hardware` node runs) to
//! [`arm_impedance_core::ImpedanceController`] (what the `arm_impedance` node runs) exactly as the
//! two nodes are wired over DDS in `lockstep` mode:
//!
//! ```text
//! state of step k (measured, noisy)  --arm/state-->    ImpedanceController::command(q, qdot)
//! Simulation::step(command of k)     <--arm/command--  to_arm_command(Some(cmd) | None)
//! ```
//!
//! - Each step uses the measured state the simulation produced at the end of the previous step
//!   (the state the node publishes with `step = k`), and the command answering it is applied for
//!   step k, so the same seed and JEP schedule give the same trajectory as the nodes in lock
//!   step (the messages carry the same `f64` values).
//! - A `None` from the controller (a non-finite state) becomes [`ArmCommand::hold`], as
//!   `arm_impedance` answers with `MODE_HOLD` and `mock_hardware` turns that into `Hold`.
//! - JEPs go through the controller's own validation ([`ImpedanceController::set_jep`],
//!   [`ImpedanceController::set_jep_named`]): non-finite rejected (the previous JEP stays),
//!   clamped to the joint limits; before the first JEP the arm holds the position of the first
//!   state it is given, with gravity compensation.
//!
//! No logic exists only here: the impedance law, JEP handling and gravity model live in
//! `arm_impedance_core`, the physics and actuators in `mock_hardware_core`; the one conversion from the
//! controller's output to the simulation's command is [`to_arm_command`], and the nodes do the
//! same through their messages (`arm_impedance`: `Some` -> `MODE_EFFORT` with the same efforts
//! and positions, `None` -> `MODE_HOLD`; `mock_hardware`: `MODE_EFFORT` -> `ArmCommand::effort`,
//! anything else -> `ArmCommand::hold`). What the nodes add is transport only: the state
//! watchdog (no state for `state_timeout_s`: stop commanding) and the deadline timeout of lock
//! step cannot happen in one process, where every state is answered at once.
//!
//! Time is `step * dt_s` of the simulation; no clock is read.

#![warn(missing_docs)]

pub mod autonomy;
pub mod trial;

use arm_impedance_core::{
    ImpedanceCommand, ImpedanceController, ImpedanceError, ImpedanceGains, JepReport, JointEquilibrium,
};
use mock_hardware_core::{ArmCommand, ArmState, GroundTruth, SimConfig, SimError, Simulation};

/// The paper's ten mechanisms (Table I), by their file names in `urdf/mechanisms/`.
pub const PAPER_MECHANISMS: [&str; 10] = [
    "drawer_1",
    "drawer_2",
    "drawer_3",
    "left_door_1",
    "left_door_2",
    "left_door_3",
    "right_door_1",
    "right_door_2",
    "right_door_3",
    "right_door_4",
];

/// Errors of the composition: those of its parts, and bad arguments.
#[derive(Debug, thiserror::Error)]
pub enum CompositionError {
    /// The simulation could not be built or refused a request.
    #[error("simulation: {0}")]
    Sim(#[from] SimError),
    /// The impedance controller could not be built or refused a JEP or gains (boxed: the
    /// controller's error is large).
    #[error("impedance controller: {0}")]
    Impedance(Box<ImpedanceError>),
    /// The CEP controller or the estimator refused a request.
    #[error("{0}")]
    Component(String),
    /// A duration that is negative or not finite.
    #[error("duration {duration_s} s: must be finite and >= 0")]
    BadDuration {
        /// The duration asked for (s).
        duration_s: f64,
    },
}

impl From<ImpedanceError> for CompositionError {
    fn from(e: ImpedanceError) -> Self {
        Self::Impedance(Box::new(e))
    }
}

/// Result alias of this crate.
pub type Result<T> = std::result::Result<T, CompositionError>;

/// The arm command for the hardware from the impedance controller's output: efforts J0..J4
/// and positions J5, J6 (`Effort`), or `Hold` when the controller had no command (non-finite
/// state). The one conversion between the two cores; the nodes do the same through
/// `epc_msgs/ArmCommand` (`MODE_EFFORT` / `MODE_HOLD`).
pub fn to_arm_command(command: Option<&ImpedanceCommand>) -> ArmCommand {
    match command {
        Some(c) => ArmCommand::effort(c.effort_nm, c.position_rad),
        None => ArmCommand::hold(),
    }
}

/// The simulated arm under its impedance controller, stepped in lock step on the simulated
/// clock (see the crate docs).
pub struct ArmLoop {
    sim: Simulation,
    controller: ImpedanceController,
    last_command: ArmCommand,
    hold_commands: u64,
}

impl ArmLoop {
    /// Build the simulation from `sim_config` and the controller from the simulation's robot
    /// model with `gains`.
    pub fn new(sim_config: SimConfig, gains: ImpedanceGains) -> Result<Self> {
        let sim = Simulation::new(sim_config)?;
        let controller = ImpedanceController::new(sim.model(), gains)?;
        Ok(Self::from_parts(sim, controller))
    }

    /// The default model and the paper's gains.
    pub fn with_defaults() -> Result<Self> {
        Self::new(SimConfig::default(), ImpedanceGains::default())
    }

    /// Compose an existing simulation and controller (the controller keeps its JEP, if any).
    pub fn from_parts(sim: Simulation, controller: ImpedanceController) -> Self {
        Self { sim, controller, last_command: ArmCommand::hold(), hold_commands: 0 }
    }

    /// Set the JEP of all joints (the controller validates: non-finite values or stiffness
    /// scales outside [0, 2] are rejected and the previous JEP stays; positions outside the
    /// joint limits are clamped and reported).
    pub fn set_jep(&mut self, jep: JointEquilibrium) -> Result<JepReport> {
        Ok(self.controller.set_jep(jep)?)
    }

    /// Set the JEP positions J0..J6 (rad) with unit stiffness scale; as [`Self::set_jep`].
    pub fn set_jep_position(&mut self, position_rad: [f64; 7]) -> Result<JepReport> {
        self.set_jep(JointEquilibrium { position_rad, stiffness_scale: [1.0; 5] })
    }

    /// Set the JEP from named joints, as the `arm/jep` topic does (a subset keeps the other
    /// joints; with no JEP yet they take the current measured position, as in the node).
    pub fn set_jep_named(
        &mut self,
        names: &[String],
        positions_rad: &[f64],
        stiffness_scale: &[f64],
    ) -> Result<JepReport> {
        let q_now = self.sim.state().position_rad;
        Ok(self.controller.set_jep_named(names, positions_rad, stiffness_scale, &q_now)?)
    }

    /// The current JEP (`None` before the first JEP and the first step).
    pub fn jep(&self) -> Option<&JointEquilibrium> {
        self.controller.jep()
    }

    /// One lock step: the controller answers the measured state of the last step, the
    /// simulation advances one `dt_s` under that command; returns the new measured state.
    pub fn step(&mut self) -> ArmState {
        let state = self.sim.state();
        let command = self.controller.command(&state.position_rad, &state.velocity_rad_per_s);
        if command.is_none() {
            self.hold_commands += 1;
        }
        self.last_command = to_arm_command(command.as_ref());
        self.sim.step(&self.last_command)
    }

    /// Number of steps that `duration_s` of simulated time takes (rounded to the nearest step).
    pub fn steps_for(&self, duration_s: f64) -> Result<u64> {
        if !(duration_s.is_finite() && duration_s >= 0.0) {
            return Err(CompositionError::BadDuration { duration_s });
        }
        Ok((duration_s / self.sim.config().dt_s).round() as u64)
    }

    /// Run for `duration_s` of simulated time; returns the number of steps taken.
    pub fn run_for(&mut self, duration_s: f64) -> Result<u64> {
        self.run_for_with(duration_s, |_| {})
    }

    /// Run for `duration_s` of simulated time, calling `after_step` after every step (to record
    /// a trajectory); returns the number of steps taken.
    pub fn run_for_with(&mut self, duration_s: f64, mut after_step: impl FnMut(&Self)) -> Result<u64> {
        let n = self.steps_for(duration_s)?;
        for _ in 0..n {
            self.step();
            after_step(self);
        }
        Ok(n)
    }

    /// The measured state of the last step (what the controller answers next).
    pub fn state(&self) -> ArmState {
        self.sim.state()
    }

    /// The true state of the simulation (tests and tools, never the controller).
    pub fn ground_truth(&self) -> GroundTruth {
        self.sim.ground_truth()
    }

    /// Simulated time since the simulation's reset (s).
    pub fn time_s(&self) -> f64 {
        self.sim.time_s()
    }

    /// The command applied in the last step.
    pub fn last_command(&self) -> &ArmCommand {
        &self.last_command
    }

    /// Steps answered with `Hold` because the controller had no command (non-finite state).
    pub fn hold_commands(&self) -> u64 {
        self.hold_commands
    }

    /// The simulation (limits, model, configuration).
    pub fn sim(&self) -> &Simulation {
        &self.sim
    }

    /// The simulation, to apply external wrenches, move the torso or reset it (the
    /// controller keeps its JEP across a reset, as the node does).
    pub fn sim_mut(&mut self) -> &mut Simulation {
        &mut self.sim
    }

    /// The impedance controller (gains, JEP, arm chain).
    pub fn controller(&self) -> &ImpedanceController {
        &self.controller
    }

    /// The impedance controller, to change gains at run time as the node's parameters do.
    pub fn controller_mut(&mut self) -> &mut ImpedanceController {
        &mut self.controller
    }
}
