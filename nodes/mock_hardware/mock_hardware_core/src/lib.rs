//! `mock_hardware_core`: the simulation core of the EPC robot (no ROS, no DDS): the compliant arm of A.
//! Jain and C. C. Kemp, "Pulling Open Doors and Drawers: Coordinating an Omni-directional Base
//! and a Compliant Arm with Equilibrium Point Control", ICRA 2010, sec. IV ("series elastic
//! actuators in every joint"; J0-J4 torque-controlled under the 1 kHz joint impedance law,
//! J5-J6 held stiff by position control), on its torso lift on the base.
//!
//! # Physics
//! rapier3d-f64 0.36, `dt_s` = 1 ms set explicitly, gravity (0, 0, -9.81) m/s^2. One
//! reduced-coordinate multibody built from `urdf/epc_robot.urdf` through
//! [`robot_model::RobotModel`] ([`world`]): `base_link` is the root body (fixed with [`BaseMode::Fixed`]; with [`BaseMode::Omni`] the free root on four Mecanum wheel
//! contacts, [`omni_base`]),
//! `torso_lift_joint` prismatic, `arm_j0..arm_j6` revolute with the URDF limits as rapier joint
//! limits. Fixed joints (F/T sensor, hook, cameras), the wheels and the laser tilt are frozen
//! at zero and merged into their parent body (URDF inertials summed, full inertia tensors).
//! Colliders come from the URDF collision boxes/cylinders/spheres/capsules with zero density, in
//! [`ROBOT_COLLISION_GROUP`] filtering only [`ENVIRONMENT_COLLISION_GROUP`]: the robot never
//! collides with itself (self-contacts are disabled on the multibody too) but touches the
//! mechanisms ([`mechanism`]: doors and drawers from `urdf/mechanisms/*.urdf`, each its own
//! multibody with hinge or slide friction, damping, an optional closing spring and its limits).
//! Friction coefficients: hook 0.9 (rubber coating), rest of the robot 0.3, mechanisms 0.5;
//! rapier averages the pair (hook on handle 0.7).
//!
//! # Wrist F/T sensor
//! The force and torque the environment exerts on the hook: every contact impulse on the
//! `hook_link` colliders of the step (normal + friction, rapier's per-point impulses / dt),
//! summed about the `ft_sensor_link` origin, in the sensor frame, plus the hook's weight
//! (0.12 kg at its centre of mass), plus a bias drawn at each reset (1 N, 0.03 Nm per axis),
//! plus noise per 1 kHz sample (0.06 N, 0.002 Nm). [`Simulation::tare_ft`] zeroes the reading in
//! the current load, as a real sensor's driver does with the tool hanging free; reset tares once,
//! so the hook's weight is removed for the start orientation and reappears only as the hook
//! tilts. The static check in `tests/hook_contact.rs` pulls 20 N against a stuck drawer and reads
//! 20 N back.
//!
//! - Joint damping (rapier's hidden multibody damping, default 0.1 Nms/rad per DoF, is set
//!   explicitly for every DoF): `joint_damping_nms_per_rad` = 0.1 Nms/rad at each arm joint
//!   (output bearings; it also damps the wrist ringing on its 40 Nm/rad springs to zeta ~ 0.2),
//!   `torso_servo_damping_ns_per_m` on the torso DoF.
//! - Armature: none (`joint_armature_kg_m2` = 0). The SEA springs are rapier's *implicit* joint
//!   springs (stiffness `k_s`, rest angle = motor angle, backward Euler), so the light wrist
//!   links (~1e-4..1e-3 kg m^2 on 40 Nm/rad, up to ~45 Hz) are stable without added inertia.
//! - Torso lift: a speed-limited set-point profile (<= `torso_speed_limit_m_per_s` = 0.08 m/s,
//!   the URDF velocity limit; <= 0.5 m/s^2) followed by a stiff implicit joint spring (1e7 N/m,
//!   2.5e4 Ns/m, velocity lag fed forward): holds the arm with ~15 um sag. (A kinematic DoF
//!   would be the obvious choice, but rapier 0.36 panics in the joint-limit constraints of a
//!   multibody that has one: LU dimension mismatch.)
//! - Solver iterations: 1 substep without a mechanism (only joint limits use the solver); with
//!   one, 1 substep of 4 Gauss-Seidel iterations (`contact_solver_iterations`,
//!   `contact_pgs_iterations`, the hook-handle contacts; docs/simulation.md for the measurement). Measured with `sim_bench`
//!   (2-core Xeon VM, no mechanism, a noisy shared machine): 1 iteration 26-56 us/step, 2 ~46-94
//!   us, 4 ~82-160 us.
//!
//! # Series elastic actuators ([`sea`])
//! Each joint: motor (reflected inertia `J_m`, viscous damping `b_m`) -> torsional spring `k_s`
//! -> joint; `tau_s = k_s (theta_m - q)` acts on the joint (a joint-space generalised force:
//! equal and opposite on parent and child about the axis) and is the measured joint torque
//! (+ seeded noise). J0..J4: inner torque loop `tau_m = tau_d + K (tau_d - tau_s) - D
//! (theta_m' - q')` with `K = w^2 J_m / k_s - 1`, `D = 2 zeta w J_m - b_m`, `w = 2 pi f_bw`,
//! `zeta = 1/sqrt(2)`: with the joint held, tau_s/tau_d is second order with unit DC gain and
//! -3 dB at `f_bw` = 25 Hz (10-90 % rise ~14 ms, checked in the tests); the motor torque
//! saturates at `motor_torque_limit_nm`, commanded efforts are clamped to the URDF effort limits
//! (40, 40, 20, 20, 5 Nm). J5, J6: motor position servo (30 Hz, zeta 1, spring torque fed
//! forward) to `q_cmd - g_j(q)/k_s`, i.e. a stiff position hold with gravity offset (as MEKA's
//! gravity-compensated position mode), compliant only through `k_s`. `Hold`: every motor holds
//! its latched angle with that servo. Motor states are integrated semi-implicitly at 1 ms
//! (stability shown on the linearised map in `tests/sea_integration_stability.rs`).
//!
//! | joint | k_s Nm/rad | J_m kg m^2 | b_m Nms/rad | f_bw Hz | motor limit Nm |
//! |---|---|---|---|---|---|
//! | J0 | 400 | 0.1987 | 0.5 | 25 | 72.5 |
//! | J1 | 400 | 0.138 | 0.5 | 25 | 60.4 |
//! | J2, J3 | 200 | 0.135 | 0.3 | 25 | 33.7 |
//! | J4 | 40 | 0.035 | 0.05 | 25 | 8.5 |
//! | J5, J6 | 40 | 0.0124 | 0.03 | (servo 30) | 5.06 |
//!
//! Sources: Meka Robotics' released configuration of the A2 arm (`m3qa/config_arm_a2r2.py`, the
//! closest published relative of Cody's A1): motors Maxon RE40 (J0, J1; rotor 138 g cm^2, gear
//! 120 and 100, amplifier limit 20 A x 30.2 mNm/A), EC45 flat (J2, J3; 135 g cm^2, gear 100,
//! stall 337 mNm), EC32 flat (J4-J6; 35 g cm^2, gear 100, 59.5 for J5, J6; stall 85 mNm). So
//! `J_m` = rotor inertia x ratio^2 and the motor limit = min(stall, amplifier) torque x ratio
//! are derived from that data (gear efficiency ignored). Not published there and estimated
//! here: the spring stiffness (chosen so the rated torque deflects the spring ~0.1 rad, the
//! usual SEA design point), the 25 Hz torque bandwidth (typical of SEA arms; the brief's 20-40
//! Hz band), motor-side damping. Sensor noise: encoder 1e-4 rad (14-bit VertX-class encoder
//! quantisation), velocity 2e-3 rad/s, torque 0.03 Nm (estimates), all seeded ChaCha8.
//!
//! # Determinism
//! Same config + seed + commands = bit-identical states (tested); `reset` rebuilds the rapier
//! world and re-seeds the noise. No clock is read; time is `step * dt_s`.

// Product code: no bare unwrap() (an error carries its context); tests may unwrap.
#![cfg_attr(not(test), warn(clippy::unwrap_used))]
#![warn(missing_docs)]

mod bodies;
pub mod config;
pub mod error;
pub mod floor_camera;
pub mod ft;
pub mod mechanism;
pub mod omni_base;
pub mod perception;
pub mod scenario;
pub mod sea;
pub mod sim;
pub mod world;

pub use config::{BaseMode, SeaParams, SimConfig, ARM_DOF, DEFAULT_SEA, TORQUE_DOF};
pub use error::{Result, SimError};
pub use ft::FtAverager;
pub use mechanism::{MechanismKind, MechanismSpec, PlacedMechanism};
pub use omni_base::{OmniBase, OmniBaseParams, PlanarPose, PlanarTwist, WheelOdometry};
pub use scenario::{
    hooked_simulation, hooked_start, load_mechanism, standing_back_simulation, HookedStart, TargetPosition,
};
pub use sim::{ArmCommand, ArmCommandMode, ArmState, GroundTruth, MechanismTruth, Simulation, TORSO_LIMIT_MARGIN_M};
pub use world::{ENVIRONMENT_COLLISION_GROUP, ROBOT_COLLISION_GROUP};
