//! Method (a) of the comparison (paper sec. III): phase correlation, coarse to fine.
//! 1. Rotation: the magnitude spectra of the keyframe and the image (centre square, Hanning
//!    window, `dft`, log magnitude, centred) are resampled to log-polar (`warpPolar`); their
//!    phase correlation (`phaseCorrelate`) shifts along the angle axis by the rotation (the
//!    spectrum ignores translation; its 180 deg symmetry is resolved with the prediction).
//! 2. The image is derotated (`warpAffine`, bilinear) and phase-correlated with the keyframe
//!    (Hanning window) for the translation.
//! 3. Fine step: a 3 x 3 grid of patches inside the overlap, each phase-correlated at its
//!    predicted place, gives point correspondences whose fit (the odometry's RANSAC) refines
//!    rotation and translation well below the log-polar's angular resolution.

use opencv::core::{self, Mat, Point2f, Rect, Scalar, Size, Vector};
use opencv::imgproc;
use opencv::prelude::*;

use super::{Correspondences, MotionEstimator};
use crate::camera::apply_affine;
use crate::error::{CvContext, VoError};

const ANGLE_BINS: i32 = 360;
/// A global response at least this strong needs no rotation search.
const STRONG_RESPONSE: f64 = 0.3;
/// The log-polar rotation is used only this close to the prediction (rad).
const LOG_POLAR_TRUST_RAD: f64 = 0.26;
/// The patches are re-matched after derotating by their own rotation when it differs from the
/// coarse one by more than this (rad, 0.3 deg).
const REFINE_ABOVE_RAD: f64 = 0.005;

/// Log-polar + patch phase correlation.
pub struct PhaseCorrelation {
    patch_px: i32,
    min_response: f64,
    size: Size,
    square: Rect,
    hann_full: Mat,
    hann_square: Mat,
    hann_patch: Mat,
    /// Reddy-Chatterji high-pass on the centred spectrum of the centre square.
    high_pass: Mat,
    key: Mat,
    key_log_polar: Mat,
    has_key: bool,
}

impl PhaseCorrelation {
    /// For `width` x `height` images, `patch_px` patches, refusing responses below
    /// `min_response`.
    pub fn new(width: u32, height: u32, patch_px: i32, min_response: f64) -> Result<Self, VoError> {
        let size = Size::new(width as i32, height as i32);
        let side = (size.width.min(size.height) / 2) * 2;
        let square = Rect::new((size.width - side) / 2, (size.height - side) / 2, side, side);
        let mut hann_full = Mat::default();
        imgproc::create_hanning_window(&mut hann_full, size, core::CV_32F).cv("createHanningWindow")?;
        let mut hann_square = Mat::default();
        imgproc::create_hanning_window(&mut hann_square, Size::new(side, side), core::CV_32F)
            .cv("createHanningWindow")?;
        let mut hann_patch = Mat::default();
        imgproc::create_hanning_window(&mut hann_patch, Size::new(patch_px, patch_px), core::CV_32F)
            .cv("createHanningWindow")?;
        let mut high_pass =
            Mat::new_rows_cols_with_default(side, side, core::CV_32F, Scalar::all(0.0)).cv("Mat::new")?;
        for r in 0..side {
            for c in 0..side {
                // Centred frequency in cycles per pixel, -0.5..0.5.
                let fy = f64::from(r - side / 2) / f64::from(side);
                let fx = f64::from(c - side / 2) / f64::from(side);
                let x = (std::f64::consts::PI * fx).cos() * (std::f64::consts::PI * fy).cos();
                *high_pass.at_2d_mut::<f32>(r, c).cv("at_2d_mut")? = ((1.0 - x) * (2.0 - x)) as f32;
            }
        }
        Ok(Self {
            high_pass,
            patch_px,
            min_response,
            size,
            square,
            hann_full,
            hann_square,
            hann_patch,
            key: Mat::default(),
            key_log_polar: Mat::default(),
            has_key: false,
        })
    }

    /// Log-polar resampling of the centred log-magnitude spectrum of the centre square.
    fn log_polar_spectrum(&self, image_f32: &Mat) -> Result<Mat, VoError> {
        let roi = image_f32.roi(self.square).cv("roi")?;
        let mut windowed = Mat::default();
        core::multiply(&roi, &self.hann_square, &mut windowed, 1.0, -1).cv("multiply")?;
        let mut spectrum = Mat::default();
        core::dft(&windowed, &mut spectrum, core::DFT_COMPLEX_OUTPUT, 0).cv("dft")?;
        let mut planes = Vector::<Mat>::new();
        core::split(&spectrum, &mut planes).cv("split")?;
        let mut mag = Mat::default();
        core::magnitude(&planes.get(0).cv("re")?, &planes.get(1).cv("im")?, &mut mag).cv("magnitude")?;
        let mut mag1 = Mat::default();
        core::add(&mag, &Scalar::all(1.0), &mut mag1, &core::no_array(), -1).cv("add")?;
        let mut log_mag = Mat::default();
        core::log(&mag1, &mut log_mag).cv("log")?;
        let shifted = fft_shift(&log_mag)?;
        let mut centred = Mat::default();
        core::multiply(&shifted, &self.high_pass, &mut centred, 1.0, -1).cv("multiply")?;
        let side = self.square.width;
        let centre = Point2f::new(side as f32 / 2.0, side as f32 / 2.0);
        let mut polar = Mat::default();
        imgproc::warp_polar(
            &centred,
            &mut polar,
            Size::new(side / 2, ANGLE_BINS),
            centre,
            f64::from(side) / 2.0,
            imgproc::INTER_LINEAR + imgproc::WARP_POLAR_LOG,
        )
        .cv("warpPolar")?;
        Ok(polar)
    }
}

impl PhaseCorrelation {
    /// The log-polar rotation estimate (mod 180 deg, nearest to `predicted`), if within
    /// [`LOG_POLAR_TRUST_RAD`] of it.
    fn log_polar_rotation(&self, cur: &Mat, predicted: f64) -> Result<Option<f64>, VoError> {
        let cur_lp = self.log_polar_spectrum(cur)?;
        let shift = imgproc::phase_correlate(&self.key_log_polar, &cur_lp, &core::no_array(), None)
            .cv("phaseCorrelate (log-polar)")?;
        let measured = -shift.y * 2.0 * std::f64::consts::PI / f64::from(ANGLE_BINS);
        let pi = std::f64::consts::PI;
        let nearest = [measured, measured + pi, measured - pi]
            .into_iter()
            .map(|a| predicted + wrap(a - predicted))
            .min_by(|a, b| (a - predicted).abs().total_cmp(&(b - predicted).abs()))
            .unwrap_or(measured);
        Ok(((nearest - predicted).abs() < LOG_POLAR_TRUST_RAD).then_some(nearest))
    }

    /// Patch correspondences (keyframe px, current px) for `aligned` = the image derotated by
    /// `angle`, globally shifted by `t` from the keyframe.
    fn patches(
        &self,
        aligned: &Mat,
        centre: (f64, f64),
        angle: f64,
        t: (f64, f64),
    ) -> Result<Correspondences, VoError> {
        // aligned(x) = key(x - t): key pixel k is seen at aligned pixel k + t.
        // Patches on a 3 x 3 grid of keyframe positions whose match lies inside the image.
        let p = self.patch_px;
        let half = f64::from(p) / 2.0;
        let (w, h) = (f64::from(self.size.width), f64::from(self.size.height));
        let inv_rot = rotation_about(centre, -angle);
        let mut out = Correspondences::default();
        for gy in 0..3 {
            for gx in 0..3 {
                let kx0 = ((w - f64::from(p)) * f64::from(gx) / 2.0).round();
                let ky0 = ((h - f64::from(p)) * f64::from(gy) / 2.0).round();
                let ax0 = (kx0 + t.0).round();
                let ay0 = (ky0 + t.1).round();
                if ax0 < 0.0 || ay0 < 0.0 || ax0 + f64::from(p) > w || ay0 + f64::from(p) > h {
                    continue;
                }
                let kp = self.key.roi(Rect::new(kx0 as i32, ky0 as i32, p, p)).cv("roi")?.try_clone().cv("clone")?;
                let ap = aligned.roi(Rect::new(ax0 as i32, ay0 as i32, p, p)).cv("roi")?.try_clone().cv("clone")?;
                let mut r = 0.0;
                let d =
                    imgproc::phase_correlate(&kp, &ap, &self.hann_patch, Some(&mut r)).cv("phaseCorrelate (patch)")?;
                if r < self.min_response || d.x.abs() > half / 2.0 || d.y.abs() > half / 2.0 {
                    continue;
                }
                // Patch centres: key (k0 + half - 0.5), aligned (a0 + half - 0.5 + d).
                let key_pt = [kx0 + half - 0.5, ky0 + half - 0.5];
                let (au, av) = (ax0 + half - 0.5 + d.x, ay0 + half - 0.5 + d.y);
                let (cu, cv) = apply_affine(&inv_rot, au, av);
                out.key_px.push(key_pt);
                out.current_px.push([cu, cv]);
            }
        }
        Ok(out)
    }

    /// Derotates `cur` by `angle` about `centre` and phase-correlates it with the keyframe:
    /// (angle, derotated image, shift, response).
    fn global_at(&self, cur: &Mat, centre: (f64, f64), angle: f64) -> Result<(f64, Mat, core::Point2d, f64), VoError> {
        let rot = rotation_about(centre, angle);
        let mut aligned = Mat::default();
        imgproc::warp_affine(
            cur,
            &mut aligned,
            &to_mat(&rot)?,
            self.size,
            imgproc::INTER_LINEAR,
            core::BORDER_REFLECT,
            Scalar::all(0.0),
        )
        .cv("warpAffine")?;
        let mut response = 0.0;
        let shift = imgproc::phase_correlate(&self.key, &aligned, &self.hann_full, Some(&mut response))
            .cv("phaseCorrelate (global)")?;
        Ok((angle, aligned, shift, response))
    }
}

/// The rotation (rad) that maps the current points onto the keyframe points (closed-form 2-D
/// least squares over the centred sets), or None with fewer than 3 points.
fn rotation_of(c: &Correspondences) -> Option<f64> {
    let n = c.key_px.len();
    if n < 3 {
        return None;
    }
    let mean = |pts: &[[f64; 2]]| {
        let (sx, sy) = pts.iter().fold((0.0, 0.0), |(a, b), p| (a + p[0], b + p[1]));
        (sx / n as f64, sy / n as f64)
    };
    let (mk, mc) = (mean(&c.key_px), mean(&c.current_px));
    let (mut dot, mut cross) = (0.0, 0.0);
    for (k, p) in c.key_px.iter().zip(&c.current_px) {
        let (kx, ky, px, py) = (k[0] - mk.0, k[1] - mk.1, p[0] - mc.0, p[1] - mc.1);
        dot += px * kx + py * ky;
        cross += px * ky - py * kx;
    }
    Some(cross.atan2(dot))
}

/// Swaps the quadrants so that the zero frequency is at the centre (even sizes).
fn fft_shift(m: &Mat) -> Result<Mat, VoError> {
    let (w, h) = (m.cols() / 2, m.rows() / 2);
    let mut out = Mat::new_rows_cols_with_default(2 * h, 2 * w, m.typ(), Scalar::all(0.0)).cv("Mat::new")?;
    for (src, dst) in [
        (Rect::new(0, 0, w, h), Rect::new(w, h, w, h)),
        (Rect::new(w, h, w, h), Rect::new(0, 0, w, h)),
        (Rect::new(w, 0, w, h), Rect::new(0, h, w, h)),
        (Rect::new(0, h, w, h), Rect::new(w, 0, w, h)),
    ] {
        let s = m.roi(src).cv("roi")?;
        let mut d = out.roi_mut(dst).cv("roi_mut")?;
        s.copy_to(&mut d).cv("copyTo")?;
    }
    Ok(out)
}

/// Rotation by `angle_rad` about `centre` as a row-major 2x3 affine (x right, y down: positive
/// angles turn +x towards +y).
fn rotation_about(centre: (f64, f64), angle_rad: f64) -> [f64; 6] {
    let (s, c) = angle_rad.sin_cos();
    [c, -s, centre.0 - c * centre.0 + s * centre.1, s, c, centre.1 - s * centre.0 - c * centre.1]
}

fn to_mat(a: &[f64; 6]) -> Result<Mat, VoError> {
    let mut m = Mat::new_rows_cols_with_default(2, 3, core::CV_64F, Scalar::all(0.0)).cv("Mat::new")?;
    for (i, v) in a.iter().enumerate() {
        *m.at_2d_mut::<f64>((i / 3) as i32, (i % 3) as i32).cv("at_2d_mut")? = *v;
    }
    Ok(m)
}

/// Wraps an angle to (-pi, pi].
fn wrap(a: f64) -> f64 {
    let t = a.rem_euclid(2.0 * std::f64::consts::PI);
    if t > std::f64::consts::PI {
        t - 2.0 * std::f64::consts::PI
    } else {
        t
    }
}

impl MotionEstimator for PhaseCorrelation {
    fn name(&self) -> &'static str {
        "phase_correlation"
    }

    fn set_keyframe(&mut self, image: &Mat) -> Result<(), VoError> {
        let mut f = Mat::default();
        image.convert_to(&mut f, core::CV_32F, 1.0, 0.0).cv("convertTo")?;
        self.key_log_polar = self.log_polar_spectrum(&f)?;
        self.key = f;
        self.has_key = true;
        Ok(())
    }

    fn track(
        &mut self,
        image: &Mat,
        key_px_from_current_px: &[f64; 6],
    ) -> Result<Result<Correspondences, String>, VoError> {
        if !self.has_key {
            return Ok(Err("no keyframe".into()));
        }
        let mut cur = Mat::default();
        image.convert_to(&mut cur, core::CV_32F, 1.0, 0.0).cv("convertTo")?;
        // 1. Rotation candidates: the prediction first; if its global match is weak, the
        //    log-polar measurement (mod 180 deg, taken only within 15 deg of the prediction),
        //    then a +-4, +-8 deg search around the prediction. The best global response wins.
        let predicted = key_px_from_current_px[3].atan2(key_px_from_current_px[0]);
        let centre = (f64::from(self.size.width - 1) / 2.0, f64::from(self.size.height - 1) / 2.0);
        let mut best = self.global_at(&cur, centre, predicted)?;
        if best.3 < STRONG_RESPONSE {
            let mut candidates = Vec::with_capacity(5);
            if let Some(a) = self.log_polar_rotation(&cur, predicted)? {
                candidates.push(a);
            }
            for d in [-4.0f64, 4.0, -8.0, 8.0] {
                candidates.push(predicted + d.to_radians());
            }
            for a in candidates {
                let c = self.global_at(&cur, centre, a)?;
                if c.3 > best.3 {
                    best = c;
                }
                if best.3 >= STRONG_RESPONSE {
                    break;
                }
            }
        }
        let (angle, aligned, global, response) = best;
        if response < self.min_response {
            return Ok(Err(format!("phase correlation response {response:.3} < {:.3}", self.min_response)));
        }
        let mut out = self.patches(&aligned, centre, angle, (global.x, global.y))?;
        // One refinement: derotate by the rotation the patches imply, if it differs.
        if let Some(total) = rotation_of(&out) {
            let d = wrap(total - angle);
            if d.abs() > REFINE_ABOVE_RAD {
                let (angle2, aligned2, global2, response2) = self.global_at(&cur, centre, angle + d)?;
                if response2 >= self.min_response {
                    let again = self.patches(&aligned2, centre, angle2, (global2.x, global2.y))?;
                    if again.key_px.len() >= out.key_px.len() {
                        out = again;
                    }
                }
            }
        }
        if out.key_px.len() < 3 {
            return Ok(Err(format!("only {} patches matched", out.key_px.len())));
        }
        Ok(Ok(out))
    }
}
