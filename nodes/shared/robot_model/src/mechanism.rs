//! The two kinds of mechanism the robot opens (paper sec. V-B: the estimator "assumes a rotary
//! or prismatic joint moving in a plane parallel to the floor"). One type for the whole
//! workspace: the simulation's mechanism files, the estimator's fit and the controller's task
//! frame all say [`MechanismKind`]; "not known yet" is `Option::None`, never a third kind.
//! [`MechanismEstimate`] is the estimate of paper sec. V-B in `odom` that the estimator publishes
//! and the CEP controller steers by (the message `epc_msgs/MechanismKinematics` field for field,
//! in math types).

use nalgebra::{Point3, Vector3};
use serde::{Deserialize, Serialize};

/// A door on a hinge (opening in rad) or a drawer on a slide (opening in m).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MechanismKind {
    /// A revolute joint: a door. Opening in rad.
    Rotary,
    /// A prismatic joint: a drawer. Opening in m.
    Prismatic,
}

impl MechanismKind {
    /// Unit of the opening: `rad` or `m`.
    pub fn opening_unit(self) -> &'static str {
        match self {
            MechanismKind::Rotary => "rad",
            MechanismKind::Prismatic => "m",
        }
    }
}

impl std::fmt::Display for MechanismKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            MechanismKind::Rotary => "rotary",
            MechanismKind::Prismatic => "prismatic",
        })
    }
}

/// The mechanism estimate in `odom` (see the module docs; metres, radians).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MechanismEstimate {
    /// Stamp (ns, ROS clock) of the newest hook-tip sample fitted; the clock's time when there is
    /// none. A controller ignores estimates stamped before its goal started.
    pub stamp_ns: i64,
    /// Rotary, prismatic, or `None` (UNKNOWN).
    pub kind: Option<MechanismKind>,
    /// ROTARY: the fitted centre of rotation at the track's mean height. Otherwise the track's
    /// first point (the first fitted point at the first sample's height), the origin without
    /// points (m, `odom`).
    pub center_odom_m: Point3<f64>,
    /// ROTARY: the rotation axis, +-z, right-handed with the sense of opening; PRISMATIC: the unit
    /// direction of motion (first towards last point); zero when UNKNOWN (`odom`).
    pub axis_odom: Vector3<f64>,
    /// Hinge-to-handle radius (m; ROTARY, else 0).
    pub radius_m: f64,
    /// RMS residual of the chosen model (m; of the line for an UNKNOWN fit; 0 without a fit).
    pub fit_residual_m: f64,
    /// Fitted points in the track.
    pub num_points: u32,
    /// How far the mechanism has opened from the first point: swept angle (rad, >= 0) or distance
    /// along the axis (m); 0 when UNKNOWN.
    pub opening: f64,
}

impl MechanismEstimate {
    /// An UNKNOWN estimate without points, stamped `stamp_ns`.
    pub fn unknown(stamp_ns: i64) -> Self {
        Self {
            stamp_ns,
            kind: None,
            center_odom_m: Point3::origin(),
            axis_odom: Vector3::zeros(),
            radius_m: 0.0,
            fit_residual_m: 0.0,
            num_points: 0,
            opening: 0.0,
        }
    }

    /// The stamp in seconds (ROS clock).
    pub fn stamp_s(&self) -> f64 {
        self.stamp_ns as f64 * 1e-9
    }

    /// True if every number is finite.
    pub fn is_finite(&self) -> bool {
        self.center_odom_m.coords.iter().all(|v| v.is_finite())
            && self.axis_odom.iter().all(|v| v.is_finite())
            && self.radius_m.is_finite()
            && self.fit_residual_m.is_finite()
            && self.opening.is_finite()
    }
}
