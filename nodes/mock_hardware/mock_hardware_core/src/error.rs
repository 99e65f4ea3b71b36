//! Errors of the simulation core: one enum, variants carry the values involved.

use thiserror::Error;

/// Everything that can go wrong building or driving a [`crate::Simulation`].
#[derive(Debug, Error)]
pub enum SimError {
    /// A configuration field is out of range or inconsistent; `field` is its path (e.g.
    /// `sea[2].spring_stiffness_nm_per_rad`).
    #[error("invalid config field `{field}`: {reason}")]
    InvalidConfig {
        /// Path of the offending field.
        field: String,
        /// What is wrong with it.
        reason: String,
    },
    /// The URDF could not be read or lacks what the simulation needs.
    #[error("robot model: {0}")]
    Model(#[from] robot_model::KinematicsError),
    /// The URDF file could not be read.
    #[error("cannot read URDF `{path}`: {source}")]
    UrdfIo {
        /// File path.
        path: String,
        /// I/O error.
        source: std::io::Error,
    },
    /// The URDF has a shape of the robot the simulation cannot build.
    #[error("robot model: {reason}")]
    InvalidModel {
        /// What is missing or unsupported.
        reason: String,
    },
    /// No such link in the simulated robot.
    #[error("unknown link `{name}`")]
    UnknownLink {
        /// Link name asked for.
        name: String,
    },
    /// A non-finite number was passed (`what` names the argument).
    #[error("non-finite value for {what}")]
    NonFinite {
        /// Argument name.
        what: String,
    },
    /// A joint value is outside its limits.
    #[error("joint `{joint}`: {value} outside [{min}, {max}]")]
    OutOfLimit {
        /// Joint name.
        joint: String,
        /// Value asked for.
        value: f64,
        /// Lower limit.
        min: f64,
        /// Upper limit.
        max: f64,
    },
    /// A negative duration or another invalid argument.
    #[error("invalid argument `{what}`: {reason}")]
    InvalidArgument {
        /// Argument name.
        what: String,
        /// What is wrong with it.
        reason: String,
    },
    /// A mechanism file that cannot be used.
    #[error("mechanism `{name}`: {reason}")]
    InvalidMechanism {
        /// Mechanism (robot) name or file path.
        name: String,
        /// What is wrong with it.
        reason: String,
    },
}

/// Result alias of this crate.
pub type Result<T> = std::result::Result<T, SimError>;
