//! Plain input and output types of the controller (math types only; the node converts messages
//! to and from them in one place).

use nalgebra::{Isometry3, Point3, Vector3};
use robot_model::HookOrientation;
pub use robot_model::{MechanismEstimate, MechanismKind, Wrench, ARM_DOF};

/// What to open (the pulling part of epc_msgs/action/OpenMechanism's goal).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PullGoal {
    /// How the hook holds the handle.
    pub hook: HookOrientation,
    /// Stop when a rotary mechanism has opened this far (rad); 0 = no angle goal.
    pub goal_angle_rad: f64,
    /// Stop when a prismatic mechanism has opened this far (m); 0 = no distance goal.
    pub goal_distance_m: f64,
}

impl PullGoal {
    /// The goal opening for a mechanism of `kind`: `goal_angle_rad` (rad) or `goal_distance_m`
    /// (m); 0 = none.
    pub fn opening_goal(&self, kind: MechanismKind) -> f64 {
        match kind {
            MechanismKind::Rotary => self.goal_angle_rad,
            MechanismKind::Prismatic => self.goal_distance_m,
        }
    }
}

/// Everything one tick reads (no clock reads inside the controller: time is `time_s`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Inputs {
    /// Time of this tick (s, ROS clock: sim time under `use_sim_time`).
    pub time_s: f64,
    /// Measured arm joint angles J0..J6 (rad, MEKA angles; `/joint_states`).
    pub q_arm: [f64; ARM_DOF],
    /// Measured torso lift (m; `torso_lift_joint`).
    pub torso_m: f64,
    /// Base pose o: `base_link` in `odom` (`odom` topic).
    pub odom_from_base: Isometry3<f64>,
    /// Wrench on the hook in `ft_sensor_link`: the newest `ft/wrench` sample.
    pub wrench_ft: Wrench,
    /// The mean of the `ft/wrench` samples of the last `CepConfig::wrench_window_s` (the tick),
    /// `ft_sensor_link`; the slip stop judges it (`wrench_ft` where the caller keeps no window).
    pub wrench_mean_ft: Wrench,
    /// Latest mechanism estimate, if any (`mechanism/kinematics`, in odom).
    pub estimate: Option<MechanismEstimate>,
}

impl Inputs {
    /// Name of the first non-finite field (the estimate is not checked: a bad estimate is
    /// ignored, not a sensor fault).
    pub fn first_non_finite(&self) -> Option<&'static str> {
        if !self.time_s.is_finite() {
            return Some("time_s");
        }
        if self.q_arm.iter().any(|v| !v.is_finite()) {
            return Some("q_arm");
        }
        if !self.torso_m.is_finite() {
            return Some("torso_m");
        }
        let o = &self.odom_from_base;
        if o.translation.vector.iter().chain(o.rotation.coords.iter()).any(|v| !v.is_finite()) {
            return Some("odom_from_base");
        }
        if !self.wrench_ft.is_finite() {
            return Some("wrench_ft");
        }
        if !self.wrench_mean_ft.is_finite() {
            return Some("wrench_mean_ft");
        }
        None
    }
}

/// What the CEP does this tick (CartesianEquilibriumPoint.msg MODE_*).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CepMode {
    /// Not moving (stopped, cancelled, or holding on bad input).
    Hold,
    /// No usable estimate: straight towards the robot.
    StraightPull,
    /// Eq. (2) along the estimated task frame.
    Pull,
    /// Eq. (13): near the workspace boundary m is frozen (only h acts) while the base moves;
    /// also the CEP held in w while only another IK branch reaches it, waiting for the base to
    /// bring it back within reach (`branch_wait_tick_limit`).
    Boundary,
}

impl CepMode {
    /// CartesianEquilibriumPoint.msg MODE_* value.
    pub fn as_u8(self) -> u8 {
        match self {
            CepMode::Hold => 0,
            CepMode::StraightPull => 1,
            CepMode::Pull => 2,
            CepMode::Boundary => 3,
        }
    }
}

/// Why a pull ended (OpenMechanism.action STOP_*; only the ones this controller raises, plus
/// the ones a caller needs to report).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum StopReason {
    /// The goal opening was reached.
    GoalReached,
    /// |F| > F_th, eqs. (7)(8).
    ForceThreshold,
    /// |F| < 1 N for more than 1 s.
    HookSlipped,
    /// No JEP for the CEP for `ik_fail_limit` ticks: the CEP left the arm's workspace.
    LeftWorkspace,
    /// [`crate::CepController::cancel`].
    Canceled,
    /// No acceptable JEP for `branch_wait_tick_limit` ticks while the CEP was reachable only on
    /// another IK branch (a joint would move by more than `max_jep_step_rad`).
    IkFailed,
    /// Non-finite inputs for longer than `sensor_timeout_s` (the node also raises it for a
    /// missing stream).
    SensorTimeout,
    /// The goal was malformed (raised by callers when `start` refuses the goal).
    InvalidGoal,
    /// A node or hardware fault (raised by callers).
    Fault,
}

impl StopReason {
    /// OpenMechanism.action result STOP_* value.
    pub fn as_u8(self) -> u8 {
        match self {
            StopReason::GoalReached => 0,
            StopReason::ForceThreshold => 1,
            StopReason::HookSlipped => 2,
            StopReason::LeftWorkspace => 3,
            StopReason::Canceled => 4,
            StopReason::IkFailed => 7,
            StopReason::SensorTimeout => 8,
            StopReason::InvalidGoal => 9,
            StopReason::Fault => 10,
        }
    }
}

/// A stop: reason, explanation, and when (s, `time_s` of the stopping tick).
#[derive(Debug, Clone, PartialEq)]
pub struct Stop {
    /// Why.
    pub reason: StopReason,
    /// Human-readable detail with the values involved.
    pub message: String,
    /// Time of the tick that stopped (s).
    pub time_s: f64,
}

/// Result of one tick. After a stop, every further tick holds and repeats the same `stop`.
#[derive(Debug, Clone, PartialEq)]
pub struct TickOutput {
    /// Tick time (s; the last finite `time_s` if this one was not).
    pub time_s: f64,
    /// What the CEP did.
    pub mode: CepMode,
    /// CEP pose in w (position x_eq^w, orientation = desired hook orientation).
    pub cep_w: Isometry3<f64>,
    /// CEP pose in odom.
    pub cep_odom: Isometry3<f64>,
    /// Joint equilibrium point J0..J6 (rad), to publish on `arm/jep`.
    pub jep: [f64; ARM_DOF],
    /// Wrench force on the hook in w (N).
    pub force_w_n: Vector3<f64>,
    /// |F| (N).
    pub force_magnitude_n: f64,
    /// F_th of eq. (7) (N).
    pub force_threshold_n: f64,
    /// F . v_rad (N; 0 without a radial direction).
    pub force_radial_n: f64,
    /// F . v_tan (N; negative while pulling against the mechanism).
    pub force_tangential_n: f64,
    /// Task frame used (w).
    pub v_tan_w: Vector3<f64>,
    /// Radial direction used (w; zero when none).
    pub v_rad_w: Vector3<f64>,
    /// Hook rotation about z_w from its start orientation (rad).
    pub hook_yaw_rad: f64,
    /// Measured hook tip in w (m).
    pub hook_tip_w: Point3<f64>,
    /// Measured hook tip in odom (m).
    pub hook_tip_odom: Point3<f64>,
    /// Kind of the estimate in use (`None` before a usable one).
    pub kind: Option<MechanismKind>,
    /// Opening of the estimate in use (rad or m per `kind`; 0 when Unknown).
    pub opening: f64,
    /// The estimate in use (odom), if any.
    pub estimate: Option<MechanismEstimate>,
    /// Consecutive ticks without an IK solution.
    pub ik_failures: u32,
    /// Consecutive ticks with non-finite input.
    pub non_finite_ticks: u32,
    /// Set when the pull has ended (and on every tick after).
    pub stop: Option<Stop>,
    /// Coordination with the base (eq. 13), when the pull has a workspace boundary.
    pub boundary: Option<BoundaryReport>,
}

pub use base_controller_core::repulsion::ClosePoint;

/// Where the pull stands against the arm's planar workspace boundary (torso frame l), eq. (9)
/// and (13).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BoundaryReport {
    /// x_close: the one of the CEP and the hook tip nearer the boundary.
    pub close: ClosePoint,
    /// Its (x, y) in the torso frame l at the slice height (m).
    pub x_close_l_m: [f64; 2],
    /// Its signed distance to the boundary (m; negative = outside).
    pub distance_m: f64,
    /// Inward direction of the boundary nearby (l, unit): the eq. (10) resultant's.
    pub inward_l: [f64; 2],
    /// This tick froze m (eq. 13).
    pub frozen: bool,
    /// Consecutive frozen ticks.
    pub frozen_ticks: u32,
}
