//! Configuration of the visual odometry (paper sec. III): the method, the keyframe policy, the
//! image quality gates, the base's motion limits and the covariance model. `Default` is the
//! measured choice (`docs/visual_odometry.md`); `validate()` names the bad field.

use serde::Deserialize;

use crate::error::VoError;

/// Which image-to-image motion estimator runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Method {
    /// Phase correlation: rotation from a log-polar phase correlation of the magnitude
    /// spectra, then translation and a fine rotation from phase-correlated patches.
    PhaseCorrelation,
    /// Shi-Tomasi corners tracked with pyramidal Lucas-Kanade, motion by RANSAC.
    LkFlow,
}

/// The base's documented motion limits: a frame implying faster motion is refused.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MotionLimits {
    /// Largest planar speed of the base (m/s). Default 1.3 (an omnidirectional base of this
    /// class; the base simulation's limit).
    pub max_speed_m_per_s: f64,
    /// Largest yaw rate (rad/s). Default 1.5708 (90 deg/s).
    pub max_yaw_rate_rad_per_s: f64,
    /// Tolerance on top of the limits, as a fraction. Default 0.25.
    pub margin_fraction: f64,
    /// Tolerance for estimation noise on a single frame: translation (m). Default 0.002.
    pub slack_m: f64,
    /// Tolerance for estimation noise on a single frame: rotation (rad). Default 0.0087 (0.5 deg).
    pub slack_rad: f64,
}

impl Default for MotionLimits {
    fn default() -> Self {
        Self {
            max_speed_m_per_s: 1.3,
            max_yaw_rate_rad_per_s: std::f64::consts::FRAC_PI_2,
            margin_fraction: 0.25,
            slack_m: 0.002,
            slack_rad: 0.0087,
        }
    }
}

/// Image quality gates: a frame failing one is skipped before matching.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct QualityGates {
    /// Mean grey value below this is "too dark" (DN). Default 20.
    pub min_mean_dn: f64,
    /// Fraction of pixels >= 250 DN above this is "saturated". Default 0.2.
    pub max_saturated_fraction: f64,
    /// Texture measure (standard deviation of the Laplacian of the half-resolution image, DN)
    /// below this is "textureless". Default 6 (sensor noise alone gives ~3, the floor 15-40).
    pub min_texture_dn: f64,
}

impl Default for QualityGates {
    fn default() -> Self {
        Self { min_mean_dn: 20.0, max_saturated_fraction: 0.2, min_texture_dn: 6.0 }
    }
}

/// Covariance model (nav_msgs/Odometry order x, y, z, roll, pitch, yaw).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CovarianceModel {
    /// Position standard deviation at the start (m). Default 0.001.
    pub initial_position_std_m: f64,
    /// Position standard deviation grows by this fraction of the distance travelled. Default
    /// 0.005 (the 0.5 % drift bound).
    pub position_std_per_m: f64,
    /// Heading standard deviation at the start (rad). Default 0.001.
    pub initial_yaw_std_rad: f64,
    /// Heading standard deviation grows by this fraction of the rotation turned. Default 0.005.
    pub yaw_std_per_rad: f64,
    /// ... and by this much per metre travelled (rad/m). Default 0.0017 (0.1 deg/m).
    pub yaw_std_per_m: f64,
    /// Position variance added per skipped frame (m^2). Default 4e-6 ((2 mm)^2).
    pub position_var_per_bad_frame_m2: f64,
    /// Heading variance added per skipped frame (rad^2). Default 3e-6 ((0.1 deg)^2).
    pub yaw_var_per_bad_frame_rad2: f64,
    /// Position variance added when tracking is lost and restarted (m^2). Default 0.01
    /// ((10 cm)^2: the motion during the gap is unknown).
    pub position_var_per_loss_m2: f64,
    /// Heading variance added when tracking is lost (rad^2). Default 0.0076 ((5 deg)^2).
    pub yaw_var_per_loss_rad2: f64,
    /// Variance of z, roll and pitch (m^2, rad^2): fixed by the planar floor. Default 1e-6.
    pub planar_var: f64,
}

impl Default for CovarianceModel {
    fn default() -> Self {
        Self {
            initial_position_std_m: 0.001,
            position_std_per_m: 0.005,
            initial_yaw_std_rad: 0.001,
            yaw_std_per_rad: 0.005,
            yaw_std_per_m: 0.0017,
            position_var_per_bad_frame_m2: 4e-6,
            yaw_var_per_bad_frame_rad2: 3e-6,
            position_var_per_loss_m2: 0.01,
            yaw_var_per_loss_rad2: 0.0076,
            planar_var: 1e-6,
        }
    }
}

/// Configuration of [`crate::VisualOdometry`].
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct VoConfig {
    /// The estimator (see [`Method`]). Default `lk_flow` (measured better:
    /// `docs/visual_odometry.md`).
    pub method: Method,
    /// A new keyframe is taken when the image has moved more than this fraction of the smaller
    /// image side from the keyframe (0 = every frame is a keyframe: frame-to-frame). Default 0.25.
    pub keyframe_max_shift_fraction: f64,
    /// ... or rotated more than this from the keyframe (rad). Default 0.07 (4 deg; 8 deg
    /// measured worse: 2.58 vs 2.47 deg of heading error over the `vo_bench` path).
    pub keyframe_max_rotation_rad: f64,
    /// ... or fewer than this many inliers supported the match. Default 40.
    pub keyframe_min_inliers: usize,
    /// A match with fewer inliers than this is refused ("no match"). Default 12 (LK) and the
    /// phase-correlation patches need all but one of theirs.
    pub min_inliers: usize,
    /// RANSAC inlier threshold on the floor (m). Default 0.0015 (1.5 px at 1 mm/px).
    pub ransac_threshold_m: f64,
    /// A match whose fitted scale differs from 1 by more than this is refused. Default 0.03.
    pub max_scale_error: f64,
    /// Phase correlation: a response below this is refused. Default 0.05.
    pub min_phase_response: f64,
    /// No good frame for longer than this is a gap (s); a failed match after a gap restarts
    /// tracking from the current frame (the motion in between is lost). Default 0.5.
    pub max_gap_s: f64,
    /// LK: corners detected per keyframe. Default 120.
    pub lk_max_corners: usize,
    /// LK: window edge (px). Default 15.
    pub lk_window_px: i32,
    /// LK: pyramid levels above the base image. Default 3.
    pub lk_pyramid_levels: i32,
    /// Phase correlation: patch edge for the fine step (px). Default 48.
    pub phase_patch_px: i32,
    /// Motion limits of the base.
    pub limits: MotionLimits,
    /// Image quality gates.
    pub quality: QualityGates,
    /// Covariance model.
    pub covariance: CovarianceModel,
}

impl Default for VoConfig {
    fn default() -> Self {
        Self {
            method: Method::LkFlow,
            keyframe_max_shift_fraction: 0.25,
            keyframe_max_rotation_rad: 0.07,
            keyframe_min_inliers: 40,
            min_inliers: 12,
            ransac_threshold_m: 0.0015,
            max_scale_error: 0.03,
            min_phase_response: 0.05,
            max_gap_s: 0.5,
            lk_max_corners: 120,
            lk_window_px: 15,
            lk_pyramid_levels: 3,
            phase_patch_px: 48,
            limits: MotionLimits::default(),
            quality: QualityGates::default(),
            covariance: CovarianceModel::default(),
        }
    }
}

impl VoConfig {
    /// The default with another method.
    pub fn with_method(method: Method) -> Self {
        Self { method, ..Self::default() }
    }

    /// Checks every field; the error names the first bad one.
    pub fn validate(&self) -> Result<(), VoError> {
        let bad = |field: &str, reason: String| Err(VoError::InvalidConfig { field: field.into(), reason });
        let non_negative = [
            ("keyframe_max_shift_fraction", self.keyframe_max_shift_fraction),
            ("keyframe_max_rotation_rad", self.keyframe_max_rotation_rad),
            ("ransac_threshold_m", self.ransac_threshold_m),
            ("max_scale_error", self.max_scale_error),
            ("min_phase_response", self.min_phase_response),
            ("max_gap_s", self.max_gap_s),
            ("limits.margin_fraction", self.limits.margin_fraction),
            ("limits.slack_m", self.limits.slack_m),
            ("limits.slack_rad", self.limits.slack_rad),
            ("quality.min_mean_dn", self.quality.min_mean_dn),
            ("quality.max_saturated_fraction", self.quality.max_saturated_fraction),
            ("quality.min_texture_dn", self.quality.min_texture_dn),
            ("covariance.initial_position_std_m", self.covariance.initial_position_std_m),
            ("covariance.position_std_per_m", self.covariance.position_std_per_m),
            ("covariance.initial_yaw_std_rad", self.covariance.initial_yaw_std_rad),
            ("covariance.yaw_std_per_rad", self.covariance.yaw_std_per_rad),
            ("covariance.yaw_std_per_m", self.covariance.yaw_std_per_m),
            ("covariance.position_var_per_bad_frame_m2", self.covariance.position_var_per_bad_frame_m2),
            ("covariance.yaw_var_per_bad_frame_rad2", self.covariance.yaw_var_per_bad_frame_rad2),
            ("covariance.position_var_per_loss_m2", self.covariance.position_var_per_loss_m2),
            ("covariance.yaw_var_per_loss_rad2", self.covariance.yaw_var_per_loss_rad2),
            ("covariance.planar_var", self.covariance.planar_var),
        ];
        for (name, v) in non_negative {
            if !(v.is_finite() && v >= 0.0) {
                return bad(name, format!("{v} must be finite and >= 0"));
            }
        }
        for (name, v) in [
            ("limits.max_speed_m_per_s", self.limits.max_speed_m_per_s),
            ("limits.max_yaw_rate_rad_per_s", self.limits.max_yaw_rate_rad_per_s),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return bad(name, format!("{v} must be finite and > 0"));
            }
        }
        if self.keyframe_max_shift_fraction > 0.6 {
            return bad(
                "keyframe_max_shift_fraction",
                format!("{} > 0.6 leaves too little overlap", self.keyframe_max_shift_fraction),
            );
        }
        if self.min_inliers < 3 {
            return bad("min_inliers", format!("{} < 3", self.min_inliers));
        }
        if self.lk_max_corners < self.min_inliers {
            return bad("lk_max_corners", format!("{} < min_inliers {}", self.lk_max_corners, self.min_inliers));
        }
        if !(5..=61).contains(&self.lk_window_px) || self.lk_window_px % 2 == 0 {
            return bad("lk_window_px", format!("{} must be odd in 5..=61", self.lk_window_px));
        }
        if !(0..=6).contains(&self.lk_pyramid_levels) {
            return bad("lk_pyramid_levels", format!("{} not in 0..=6", self.lk_pyramid_levels));
        }
        if !(16..=256).contains(&self.phase_patch_px) {
            return bad("phase_patch_px", format!("{} not in 16..=256", self.phase_patch_px));
        }
        Ok(())
    }
}
