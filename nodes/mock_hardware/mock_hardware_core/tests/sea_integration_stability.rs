//! Stability of the 1 ms SEA integration scheme (motor semi-implicit with the joint held, joint
//! side implicit as rapier's joint spring), proved on the linearised one-joint discrete map A:
//! ||A^(2^20)|| < 0.1 (so its spectral radius is below 1) for every joint's parameters, both controllers, and any link
//! inertia from 1e-5 to 1 kg m^2 (the wrist links are ~1e-4); the torque loop is closed by the
//! paper's joint stiffness with Kd = 1.4 sqrt(Kp I).

use mock_hardware_core::sea::{self, MotorState, TorqueLoopGains};
use mock_hardware_core::{SeaParams, SimConfig, TORQUE_DOF};
use nalgebra::{Matrix4, Vector4};

/// The paper's joint stiffness (sec. IV), the outer loop around the torque loop.
const KP: [f64; TORQUE_DOF] = [20.0, 50.0, 15.0, 25.0, 2.5];

#[derive(Clone, Copy)]
enum Ctrl {
    /// Torque loop under the paper's joint impedance (outer gains kp, kd) commanding tau_d.
    Torque {
        gains: TorqueLoopGains,
        kp: f64,
        kd: f64,
    },
    Servo {
        bandwidth_hz: f64,
        zeta: f64,
    },
}

/// One step of (theta_m, omega_m, q, qd) with zero command, as `Simulation::step` does it.
fn step(p: &SeaParams, c: Ctrl, link_inertia: f64, joint_damping: f64, dt: f64, x: Vector4<f64>) -> Vector4<f64> {
    let mut m = MotorState { theta_rad: x[0], omega_rad_per_s: x[1] };
    let (q, v) = (x[2], x[3]);
    let tau_m = match c {
        Ctrl::Torque { gains, kp, kd } => sea::torque_loop_nm(p, &gains, &m, q, v, -kp * q - kd * v),
        Ctrl::Servo { bandwidth_hz, zeta } => sea::position_servo_nm(p, &m, q, 0.0, bandwidth_hz, zeta),
    };
    sea::integrate_motor(p, &mut m, q, tau_m, dt);
    let k = p.spring_stiffness_nm_per_rad;
    // rapier: backward Euler with the implicit joint spring (rest = new motor angle) and damping.
    let v_new = (link_inertia * v + dt * k * (m.theta_rad - q)) / (link_inertia + dt * joint_damping + dt * dt * k);
    Vector4::new(m.theta_rad, m.omega_rad_per_s, q + dt * v_new, v_new)
}

/// ||A^n|| for n = 2^20 steps (17 min of simulated time), by repeated squaring: it tends to 0
/// iff the spectral radius is below 1 (here it must fall below 0.1: the map decays).
fn norm_after_2_pow_20_steps(a: &Matrix4<f64>) -> f64 {
    let mut m = *a;
    for _ in 0..20 {
        m = m * m;
    }
    m.norm()
}

#[test]
fn sea_step_map_decays_for_link_inertias_1e_5_to_1_kg_m2() {
    let cfg = SimConfig::default();
    let dt = cfg.dt_s;
    let mut worst: f64 = 0.0;
    for (j, p) in cfg.sea.iter().enumerate() {
        let ctrls =
            vec![Ctrl::Servo { bandwidth_hz: cfg.position_servo_bandwidth_hz, zeta: cfg.position_servo_damping_ratio }];
        for e in 0..=50 {
            let inertia = 10f64.powf(-5.0 + 5.0 * e as f64 / 50.0);
            let mut ctrls = ctrls.clone();
            if j < TORQUE_DOF {
                let gains = TorqueLoopGains::new(p, cfg.torque_loop_damping_ratio);
                let kp = KP[j];
                // A joint stiffness without damping through a lagging torque loop is unstable in
                // continuous time too (negative effective damping), so the outer loop is damped.
                ctrls.push(Ctrl::Torque { gains, kp, kd: 1.4 * (kp * inertia).sqrt() });
            }
            for &c in &ctrls {
                for damping in [0.0, cfg.joint_damping_nms_per_rad[j]] {
                    let mut a = Matrix4::zeros();
                    for col in 0..4 {
                        // Small perturbation: the motor stays below saturation (linear map).
                        let eps = 1e-6;
                        let mut x = Vector4::zeros();
                        x[col] = eps;
                        a.set_column(col, &(step(p, c, inertia, damping, dt, x) / eps));
                    }
                    let rho = norm_after_2_pow_20_steps(&a);
                    worst = worst.max(rho);
                    assert!(rho < 0.1, "J{j}: ||A^n|| = {rho} at link inertia {inertia} kg m^2, damping {damping}");
                }
            }
        }
    }
    eprintln!("worst ||A^1048576|| = {worst:.3e}");
}
