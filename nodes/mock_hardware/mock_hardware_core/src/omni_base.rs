//! The omnidirectional base (paper sec. III and VI: "an omni-directional base with four Mecanum
//! wheels"; its wheel odometry is poor because the wheels slip, which is why the robot has visual
//! odometry): a drive controller, the four wheel-floor contacts, the slip process and the wheel
//! encoders. rapier integrates the base as the free root of the robot's multibody; this module
//! computes the forces the floor puts on it, so the arm's reaction forces, the wheels' traction
//! and the weight transfer all meet in one rigid-body dynamics.
//!
//! # Frames and signs
//! `base_link`: origin on the floor at the base centre, x forward, y left, z up (REP-103).
//! `cmd_vel` is a planar twist (vx, vy, wz) in `base_link`. Wheels (URDF `wheel_*_joint`): front
//! left (+lx, +ly), front right (+lx, -ly), rear left (-lx, +ly), rear right (-lx, -ly), radius R.
//!
//! # Mecanum kinematics
//! A mecanum wheel drives its floor contact only along its roller axis d_i (45 deg to the wheel's
//! axle); across it the roller spins freely. With d = (1, -1)/sqrt 2 for front left and rear right
//! and (1, 1)/sqrt 2 for front right and rear left (the "X" arrangement seen from above), the
//! rim speed w_i R equals sqrt 2 times the contact velocity along d_i:
//!   w_FL R = vx - vy - (lx + ly) wz      w_FR R = vx + vy + (lx + ly) wz
//!   w_RL R = vx + vy - (lx + ly) wz      w_RR R = vx - vy + (lx + ly) wz
//! and the wheel odometry inverts it (least squares over the four wheels):
//!   vx = R/4 (w_FL + w_FR + w_RL + w_RR), vy = R/4 (-w_FL + w_FR + w_RL - w_RR),
//!   wz = R / (4 (lx + ly)) (-w_FL + w_FR - w_RL + w_RR).
//!
//! # Drive controller
//! The commanded twist is clamped to the speed limits, ramped at the acceleration limits, turned
//! into wheel speeds by the inverse kinematics, and the wheel motors track them (stiff velocity
//! servos: the wheel spins at its set point whatever the floor does). No command for
//! `cmd_timeout_s` (Clearpath's mecanum_drive_controller default for its omni bases, 0.25 s) and the
//! set point ramps to zero at `brake_decel_m_per_s2`.
//!
//! # Wheel-floor contact (per wheel, at the contact point below the wheel centre)
//! - Normal load: a stiff tyre spring-damper on the penetration below the floor plane z = 0,
//!   N_i = max(0, k_n delta - c_n delta_dot). The four loads carry the robot's weight and shift
//!   with the arm's pull (weight transfer), and they bound the traction.
//! - Traction along d_i: an elasto-plastic tread (a brush model): the tread deflection z_i
//!   integrates the difference between the velocity the wheel imposes, (1 - s_i) w_i R / sqrt 2,
//!   and the contact point's velocity along d_i; F_i = k_t z_i + c_t (that difference), limited by
//!   Coulomb friction |F_i| <= mu N_i. Below the limit a held wheel does not creep (a pull
//!   deflects the tread by millimetres); above it the contact slides and the base moves under a
//!   pull, or a wheel spins without moving the base.
//! - Across d_i: the free roller's rolling resistance, a regularised Coulomb force
//!   |F| <= mu_r N_i opposing the contact point's velocity.
//!
//! # Slip process (seeded, ChaCha8, its own stream)
//! s_i = s_base,i + burst: each wheel loses a fraction s_base,i (drawn once per reset, within
//! +-50 % of `slip_fraction`) of its rim motion (rollers deforming, effective radius below the
//! nominal), and bursts start as a Poisson process (`slip_burst_rate_hz`) that lose a further
//! fraction (uniform within +-50 % of `slip_burst_fraction`) for an exponentially distributed
//! time (mean `slip_burst_duration_s`): dust, a tile joint, a roller's edge. The encoders count
//! the rim motion, so the wheel odometry overestimates the distance and drifts in heading where
//! one wheel slips more than the others.
//!
//! # Wheel encoders and odometry
//! Each wheel's angle is quantised to `encoder_counts_per_rev` counts; the odometry integrates
//! the forward kinematics of the count increments (midpoint heading), starting at the base's pose
//! at reset; its twist is the increments low-passed over 20 ms. Its covariance grows with the distance travelled (`wheel_odom_drift_per_m`).

use nalgebra::{Vector2, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Deserialize;

use crate::error::{Result, SimError};

/// Time constant of the wheel odometry's twist low-pass (s).
pub const ODOM_TWIST_TIME_CONSTANT_S: f64 = 0.02;

/// Number of wheels.
pub const WHEELS: usize = 4;
/// Wheel order of every per-wheel array: front left, front right, rear left, rear right.
pub const WHEEL_JOINTS: [&str; WHEELS] = ["wheel_fl_joint", "wheel_fr_joint", "wheel_rl_joint", "wheel_rr_joint"];

/// Parameters of the base (defaults: crate docs and the module header for sources).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OmniBaseParams {
    /// Translational speed limit, each of |vx|, |vy| (m/s). Default 0.5 (an indoor mobile
    /// manipulator's base near people; the released code pulls at about 0.1 m/s).
    pub max_linear_speed_m_per_s: f64,
    /// Yaw rate limit (rad/s). Default 1.0.
    pub max_angular_speed_rad_per_s: f64,
    /// Translational acceleration limit of the drive set point (m/s^2). Default 0.5.
    pub max_linear_accel_m_per_s2: f64,
    /// Yaw acceleration limit of the drive set point (rad/s^2). Default 1.5.
    pub max_angular_accel_rad_per_s2: f64,
    /// Deceleration when braking after a command timeout (m/s^2; the yaw rate brakes at the
    /// same ratio to its own acceleration limit). Default 1.0.
    pub brake_decel_m_per_s2: f64,
    /// With no `cmd_vel` for this long the base brakes to a stop (s). Default 0.25 (Clearpath's
    /// `mecanum_drive_controller` configuration for its omni bases).
    pub cmd_timeout_s: f64,
    /// Wheel-floor friction coefficient (polyurethane rollers on a sealed floor). Default 0.5.
    pub floor_friction: f64,
    /// Rolling resistance of a free roller across its wheel's drive direction (fraction of the
    /// normal load). Default 0.03.
    pub roller_resistance: f64,
    /// Tread stiffness along the drive direction, per wheel (N/m). Default 5e4: 80 N of pull
    /// deflects the four treads by ~1 mm.
    pub tread_stiffness_n_per_m: f64,
    /// Tread damping along the drive direction, per wheel (N s/m). Default 1500.
    pub tread_damping_ns_per_m: f64,
    /// Velocity that saturates the rolling resistance's regularised Coulomb law (m/s). Default 0.005.
    pub roller_slip_velocity_m_per_s: f64,
    /// Vertical tyre stiffness, per wheel (N/m). Default 2e5 (~1 mm static sag).
    pub tyre_stiffness_n_per_m: f64,
    /// Vertical tyre damping, per wheel (N s/m). Default 3000.
    pub tyre_damping_ns_per_m: f64,
    /// Mean fraction of each wheel's rim motion lost to slip (0..1). Default 0.02.
    pub slip_fraction: f64,
    /// Rate of slip bursts per wheel (1/s). Default 0.2.
    pub slip_burst_rate_hz: f64,
    /// Mean duration of a slip burst (s). Default 0.3.
    pub slip_burst_duration_s: f64,
    /// Mean fraction of the rim motion a burst loses (0..1). Default 0.25.
    pub slip_burst_fraction: f64,
    /// Wheel encoder resolution (counts per wheel revolution). Default 4096.
    pub encoder_counts_per_rev: f64,
    /// Standard deviation of the wheel odometry's position error per metre travelled, for its
    /// covariance (m/m). Default 0.05 (what the slip process gives, measured in the tests).
    pub wheel_odom_drift_per_m: f64,
}

impl Default for OmniBaseParams {
    fn default() -> Self {
        Self {
            max_linear_speed_m_per_s: 0.5,
            max_angular_speed_rad_per_s: 1.0,
            max_linear_accel_m_per_s2: 0.5,
            max_angular_accel_rad_per_s2: 1.5,
            brake_decel_m_per_s2: 1.0,
            cmd_timeout_s: 0.25,
            floor_friction: 0.5,
            roller_resistance: 0.03,
            tread_stiffness_n_per_m: 5e4,
            tread_damping_ns_per_m: 1500.0,
            roller_slip_velocity_m_per_s: 0.005,
            tyre_stiffness_n_per_m: 2e5,
            tyre_damping_ns_per_m: 3000.0,
            slip_fraction: 0.02,
            slip_burst_rate_hz: 0.2,
            slip_burst_duration_s: 0.3,
            slip_burst_fraction: 0.25,
            encoder_counts_per_rev: 4096.0,
            wheel_odom_drift_per_m: 0.05,
        }
    }
}

fn bad(field: &str, reason: String) -> SimError {
    SimError::InvalidConfig { field: format!("base.{field}"), reason }
}

impl OmniBaseParams {
    /// Check every field; the error names the first bad one.
    pub fn validate(&self) -> Result<()> {
        let positive = [
            ("max_linear_speed_m_per_s", self.max_linear_speed_m_per_s),
            ("max_angular_speed_rad_per_s", self.max_angular_speed_rad_per_s),
            ("max_linear_accel_m_per_s2", self.max_linear_accel_m_per_s2),
            ("max_angular_accel_rad_per_s2", self.max_angular_accel_rad_per_s2),
            ("brake_decel_m_per_s2", self.brake_decel_m_per_s2),
            ("cmd_timeout_s", self.cmd_timeout_s),
            ("floor_friction", self.floor_friction),
            ("tread_stiffness_n_per_m", self.tread_stiffness_n_per_m),
            ("roller_slip_velocity_m_per_s", self.roller_slip_velocity_m_per_s),
            ("tyre_stiffness_n_per_m", self.tyre_stiffness_n_per_m),
            ("slip_burst_duration_s", self.slip_burst_duration_s),
            ("encoder_counts_per_rev", self.encoder_counts_per_rev),
        ];
        for (field, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(bad(field, format!("{v} must be finite and > 0")));
            }
        }
        let non_negative = [
            ("roller_resistance", self.roller_resistance),
            ("tread_damping_ns_per_m", self.tread_damping_ns_per_m),
            ("tyre_damping_ns_per_m", self.tyre_damping_ns_per_m),
            ("slip_burst_rate_hz", self.slip_burst_rate_hz),
            ("wheel_odom_drift_per_m", self.wheel_odom_drift_per_m),
        ];
        for (field, v) in non_negative {
            if !(v.is_finite() && v >= 0.0) {
                return Err(bad(field, format!("{v} must be finite and >= 0")));
            }
        }
        for (field, v) in [("slip_fraction", self.slip_fraction), ("slip_burst_fraction", self.slip_burst_fraction)] {
            // +-50 % spread must stay below 1: a wheel never loses all of its motion on average.
            if !(v.is_finite() && (0.0..0.6).contains(&v)) {
                return Err(bad(field, format!("{v} must be in [0, 0.6)")));
            }
        }
        Ok(())
    }
}

/// The wheels' geometry (from the URDF).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WheelGeometry {
    /// Wheel radius R (m).
    pub radius_m: f64,
    /// Contact points (x, y) in `base_link` (m), in [`WHEEL_JOINTS`] order.
    pub contact_base_m: [[f64; 2]; WHEELS],
}

impl WheelGeometry {
    /// lx + ly: the lever arm of the yaw term (m), mean over the wheels.
    pub fn lever_m(&self) -> f64 {
        self.contact_base_m.iter().map(|p| p[0].abs() + p[1].abs()).sum::<f64>() / WHEELS as f64
    }

    /// Drive direction d_i (unit, `base_link`) of wheel `i`: the roller axis on the floor.
    pub fn drive_direction(i: usize) -> Vector2<f64> {
        let s = std::f64::consts::FRAC_1_SQRT_2;
        match i {
            0 | 3 => Vector2::new(s, -s),
            _ => Vector2::new(s, s),
        }
    }

    /// Wheel speeds (rad/s) for a planar twist in `base_link` (inverse kinematics).
    pub fn wheel_speeds(&self, twist: &PlanarTwist) -> [f64; WHEELS] {
        let l = self.lever_m();
        let (vx, vy, wz) = (twist.vx_m_per_s, twist.vy_m_per_s, twist.wz_rad_per_s);
        [vx - vy - l * wz, vx + vy + l * wz, vx + vy - l * wz, vx - vy + l * wz].map(|v| v / self.radius_m)
    }

    /// The planar twist in `base_link` that wheel speeds (rad/s) give (forward kinematics).
    pub fn twist(&self, w: &[f64; WHEELS]) -> PlanarTwist {
        let r = self.radius_m;
        PlanarTwist {
            vx_m_per_s: r / 4.0 * (w[0] + w[1] + w[2] + w[3]),
            vy_m_per_s: r / 4.0 * (-w[0] + w[1] + w[2] - w[3]),
            wz_rad_per_s: r / (4.0 * self.lever_m()) * (-w[0] + w[1] - w[2] + w[3]),
        }
    }
}

/// A planar twist in `base_link`: vx, vy (m/s), wz (rad/s).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PlanarTwist {
    /// Forward (m/s).
    pub vx_m_per_s: f64,
    /// Left (m/s).
    pub vy_m_per_s: f64,
    /// Yaw rate, counter-clockwise seen from above (rad/s).
    pub wz_rad_per_s: f64,
}

impl PlanarTwist {
    /// Zero twist.
    pub const ZERO: PlanarTwist = PlanarTwist { vx_m_per_s: 0.0, vy_m_per_s: 0.0, wz_rad_per_s: 0.0 };

    fn is_finite(&self) -> bool {
        self.vx_m_per_s.is_finite() && self.vy_m_per_s.is_finite() && self.wz_rad_per_s.is_finite()
    }
}

/// A planar pose: x, y (m), yaw (rad).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PlanarPose {
    /// x (m).
    pub x_m: f64,
    /// y (m).
    pub y_m: f64,
    /// Yaw (rad), in (-pi, pi].
    pub yaw_rad: f64,
}

/// The wheel odometry (the base's own estimate, as its driver publishes it on `wheel_odom`).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct WheelOdometry {
    /// Pose of `base_link` in `odom` (odom = the world at reset).
    pub pose: PlanarPose,
    /// Twist in `base_link` from the last step's encoder increments.
    pub twist: PlanarTwist,
    /// Distance travelled by the odometry's estimate since reset (m).
    pub distance_m: f64,
    /// Standard deviation of its position error, for the covariance (m).
    pub position_std_m: f64,
    /// Standard deviation of its heading error (rad).
    pub yaw_std_rad: f64,
}

/// The kinematic state of the base body the contact model needs (world frame, z up).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactKinematics {
    /// Each wheel's contact point (world, m): the point of `base_link` below the wheel centre.
    pub point_world_m: [Vector3<f64>; WHEELS],
    /// The velocity of that point of the base body (world, m/s).
    pub velocity_world_m_per_s: [Vector3<f64>; WHEELS],
    /// `base_link` x and y axes in the world (unit).
    pub base_x_world: Vector3<f64>,
    /// See `base_x_world`.
    pub base_y_world: Vector3<f64>,
}

/// What the floor does to one wheel this step (world frame).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct WheelContact {
    /// Force on the base at the contact point (world, N).
    pub force_world_n: Vector3<f64>,
    /// Normal load (N).
    pub normal_n: f64,
    /// The tread slides (traction at the friction limit).
    pub sliding: bool,
    /// Slip fraction in force this step.
    pub slip_fraction: f64,
}

#[derive(Debug, Clone, Copy, Default)]
struct Wheel {
    /// Rim speed set point = wheel speed (rad/s).
    speed_rad_per_s: f64,
    /// True wheel angle (rad).
    angle_rad: f64,
    /// Encoder count at the last odometry update.
    last_count: f64,
    /// Tread deflection along d_i (m).
    tread_m: f64,
    base_slip: f64,
    burst_slip: f64,
    burst_left_s: f64,
}

/// The base's drive, contacts, slip and odometry (see the module header).
#[derive(Debug, Clone)]
pub struct OmniBase {
    params: OmniBaseParams,
    geometry: WheelGeometry,
    rng: ChaCha8Rng,
    command: PlanarTwist,
    command_time_s: Option<f64>,
    setpoint: PlanarTwist,
    wheels: [Wheel; WHEELS],
    odometry: WheelOdometry,
    contacts: [WheelContact; WHEELS],
    timed_out: bool,
    rejected: u64,
}

impl OmniBase {
    /// A base at rest at `start` (the odometry's origin), slip drawn from `seed`.
    pub fn new(params: OmniBaseParams, geometry: WheelGeometry, seed: u64, start: PlanarPose) -> Result<Self> {
        params.validate()?;
        if !(geometry.radius_m.is_finite() && geometry.radius_m > 0.0 && geometry.lever_m() > 0.0) {
            return Err(SimError::InvalidModel { reason: format!("bad wheel geometry {geometry:?}") });
        }
        let mut base = Self {
            params,
            geometry,
            rng: ChaCha8Rng::seed_from_u64(seed),
            command: PlanarTwist::ZERO,
            command_time_s: None,
            setpoint: PlanarTwist::ZERO,
            wheels: [Wheel::default(); WHEELS],
            odometry: WheelOdometry::default(),
            contacts: [WheelContact::default(); WHEELS],
            timed_out: false,
            rejected: 0,
        };
        base.reset(seed, start);
        Ok(base)
    }

    /// Stop, clear the command, re-draw the slip from `seed`, restart the odometry at `start`.
    pub fn reset(&mut self, seed: u64, start: PlanarPose) {
        self.rng = ChaCha8Rng::seed_from_u64(seed);
        self.command = PlanarTwist::ZERO;
        self.command_time_s = None;
        self.setpoint = PlanarTwist::ZERO;
        let s = self.params.slip_fraction;
        for w in self.wheels.iter_mut() {
            let spread: f64 = self.rng.random_range(-0.5..0.5);
            *w = Wheel { base_slip: s * (1.0 + spread), ..Wheel::default() };
        }
        self.odometry = WheelOdometry { pose: start, ..WheelOdometry::default() };
        self.contacts = [WheelContact::default(); WHEELS];
        self.timed_out = false;
        self.rejected = 0;
    }

    /// The parameters.
    pub fn params(&self) -> &OmniBaseParams {
        &self.params
    }

    /// The wheel geometry.
    pub fn geometry(&self) -> &WheelGeometry {
        &self.geometry
    }

    /// A `cmd_vel` at simulated time `now_s`: clamped to the speed limits (the clamped twist is
    /// returned). A non-finite command is refused (counted; the previous command's clock keeps
    /// running, so a stream of bad commands times out and brakes).
    pub fn command(&mut self, twist: PlanarTwist, now_s: f64) -> Result<PlanarTwist> {
        if !twist.is_finite() {
            self.rejected += 1;
            return Err(SimError::NonFinite { what: "cmd_vel".into() });
        }
        let v = self.params.max_linear_speed_m_per_s;
        let w = self.params.max_angular_speed_rad_per_s;
        let clamped = PlanarTwist {
            vx_m_per_s: twist.vx_m_per_s.clamp(-v, v),
            vy_m_per_s: twist.vy_m_per_s.clamp(-v, v),
            wz_rad_per_s: twist.wz_rad_per_s.clamp(-w, w),
        };
        self.command = clamped;
        self.command_time_s = Some(now_s);
        Ok(clamped)
    }

    /// Commands refused since reset.
    pub fn rejected_commands(&self) -> u64 {
        self.rejected
    }

    /// The command timed out and the base is braking (or stopped by it).
    pub fn timed_out(&self) -> bool {
        self.timed_out
    }

    /// The drive's ramped set point (`base_link`).
    pub fn setpoint(&self) -> PlanarTwist {
        self.setpoint
    }

    /// Wheel speeds (rad/s) and angles (rad), [`WHEEL_JOINTS`] order.
    pub fn wheel_states(&self) -> ([f64; WHEELS], [f64; WHEELS]) {
        (self.wheels.map(|w| w.speed_rad_per_s), self.wheels.map(|w| w.angle_rad))
    }

    /// The last step's contacts.
    pub fn contacts(&self) -> &[WheelContact; WHEELS] {
        &self.contacts
    }

    /// The wheel odometry.
    pub fn odometry(&self) -> WheelOdometry {
        self.odometry
    }

    /// One step of `dt_s` at simulated time `now_s`: the drive's set point and wheel speeds, the
    /// slip process, the contact forces on the base for `kin` (returned, to apply at
    /// `kin.point_world_m`), the encoders and the odometry.
    pub fn step(&mut self, now_s: f64, dt_s: f64, kin: &ContactKinematics) -> [WheelContact; WHEELS] {
        self.drive(now_s, dt_s);
        self.slip(dt_s);
        for i in 0..WHEELS {
            self.contacts[i] = self.contact(i, dt_s, kin);
            let w = &mut self.wheels[i];
            w.angle_rad += w.speed_rad_per_s * dt_s;
        }
        self.update_odometry(dt_s);
        self.contacts
    }

    /// Ramp the set point towards the command (or towards zero after a timeout) and set the
    /// wheel speeds from it.
    fn drive(&mut self, now_s: f64, dt_s: f64) {
        let fresh = self.command_time_s.is_some_and(|t| now_s - t <= self.params.cmd_timeout_s + 1e-9);
        self.timed_out = self.command_time_s.is_some() && !fresh;
        let p = &self.params;
        let (target, a_lin, a_ang) = if fresh {
            (self.command, p.max_linear_accel_m_per_s2, p.max_angular_accel_rad_per_s2)
        } else {
            let ratio = p.brake_decel_m_per_s2 / p.max_linear_accel_m_per_s2;
            (PlanarTwist::ZERO, p.brake_decel_m_per_s2, p.max_angular_accel_rad_per_s2 * ratio)
        };
        let ramp = |from: f64, to: f64, a: f64| from + (to - from).clamp(-a * dt_s, a * dt_s);
        self.setpoint = PlanarTwist {
            vx_m_per_s: ramp(self.setpoint.vx_m_per_s, target.vx_m_per_s, a_lin),
            vy_m_per_s: ramp(self.setpoint.vy_m_per_s, target.vy_m_per_s, a_lin),
            wz_rad_per_s: ramp(self.setpoint.wz_rad_per_s, target.wz_rad_per_s, a_ang),
        };
        let speeds = self.geometry.wheel_speeds(&self.setpoint);
        for (w, s) in self.wheels.iter_mut().zip(speeds) {
            w.speed_rad_per_s = s;
        }
    }

    /// Advance every wheel's burst; the same number of draws each step (determinism).
    fn slip(&mut self, dt_s: f64) {
        let p = self.params;
        for w in self.wheels.iter_mut() {
            let u: f64 = self.rng.random();
            let d: f64 = self.rng.random();
            let f: f64 = self.rng.random_range(-0.5..0.5);
            if w.burst_left_s > 0.0 {
                w.burst_left_s -= dt_s;
                if w.burst_left_s <= 0.0 {
                    w.burst_slip = 0.0;
                }
            } else if u < p.slip_burst_rate_hz * dt_s {
                w.burst_left_s = -p.slip_burst_duration_s * (1.0 - d).ln();
                w.burst_slip = p.slip_burst_fraction * (1.0 + f);
            }
        }
    }

    /// The floor's force on the base at wheel `i` (module header: tyre, tread, roller).
    fn contact(&mut self, i: usize, dt_s: f64, kin: &ContactKinematics) -> WheelContact {
        let p = self.params;
        let point = kin.point_world_m[i];
        let vel = kin.velocity_world_m_per_s[i];
        let normal = (p.tyre_stiffness_n_per_m * -point.z - p.tyre_damping_ns_per_m * vel.z).max(0.0);
        let d_base = WheelGeometry::drive_direction(i);
        let d = (kin.base_x_world * d_base.x + kin.base_y_world * d_base.y).normalize();
        let e = Vector3::z().cross(&d);
        let w = &mut self.wheels[i];
        let slip = (w.base_slip + w.burst_slip).min(0.95);
        let imposed = (1.0 - slip) * w.speed_rad_per_s * self.geometry.radius_m * std::f64::consts::FRAC_1_SQRT_2;
        let rel = imposed - vel.dot(&d);
        w.tread_m += rel * dt_s;
        let limit = p.floor_friction * normal;
        let mut traction = p.tread_stiffness_n_per_m * w.tread_m + p.tread_damping_ns_per_m * rel;
        let sliding = traction.abs() > limit;
        if sliding {
            traction = traction.clamp(-limit, limit);
            w.tread_m = (traction - p.tread_damping_ns_per_m * rel) / p.tread_stiffness_n_per_m;
            w.tread_m = w.tread_m.clamp(-limit / p.tread_stiffness_n_per_m, limit / p.tread_stiffness_n_per_m);
        }
        let v_across = vel.dot(&e);
        let resistance = -p.roller_resistance * normal * (v_across / p.roller_slip_velocity_m_per_s).clamp(-1.0, 1.0);
        WheelContact {
            force_world_n: d * traction + e * resistance + Vector3::z() * normal,
            normal_n: normal,
            sliding,
            slip_fraction: slip,
        }
    }

    /// Integrate the forward kinematics of the encoder increments (midpoint heading).
    fn update_odometry(&mut self, dt_s: f64) {
        let counts_per_rad = self.params.encoder_counts_per_rev / std::f64::consts::TAU;
        let mut delta = [0.0; WHEELS];
        for (d, w) in delta.iter_mut().zip(self.wheels.iter_mut()) {
            let count = (w.angle_rad * counts_per_rad).floor();
            *d = (count - w.last_count) / counts_per_rad;
            w.last_count = count;
        }
        let inc = self.geometry.twist(&delta);
        let o = &mut self.odometry;
        let yaw_mid = o.pose.yaw_rad + 0.5 * inc.wz_rad_per_s;
        let (s, c) = yaw_mid.sin_cos();
        o.pose.x_m += c * inc.vx_m_per_s - s * inc.vy_m_per_s;
        o.pose.y_m += s * inc.vx_m_per_s + c * inc.vy_m_per_s;
        o.pose.yaw_rad = wrap_angle(o.pose.yaw_rad + inc.wz_rad_per_s);
        let step_m = inc.vx_m_per_s.hypot(inc.vy_m_per_s);
        o.distance_m += step_m;
        o.position_std_m = self.params.wheel_odom_drift_per_m * o.distance_m;
        o.yaw_std_rad +=
            self.params.wheel_odom_drift_per_m * (step_m + self.geometry.lever_m() * inc.wz_rad_per_s.abs());
        // The twist: the increments low-passed over ODOM_TWIST_TIME_CONSTANT_S (one step's
        // increments are a count or two at walking speeds).
        let a = (dt_s / ODOM_TWIST_TIME_CONSTANT_S).min(1.0);
        let lp = |prev: f64, inc: f64| prev + a * (inc / dt_s - prev);
        o.twist = PlanarTwist {
            vx_m_per_s: lp(o.twist.vx_m_per_s, inc.vx_m_per_s),
            vy_m_per_s: lp(o.twist.vy_m_per_s, inc.vy_m_per_s),
            wz_rad_per_s: lp(o.twist.wz_rad_per_s, inc.wz_rad_per_s),
        };
    }
}

/// `a` wrapped into (-pi, pi].
pub fn wrap_angle(a: f64) -> f64 {
    let t = std::f64::consts::TAU;
    let r = a.rem_euclid(t);
    if r > std::f64::consts::PI {
        r - t
    } else {
        r
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn geometry() -> WheelGeometry {
        WheelGeometry {
            radius_m: 0.15,
            contact_base_m: [[0.15, 0.215], [0.15, -0.215], [-0.15, 0.215], [-0.15, -0.215]],
        }
    }

    #[test]
    fn forward_kinematics_inverts_the_inverse_kinematics() {
        let g = geometry();
        let t = PlanarTwist { vx_m_per_s: 0.3, vy_m_per_s: -0.2, wz_rad_per_s: 0.7 };
        let back = g.twist(&g.wheel_speeds(&t));
        assert!((back.vx_m_per_s - 0.3).abs() < 1e-12);
        assert!((back.vy_m_per_s + 0.2).abs() < 1e-12);
        assert!((back.wz_rad_per_s - 0.7).abs() < 1e-12);
    }

    #[test]
    fn each_wheel_drives_its_contact_point_along_its_roller_axis() {
        // The contact velocity of a rigid base moving with twist t, projected on d_i, is the
        // rim speed / sqrt 2 (the module header's kinematics).
        let g = geometry();
        let t = PlanarTwist { vx_m_per_s: 0.1, vy_m_per_s: 0.25, wz_rad_per_s: -0.4 };
        let w = g.wheel_speeds(&t);
        for (i, (&[x, y], w_i)) in g.contact_base_m.iter().zip(w).enumerate() {
            let v = Vector2::new(t.vx_m_per_s - t.wz_rad_per_s * y, t.vy_m_per_s + t.wz_rad_per_s * x);
            let along = v.dot(&WheelGeometry::drive_direction(i));
            assert!((along - w_i * g.radius_m * std::f64::consts::FRAC_1_SQRT_2).abs() < 1e-12, "wheel {i}");
        }
    }

    #[test]
    fn commands_are_clamped_and_non_finite_ones_refused() {
        let mut b = OmniBase::new(OmniBaseParams::default(), geometry(), 1, PlanarPose::default()).unwrap();
        let c = b.command(PlanarTwist { vx_m_per_s: 3.0, vy_m_per_s: -3.0, wz_rad_per_s: 9.0 }, 0.0).unwrap();
        assert_eq!((c.vx_m_per_s, c.vy_m_per_s, c.wz_rad_per_s), (0.5, -0.5, 1.0));
        assert!(b.command(PlanarTwist { vx_m_per_s: f64::NAN, ..PlanarTwist::ZERO }, 0.0).is_err());
        assert_eq!(b.rejected_commands(), 1);
        assert_eq!(b.command, c, "a refused command keeps the previous one");
    }

    #[test]
    fn invalid_parameters_name_the_field() {
        let p = OmniBaseParams { slip_fraction: 0.9, ..OmniBaseParams::default() };
        let e = p.validate().unwrap_err().to_string();
        assert!(e.contains("base.slip_fraction"), "{e}");
        let p = OmniBaseParams { cmd_timeout_s: 0.0, ..OmniBaseParams::default() };
        assert!(p.validate().unwrap_err().to_string().contains("cmd_timeout_s"));
    }

    #[test]
    fn angles_wrap_into_minus_pi_pi() {
        assert!((wrap_angle(3.0 * std::f64::consts::PI) - std::f64::consts::PI).abs() < 1e-12);
        assert!((wrap_angle(-0.5) + 0.5).abs() < 1e-12);
        assert!((wrap_angle(7.0) - (7.0 - std::f64::consts::TAU)).abs() < 1e-12);
    }
}
