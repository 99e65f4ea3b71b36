//! Errors of `cep_controller_core` (construction, goal start); a running tick never fails, it stops with a
//! [`crate::StopReason`] instead.

use robot_model::KinematicsError;

/// What went wrong, with the values involved.
#[derive(Debug, thiserror::Error)]
pub enum CepError {
    /// A configuration field is out of range.
    #[error("invalid CEP config `{name}` = {value}: {reason}")]
    InvalidConfig {
        /// Field name.
        name: String,
        /// Offending value.
        value: String,
        /// What is expected.
        reason: String,
    },
    /// The goal is malformed (STOP_INVALID_GOAL).
    #[error("invalid pull goal: {reason}")]
    InvalidGoal {
        /// What is wrong.
        reason: String,
    },
    /// An input needed to start is NaN or infinite.
    #[error("input `{what}` is not finite")]
    NonFiniteInput {
        /// Which input.
        what: String,
    },
    /// The start posture cannot define frame w (e.g. the hook's approach axis is vertical).
    #[error("cannot start from this posture: {reason}")]
    BadStartPose {
        /// Why.
        reason: String,
    },
    /// `tick` before `start`.
    #[error("tick before start: no pull is active")]
    NotStarted,
    /// The robot model lacks the expected chains or joints.
    #[error("robot model: {0}")]
    Kinematics(#[from] KinematicsError),
}
