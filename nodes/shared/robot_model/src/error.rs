//! Error type of the kinematics crate: every variant carries the values involved, so a caller
//! can log one line that says what was wrong (STYLE.md: one `thiserror` enum per crate).

use std::path::PathBuf;

/// Errors of model loading, chain building, kinematics and the workspace cache.
#[derive(Debug, thiserror::Error)]
pub enum KinematicsError {
    /// The URDF file could not be read.
    #[error("cannot read URDF file {path}: {source}")]
    UrdfIo {
        /// The file that was read.
        path: PathBuf,
        /// The underlying I/O error.
        source: std::io::Error,
    },
    /// The URDF text is not valid URDF.
    #[error("cannot parse URDF: {message}")]
    UrdfParse {
        /// The parser's message.
        message: String,
    },
    /// The URDF is valid XML/URDF but not a tree this crate can use.
    #[error("invalid robot model: {reason}")]
    InvalidModel {
        /// What is wrong with it.
        reason: String,
    },
    /// A link (frame) name that is not in the model.
    #[error("unknown link `{name}`")]
    UnknownLink {
        /// The name asked for.
        name: String,
    },
    /// A joint name that is not in the model or the chain.
    #[error("unknown joint `{name}`")]
    UnknownJoint {
        /// The name asked for.
        name: String,
    },
    /// `tip` does not descend from `root`, so no serial chain root -> tip exists.
    #[error("no serial chain from `{root}` to `{tip}`: `{tip}` is not a descendant of `{root}`")]
    NoChain {
        /// The requested root frame.
        root: String,
        /// The requested tip frame.
        tip: String,
    },
    /// A joint type this crate does not model (floating, planar, spherical).
    #[error("joint `{joint}` has unsupported type {joint_type}")]
    UnsupportedJoint {
        /// The joint.
        joint: String,
        /// Its URDF type.
        joint_type: String,
    },
    /// A joint vector of the wrong length.
    #[error("expected {expected} joint values, got {got}")]
    WrongJointCount {
        /// Movable joints in the chain.
        expected: usize,
        /// Values given.
        got: usize,
    },
    /// A joint value outside its URDF limits.
    #[error("joint `{joint}` at {position} is outside its limits [{min}, {max}]")]
    OutOfLimit {
        /// The joint.
        joint: String,
        /// The value given (rad or m).
        position: f64,
        /// Lower limit (rad or m).
        min: f64,
        /// Upper limit (rad or m).
        max: f64,
    },
    /// A non-finite number where a finite one is required.
    #[error("non-finite value in {what}")]
    NonFinite {
        /// Which input.
        what: String,
    },
    /// A parameter struct failed validation.
    #[error("invalid parameter `{name}` = {value}: {reason}")]
    InvalidParameter {
        /// Parameter name.
        name: String,
        /// Its value, formatted.
        value: String,
        /// Why it is rejected.
        reason: String,
    },
    /// Reading or writing a cache / output file failed.
    #[error("I/O error on {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// A cache file could not be (de)serialised.
    #[error("cache file {path} is not valid: {message}")]
    Cache {
        /// The file.
        path: PathBuf,
        /// The JSON error.
        message: String,
    },
    /// A workspace slice with no reachable cell has no boundary to measure from.
    #[error("the workspace slice at z = {z_m} m for hook {orientation} has no reachable cell")]
    EmptyWorkspace {
        /// Hook orientation of the slice.
        orientation: crate::hook::HookOrientation,
        /// Height of the slice relative to `torso_link` (m).
        z_m: f64,
    },
    /// A workspace worker thread panicked (a bug; the computation is discarded).
    #[error("workspace computation failed: {what}")]
    WorkerFailed {
        /// What went wrong.
        what: String,
    },
}

/// Result alias of this crate.
pub type Result<T> = std::result::Result<T, KinematicsError>;
