//! Method (b) of the comparison (paper sec. III): Shi-Tomasi corners detected in the keyframe
//! (`goodFeaturesToTrack`), tracked into each new image with pyramidal Lucas-Kanade
//! (`calcOpticalFlowPyrLK`) started from the predicted motion (so the search is small even far
//! from the keyframe); the keyframe's pyramid is built once. The motion fit (RANSAC
//! `estimateAffinePartial2D` on the floor) is the odometry's.

use opencv::core::{self, Mat, Point2f, Size, TermCriteria, Vector};
use opencv::prelude::*;
use opencv::{imgproc, video};

use super::{Correspondences, MotionEstimator};
use crate::camera::{apply_affine, invert_affine};
use crate::error::{CvContext, VoError};

/// Corners + pyramidal LK.
pub struct LkFlow {
    max_corners: i32,
    window: Size,
    levels: i32,
    key_pyramid: Vector<Mat>,
    key_points: Vector<Point2f>,
    size: Size,
    /// Corners are detected only where their whole window is inside the image (255), cached
    /// per image size.
    inner_mask: Mat,
}

impl LkFlow {
    /// `max_corners` per keyframe, LK window edge (px, odd), pyramid levels above the image.
    pub fn new(max_corners: usize, window_px: i32, levels: i32) -> Self {
        Self {
            max_corners: max_corners as i32,
            window: Size::new(window_px, window_px),
            levels,
            key_pyramid: Vector::new(),
            key_points: Vector::new(),
            size: Size::default(),
            inner_mask: Mat::default(),
        }
    }

    /// Distance from the image edge (px) a point needs for its whole LK window (and the
    /// bilinear neighbour) to lie inside the image. Nearer the edge, LK reads the pyramid's
    /// reflected border, whose content moves like the mirrored interior: in a turn it moves
    /// slower than the point, and the rotation is under-read (measured: -0.25 % of the rotation
    /// with a 15 px window, `docs/visual_odometry.md`).
    pub fn border_margin_px(&self) -> i32 {
        (self.window.width - 1) / 2 + 1
    }

    fn ensure_mask(&mut self, size: Size) -> Result<(), VoError> {
        if self.inner_mask.size().cv("Mat::size")? == size {
            return Ok(());
        }
        let m = self.border_margin_px();
        let mut mask = Mat::new_size_with_default(size, core::CV_8UC1, core::Scalar::all(0.0)).cv("Mat::new")?;
        if size.width > 2 * m && size.height > 2 * m {
            let inner = core::Rect::new(m, m, size.width - 2 * m, size.height - 2 * m);
            mask.roi_mut(inner).cv("roi_mut")?.set_to(&core::Scalar::all(255.0), &core::no_array()).cv("setTo")?;
        }
        self.inner_mask = mask;
        Ok(())
    }
}

impl MotionEstimator for LkFlow {
    fn name(&self) -> &'static str {
        "lk_flow"
    }

    fn set_keyframe(&mut self, image: &Mat) -> Result<(), VoError> {
        let mut corners = Vector::<Point2f>::new();
        let min_distance = f64::from(image.cols().min(image.rows())) / 20.0;
        self.ensure_mask(image.size().cv("Mat::size")?)?;
        imgproc::good_features_to_track(
            image,
            &mut corners,
            self.max_corners,
            0.01,
            min_distance,
            &self.inner_mask,
            5,
            false,
            0.04,
        )
        .cv("goodFeaturesToTrack")?;
        let mut pyramid = Vector::<Mat>::new();
        video::build_optical_flow_pyramid(
            image,
            &mut pyramid,
            self.window,
            self.levels,
            true,
            core::BORDER_REFLECT_101,
            core::BORDER_CONSTANT,
            true,
        )
        .cv("buildOpticalFlowPyramid")?;
        self.key_pyramid = pyramid;
        self.key_points = corners;
        self.size = image.size().cv("Mat::size")?;
        Ok(())
    }

    fn track(
        &mut self,
        image: &Mat,
        key_px_from_current_px: &[f64; 6],
    ) -> Result<Result<Correspondences, String>, VoError> {
        if self.key_points.is_empty() {
            return Ok(Err("no corners in the keyframe".into()));
        }
        let Some(current_from_key) = invert_affine(key_px_from_current_px) else {
            return Ok(Err("singular prediction".into()));
        };
        let mut guess = Vector::<Point2f>::with_capacity(self.key_points.len());
        for p in &self.key_points {
            let (u, v) = apply_affine(&current_from_key, f64::from(p.x), f64::from(p.y));
            guess.push(Point2f::new(u as f32, v as f32));
        }
        let mut status = Vector::<u8>::new();
        let mut err = Vector::<f32>::new();
        let criteria =
            TermCriteria::new(core::TermCriteria_COUNT + core::TermCriteria_EPS, 20, 0.01).cv("TermCriteria")?;
        video::calc_optical_flow_pyr_lk(
            &self.key_pyramid,
            image,
            &self.key_points,
            &mut guess,
            &mut status,
            &mut err,
            self.window,
            self.levels,
            criteria,
            video::OPTFLOW_USE_INITIAL_FLOW,
            1e-4,
        )
        .cv("calcOpticalFlowPyrLK")?;
        // Only points whose window stayed inside the image (see `border_margin_px`).
        let m = f64::from(self.border_margin_px());
        let (w, h) = (f64::from(self.size.width), f64::from(self.size.height));
        let mut out = Correspondences::default();
        for ((k, c), s) in self.key_points.iter().zip(guess.iter()).zip(status.iter()) {
            let (u, v) = (f64::from(c.x), f64::from(c.y));
            if s == 1 && u >= m && v >= m && u <= w - 1.0 - m && v <= h - 1.0 - m {
                out.key_px.push([f64::from(k.x), f64::from(k.y)]);
                out.current_px.push([u, v]);
            }
        }
        Ok(Ok(out))
    }
}
