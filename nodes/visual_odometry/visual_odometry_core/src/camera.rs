//! The floor camera's geometry for the visual odometry (paper sec. III): intrinsics from
//! `camera_info` (K, no distortion) and the fixed extrinsics `base_from_camera` (the URDF's
//! `base_link` -> `floor_camera_optical_frame`). Maps pixels to floor points in `base_link` (the
//! ray through the pixel meets the floor plane z = 0 of `base_link`) and back, exactly for any
//! mounting that sees the floor (a homography), so the motion is estimated in metres on the floor.

use nalgebra::{Isometry2, Isometry3, Point2, Point3, Vector3};

use crate::error::VoError;

/// Pinhole intrinsics (OpenCV convention: pixel centres at integers).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CameraIntrinsics {
    /// Image width (px).
    pub width_px: u32,
    /// Image height (px).
    pub height_px: u32,
    /// Focal length x (px).
    pub fx_px: f64,
    /// Focal length y (px).
    pub fy_px: f64,
    /// Principal point x (px).
    pub cx_px: f64,
    /// Principal point y (px).
    pub cy_px: f64,
}

impl CameraIntrinsics {
    /// From a `sensor_msgs/CameraInfo`'s width, height and row-major K.
    pub fn from_camera_info(width_px: u32, height_px: u32, k: &[f64; 9]) -> Result<Self, VoError> {
        let c = Self { width_px, height_px, fx_px: k[0], fy_px: k[4], cx_px: k[2], cy_px: k[5] };
        if k[1] != 0.0 || k[3] != 0.0 || k[6] != 0.0 || k[7] != 0.0 || k[8] != 1.0 {
            return Err(VoError::InvalidIntrinsics { reason: format!("K is not [fx 0 cx; 0 fy cy; 0 0 1]: {k:?}") });
        }
        c.validate()?;
        Ok(c)
    }

    /// Checks the numbers.
    pub fn validate(&self) -> Result<(), VoError> {
        if self.width_px < 32 || self.height_px < 32 {
            return Err(VoError::InvalidIntrinsics {
                reason: format!("{} x {} px is too small (>= 32 x 32)", self.width_px, self.height_px),
            });
        }
        let ok = |v: f64| v.is_finite() && v > 0.0;
        if !(ok(self.fx_px) && ok(self.fy_px) && ok(self.cx_px) && ok(self.cy_px)) {
            return Err(VoError::InvalidIntrinsics {
                reason: format!(
                    "fx {} fy {} cx {} cy {} must be finite and > 0",
                    self.fx_px, self.fy_px, self.cx_px, self.cy_px
                ),
            });
        }
        Ok(())
    }
}

/// Intrinsics + extrinsics: pixel <-> floor point in `base_link`.
#[derive(Debug, Clone, PartialEq)]
pub struct FloorCameraModel {
    intrinsics: CameraIntrinsics,
    base_from_camera: Isometry3<f64>,
    /// Floor metres per pixel at the principal point (for pixel-scale thresholds).
    metres_per_px: f64,
}

impl FloorCameraModel {
    /// Fails if the intrinsics are bad or a corner pixel does not see the floor.
    pub fn new(intrinsics: CameraIntrinsics, base_from_camera: Isometry3<f64>) -> Result<Self, VoError> {
        intrinsics.validate()?;
        let mut m = Self { intrinsics, base_from_camera, metres_per_px: 0.0 };
        let (w, h) = (f64::from(intrinsics.width_px), f64::from(intrinsics.height_px));
        for (u, v) in [(0.0, 0.0), (w - 1.0, 0.0), (0.0, h - 1.0), (w - 1.0, h - 1.0)] {
            m.floor_from_pixel(u, v)?;
        }
        let a = m.floor_from_pixel(intrinsics.cx_px, intrinsics.cy_px)?;
        let b = m.floor_from_pixel(intrinsics.cx_px + 1.0, intrinsics.cy_px)?;
        m.metres_per_px = (b - a).norm();
        Ok(m)
    }

    /// The intrinsics.
    pub fn intrinsics(&self) -> &CameraIntrinsics {
        &self.intrinsics
    }

    /// Floor distance of one pixel at the principal point (m).
    pub fn metres_per_px(&self) -> f64 {
        self.metres_per_px
    }

    /// The floor point (x, y in `base_link`, m) seen at pixel (u, v).
    pub fn floor_from_pixel(&self, u_px: f64, v_px: f64) -> Result<Point2<f64>, VoError> {
        let c = &self.intrinsics;
        let ray_cam = Vector3::new((u_px - c.cx_px) / c.fx_px, (v_px - c.cy_px) / c.fy_px, 1.0);
        let ray = self.base_from_camera.rotation * ray_cam;
        let origin = self.base_from_camera.translation.vector;
        if !(origin.z > 0.0 && ray.z < -1e-9) {
            return Err(VoError::FloorNotInView { u_px, v_px, ray_z: ray.z, height_m: origin.z });
        }
        let s = -origin.z / ray.z;
        Ok(Point2::new(origin.x + s * ray.x, origin.y + s * ray.y))
    }

    /// The pixel (u, v) that sees the floor point (x, y) of `base_link`.
    pub fn pixel_from_floor(&self, floor_m: &Point2<f64>) -> Point2<f64> {
        let p = self.base_from_camera.inverse_transform_point(&Point3::new(floor_m.x, floor_m.y, 0.0));
        let c = &self.intrinsics;
        Point2::new(c.fx_px * p.x / p.z + c.cx_px, c.fy_px * p.y / p.z + c.cy_px)
    }

    /// The image motion of a base motion: the 2x3 affine (row-major) taking a current pixel to
    /// the keyframe pixel that sees the same floor point, when the base moved by
    /// `key_from_current` (fitted through three pixels; exact for a camera looking straight
    /// down, a close approximation otherwise; used only as a prediction).
    pub fn key_px_from_current_px(&self, key_from_current: &Isometry2<f64>) -> [f64; 6] {
        let c = &self.intrinsics;
        let (w, h) = (f64::from(c.width_px), f64::from(c.height_px));
        let src = [(0.25 * w, 0.25 * h), (0.75 * w, 0.25 * h), (0.25 * w, 0.75 * h)];
        let mut dst = [(0.0, 0.0); 3];
        for (d, &(u, v)) in dst.iter_mut().zip(&src) {
            let q = match self.floor_from_pixel(u, v) {
                Ok(f) => self.pixel_from_floor(&(key_from_current * f)),
                Err(_) => Point2::new(u, v),
            };
            *d = (q.x, q.y);
        }
        // Solve [a b tx; c d ty] from the three pairs (src differs along u, then along v).
        let du = (dst[1].0 - dst[0].0, dst[1].1 - dst[0].1);
        let dv = (dst[2].0 - dst[0].0, dst[2].1 - dst[0].1);
        let (su, sv) = (src[1].0 - src[0].0, src[2].1 - src[0].1);
        let (a, b) = (du.0 / su, dv.0 / sv);
        let (cc, d) = (du.1 / su, dv.1 / sv);
        let tx = dst[0].0 - a * src[0].0 - b * src[0].1;
        let ty = dst[0].1 - cc * src[0].0 - d * src[0].1;
        [a, b, tx, cc, d, ty]
    }
}

/// Applies a row-major 2x3 affine to a point.
pub fn apply_affine(m: &[f64; 6], u: f64, v: f64) -> (f64, f64) {
    (m[0] * u + m[1] * v + m[2], m[3] * u + m[4] * v + m[5])
}

/// Inverts a row-major 2x3 affine (None if singular).
pub fn invert_affine(m: &[f64; 6]) -> Option<[f64; 6]> {
    let det = m[0] * m[4] - m[1] * m[3];
    if !det.is_finite() || det.abs() < 1e-12 {
        return None;
    }
    let (a, b, c, d) = (m[4] / det, -m[1] / det, -m[3] / det, m[0] / det);
    Some([a, b, -(a * m[2] + b * m[5]), c, d, -(c * m[2] + d * m[5])])
}
