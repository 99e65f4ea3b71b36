//! Incoming floor images and the gates they pass before matching (paper sec. III): a frame of
//! the wrong encoding or size, too dark, saturated or textureless is skipped, with its reason
//! counted, and never reaches the estimator.

use opencv::core::{self, Mat, MatTraitConst, MatTraitManual, Scalar, Size};
use opencv::imgproc;

use crate::camera::CameraIntrinsics;
use crate::config::QualityGates;
use crate::error::{CvContext, VoError};

/// One image as `sensor_msgs/Image` carries it (borrowed).
#[derive(Debug, Clone, Copy)]
pub struct Frame<'a> {
    /// Width (px).
    pub width: u32,
    /// Height (px).
    pub height: u32,
    /// Encoding; only `mono8` (or `8UC1`) is accepted.
    pub encoding: &'a str,
    /// Row length (bytes).
    pub step: u32,
    /// Pixel data, `step * height` bytes.
    pub data: &'a [u8],
}

impl<'a> Frame<'a> {
    /// A tightly packed mono8 frame.
    pub fn mono8(width: u32, height: u32, data: &'a [u8]) -> Self {
        Self { width, height, encoding: "mono8", step: width, data }
    }
}

/// Why a frame was skipped.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum SkipReason {
    /// Not mono8.
    WrongEncoding {
        /// The frame's encoding.
        encoding: String,
    },
    /// Width or height differ from camera_info, or the buffer is too short.
    WrongSize {
        /// Frame width (px).
        width: u32,
        /// Frame height (px).
        height: u32,
        /// Frame step (bytes).
        step: u32,
        /// Buffer length (bytes).
        len: usize,
        /// Expected width (px).
        expected_width: u32,
        /// Expected height (px).
        expected_height: u32,
    },
    /// Mean grey value too low.
    TooDark {
        /// Mean (DN).
        mean_dn: f64,
    },
    /// Too many saturated pixels.
    Saturated {
        /// Fraction of pixels >= 250 DN.
        fraction: f64,
    },
    /// Too little texture to match.
    Textureless {
        /// Texture measure (DN).
        texture_dn: f64,
    },
    /// The stamp is not after the last frame's, or not finite.
    StampNotIncreasing {
        /// This frame's stamp (s).
        stamp_s: f64,
        /// The last frame's stamp (s).
        last_stamp_s: f64,
    },
    /// The estimator found no trustworthy match.
    NoMatch {
        /// Why.
        reason: String,
    },
    /// The match implies motion beyond the base's limits.
    ExceedsMotionLimits {
        /// Implied speed (m/s).
        speed_m_per_s: f64,
        /// Implied yaw rate (rad/s).
        yaw_rate_rad_per_s: f64,
    },
    /// An OpenCV call failed on this frame.
    Internal {
        /// The error.
        error: String,
    },
}

/// Skipped frames by reason, since construction or [`crate::VisualOdometry::reset`].
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct SkipCounts {
    /// [`SkipReason::WrongEncoding`].
    pub wrong_encoding: u64,
    /// [`SkipReason::WrongSize`].
    pub wrong_size: u64,
    /// [`SkipReason::TooDark`].
    pub too_dark: u64,
    /// [`SkipReason::Saturated`].
    pub saturated: u64,
    /// [`SkipReason::Textureless`].
    pub textureless: u64,
    /// [`SkipReason::StampNotIncreasing`].
    pub stamp_not_increasing: u64,
    /// [`SkipReason::NoMatch`].
    pub no_match: u64,
    /// [`SkipReason::ExceedsMotionLimits`].
    pub motion_limits: u64,
    /// [`SkipReason::Internal`].
    pub internal: u64,
}

impl SkipCounts {
    /// Counts one skip.
    pub fn add(&mut self, reason: &SkipReason) {
        let c = match reason {
            SkipReason::WrongEncoding { .. } => &mut self.wrong_encoding,
            SkipReason::WrongSize { .. } => &mut self.wrong_size,
            SkipReason::TooDark { .. } => &mut self.too_dark,
            SkipReason::Saturated { .. } => &mut self.saturated,
            SkipReason::Textureless { .. } => &mut self.textureless,
            SkipReason::StampNotIncreasing { .. } => &mut self.stamp_not_increasing,
            SkipReason::NoMatch { .. } => &mut self.no_match,
            SkipReason::ExceedsMotionLimits { .. } => &mut self.motion_limits,
            SkipReason::Internal { .. } => &mut self.internal,
        };
        *c += 1;
    }

    /// All skips.
    pub fn total(&self) -> u64 {
        self.wrong_encoding
            + self.wrong_size
            + self.too_dark
            + self.saturated
            + self.textureless
            + self.stamp_not_increasing
            + self.no_match
            + self.motion_limits
            + self.internal
    }
}

/// Checks encoding and size and copies the pixels into an owned CV_8UC1 Mat.
pub fn frame_to_mat(frame: &Frame<'_>, intrinsics: &CameraIntrinsics) -> Result<Result<Mat, SkipReason>, VoError> {
    if !(frame.encoding == "mono8" || frame.encoding == "8UC1") {
        return Ok(Err(SkipReason::WrongEncoding { encoding: frame.encoding.to_string() }));
    }
    let needed = u64::from(frame.step) * u64::from(frame.height.saturating_sub(1)) + u64::from(frame.width);
    if frame.width != intrinsics.width_px
        || frame.height != intrinsics.height_px
        || frame.step < frame.width
        || (frame.data.len() as u64) < needed
    {
        return Ok(Err(SkipReason::WrongSize {
            width: frame.width,
            height: frame.height,
            step: frame.step,
            len: frame.data.len(),
            expected_width: intrinsics.width_px,
            expected_height: intrinsics.height_px,
        }));
    }
    let (w, h) = (frame.width as usize, frame.height as usize);
    let mut mat =
        Mat::new_rows_cols_with_default(h as i32, w as i32, core::CV_8UC1, Scalar::all(0.0)).cv("Mat::new")?;
    let dst = mat.data_bytes_mut().cv("Mat::data_bytes_mut")?;
    for (r, row) in dst.chunks_exact_mut(w).enumerate() {
        let start = r * frame.step as usize;
        row.copy_from_slice(&frame.data[start..start + w]);
    }
    Ok(Ok(mat))
}

/// Image statistics used by the gates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImageQuality {
    /// Mean grey value (DN).
    pub mean_dn: f64,
    /// Fraction of pixels >= 250 DN.
    pub saturated_fraction: f64,
    /// Standard deviation of the Laplacian of the half-resolution image (DN).
    pub texture_dn: f64,
}

/// Measures an 8-bit image (OpenCV: mean, inRange + countNonZero, pyrDown + Laplacian).
pub fn measure_quality(image: &Mat) -> Result<ImageQuality, VoError> {
    let mean_dn = core::mean(image, &core::no_array()).cv("mean")?[0];
    let mut bright = Mat::default();
    core::in_range(image, &Scalar::all(250.0), &Scalar::all(255.0), &mut bright).cv("inRange")?;
    let n = (image.rows() * image.cols()).max(1);
    let saturated_fraction = f64::from(core::count_non_zero(&bright).cv("countNonZero")?) / f64::from(n);
    let mut half = Mat::default();
    imgproc::pyr_down(image, &mut half, Size::default(), core::BORDER_DEFAULT).cv("pyrDown")?;
    let mut lap = Mat::default();
    imgproc::laplacian(&half, &mut lap, core::CV_16S, 1, 1.0, 0.0, core::BORDER_DEFAULT).cv("Laplacian")?;
    let (mut m, mut s) = (core::Vector::<f64>::new(), core::Vector::<f64>::new());
    core::mean_std_dev(&lap, &mut m, &mut s, &core::no_array()).cv("meanStdDev")?;
    let texture_dn = s.get(0).cv("meanStdDev result")?;
    Ok(ImageQuality { mean_dn, saturated_fraction, texture_dn })
}

/// The first gate a measured image fails, if any.
pub fn gate(q: &ImageQuality, gates: &QualityGates) -> Option<SkipReason> {
    if q.mean_dn < gates.min_mean_dn {
        Some(SkipReason::TooDark { mean_dn: q.mean_dn })
    } else if q.saturated_fraction > gates.max_saturated_fraction {
        Some(SkipReason::Saturated { fraction: q.saturated_fraction })
    } else if q.texture_dn < gates.min_texture_dn {
        Some(SkipReason::Textureless { texture_dn: q.texture_dn })
    } else {
        None
    }
}
