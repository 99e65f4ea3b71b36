//! Flat-field correction of the floor images before matching (paper sec. III: the floor is lit
//! by the camera's own light ring). The ring and the lens darken the image towards its corners
//! (the simulated camera loses 35 % there); that shading is fixed in the image, not on the floor.
//! Matched as it is, a fixed pattern pulls every Lucas-Kanade window towards zero image motion:
//! in a turn in place a window moves along a straight line and leaves the circle of equal
//! shading it sits on, so the shading penalises tangential motion and the rotation is under-read
//! (measured with `examples/rotation_probe.rs`: -0.25 % of the rotation from the shading alone;
//! `docs/visual_odometry.md`).
//!
//! The correction divides each image by a radial vignetting model about the principal point,
//! V(r) = 1 + v1 r^2 + v2 r^4 (r normalised to the corner), the even polynomial of photometric
//! camera calibration (J. Engel, V. Usenko, D. Cremers, "A Photometrically Calibrated Benchmark
//! For Monocular Visual Odometry", 2016, sec. 2.2). v1, v2 are estimated from the images
//! themselves: a linear least-squares fit of image = c0 + c1 r^2 + c2 r^4 per frame (the floor
//! texture is the noise of that fit), averaged over the last frames (the vignetting is a
//! property of the camera; the average over many floor views converges to it). Unlike a local
//! mean filter, this keeps all of the texture, which the coarse pyramid levels of LK need.

use opencv::core::{self, Mat};
use opencv::prelude::*;

use crate::error::{CvContext, VoError};

/// Frames in the running average of the vignetting coefficients (a running mean up to this
/// many, then exponential with this time constant).
const AVERAGE_FRAMES: f64 = 50.0;

/// The vignetting model and its estimate (reusable buffers; no allocation per frame once sized).
#[derive(Default)]
pub struct FlatField {
    width: usize,
    height: usize,
    /// r^2 per pixel (r normalised to the image corner), row-major.
    r2: Vec<f32>,
    /// Inverse normal matrix of the fit on (1, r^2, r^4) over the image.
    inverse_normal: [[f64; 3]; 3],
    /// Current estimate of (v1, v2).
    v: [f64; 2],
    frames: f64,
    /// 1 / V(r) per pixel for the current estimate.
    inverse_gain: Vec<f32>,
}

impl FlatField {
    /// The vignetting coefficients (v1, v2) currently used.
    pub fn coefficients(&self) -> [f64; 2] {
        self.v
    }

    fn ensure_size(&mut self, width: usize, height: usize, cx: f64, cy: f64) {
        if self.width == width && self.height == height && !self.r2.is_empty() {
            return;
        }
        self.width = width;
        self.height = height;
        let corner2 = (cx.max(width as f64 - 1.0 - cx)).powi(2) + (cy.max(height as f64 - 1.0 - cy)).powi(2);
        self.r2 = (0..height)
            .flat_map(|v| (0..width).map(move |u| (u as f64, v as f64)))
            .map(|(u, v)| (((u - cx).powi(2) + (v - cy).powi(2)) / corner2) as f32)
            .collect();
        let mut n = [[0.0f64; 3]; 3];
        for &r2 in &self.r2 {
            let b = [1.0, f64::from(r2), f64::from(r2) * f64::from(r2)];
            for (i, row) in n.iter_mut().enumerate() {
                for (j, x) in row.iter_mut().enumerate() {
                    *x += b[i] * b[j];
                }
            }
        }
        self.inverse_normal = invert3(&n).unwrap_or([[0.0; 3]; 3]);
        self.v = [0.0; 2];
        self.frames = 0.0;
        self.inverse_gain = vec![1.0; width * height];
    }

    /// Estimates the vignetting on `image` (CV_8UC1, continuous), updates the running estimate
    /// and writes the corrected image into `out` (CV_8UC1, same size): out = image / V(r).
    /// (cx, cy): the principal point (px).
    pub fn apply(&mut self, image: &Mat, cx: f64, cy: f64, out: &mut Mat) -> Result<(), VoError> {
        let (w, h) = (image.cols() as usize, image.rows() as usize);
        self.ensure_size(w, h, cx, cy);
        let data = image.data_bytes().cv("Mat::data_bytes (flat field)")?;
        // Fit image = c0 + c1 r^2 + c2 r^4.
        let mut rhs = [0.0f64; 3];
        for (row_px, row_r2) in data.chunks_exact(w).zip(self.r2.chunks_exact(w)) {
            let (mut s0, mut s1, mut s2) = (0.0f32, 0.0f32, 0.0f32);
            for (&p, &r2) in row_px.iter().zip(row_r2) {
                let p = f32::from(p);
                s0 += p;
                s1 += p * r2;
                s2 += p * r2 * r2;
            }
            rhs[0] += f64::from(s0);
            rhs[1] += f64::from(s1);
            rhs[2] += f64::from(s2);
        }
        let c: Vec<f64> =
            self.inverse_normal.iter().map(|row| row.iter().zip(&rhs).map(|(a, b)| a * b).sum()).collect();
        if c[0] > 1.0 {
            let v = [c[1] / c[0], c[2] / c[0]];
            self.frames = (self.frames + 1.0).min(AVERAGE_FRAMES);
            let k = 1.0 / self.frames;
            self.v = [self.v[0] + k * (v[0] - self.v[0]), self.v[1] + k * (v[1] - self.v[1])];
            let (v1, v2) = (self.v[0] as f32, self.v[1] as f32);
            for (g, &r2) in self.inverse_gain.iter_mut().zip(&self.r2) {
                *g = 1.0 / (1.0 + v1 * r2 + v2 * r2 * r2).max(0.2);
            }
        }
        if out.rows() != image.rows() || out.cols() != image.cols() || out.typ() != core::CV_8UC1 {
            *out = Mat::new_rows_cols_with_default(image.rows(), image.cols(), core::CV_8UC1, core::Scalar::all(0.0))
                .cv("Mat::new (flat field)")?;
        }
        let dst = out.data_bytes_mut().cv("Mat::data_bytes_mut (flat field)")?;
        for ((d, &p), &g) in dst.iter_mut().zip(data).zip(&self.inverse_gain) {
            *d = (f32::from(p) * g + 0.5).min(255.0) as u8;
        }
        Ok(())
    }
}

/// Inverse of a 3 x 3 matrix (None if singular).
fn invert3(m: &[[f64; 3]; 3]) -> Option<[[f64; 3]; 3]> {
    let cof = |r0: usize, r1: usize, c0: usize, c1: usize| m[r0][c0] * m[r1][c1] - m[r0][c1] * m[r1][c0];
    let adj = [
        [cof(1, 2, 1, 2), -cof(0, 2, 1, 2), cof(0, 1, 1, 2)],
        [-cof(1, 2, 0, 2), cof(0, 2, 0, 2), -cof(0, 1, 0, 2)],
        [cof(1, 2, 0, 1), -cof(0, 2, 0, 1), cof(0, 1, 0, 1)],
    ];
    let det = m[0][0] * adj[0][0] + m[0][1] * adj[1][0] + m[0][2] * adj[2][0];
    if !det.is_finite() || det.abs() < 1e-12 {
        return None;
    }
    Some(adj.map(|row| row.map(|x| x / det)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_quadratic_shading_of_a_flat_grey_is_estimated_and_divided_out() {
        let (w, h) = (160usize, 120usize);
        let (cx, cy) = (79.5, 59.5);
        let corner2 = cx * cx + cy * cy;
        let data: Vec<u8> = (0..h)
            .flat_map(|v| (0..w).map(move |u| (u, v)))
            .map(|(u, v)| {
                let r2 = ((u as f64 - cx).powi(2) + (v as f64 - cy).powi(2)) / corner2;
                (150.0 * (1.0 - 0.35 * r2)).round() as u8
            })
            .collect();
        let mut image =
            Mat::new_rows_cols_with_default(h as i32, w as i32, core::CV_8UC1, core::Scalar::all(0.0)).unwrap();
        image.data_bytes_mut().unwrap().copy_from_slice(&data);
        let mut ff = FlatField::default();
        let mut out = Mat::default();
        ff.apply(&image, cx, cy, &mut out).unwrap();
        let [v1, v2] = ff.coefficients();
        assert!((v1 + 0.35).abs() < 0.01 && v2.abs() < 0.01, "v1 {v1}, v2 {v2}");
        let px = out.data_bytes().unwrap();
        let (lo, hi) = px.iter().fold((255u8, 0u8), |(a, b), &p| (a.min(p), b.max(p)));
        assert!(hi - lo <= 2, "corrected image spans {lo}..{hi} DN");
    }
}
