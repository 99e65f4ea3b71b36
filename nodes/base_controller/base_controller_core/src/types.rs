//! Plain types shared by the modules: the planar twist the base is commanded with, a stamped
//! value, and the names of the inputs (math types only; the node converts messages).

/// A planar velocity of `base_link` expressed in `base_link` (REP-103: x forward, y left, z up;
/// `wz_rad_per_s` > 0 turns counter-clockwise seen from above): geometry_msgs/Twist
/// `linear.x`, `linear.y`, `angular.z` of `cmd_vel`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PlanarTwist {
    /// Forward velocity (m/s).
    pub vx_m_per_s: f64,
    /// Leftward velocity (m/s).
    pub vy_m_per_s: f64,
    /// Yaw rate (rad/s).
    pub wz_rad_per_s: f64,
}

impl PlanarTwist {
    /// No motion.
    pub const ZERO: PlanarTwist = PlanarTwist { vx_m_per_s: 0.0, vy_m_per_s: 0.0, wz_rad_per_s: 0.0 };

    /// Translation speed (m/s).
    pub fn speed_m_per_s(&self) -> f64 {
        self.vx_m_per_s.hypot(self.vy_m_per_s)
    }

    /// True when every component is finite.
    pub fn is_finite(&self) -> bool {
        self.vx_m_per_s.is_finite() && self.vy_m_per_s.is_finite() && self.wz_rad_per_s.is_finite()
    }
}

/// A value and the time it was measured or received (s, on the same clock as `now_s`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stamped<T> {
    /// The value.
    pub value: T,
    /// Its time (s).
    pub stamp_s: f64,
}

impl<T> Stamped<T> {
    /// `value` at `stamp_s`.
    pub fn new(value: T, stamp_s: f64) -> Self {
        Self { value, stamp_s }
    }
}

/// The inputs the controller can find missing, stale or non-finite.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Input {
    /// The tick time `now_s` itself.
    Clock,
    /// The CEP x_eq (`cep`).
    Cep,
    /// The hook tip x_ee from `/joint_states` and forward kinematics.
    JointStates,
    /// The base pose from visual odometry (`odom`).
    Odom,
}

impl Input {
    /// Name as in logs and diagnostics.
    pub fn as_str(&self) -> &'static str {
        match self {
            Input::Clock => "clock",
            Input::Cep => "cep",
            Input::JointStates => "/joint_states",
            Input::Odom => "odom",
        }
    }
}

impl std::fmt::Display for Input {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// Wraps an angle to (-pi, pi] (rad).
pub fn wrap_angle_rad(a: f64) -> f64 {
    let two_pi = std::f64::consts::TAU;
    let w = (a + std::f64::consts::PI).rem_euclid(two_pi) - std::f64::consts::PI;
    if w <= -std::f64::consts::PI {
        w + two_pi
    } else {
        w
    }
}
