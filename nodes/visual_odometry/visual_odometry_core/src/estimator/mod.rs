//! Image-to-image motion estimators of the visual odometry (paper sec. III), behind one trait so
//! they can be compared on the same images: [`LkFlow`] (corners + pyramidal Lucas-Kanade) and
//! [`PhaseCorrelation`] (log-polar + patch phase correlation). Each matches the current image
//! against a keyframe and returns pixel correspondences; the odometry maps them to the floor and
//! fits the base motion (RANSAC) the same way for both.

mod lk;
mod phase;

pub use lk::LkFlow;
pub use phase::PhaseCorrelation;

use opencv::core::Mat;

use crate::error::VoError;

/// Matched pixels: `key_px[i]` in the keyframe sees the floor point that `current_px[i]` sees now.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Correspondences {
    /// Keyframe pixels (u, v).
    pub key_px: Vec<[f64; 2]>,
    /// Current pixels (u, v).
    pub current_px: Vec<[f64; 2]>,
}

/// An image-to-image motion estimator.
pub trait MotionEstimator {
    /// Short name (for reports).
    fn name(&self) -> &'static str;

    /// Makes `image` (CV_8UC1) the keyframe.
    fn set_keyframe(&mut self, image: &Mat) -> Result<(), VoError>;

    /// Matches `image` (CV_8UC1, same size) against the keyframe. `key_px_from_current_px` is
    /// the predicted image motion (row-major 2x3 affine: current pixel -> keyframe pixel).
    /// `Ok(Err(why))` when no trustworthy match was found; `Err` only when OpenCV fails.
    fn track(
        &mut self,
        image: &Mat,
        key_px_from_current_px: &[f64; 6],
    ) -> Result<Result<Correspondences, String>, VoError>;
}
