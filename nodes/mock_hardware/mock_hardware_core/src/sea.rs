//! Series elastic actuator model (paper sec. IV: "series elastic actuators in every joint";
//! J0-J4 torque-controlled, J5-J6 stiff position control).
//!
//! One actuator: motor (reflected inertia `J_m`, viscous damping `b_m`) -> torsional spring
//! `k_s` -> joint. The spring torque `tau_s = k_s (theta_m - q)` drives the joint (applied in
//! the rapier multibody as an implicit joint spring with rest angle `theta_m`, see
//! [`crate::Simulation`]) and is what the torque sensor measures.
//!
//! Motor dynamics, joint side: `J_m theta_m'' = tau_m - b_m theta_m' - tau_s`.
//!
//! Controllers (digital, 1 kHz, zero-order hold: `tau_m` is computed from the state at the
//! start of the step, then saturated at `motor_torque_limit_nm`):
//! - torque loop (J0..J4): `tau_m = tau_d + K (tau_d - tau_s) - D (theta_m' - q')`, with
//!   `K = w^2 J_m / k_s - 1` and `D = 2 zeta w J_m - b_m` (>= 0), `w = 2 pi f_bw`. With the
//!   joint held this gives `tau_s / tau_d = w^2 / (s^2 + 2 zeta w s + w^2)`: unit DC gain
//!   (no steady-state error), -3 dB at `f_bw` for `zeta = 1/sqrt(2)`, 10-90 % rise time about
//!   `0.34 / f_bw`.
//! - position servo (J5, J6, and every joint in Hold): `tau_m = tau_s + J_m (w_p^2 (theta_t -
//!   theta_m) - 2 zeta_p w_p theta_m')`: spring torque fed forward, so the motor angle follows
//!   `theta_t` as a critically damped second-order system of bandwidth `w_p` regardless of the
//!   load; the joint then sits on the spring (compliance only from `k_s`).
//!
//! Integration: semi-implicit (backward) Euler in the motor's own spring and damping, with the
//! joint angle held over the step: `w+ (J_m + dt b_m + dt^2 k_s) = J_m w + dt (tau_m - k_s
//! (theta_m - q))`, `theta_m+ = theta_m + dt w+`. The joint side is integrated implicitly by
//! rapier. The tests check the spectral radius of the resulting discrete map, coupled with a
//! joint inertia from 1e-5 to 1 kg m^2, stays below 1.

use crate::config::SeaParams;

/// Motor state, joint side.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct MotorState {
    /// Motor output angle (rad).
    pub theta_rad: f64,
    /// Motor output velocity (rad/s).
    pub omega_rad_per_s: f64,
}

/// Gains of the inner torque loop, derived from [`SeaParams`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TorqueLoopGains {
    /// Proportional gain on the torque error (dimensionless).
    pub kp: f64,
    /// Damping on the spring deflection rate (Nm s/rad).
    pub kd_nms_per_rad: f64,
}

impl TorqueLoopGains {
    /// Gains for closed-loop bandwidth `p.torque_bandwidth_hz` and damping ratio `zeta`.
    pub fn new(p: &SeaParams, zeta: f64) -> Self {
        let w = 2.0 * std::f64::consts::PI * p.torque_bandwidth_hz;
        Self {
            kp: w * w * p.motor_inertia_kg_m2 / p.spring_stiffness_nm_per_rad - 1.0,
            kd_nms_per_rad: (2.0 * zeta * w * p.motor_inertia_kg_m2 - p.motor_damping_nms_per_rad).max(0.0),
        }
    }
}

/// Spring torque `k_s (theta_m - q)` (Nm).
#[inline]
pub fn spring_torque_nm(p: &SeaParams, m: &MotorState, q_rad: f64) -> f64 {
    p.spring_stiffness_nm_per_rad * (m.theta_rad - q_rad)
}

/// Torque loop: motor torque (saturated) that makes the spring torque follow `tau_d_nm`.
#[inline]
pub fn torque_loop_nm(
    p: &SeaParams,
    g: &TorqueLoopGains,
    m: &MotorState,
    q_rad: f64,
    qd_rad_per_s: f64,
    tau_d_nm: f64,
) -> f64 {
    let tau_s = spring_torque_nm(p, m, q_rad);
    let tau = tau_d_nm + g.kp * (tau_d_nm - tau_s) - g.kd_nms_per_rad * (m.omega_rad_per_s - qd_rad_per_s);
    tau.clamp(-p.motor_torque_limit_nm, p.motor_torque_limit_nm)
}

/// Position servo: motor torque (saturated) that brings the motor angle to `theta_target_rad`
/// with bandwidth `bandwidth_hz` and damping ratio `zeta`, spring torque fed forward.
#[inline]
pub fn position_servo_nm(
    p: &SeaParams,
    m: &MotorState,
    q_rad: f64,
    theta_target_rad: f64,
    bandwidth_hz: f64,
    zeta: f64,
) -> f64 {
    let w = 2.0 * std::f64::consts::PI * bandwidth_hz;
    let tau_s = spring_torque_nm(p, m, q_rad);
    let tau =
        tau_s + p.motor_inertia_kg_m2 * (w * w * (theta_target_rad - m.theta_rad) - 2.0 * zeta * w * m.omega_rad_per_s);
    tau.clamp(-p.motor_torque_limit_nm, p.motor_torque_limit_nm)
}

/// Advance the motor by `dt_s` under motor torque `tau_m_nm`, joint angle `q_rad` held
/// (semi-implicit in the motor's spring and damping; see the module docs).
#[inline]
pub fn integrate_motor(p: &SeaParams, m: &mut MotorState, q_rad: f64, tau_m_nm: f64, dt_s: f64) {
    let j = p.motor_inertia_kg_m2;
    let k = p.spring_stiffness_nm_per_rad;
    let b = p.motor_damping_nms_per_rad;
    let w = (j * m.omega_rad_per_s + dt_s * (tau_m_nm - k * (m.theta_rad - q_rad))) / (j + dt_s * b + dt_s * dt_s * k);
    m.omega_rad_per_s = w;
    m.theta_rad += dt_s * w;
}
