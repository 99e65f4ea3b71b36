//! The one error type of message conversion: every variant names the field (its path in the
//! message, e.g. `pose.pose.position.x`, `position[4] (arm_j3)`) and carries the values involved.
//! The topic is added by the node's `InputGuard` when it reports the rejection.

/// Why a message was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum InputError {
    /// A used float is NaN or infinite.
    #[error("field `{field}` is {value} (not finite)")]
    NonFinite {
        /// Path of the field.
        field: String,
        /// Its value.
        value: f64,
    },
    /// A number outside its valid range.
    #[error("field `{field}` = {value} is outside [{min}, {max}]")]
    OutOfRange {
        /// Path of the field.
        field: String,
        /// Its value.
        value: f64,
        /// Lowest valid value.
        min: f64,
        /// Highest valid value.
        max: f64,
    },
    /// Two sequences that must have the same length do not.
    #[error("field `{field}` has {len} values but `{reference}` has {reference_len} (lengths must match)")]
    LengthMismatch {
        /// The sequence that is wrong.
        field: String,
        /// Its length.
        len: usize,
        /// The sequence it must match.
        reference: String,
        /// That length.
        reference_len: usize,
    },
    /// A joint the node needs is not named.
    #[error("joint `{joint}` is missing from field `name`")]
    MissingJoint {
        /// The joint.
        joint: String,
    },
    /// A joint named more than once.
    #[error("joint `{joint}` appears more than once in field `name`")]
    DuplicateJoint {
        /// The joint.
        joint: String,
    },
    /// A frame id other than the one the convention requires.
    #[error("field `{field}` is `{got}`; expected `{expected}`")]
    WrongFrame {
        /// `header.frame_id` or `child_frame_id`.
        field: String,
        /// What the message said.
        got: String,
        /// What it must say.
        expected: String,
    },
    /// An orientation that is not a unit quaternion.
    #[error("field `{field}` has norm {norm}: not a unit quaternion")]
    NotUnitQuaternion {
        /// Path of the quaternion.
        field: String,
        /// Its norm.
        norm: f64,
    },
    /// A field whose value breaks a rule of its message (the reason says which).
    #[error("field `{field}`: {reason}")]
    Invalid {
        /// Path of the field.
        field: String,
        /// What is wrong.
        reason: String,
    },
    /// A field whose value is not the one (or of the form) the rule requires.
    #[error("field `{field}` is {got}; expected {expected}")]
    WrongValue {
        /// Path of the field.
        field: String,
        /// What the message said.
        got: String,
        /// What the rule requires.
        expected: String,
    },
    /// An enumeration field with a value that is none of its constants.
    #[error("field `{field}` = {value} is not one of {expected}")]
    UnknownValue {
        /// Path of the field.
        field: String,
        /// Its value.
        value: i64,
        /// The valid constants.
        expected: String,
    },
}

/// `value` if it is finite and within `[min, max]`, else the error naming `field`.
pub fn check_range(field: &str, value: f64, min: f64, max: f64) -> Result<f64, InputError> {
    if !value.is_finite() {
        return Err(InputError::NonFinite { field: field.into(), value });
    }
    if value >= min && value <= max {
        Ok(value)
    } else {
        Err(InputError::OutOfRange { field: field.into(), value, min, max })
    }
}

/// [`InputError::LengthMismatch`] of a sequence `field` of `len` values that must be as long as
/// `name` (`names` values).
pub(crate) fn name_length_mismatch(field: &str, len: usize, names: usize) -> InputError {
    InputError::LengthMismatch { field: field.into(), len, reference: "name".into(), reference_len: names }
}

/// `Ok` if the frame id in `field` is `expected`, else [`InputError::WrongFrame`].
pub fn expect_frame(field: &str, got: &str, expected: &str) -> Result<(), InputError> {
    if got == expected {
        Ok(())
    } else {
        Err(InputError::WrongFrame { field: field.into(), got: got.into(), expected: expected.into() })
    }
}

/// `value` if it is finite, else the error naming `field`.
pub fn finite(field: impl FnOnce() -> String, value: f64) -> Result<f64, InputError> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(InputError::NonFinite { field: field(), value })
    }
}
