//! Errors of `base_controller_core` (construction and configuration). A running tick never
//! fails: bad or stale input becomes a zero twist and a [`crate::BaseStatus`] saying why.

use robot_model::{HookOrientation, KinematicsError};

/// What went wrong, with the values involved.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum BaseControllerError {
    /// A configuration field is out of range.
    #[error("invalid base controller config `{name}` = {value}: {reason}")]
    InvalidConfig {
        /// Field name (dotted for nested structs, e.g. `move_to.max_speed_m_per_s`).
        name: String,
        /// Offending value, formatted.
        value: String,
        /// What is expected.
        reason: String,
    },
    /// No workspace boundary to repel from (every slice was empty).
    #[error("no workspace boundary: the controller needs at least one non-empty slice")]
    NoBoundary,
    /// The boundaries belong to different hook orientations.
    #[error("workspace boundaries of hook {first} and {other} mixed: give one orientation's slices")]
    MixedOrientations {
        /// Orientation of the first slice.
        first: HookOrientation,
        /// A different orientation found among the others.
        other: HookOrientation,
    },
    /// A goal or measurement needed to start is NaN or infinite.
    #[error("`{what}` is not finite")]
    NonFinite {
        /// Which value.
        what: String,
    },
    /// The robot model failed (forward kinematics of the measurements).
    #[error("robot model: {0}")]
    Kinematics(#[from] KinematicsError),
}
