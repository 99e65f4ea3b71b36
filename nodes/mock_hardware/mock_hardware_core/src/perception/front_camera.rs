//! The front camera (paper sec. II-A: the user clicks the handle in its image): a colour
//! pinhole camera at `front_camera_optical_frame` (URDF: on the torso, pitched down 0.45 rad;
//! REP-103 optical frame, z forward, x right, y down), rendered by ray casting the [`Scene`]:
//! one ray through every pixel centre (no supersampling; edges alias as a real sensor's do not,
//! a documented simplification).
//!
//! # Image formation
//! - Shading: Lambertian, `albedo * (ambient + (1 - ambient) * max(0, n . l))` under a ceiling
//!   light from `light_direction` (world, towards the light), no shadows; rays that hit nothing
//!   see the room's far wall (`background_albedo`, ambient-lit).
//! - Exposure `exposure_gain`, lens vignetting `cos^4` of the pixel's off-axis angle (natural
//!   vignetting), sRGB-like gamma 1/2.2, then per-pixel Gaussian read noise
//!   (`noise_std_dn` in 8-bit numbers, one seeded ChaCha8 stream in frame order), rounded and
//!   clamped to 0..255, rgb8.
//! - Intrinsics: `width_px` x `height_px`, horizontal field of view `hfov_rad`, square pixels,
//!   principal point at the centre, no distortion (`camera_info` says `plumb_bob` with zeros).
//!
//! The camera is for the click (a still robot); 320 x 240 at 2 Hz by default, its rays ~20 ms
//! a frame, rendered off the physics thread.

use nalgebra::{Isometry3, Point3, Unit, Vector3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use super::scene::Scene;
use super::tilt_laser::gaussian;
use super::PerceptionError;

/// Camera parameters.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FrontCameraConfig {
    /// Image width (px).
    pub width_px: u32,
    /// Image height (px).
    pub height_px: u32,
    /// Horizontal field of view (rad).
    pub hfov_rad: f64,
    /// Frames per second of sim time (Hz).
    pub rate_hz: f64,
    /// Rays that hit nothing see this far wall (linear albedo).
    pub background_albedo: [f64; 3],
    /// Ambient fraction of the lighting (0..1).
    pub ambient: f64,
    /// Direction towards the ceiling light (world; normalised here).
    pub light_direction: [f64; 3],
    /// Exposure: linear radiance -> sensor value before gamma.
    pub exposure_gain: f64,
    /// Read noise (8-bit numbers, Gaussian standard deviation).
    pub noise_std_dn: f64,
    /// Farthest surface rendered (m).
    pub max_range_m: f64,
}

impl Default for FrontCameraConfig {
    fn default() -> Self {
        Self {
            width_px: 320,
            height_px: 240,
            hfov_rad: 60f64.to_radians(),
            rate_hz: 2.0,
            background_albedo: [0.78, 0.78, 0.75],
            ambient: 0.35,
            light_direction: [0.3, 0.2, 1.0],
            exposure_gain: 1.1,
            noise_std_dn: 2.0,
            max_range_m: 20.0,
        }
    }
}

/// The pinhole numbers of a [`FrontCameraConfig`] (pixels; REP-103 optical frame).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pinhole {
    /// Width (px).
    pub width_px: u32,
    /// Height (px).
    pub height_px: u32,
    /// Focal length in x and y (px).
    pub f_px: f64,
    /// Principal point x (px).
    pub cx_px: f64,
    /// Principal point y (px).
    pub cy_px: f64,
}

impl FrontCameraConfig {
    /// Every field finite and in range.
    pub fn validate(&self) -> Result<(), PerceptionError> {
        let bad = |field: &str, reason: String| Err(PerceptionError::InvalidConfig { field: field.into(), reason });
        if !(8..=4096).contains(&self.width_px) || !(8..=4096).contains(&self.height_px) {
            return bad("width_px", format!("{} x {} outside 8..4096", self.width_px, self.height_px));
        }
        if !(self.hfov_rad.is_finite() && self.hfov_rad > 0.05 && self.hfov_rad < 3.0) {
            return bad("hfov_rad", format!("{} outside (0.05, 3.0)", self.hfov_rad));
        }
        for (f, v) in
            [("rate_hz", self.rate_hz), ("exposure_gain", self.exposure_gain), ("max_range_m", self.max_range_m)]
        {
            if !(v.is_finite() && v > 0.0) {
                return bad(f, format!("{v} must be finite and > 0"));
            }
        }
        if !(self.ambient.is_finite() && (0.0..=1.0).contains(&self.ambient)) {
            return bad("ambient", format!("{} outside [0, 1]", self.ambient));
        }
        if !(self.noise_std_dn.is_finite() && self.noise_std_dn >= 0.0) {
            return bad("noise_std_dn", format!("{} must be finite and >= 0", self.noise_std_dn));
        }
        let l = Vector3::from(self.light_direction);
        if !(l.iter().all(|x| x.is_finite()) && l.norm() > 1e-9) {
            return bad("light_direction", format!("{:?} is not a direction", self.light_direction));
        }
        if self.background_albedo.iter().any(|a| !(a.is_finite() && (0.0..=1.0).contains(a))) {
            return bad("background_albedo", format!("{:?} outside [0, 1]", self.background_albedo));
        }
        Ok(())
    }

    /// The intrinsics.
    pub fn pinhole(&self) -> Pinhole {
        let f_px = self.width_px as f64 / 2.0 / (self.hfov_rad / 2.0).tan();
        Pinhole {
            width_px: self.width_px,
            height_px: self.height_px,
            f_px,
            cx_px: self.width_px as f64 / 2.0 - 0.5,
            cy_px: self.height_px as f64 / 2.0 - 0.5,
        }
    }
}

impl Pinhole {
    /// The unit ray (optical frame) through pixel coordinates (u, v) (px; pixel centres are whole numbers).
    pub fn ray(&self, u: f64, v: f64) -> Unit<Vector3<f64>> {
        Unit::new_normalize(Vector3::new((u - self.cx_px) / self.f_px, (v - self.cy_px) / self.f_px, 1.0))
    }

    /// The pixel a point in the optical frame projects to, if it is in front of the camera.
    pub fn project(&self, p: &Point3<f64>) -> Option<(f64, f64)> {
        (p.z > 1e-9).then(|| (self.cx_px + self.f_px * p.x / p.z, self.cy_px + self.f_px * p.y / p.z))
    }
}

/// An rgb8 image, row-major, 3 bytes per pixel.
#[derive(Debug, Clone, PartialEq)]
pub struct RgbImage {
    /// Width (px).
    pub width: u32,
    /// Height (px).
    pub height: u32,
    /// `width * height * 3` bytes.
    pub data: Vec<u8>,
}

/// The renderer with its noise stream.
#[derive(Debug, Clone)]
pub struct FrontCamera {
    cfg: FrontCameraConfig,
    pinhole: Pinhole,
    /// Ray directions per pixel (optical frame) and their vignetting factor, computed once.
    rays: Vec<(Unit<Vector3<f64>>, f64)>,
    light: Unit<Vector3<f64>>,
    rng: ChaCha8Rng,
}

impl FrontCamera {
    /// A camera (validated) with the noise stream of `seed`.
    pub fn new(cfg: FrontCameraConfig, seed: u64) -> Result<Self, PerceptionError> {
        cfg.validate()?;
        let pinhole = cfg.pinhole();
        let mut rays = Vec::with_capacity((cfg.width_px * cfg.height_px) as usize);
        for v in 0..cfg.height_px {
            for u in 0..cfg.width_px {
                let r = pinhole.ray(u as f64, v as f64);
                rays.push((r, r.z.powi(4)));
            }
        }
        let light = Unit::new_normalize(Vector3::from(cfg.light_direction));
        Ok(Self { cfg, pinhole, rays, light, rng: ChaCha8Rng::seed_from_u64(seed) })
    }

    /// The configuration.
    pub fn config(&self) -> &FrontCameraConfig {
        &self.cfg
    }

    /// The intrinsics.
    pub fn pinhole(&self) -> Pinhole {
        self.pinhole
    }

    /// Renders `scene` from `world_from_optical`.
    pub fn render(&mut self, scene: &Scene, world_from_optical: &Isometry3<f64>) -> RgbImage {
        let origin = Point3::from(world_from_optical.translation.vector);
        let c = &self.cfg;
        let mut data = Vec::with_capacity(self.rays.len() * 3);
        for (ray, vignette) in &self.rays {
            let dir = world_from_optical.rotation * *ray;
            let radiance = match scene.cast(&origin, &dir, c.max_range_m) {
                Some(hit) => {
                    let lambert = hit.normal.dot(&self.light).max(0.0);
                    let shade = c.ambient + (1.0 - c.ambient) * lambert;
                    hit.material.albedo.map(|a| a * shade)
                }
                None => c.background_albedo.map(|a| a * (c.ambient + 0.5 * (1.0 - c.ambient))),
            };
            for r in radiance {
                let linear = (r * c.exposure_gain * vignette).clamp(0.0, 1.0);
                let dn = 255.0 * linear.powf(1.0 / 2.2) + c.noise_std_dn * gaussian(&mut self.rng);
                data.push(dn.round().clamp(0.0, 255.0) as u8);
            }
        }
        RgbImage { width: c.width_px, height: c.height_px, data }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::perception::scene::{Material, SurfaceKind};
    use rapier3d_f64::prelude::SharedShape;

    /// The optical frame looking along world +x from (0, 0, 1): z_opt = +x, x_opt = -y, y_opt = -z.
    fn looking_forward() -> Isometry3<f64> {
        let r = nalgebra::Rotation3::from_basis_unchecked(&[-Vector3::y(), -Vector3::z(), Vector3::x()]);
        Isometry3::from_parts(
            nalgebra::Translation3::new(0.0, 0.0, 1.0),
            nalgebra::UnitQuaternion::from_rotation_matrix(&r),
        )
    }

    #[test]
    fn intrinsics_project_what_the_rays_leave() {
        let p = FrontCameraConfig::default().pinhole();
        assert!((p.f_px - 277.128).abs() < 1e-3, "{}", p.f_px);
        let r = p.ray(10.0, 200.0);
        let (u, v) = p.project(&Point3::from(r.into_inner() * 3.0)).unwrap();
        assert!((u - 10.0).abs() < 1e-9 && (v - 200.0).abs() < 1e-9);
        assert!(p.project(&Point3::new(0.0, 0.0, -1.0)).is_none());
    }

    #[test]
    fn a_red_box_appears_where_it_projects_and_the_floor_below_the_horizon() {
        let mut scene = Scene::new(Some(Default::default()));
        let red = Material { albedo: [0.8, 0.1, 0.1], kind: SurfaceKind::Handle };
        // A 0.2 m box 2 m ahead, 0.3 m to the left, at camera height.
        scene.push(SharedShape::cuboid(0.1, 0.1, 0.1), Isometry3::translation(2.0, 0.3, 1.0), red);
        let mut cam = FrontCamera::new(FrontCameraConfig { noise_std_dn: 0.0, ..Default::default() }, 1).unwrap();
        let pose = looking_forward();
        let img = cam.render(&scene, &pose);
        assert_eq!(img.data.len(), 320 * 240 * 3);
        let px = |u: usize, v: usize| &img.data[(v * 320 + u) * 3..(v * 320 + u) * 3 + 3];
        let centre = pose.inverse() * Point3::new(1.9, 0.3, 1.0);
        let (u, v) = cam.pinhole().project(&centre).unwrap();
        let c = px(u.round() as usize, v.round() as usize);
        assert!(c[0] as u16 > 2 * c[1] as u16 && c[0] > 60, "red at the box: {c:?}");
        // Bottom row: floor (grey, r ~ g); top row: the far wall, brighter than the floor.
        let floor = px(160, 235);
        let wall = px(160, 5);
        assert!((floor[0] as i32 - floor[1] as i32).abs() < 12, "{floor:?}");
        assert!(wall[0] > floor[0], "wall {wall:?} floor {floor:?}");
    }

    #[test]
    fn the_same_seed_renders_the_same_image_and_noise_has_its_spread() {
        let scene = Scene::new(None);
        let cfg = FrontCameraConfig { width_px: 64, height_px: 48, ..Default::default() };
        let a = FrontCamera::new(cfg, 5).unwrap().render(&scene, &looking_forward());
        let b = FrontCamera::new(cfg, 5).unwrap().render(&scene, &looking_forward());
        assert_eq!(a, b);
        let clean = FrontCamera::new(FrontCameraConfig { noise_std_dn: 0.0, ..cfg }, 5)
            .unwrap()
            .render(&scene, &looking_forward());
        let d: Vec<f64> = a.data.iter().zip(&clean.data).map(|(x, y)| *x as f64 - *y as f64).collect();
        let std = (d.iter().map(|x| x * x).sum::<f64>() / d.len() as f64).sqrt();
        assert!((std - 2.0).abs() < 0.3, "noise std {std} DN");
    }

    #[test]
    fn bad_configurations_are_refused_by_name() {
        let e = FrontCamera::new(FrontCameraConfig { hfov_rad: f64::NAN, ..Default::default() }, 1).unwrap_err();
        assert!(e.to_string().contains("hfov_rad"), "{e}");
        let e = FrontCamera::new(FrontCameraConfig { width_px: 2, ..Default::default() }, 1).unwrap_err();
        assert!(e.to_string().contains("width_px"), "{e}");
    }
}
