//! Inverse kinematics for the hook pose (paper eq. 4: q_eq = IK(x_eq), seeded with the previous
//! solution; sec. VIII: the workspace is the set of hook poses that have an IK solution).
//!
//! Method, TRAC-IK style (P. Beeson and B. Ames, "TRAC-IK: An open-source library for improved
//! solving of generic inverse kinematics", IEEE-RAS Humanoids 2015): a local Jacobian solver run
//! first from the caller's seed and then from uniformly random restarts inside the joint limits
//! until it converges, a restart count is used up, or a time budget expires. TRAC-IK's own local
//! solvers are KDL's Newton-Raphson with random restarts and an SQP; ours is one damped
//! least-squares / Levenberg-Marquardt iteration:
//! - step dq = J^T (J J^T + lambda W^-1)^-1 e, i.e. the minimiser of
//!   1/2 e^T W e + 1/2 lambda |dq|^2 linearised (Wampler 1986, "Manipulator inverse kinematic
//!   solutions based on vector formulations and damped least-squares methods"; Nakamura &
//!   Hanafusa 1986), computed in the 6 x 6 task space so its cost does not grow with N;
//! - damping lambda = mu (E + w_bar) with E = 1/2 e^T W e, after T. Sugihara, "Solvability-
//!   unconcerned inverse kinematics by the Levenberg-Marquardt method", IEEE T-RO 27(5), 2011;
//!   mu adapts (halved on an accepted step, x10 on a rejected one, as in Marquardt 1963);
//! - joint limits by clamping (P. Baerlocher and R. Boulic, "An inverse kinematics
//!   architecture enforcing an arbitrary number of strict priority levels", The Visual Computer
//!   20, 2004, sec. 4.1): a joint at a limit whose step would push it further is taken out of
//!   the Jacobian and the step recomputed, so the other joints (the arm's redundancy) take up
//!   its share instead of the step being cut by projection; every iterate is then clamped into
//!   the limits, so a returned solution is always within limits;
//! - the error e = (p_target - p, log(R_target R^T)) in the chain's root frame; `IkMode::Position`
//!   drops the three rotation rows.
//!
//! Success means |position error| <= `tolerance.position_m` and (in `Pose` mode) |rotation
//! error| <= `tolerance.rotation_rad`; defaults 0.1 mm and 1 mrad (the CEP controller steps 1 cm
//! per cycle, so this is two orders below what it can notice, and costs about one iteration
//! more than 1 mm / 10 mrad). Random restarts use a seeded ChaCha8 generator, so a solve with
//! `max_duration: None` is reproducible bit for bit.

use std::time::{Duration, Instant};

use nalgebra::{Isometry3, Matrix6, Vector3, Vector6};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::chain::SerialChain;
use crate::error::{KinematicsError, Result};

/// What the IK must match.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum IkMode {
    /// Position and orientation of the tip.
    Pose,
    /// Position of the tip only (orientation free).
    Position,
}

/// Convergence tolerances.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct IkTolerance {
    /// Maximum position error (m). Default 1e-4 (0.1 mm).
    pub position_m: f64,
    /// Maximum rotation error, angle of R_target R^T (rad). Default 1e-3.
    pub rotation_rad: f64,
}

impl Default for IkTolerance {
    fn default() -> Self {
        Self { position_m: 1e-4, rotation_rad: 1e-3 }
    }
}

/// How much work one `solve` may do.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct IkBudget {
    /// Random restarts after the seeded attempt (0 = seed only). Default 100.
    pub max_restarts: u32,
    /// Wall-clock budget for the whole solve; `None` = unlimited (deterministic). Default 5 ms.
    pub max_duration: Option<Duration>,
    /// Seed of the restart generator. Default 0x5eed.
    pub rng_seed: u64,
}

impl Default for IkBudget {
    fn default() -> Self {
        Self { max_restarts: 100, max_duration: Some(Duration::from_millis(5)), rng_seed: 0x5eed }
    }
}

impl IkBudget {
    /// Reproducible budget: `max_restarts` restarts, no time limit, fixed seed.
    pub fn deterministic(max_restarts: u32) -> Self {
        Self { max_restarts, max_duration: None, rng_seed: 0x5eed }
    }
}

/// Solver settings (read once at construction).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct IkConfig {
    /// Convergence tolerances.
    pub tolerance: IkTolerance,
    /// Iteration cap of one attempt (seeded or restart). Default 60.
    pub max_iterations_per_attempt: u32,
    /// Weight of rotation errors relative to position errors (m^2/rad^2). Default 0.25
    /// (1 rad of rotation error costs like 0.5 m of position error).
    pub rotation_weight_m2_per_rad2: f64,
    /// Sugihara's bias damping w_bar (m^2). Default 1e-4.
    pub damping_bias_m2: f64,
    /// An attempt is abandoned when an accepted step lowers the cost by less than this
    /// fraction (a local minimum or a joint-limit corner). Default 1e-3.
    pub min_relative_progress: f64,
}

impl Default for IkConfig {
    fn default() -> Self {
        Self {
            tolerance: IkTolerance::default(),
            max_iterations_per_attempt: 60,
            rotation_weight_m2_per_rad2: 0.25,
            damping_bias_m2: 1e-4,
            min_relative_progress: 1e-3,
        }
    }
}

impl IkConfig {
    /// Check that every value is usable; says which one is not.
    pub fn validate(&self) -> Result<()> {
        let positive = [
            ("tolerance.position_m", self.tolerance.position_m),
            ("tolerance.rotation_rad", self.tolerance.rotation_rad),
            ("rotation_weight_m2_per_rad2", self.rotation_weight_m2_per_rad2),
            ("damping_bias_m2", self.damping_bias_m2),
        ];
        for (name, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(KinematicsError::InvalidParameter {
                    name: name.to_string(),
                    value: v.to_string(),
                    reason: "must be finite and > 0".to_string(),
                });
            }
        }
        if self.max_iterations_per_attempt == 0 {
            return Err(KinematicsError::InvalidParameter {
                name: "max_iterations_per_attempt".to_string(),
                value: "0".to_string(),
                reason: "must be >= 1".to_string(),
            });
        }
        if !(self.min_relative_progress.is_finite() && (0.0..1.0).contains(&self.min_relative_progress)) {
            return Err(KinematicsError::InvalidParameter {
                name: "min_relative_progress".to_string(),
                value: self.min_relative_progress.to_string(),
                reason: "must be in [0, 1)".to_string(),
            });
        }
        Ok(())
    }
}

/// A converged IK solution.
#[derive(Debug, Clone, PartialEq)]
pub struct IkSolution {
    /// Joint values, chain order (rad / m), within limits.
    pub q: Vec<f64>,
    /// Final position error (m).
    pub position_error_m: f64,
    /// Final rotation error (rad; 0 in `Position` mode).
    pub rotation_error_rad: f64,
    /// Iterations over all attempts.
    pub iterations: u32,
    /// Random restarts used (0 = converged from the seed).
    pub restarts: u32,
}

/// Why IK failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum IkError {
    /// The seed does not have one value per chain joint.
    #[error("IK seed has {got} values, the chain has {expected} joints")]
    WrongSeedLength {
        /// Chain joints.
        expected: usize,
        /// Seed values.
        got: usize,
    },
    /// The target or seed contains NaN or infinity.
    #[error("IK target or seed is not finite")]
    NonFinite,
    /// No attempt converged within the budget.
    #[error("IK did not converge after {restarts} restarts / {iterations} iterations (best error {best_position_error_m} m, {best_rotation_error_rad} rad)")]
    NotConverged {
        /// Restarts used.
        restarts: u32,
        /// Iterations over all attempts.
        iterations: u32,
        /// Position error of the best iterate (m).
        best_position_error_m: f64,
        /// Rotation error of the best iterate (rad).
        best_rotation_error_rad: f64,
        /// The best iterate (within limits), useful as a fallback.
        best_q: Vec<f64>,
    },
}

/// Inverse kinematics of one serial chain (see the module docs).
#[derive(Debug, Clone)]
pub struct IkSolver {
    chain: SerialChain,
    config: IkConfig,
    sample_low: Vec<f64>,
    sample_high: Vec<f64>,
}

struct Attempt {
    converged: bool,
    iterations: u32,
    cost: f64,
    position_error_m: f64,
    rotation_error_rad: f64,
}

impl IkSolver {
    /// Solver for `chain` with `config` (validated).
    pub fn new(chain: SerialChain, config: IkConfig) -> Result<Self> {
        config.validate()?;
        let (sample_low, sample_high) = chain
            .joints()
            .iter()
            .map(|j| {
                if j.lower.is_finite() && j.upper.is_finite() {
                    (j.lower, j.upper)
                } else {
                    (-std::f64::consts::PI, std::f64::consts::PI)
                }
            })
            .unzip();
        Ok(Self { chain, config, sample_low, sample_high })
    }

    /// The chain this solver works on.
    pub fn chain(&self) -> &SerialChain {
        &self.chain
    }

    /// The configuration.
    pub fn config(&self) -> &IkConfig {
        &self.config
    }

    /// Solve for `target` = `root_from_tip` (the chain's root frame), starting from `seed`.
    pub fn solve(
        &self,
        target: &Isometry3<f64>,
        seed: &[f64],
        mode: IkMode,
        budget: IkBudget,
    ) -> std::result::Result<IkSolution, IkError> {
        let n = self.chain.dof();
        if seed.len() != n {
            return Err(IkError::WrongSeedLength { expected: n, got: seed.len() });
        }
        let target_finite = target.translation.vector.iter().all(|v| v.is_finite())
            && target.rotation.coords.iter().all(|v| v.is_finite());
        if !target_finite || seed.iter().any(|v| !v.is_finite()) {
            return Err(IkError::NonFinite);
        }
        let start = budget.max_duration.map(|_| Instant::now());
        let mut rng: Option<ChaCha8Rng> = None;
        let mut q = seed.to_vec();
        let mut scratch = Scratch::new(n);
        let mut best: Option<(f64, f64, f64, Vec<f64>)> = None;
        let mut iterations = 0;
        let mut restarts = 0;
        loop {
            let a = self.attempt(&mut q, target, mode, &mut scratch);
            iterations += a.iterations;
            if a.converged {
                return Ok(IkSolution {
                    q,
                    position_error_m: a.position_error_m,
                    rotation_error_rad: a.rotation_error_rad,
                    iterations,
                    restarts,
                });
            }
            if best.as_ref().is_none_or(|b| a.cost < b.0) {
                best = Some((a.cost, a.position_error_m, a.rotation_error_rad, q.clone()));
            }
            let timed_out = match (start, budget.max_duration) {
                (Some(s), Some(d)) => s.elapsed() >= d,
                _ => false,
            };
            if restarts >= budget.max_restarts || timed_out {
                let (_, p, r, best_q) = best.unwrap_or((f64::INFINITY, f64::INFINITY, f64::INFINITY, q));
                return Err(IkError::NotConverged {
                    restarts,
                    iterations,
                    best_position_error_m: p,
                    best_rotation_error_rad: r,
                    best_q,
                });
            }
            restarts += 1;
            let rng = rng.get_or_insert_with(|| ChaCha8Rng::seed_from_u64(budget.rng_seed));
            for ((v, lo), hi) in q.iter_mut().zip(&self.sample_low).zip(&self.sample_high) {
                *v = rng.random_range(*lo..=*hi);
            }
        }
    }

    /// Error vector (position m, rotation vector rad) of `root_from_tip` against `target`.
    fn error(target: &Isometry3<f64>, tip: &Isometry3<f64>, mode: IkMode) -> (Vector6<f64>, f64, f64) {
        let dp: Vector3<f64> = target.translation.vector - tip.translation.vector;
        let dr = match mode {
            IkMode::Pose => (target.rotation * tip.rotation.inverse()).scaled_axis(),
            IkMode::Position => Vector3::zeros(),
        };
        (Vector6::new(dp.x, dp.y, dp.z, dr.x, dr.y, dr.z), dp.norm(), dr.norm())
    }

    fn cost(&self, e: &Vector6<f64>) -> f64 {
        let w = self.config.rotation_weight_m2_per_rad2;
        0.5 * (e[0] * e[0] + e[1] * e[1] + e[2] * e[2] + w * (e[3] * e[3] + e[4] * e[4] + e[5] * e[5]))
    }

    /// The task-space solution y of (J_f J_f^T + lambda W^-1) y = e, where J_f holds the columns
    /// of the joints not in `s.locked` (the joint step is dq_j = c_j . y for a free joint j).
    /// A free joint at (within 1e-9 rad of) a limit whose step points past it is locked and the
    /// step recomputed, at most once per joint (module docs: clamping). `None` when the system
    /// is singular.
    fn clamped_step(
        &self,
        q: &[f64],
        e: &Vector6<f64>,
        lambda: f64,
        inv_w_rot: f64,
        mode: IkMode,
        s: &mut Scratch,
    ) -> Option<Vector6<f64>> {
        const AT_LIMIT_RAD: f64 = 1e-9;
        loop {
            // A = J_f J_f^T + lambda W^-1 (rotation block replaced by identity in Position mode).
            let mut a = Matrix6::zeros();
            for (c, _) in s.cols.iter().zip(&s.locked).filter(|(_, l)| !**l) {
                a += c * c.transpose();
            }
            if mode == IkMode::Position {
                for i in 0..6 {
                    for j in 0..6 {
                        if i >= 3 || j >= 3 {
                            a[(i, j)] = if i == j { 1.0 } else { 0.0 };
                        }
                    }
                }
            }
            for i in 0..3 {
                a[(i, i)] += lambda;
                if mode == IkMode::Pose {
                    a[(i + 3, i + 3)] += lambda * inv_w_rot;
                }
            }
            let y = a.cholesky()?.solve(e);
            let mut newly_locked = false;
            for (((joint, &v), c), locked) in self.chain.joints().iter().zip(q).zip(&s.cols).zip(s.locked.iter_mut()) {
                if *locked {
                    continue;
                }
                let dq = c.dot(&y);
                if (dq > 0.0 && v >= joint.upper - AT_LIMIT_RAD) || (dq < 0.0 && v <= joint.lower + AT_LIMIT_RAD) {
                    *locked = true;
                    newly_locked = true;
                }
            }
            if !newly_locked {
                return Some(y);
            }
        }
    }

    fn converged(&self, p_err: f64, r_err: f64, mode: IkMode) -> bool {
        p_err <= self.config.tolerance.position_m
            && (mode == IkMode::Position || r_err <= self.config.tolerance.rotation_rad)
    }

    /// One damped least-squares run from `q` (modified in place, always within limits).
    fn attempt(&self, q: &mut [f64], target: &Isometry3<f64>, mode: IkMode, s: &mut Scratch) -> Attempt {
        let cfg = &self.config;
        self.chain.clamp_to_limits(q);
        let tip = self.chain.fk_and_jacobian_into(q, &mut s.cols);
        let (mut e, mut p_err, mut r_err) = Self::error(target, &tip, mode);
        let mut cost = self.cost(&e);
        let inv_w_rot = 1.0 / cfg.rotation_weight_m2_per_rad2;
        let mut mu = 1.0;
        let mut iterations = 0;
        while iterations < cfg.max_iterations_per_attempt {
            if self.converged(p_err, r_err, mode) {
                return Attempt {
                    converged: true,
                    iterations,
                    cost,
                    position_error_m: p_err,
                    rotation_error_rad: r_err,
                };
            }
            iterations += 1;
            let lambda = mu * (cost + cfg.damping_bias_m2);
            s.locked.iter_mut().for_each(|l| *l = false);
            let Some(y) = self.clamped_step(q, &e, lambda, inv_w_rot, mode, s) else { break };
            for (((t, v), c), &locked) in s.trial.iter_mut().zip(q.iter()).zip(&s.cols).zip(&s.locked) {
                *t = if locked { *v } else { v + c.dot(&y) };
            }
            self.chain.clamp_to_limits(&mut s.trial);
            let tip_t = self.chain.fk_and_jacobian_into(&s.trial, &mut s.trial_cols);
            let (e_t, p_t, r_t) = Self::error(target, &tip_t, mode);
            let cost_t = self.cost(&e_t);
            if cost_t < cost {
                let progress = (cost - cost_t) / cost;
                q.copy_from_slice(&s.trial);
                std::mem::swap(&mut s.cols, &mut s.trial_cols);
                e = e_t;
                p_err = p_t;
                r_err = r_t;
                cost = cost_t;
                mu = (mu * 0.5).max(1e-3);
                if progress < cfg.min_relative_progress && !self.converged(p_err, r_err, mode) {
                    break;
                }
            } else {
                mu *= 10.0;
                if mu > 1e4 {
                    break;
                }
            }
        }
        let converged = self.converged(p_err, r_err, mode);
        Attempt { converged, iterations, cost, position_error_m: p_err, rotation_error_rad: r_err }
    }
}

struct Scratch {
    cols: Vec<Vector6<f64>>,
    trial_cols: Vec<Vector6<f64>>,
    trial: Vec<f64>,
    /// Joints taken out of this iteration's step (at a limit, pushed past it).
    locked: Vec<bool>,
}

impl Scratch {
    fn new(n: usize) -> Self {
        Self {
            cols: vec![Vector6::zeros(); n],
            trial_cols: vec![Vector6::zeros(); n],
            trial: vec![0.0; n],
            locked: vec![false; n],
        }
    }
}
