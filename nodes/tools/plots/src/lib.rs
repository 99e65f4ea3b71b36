//! `plots`: every figure and table the repository shows, drawn from the in-process runs of
//! [`composition`] and the workspace of [`robot_model`] (no ROS):
//!
//! - [`canvas`]: the PNG canvas with a built-in 5x7 font;
//! - [`workspace`]: the paper's Fig. 7 for our robot (`workspace_report`);
//! - [`trial`]: one picture per pulling trial (`fixed_base_table`);
//! - `arm_plots`: the arm's JEP step response and static stiffness (sec. IV).

pub mod canvas;
pub mod trial;
pub mod workspace;

use std::path::PathBuf;

use robot_model::MechanismKind;

/// An estimate's kind as tables and figures name it: `Rotary`, `Prismatic`, `Unknown`.
pub fn estimate_name(kind: Option<MechanismKind>) -> &'static str {
    match kind {
        Some(MechanismKind::Rotary) => "Rotary",
        Some(MechanismKind::Prismatic) => "Prismatic",
        None => "Unknown",
    }
}

/// Why a figure could not be written.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// Creating the output file failed.
    #[error("cannot write {path}: {source}")]
    Io {
        /// The output file.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// The PNG encoder failed.
    #[error("cannot encode PNG {path}: {message}")]
    Png {
        /// The output file.
        path: PathBuf,
        /// The encoder's message.
        message: String,
    },
}

/// Result alias of this crate.
pub type Result<T> = std::result::Result<T, PlotError>;
