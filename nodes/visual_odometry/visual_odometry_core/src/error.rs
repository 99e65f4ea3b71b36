//! Errors of the visual odometry: one enum, variants carry the values involved. Bad frames are
//! not errors (they are skipped and reported in [`crate::VoOutput`]); these are the failures of
//! construction and of OpenCV itself.

use thiserror::Error;

/// What can go wrong building the visual odometry or inside an OpenCV call.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum VoError {
    /// A configuration field is out of range; `field` is its name.
    #[error("invalid visual odometry config field `{field}`: {reason}")]
    InvalidConfig {
        /// Field name.
        field: String,
        /// What is wrong.
        reason: String,
    },
    /// The camera intrinsics are unusable (from camera_info).
    #[error("invalid camera intrinsics: {reason}")]
    InvalidIntrinsics {
        /// What is wrong.
        reason: String,
    },
    /// The camera's extrinsics do not look at the floor: a pixel's ray does not hit z = 0 of
    /// `base_link` in front of the camera.
    #[error("the camera does not see the floor at pixel ({u_px}, {v_px}): ray z in base_link {ray_z}, camera height {height_m} m")]
    FloorNotInView {
        /// Pixel column.
        u_px: f64,
        /// Pixel row.
        v_px: f64,
        /// Ray direction z in base_link.
        ray_z: f64,
        /// Camera height above the floor (m).
        height_m: f64,
    },
    /// An OpenCV call failed (`what` names the step).
    #[error("OpenCV failed in {what}: {source}")]
    OpenCv {
        /// The step.
        what: &'static str,
        /// OpenCV's error.
        source: opencv::Error,
    },
}

/// Adds the step's name to an OpenCV result.
pub(crate) trait CvContext<T> {
    fn cv(self, what: &'static str) -> Result<T, VoError>;
}

impl<T> CvContext<T> for opencv::Result<T> {
    fn cv(self, what: &'static str) -> Result<T, VoError> {
        self.map_err(|source| VoError::OpenCv { what, source })
    }
}
