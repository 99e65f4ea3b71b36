//! The wrench the wrist F/T sensor measures (paper sec. II: a 6-axis F/T sensor at the base of
//! the hook). Convention everywhere in this workspace, as on `ft/wrench`: the force and torque
//! the environment exerts ON THE HOOK, the torque about the `ft_sensor_link` origin, both in
//! `ft_sensor_link`; tared (the hook's weight in the tare posture removed).

use nalgebra::Vector3;

/// Force (N) and torque (Nm) on the hook, in `ft_sensor_link` (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Wrench {
    /// Force on the hook (N).
    pub force_n: Vector3<f64>,
    /// Torque on the hook about the sensor origin (Nm).
    pub torque_nm: Vector3<f64>,
}

impl Wrench {
    /// No load.
    pub fn zero() -> Self {
        Self { force_n: Vector3::zeros(), torque_nm: Vector3::zeros() }
    }

    /// True if every component is finite.
    pub fn is_finite(&self) -> bool {
        self.force_n.iter().chain(self.torque_nm.iter()).all(|v| v.is_finite())
    }
}

impl Default for Wrench {
    fn default() -> Self {
        Self::zero()
    }
}
