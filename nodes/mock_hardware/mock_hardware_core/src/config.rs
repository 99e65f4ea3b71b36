//! Configuration of the simulation core: one struct, defaults = the documented model (see the
//! crate header for where each number comes from), `validate()` naming the bad field.

use serde::Deserialize;

use crate::error::{Result, SimError};
use crate::omni_base::OmniBaseParams;

pub use robot_model::{ARM_DOF, TORQUE_DOF};

/// Parameters of one series elastic actuator (motor -> torsional spring -> joint), all on the
/// joint side of the gearbox (reflected through the gear ratio).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SeaParams {
    /// Torsional spring stiffness between motor output and joint (Nm/rad).
    pub spring_stiffness_nm_per_rad: f64,
    /// Motor rotor inertia reflected through the gearbox, rotor inertia x ratio^2 (kg m^2).
    pub motor_inertia_kg_m2: f64,
    /// Viscous damping of motor + gearbox, joint side (Nm s/rad).
    pub motor_damping_nms_per_rad: f64,
    /// Closed-loop torque-tracking bandwidth of the inner loop with the joint held (Hz). The
    /// inner-loop gains are derived from it (crate docs). Unused by J5, J6 (position servo).
    pub torque_bandwidth_hz: f64,
    /// Motor torque saturation, joint side (Nm). Commanded efforts are clamped separately, to
    /// the URDF joint effort limits.
    pub motor_torque_limit_nm: f64,
}

impl SeaParams {
    /// Natural frequency of the motor on its spring with the joint held and no control (Hz).
    pub fn passive_natural_frequency_hz(&self) -> f64 {
        (self.spring_stiffness_nm_per_rad / self.motor_inertia_kg_m2).sqrt() / (2.0 * std::f64::consts::PI)
    }
}

/// How the base (the multibody root) moves.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum BaseMode {
    /// Fixed to the world at `base_pose_world` (the fixed-base trials).
    #[default]
    Fixed,
    /// The omnidirectional base: the free root body of the multibody on its four Mecanum wheel
    /// contacts, driven by `cmd_vel` ([`crate::omni_base`]).
    Omni,
}

/// Configuration of [`crate::Simulation`]. `Default` is the documented model.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SimConfig {
    /// Physics step (s). Default 0.001 (1 kHz, the arm impedance rate).
    pub dt_s: f64,
    /// URDF file to load; `None` (default) with `urdf_text` `None` = the repository's
    /// `urdf/epc_robot.urdf` (embedded at build time).
    pub urdf_path: Option<String>,
    /// URDF text to load instead of a file (at most one of `urdf_path`, `urdf_text`).
    pub urdf_text: Option<String>,
    /// How the base moves. Default `fixed`.
    pub base_mode: BaseMode,
    /// Base pose in the world: x (m), y (m), yaw (rad). Default (0, 0, 0).
    pub base_pose_world: [f64; 3],
    /// The omni base's drive, contacts, slip and odometry (used with `base_mode: omni`).
    pub base: OmniBaseParams,
    /// SEA parameters of J0..J6 (crate docs for the numbers and their sources).
    pub sea: [SeaParams; ARM_DOF],
    /// Damping ratio of the inner torque loop (J0..J4), joint held. Default 1/sqrt(2), so the
    /// -3 dB bandwidth equals `torque_bandwidth_hz`.
    pub torque_loop_damping_ratio: f64,
    /// Closed-loop bandwidth of the motor position servo (J5, J6 always; every joint in
    /// `Hold`) (Hz). Default 30.
    pub position_servo_bandwidth_hz: f64,
    /// Damping ratio of that servo. Default 1.0.
    pub position_servo_damping_ratio: f64,
    /// Viscous damping at each joint's output (bearings; rapier's multibody joint damping, set
    /// explicitly instead of rapier's hidden 0.1) (Nm s/rad). Default 0.1 each.
    pub joint_damping_nms_per_rad: [f64; ARM_DOF],
    /// Extra joint-side inertia added to each joint's diagonal (rapier "armature") (kg m^2).
    /// Default 0: the implicit SEA springs keep the light wrist links stable without it.
    pub joint_armature_kg_m2: [f64; ARM_DOF],
    /// Torso lift speed limit (m/s). Default 0.08 (the URDF's velocity limit).
    pub torso_speed_limit_m_per_s: f64,
    /// Torso lift acceleration limit of the set-point profile (m/s^2). Default 0.5.
    pub torso_accel_limit_m_per_s2: f64,
    /// Stiffness of the torso lift servo: an implicit joint spring pulling the torso to its
    /// speed-limited set-point profile (N/m). Default 1e7 (14 um sag under the ~14 kg it lifts).
    pub torso_servo_stiffness_n_per_m: f64,
    /// Damping of that servo (implicit joint damping, N s/m). Default 2.5e4 (about critical for
    /// the ~15 kg carriage); its lag is fed forward (set point + c/k * profile velocity).
    pub torso_servo_damping_ns_per_m: f64,
    /// Rapier solver iterations without a mechanism (only joint limits use the solver: the robot
    /// never touches itself). Default 1 (see the benchmark in the crate docs).
    pub solver_iterations: usize,
    /// Rapier solver substeps while a mechanism is loaded (the hook-handle contacts). Default 1
    /// (each substep recomputes the multibodies' mass matrices; see `contact_pgs_iterations`).
    pub contact_solver_iterations: usize,
    /// Gauss-Seidel iterations within each of those substeps while a mechanism is loaded
    /// (rapier's `num_internal_pgs_iterations`; the multibodies' mass matrices are computed once
    /// per substep, so iterations here are cheaper than substeps). Default 4.
    pub contact_pgs_iterations: usize,
    /// Create colliders from the URDF collision shapes (robot group; they never touch each
    /// other). Default true.
    pub robot_colliders: bool,
    /// Friction coefficient of the hook's colliders (rubber coating). rapier averages it with
    /// the other collider's (mechanisms 0.5): 0.9 -> 0.7 hook on handle. Default 0.9.
    pub hook_friction: f64,
    /// Wrist F/T sensor (ATI Mini40 class) force noise, 1 sigma per axis, per 1 kHz sample (N).
    /// Default 0.06 (estimate; Mini40 resolution ~0.01 N, the noise floor of a real install is
    /// several times that).
    pub ft_force_noise_std_n: f64,
    /// F/T torque noise, 1 sigma per axis, per sample (Nm). Default 0.002.
    pub ft_torque_noise_std_nm: f64,
    /// F/T sensor bias (offset), drawn once per reset from N(0, sigma) per force axis (N). The
    /// tare removes it with the hook's weight. Default 1.0.
    pub ft_force_bias_std_n: f64,
    /// F/T torque bias sigma per axis (Nm). Default 0.03.
    pub ft_torque_bias_std_nm: f64,
    /// F/T force bias drift (temperature, strain-gauge creep): after each reset the force bias
    /// walks randomly, N(0, (rate)^2 t) per axis after t seconds, so the tare taken at the start
    /// is off by that much later (N/sqrt(s)). Default 0 (a fault to inject; a warm Mini40 drifts
    /// well under 0.1 N/sqrt(s)). Drawn from its own generator: a value of 0 leaves every other
    /// draw as it was.
    pub ft_force_bias_drift_n_per_sqrt_s: f64,
    /// Joint encoder noise, standard deviation (rad). Default 1e-4 (~ a 14-bit encoder's
    /// quantisation, 2 pi / 2^14 / sqrt(12)).
    pub position_noise_std_rad: f64,
    /// Joint velocity noise, standard deviation (rad/s). Default 2e-3.
    pub velocity_noise_std_rad_per_s: f64,
    /// Spring-deflection torque sensing noise, standard deviation (Nm). Default 0.03.
    pub effort_noise_std_nm: f64,
    /// Torso position sensing noise, standard deviation (m). Default 0.
    pub torso_noise_std_m: f64,
    /// Seed of the sensor-noise generator (ChaCha8). Default 1.
    pub seed: u64,
    /// Arm configuration at construction (rad, MEKA angles). Default: elbow bent, arm forward.
    pub initial_position_rad: [f64; ARM_DOF],
    /// Torso lift at construction (m above its lower limit). Default 0.4.
    pub initial_torso_position_m: f64,
}

/// The default SEA parameters of J0..J6 (crate docs: sources and estimates).
pub const DEFAULT_SEA: [SeaParams; ARM_DOF] = [
    sea(400.0, 0.1987, 0.5, 25.0, 72.5),
    sea(400.0, 0.138, 0.5, 25.0, 60.4),
    sea(200.0, 0.135, 0.3, 25.0, 33.7),
    sea(200.0, 0.135, 0.3, 25.0, 33.7),
    sea(40.0, 0.035, 0.05, 25.0, 8.5),
    sea(40.0, 0.0124, 0.03, 25.0, 5.06),
    sea(40.0, 0.0124, 0.03, 25.0, 5.06),
];

const fn sea(k: f64, j: f64, b: f64, f: f64, limit: f64) -> SeaParams {
    SeaParams {
        spring_stiffness_nm_per_rad: k,
        motor_inertia_kg_m2: j,
        motor_damping_nms_per_rad: b,
        torque_bandwidth_hz: f,
        motor_torque_limit_nm: limit,
    }
}

impl Default for SimConfig {
    fn default() -> Self {
        Self {
            dt_s: 0.001,
            urdf_path: None,
            urdf_text: None,
            base_mode: BaseMode::Fixed,
            base_pose_world: [0.0; 3],
            base: OmniBaseParams::default(),
            sea: DEFAULT_SEA,
            torque_loop_damping_ratio: std::f64::consts::FRAC_1_SQRT_2,
            position_servo_bandwidth_hz: 30.0,
            position_servo_damping_ratio: 1.0,
            joint_damping_nms_per_rad: [0.1; ARM_DOF],
            joint_armature_kg_m2: [0.0; ARM_DOF],
            torso_speed_limit_m_per_s: 0.08,
            torso_accel_limit_m_per_s2: 0.5,
            torso_servo_stiffness_n_per_m: 1e7,
            torso_servo_damping_ns_per_m: 2.5e4,
            solver_iterations: 1,
            contact_solver_iterations: 1,
            contact_pgs_iterations: 4,
            robot_colliders: true,
            hook_friction: 0.9,
            ft_force_noise_std_n: 0.06,
            ft_torque_noise_std_nm: 0.002,
            ft_force_bias_std_n: 1.0,
            ft_torque_bias_std_nm: 0.03,
            ft_force_bias_drift_n_per_sqrt_s: 0.0,
            position_noise_std_rad: 1e-4,
            velocity_noise_std_rad_per_s: 2e-3,
            effort_noise_std_nm: 0.03,
            torso_noise_std_m: 0.0,
            seed: 1,
            initial_position_rad: [0.35, 0.15, 0.0, 1.3, 0.0, 0.0, 0.0],
            initial_torso_position_m: 0.4,
        }
    }
}

fn bad(field: impl Into<String>, reason: impl Into<String>) -> SimError {
    SimError::InvalidConfig { field: field.into(), reason: reason.into() }
}

fn positive(field: &str, v: f64) -> Result<()> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(bad(field, format!("{v} must be finite and > 0")))
    }
}

fn non_negative(field: &str, v: f64) -> Result<()> {
    if v.is_finite() && v >= 0.0 {
        Ok(())
    } else {
        Err(bad(field, format!("{v} must be finite and >= 0")))
    }
}

impl SimConfig {
    /// Check every field; the error names the first bad one.
    pub fn validate(&self) -> Result<()> {
        positive("dt_s", self.dt_s)?;
        if self.dt_s > 0.01 {
            return Err(bad("dt_s", format!("{} s is too coarse for the SEA springs (max 0.01)", self.dt_s)));
        }
        if self.urdf_path.is_some() && self.urdf_text.is_some() {
            return Err(bad("urdf_text", "give at most one of urdf_path and urdf_text"));
        }
        finite_all("base_pose_world", &self.base_pose_world)?;
        self.base.validate()?;
        // A discrete 1 kHz loop is well behaved while omega * dt stays small.
        let max_bw_hz = 0.5 / (2.0 * std::f64::consts::PI * self.dt_s);
        for (i, p) in self.sea.iter().enumerate() {
            p.validate(i, max_bw_hz, self.dt_s)?;
        }
        self.validate_servos(max_bw_hz)?;
        for (field, v) in [
            ("solver_iterations", self.solver_iterations),
            ("contact_solver_iterations", self.contact_solver_iterations),
            ("contact_pgs_iterations", self.contact_pgs_iterations),
        ] {
            if v == 0 || v > 100 {
                return Err(bad(field, format!("{v} must be in 1..=100")));
            }
        }
        let noise = [
            ("position_noise_std_rad", self.position_noise_std_rad),
            ("velocity_noise_std_rad_per_s", self.velocity_noise_std_rad_per_s),
            ("effort_noise_std_nm", self.effort_noise_std_nm),
            ("torso_noise_std_m", self.torso_noise_std_m),
            ("hook_friction", self.hook_friction),
            ("ft_force_noise_std_n", self.ft_force_noise_std_n),
            ("ft_torque_noise_std_nm", self.ft_torque_noise_std_nm),
            ("ft_force_bias_std_n", self.ft_force_bias_std_n),
            ("ft_torque_bias_std_nm", self.ft_torque_bias_std_nm),
            ("ft_force_bias_drift_n_per_sqrt_s", self.ft_force_bias_drift_n_per_sqrt_s),
        ];
        noise.into_iter().try_for_each(|(field, v)| non_negative(field, v))?;
        finite_all("initial_position_rad", &self.initial_position_rad)?;
        if !self.initial_torso_position_m.is_finite() {
            return Err(bad("initial_torso_position_m", "must be finite"));
        }
        Ok(())
    }

    /// The servo and joint settings: loop ratios, the position servo's bandwidth, joint damping
    /// and armature, the torso profile and servo.
    fn validate_servos(&self, max_bw_hz: f64) -> Result<()> {
        positive("torque_loop_damping_ratio", self.torque_loop_damping_ratio)?;
        positive("position_servo_bandwidth_hz", self.position_servo_bandwidth_hz)?;
        if self.position_servo_bandwidth_hz > max_bw_hz {
            let why = format!(
                "{} Hz is too high for dt = {} s (max {max_bw_hz:.1} Hz)",
                self.position_servo_bandwidth_hz, self.dt_s
            );
            return Err(bad("position_servo_bandwidth_hz", why));
        }
        positive("position_servo_damping_ratio", self.position_servo_damping_ratio)?;
        for i in 0..ARM_DOF {
            non_negative(&format!("joint_damping_nms_per_rad[{i}]"), self.joint_damping_nms_per_rad[i])?;
            non_negative(&format!("joint_armature_kg_m2[{i}]"), self.joint_armature_kg_m2[i])?;
        }
        positive("torso_speed_limit_m_per_s", self.torso_speed_limit_m_per_s)?;
        positive("torso_accel_limit_m_per_s2", self.torso_accel_limit_m_per_s2)?;
        positive("torso_servo_stiffness_n_per_m", self.torso_servo_stiffness_n_per_m)?;
        non_negative("torso_servo_damping_ns_per_m", self.torso_servo_damping_ns_per_m)
    }
}

impl SeaParams {
    /// Checks the actuator of joint `i` (J0..J4 have a torque loop whose bandwidth must lie
    /// between the passive motor-spring frequency and what the step `dt_s` can resolve,
    /// `max_bw_hz`).
    fn validate(&self, i: usize, max_bw_hz: f64, dt_s: f64) -> Result<()> {
        let f = |name: &str| format!("sea[{i}].{name}");
        positive(&f("spring_stiffness_nm_per_rad"), self.spring_stiffness_nm_per_rad)?;
        positive(&f("motor_inertia_kg_m2"), self.motor_inertia_kg_m2)?;
        non_negative(&f("motor_damping_nms_per_rad"), self.motor_damping_nms_per_rad)?;
        positive(&f("motor_torque_limit_nm"), self.motor_torque_limit_nm)?;
        if i >= TORQUE_DOF {
            return non_negative(&f("torque_bandwidth_hz"), self.torque_bandwidth_hz);
        }
        positive(&f("torque_bandwidth_hz"), self.torque_bandwidth_hz)?;
        let passive = self.passive_natural_frequency_hz();
        let bw = self.torque_bandwidth_hz;
        if bw < passive {
            let why =
                format!("{bw} Hz is below the passive motor-spring frequency {passive:.2} Hz (negative loop gain)");
            return Err(bad(f("torque_bandwidth_hz"), why));
        }
        if bw > max_bw_hz {
            return Err(bad(
                f("torque_bandwidth_hz"),
                format!("{bw} Hz is too high for dt = {dt_s} s (max {max_bw_hz:.1} Hz)"),
            ));
        }
        Ok(())
    }
}

/// Every element finite, else the error naming `field[i]`.
fn finite_all(field: &str, values: &[f64]) -> Result<()> {
    match values.iter().position(|v| !v.is_finite()) {
        Some(i) => Err(bad(format!("{field}[{i}]"), format!("{} must be finite", values[i]))),
        None => Ok(()),
    }
}
