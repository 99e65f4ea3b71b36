//! [`MoveTo`]: drive `base_link` to a goal pose (x, y, yaw) in `odom` on the visual-odometry
//! pose, for the approach before a pull (paper sec. III; the released `reposition_robot`
//! drives "until the handle sits at the mean of the workspace slice, within 3 cm, 3 cm,
//! 4 deg"). Each tick, with e = goal - pose:
//!
//! - translation: along e expressed in `base_link` (the omnidirectional base strafes; it does
//!   not turn to face its path), speed = min(k_p |e|, v_max, sqrt(2 a_max |e|)), raised to
//!   `min_speed_m_per_s` while outside tolerance so the proportional law does not crawl;
//! - yaw: w = min(k_yaw |e_yaw|, w_max, sqrt(2 alpha_max |e_yaw|)) towards the goal yaw, raised
//!   to `min_yaw_rate_rad_per_s` while outside tolerance;
//! - acceleration: the change from the previous command is at most a_max dt (translation, as a
//!   vector) and alpha_max dt (yaw), dt = time since the previous tick (the first tick after a
//!   start or a pause uses `max_tick_gap_s`'s fallback: from rest over one nominal 0.1 s).
//!   The previous command is taken in the current `base_link` (the rotation between two ticks,
//!   at most w_max x 0.1 s = 2 deg, is neglected).
//!
//! Success: |error| along each axis of the goal frame <= `tolerance_xy_m` and |yaw error| <=
//! `tolerance_yaw_rad` (3 cm / 4 deg, the released values); the command is then zero and the
//! base stops where it is, so the final error is within tolerance, not zero. Failure: no pose
//! and no success within `timeout_s`, or no progress (the distance measure shrinking by
//! `progress_min_m`) within `progress_window_s`.

use nalgebra::{Isometry2, Vector2};

use crate::config::MoveToConfig;
use crate::error::BaseControllerError;
use crate::types::{wrap_angle_rad, PlanarTwist};

/// Nominal tick period (s): the acceleration step of a first tick, from rest.
const NOMINAL_TICK_S: f64 = 0.1;

/// Where the base is relative to its goal.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MoveToProgress {
    /// Position error along the goal pose's x axis (m; goal minus current).
    pub error_goal_x_m: f64,
    /// Position error along the goal pose's y axis (m).
    pub error_goal_y_m: f64,
    /// Yaw error, goal minus current, wrapped to +-pi (rad).
    pub yaw_error_rad: f64,
    /// Euclidean position error (m).
    pub distance_m: f64,
    /// Time since the goal started (s).
    pub elapsed_s: f64,
}

/// Why a move-to goal failed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum MoveToFailure {
    /// Not within tolerance after `timeout_s`.
    Timeout,
    /// No progress within `progress_window_s`.
    Stalled,
}

impl MoveToFailure {
    /// Name for logs and results.
    pub fn as_str(&self) -> &'static str {
        match self {
            MoveToFailure::Timeout => "timeout",
            MoveToFailure::Stalled => "stalled",
        }
    }
}

/// The state of a move-to goal after a tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum MoveToState {
    /// Still driving (`None`: no usable pose this tick; the base is stopped).
    Running(Option<MoveToProgress>),
    /// Within tolerance: the base is stopped.
    Succeeded(MoveToProgress),
    /// Given up: the base is stopped.
    Failed {
        /// Why.
        reason: MoveToFailure,
        /// The last known progress, if any pose was ever seen.
        progress: Option<MoveToProgress>,
    },
}

impl MoveToState {
    /// True for `Succeeded` and `Failed`.
    pub fn is_terminal(&self) -> bool {
        !matches!(self, MoveToState::Running(_))
    }
}

/// A move-to goal in progress (module docs). Time is an argument; no clock reads.
#[derive(Debug, Clone, PartialEq)]
pub struct MoveTo {
    cfg: MoveToConfig,
    goal_odom_from_base: Isometry2<f64>,
    start_s: f64,
    /// Previous tick time and command (`None` after a start or a pause).
    previous: Option<(f64, PlanarTwist)>,
    /// Best progress measure so far and when it was reached.
    best: Option<(f64, f64)>,
    last_progress: Option<MoveToProgress>,
}

impl MoveTo {
    /// A goal: `base_link` at `goal_odom_from_base` (planar pose in `odom`), started at `now_s`.
    pub fn new(
        cfg: MoveToConfig,
        goal_odom_from_base: Isometry2<f64>,
        now_s: f64,
    ) -> Result<Self, BaseControllerError> {
        cfg.validate()?;
        let g = &goal_odom_from_base;
        if !(g.translation.x.is_finite() && g.translation.y.is_finite() && g.rotation.angle().is_finite()) {
            return Err(BaseControllerError::NonFinite { what: "move_to goal pose".into() });
        }
        if !now_s.is_finite() {
            return Err(BaseControllerError::NonFinite { what: "move_to start time".into() });
        }
        Ok(Self { cfg, goal_odom_from_base, start_s: now_s, previous: None, best: None, last_progress: None })
    }

    /// The goal pose of `base_link` in `odom`.
    pub fn goal(&self) -> &Isometry2<f64> {
        &self.goal_odom_from_base
    }

    /// The errors of `odom_from_base` relative to the goal.
    pub fn progress(&self, odom_from_base: &Isometry2<f64>, now_s: f64) -> MoveToProgress {
        let e_odom = self.goal_odom_from_base.translation.vector - odom_from_base.translation.vector;
        let e_goal = self.goal_odom_from_base.rotation.inverse() * e_odom;
        MoveToProgress {
            error_goal_x_m: e_goal.x,
            error_goal_y_m: e_goal.y,
            yaw_error_rad: wrap_angle_rad(self.goal_odom_from_base.rotation.angle() - odom_from_base.rotation.angle()),
            distance_m: e_odom.norm(),
            elapsed_s: now_s - self.start_s,
        }
    }

    /// One tick at `now_s` with the current pose (`None` when there is no usable pose: the base
    /// is stopped and the acceleration ramp restarts from rest). Returns the twist in
    /// `base_link` and the goal's state.
    pub fn tick(&mut self, now_s: f64, odom_from_base: Option<&Isometry2<f64>>) -> (PlanarTwist, MoveToState) {
        let Some(pose) = odom_from_base else {
            self.previous = None;
            if now_s - self.start_s > self.cfg.timeout_s {
                return self.fail(MoveToFailure::Timeout);
            }
            return (PlanarTwist::ZERO, MoveToState::Running(None));
        };
        let p = self.progress(pose, now_s);
        self.last_progress = Some(p);
        if p.error_goal_x_m.abs() <= self.cfg.tolerance_xy_m
            && p.error_goal_y_m.abs() <= self.cfg.tolerance_xy_m
            && p.yaw_error_rad.abs() <= self.cfg.tolerance_yaw_rad
        {
            self.previous = None;
            return (PlanarTwist::ZERO, MoveToState::Succeeded(p));
        }
        if p.elapsed_s > self.cfg.timeout_s {
            return self.fail(MoveToFailure::Timeout);
        }
        if self.stalled(&p, now_s) {
            return self.fail(MoveToFailure::Stalled);
        }
        let desired = self.desired_twist(pose, &p);
        let twist = self.accel_limited(desired, now_s);
        self.previous = Some((now_s, twist));
        (twist, MoveToState::Running(Some(p)))
    }

    fn fail(&mut self, reason: MoveToFailure) -> (PlanarTwist, MoveToState) {
        self.previous = None;
        (PlanarTwist::ZERO, MoveToState::Failed { reason, progress: self.last_progress })
    }

    /// Updates the best progress measure; true when it has not improved by `progress_min_m`
    /// for `progress_window_s`.
    fn stalled(&mut self, p: &MoveToProgress, now_s: f64) -> bool {
        let measure = p.distance_m + self.cfg.yaw_weight_m_per_rad * p.yaw_error_rad.abs();
        match self.best {
            Some((best, _)) if measure > best - self.cfg.progress_min_m => {}
            _ => self.best = Some((measure, now_s)),
        }
        self.best.is_some_and(|(_, since)| now_s - since > self.cfg.progress_window_s)
    }

    /// The command before the acceleration limit (module docs).
    fn desired_twist(&self, pose: &Isometry2<f64>, p: &MoveToProgress) -> PlanarTwist {
        let c = &self.cfg;
        let e_odom = self.goal_odom_from_base.translation.vector - pose.translation.vector;
        let e_base = pose.rotation.inverse() * e_odom;
        let xy_done = p.error_goal_x_m.abs() <= c.tolerance_xy_m && p.error_goal_y_m.abs() <= c.tolerance_xy_m;
        let d = e_base.norm();
        let v = if d > 1e-9 {
            let floor = if xy_done { 0.0 } else { c.min_speed_m_per_s };
            let speed = (c.position_gain_per_s * d)
                .max(floor)
                .min(c.max_speed_m_per_s)
                .min((2.0 * c.max_accel_m_per_s2 * d).sqrt());
            e_base * (speed / d)
        } else {
            Vector2::zeros()
        };
        let yaw_done = p.yaw_error_rad.abs() <= c.tolerance_yaw_rad;
        let ey = p.yaw_error_rad.abs();
        let floor = if yaw_done { 0.0 } else { c.min_yaw_rate_rad_per_s };
        let rate = (c.yaw_gain_per_s * ey)
            .max(floor)
            .min(c.max_yaw_rate_rad_per_s)
            .min((2.0 * c.max_yaw_accel_rad_per_s2 * ey).sqrt());
        PlanarTwist { vx_m_per_s: v.x, vy_m_per_s: v.y, wz_rad_per_s: rate.copysign(p.yaw_error_rad) }
    }

    /// Limits the change from the previous command to a_max dt and alpha_max dt.
    fn accel_limited(&self, desired: PlanarTwist, now_s: f64) -> PlanarTwist {
        let c = &self.cfg;
        let (prev, dt) = match self.previous {
            Some((t, prev)) if now_s - t > 0.0 && now_s - t <= c.max_tick_gap_s => (prev, now_s - t),
            Some((t, prev)) if now_s - t == 0.0 => (prev, 0.0),
            _ => (PlanarTwist::ZERO, NOMINAL_TICK_S),
        };
        let dv = Vector2::new(desired.vx_m_per_s - prev.vx_m_per_s, desired.vy_m_per_s - prev.vy_m_per_s);
        let dv_max = c.max_accel_m_per_s2 * dt;
        let dv = if dv.norm() > dv_max { dv * (dv_max / dv.norm()) } else { dv };
        let dw_max = c.max_yaw_accel_rad_per_s2 * dt;
        let dw = (desired.wz_rad_per_s - prev.wz_rad_per_s).clamp(-dw_max, dw_max);
        PlanarTwist {
            vx_m_per_s: prev.vx_m_per_s + dv.x,
            vy_m_per_s: prev.vy_m_per_s + dv.y,
            wz_rad_per_s: prev.wz_rad_per_s + dw,
        }
    }
}
