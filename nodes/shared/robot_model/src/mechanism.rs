//! The two kinds of mechanism the robot opens (paper sec. V-B: the estimator "assumes a rotary
//! or prismatic joint moving in a plane parallel to the floor"). One type for the whole
//! workspace: the simulation's mechanism files, the estimator's fit and the controller's task
//! frame all say [`MechanismKind`]; "not known yet" is `Option::None`, never a third kind.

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
