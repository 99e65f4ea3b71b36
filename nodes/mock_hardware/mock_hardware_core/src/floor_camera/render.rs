//! The floor camera's image formation (paper sec. III: a floor-facing camera with a light ring):
//! from the TRUE camera pose over the exposure to a mono8 image. Per pixel: the mean of
//! n x n jittered points (fixed per pixel, stratified in its square) x T time samples spread
//! over the exposure (T from the blur length, so blur costs only when there is blur), each point
//! cast as a ray onto the floor plane through the exact pinhole (a homography per time sample)
//! and looking up the 0.5 mm texel it hits (no interpolation: the scene is piecewise constant on
//! texels, and the jittered samples estimate the pixel's area integral); then illumination
//! (light-ring vignetting, slow gain drift), shot + read noise (seeded), rounding and clipping
//! to 0..255.

use nalgebra::{Isometry3, Matrix3, Vector3};
use rand::{RngCore, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::config::FloorCameraConfig;
use super::texture::{FloorTexture, CHUNK_TEXELS, TEXEL_M};
use super::FloorCameraError;

/// Jitter patterns: pixels pick one by a hash of their position.
const JITTER_PATTERNS: usize = 256;

/// A mono8 image, row-major, `step` = `width` bytes.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct MonoImage {
    /// Width (px).
    pub width: u32,
    /// Height (px).
    pub height: u32,
    /// `width * height` bytes, row by row.
    pub data: Vec<u8>,
}

impl MonoImage {
    /// Mean grey value (DN).
    pub fn mean_dn(&self) -> f64 {
        self.data.iter().map(|&v| f64::from(v)).sum::<f64>() / self.data.len().max(1) as f64
    }

    /// Standard deviation of the grey values (DN).
    pub fn std_dn(&self) -> f64 {
        let m = self.mean_dn();
        (self.data.iter().map(|&v| (f64::from(v) - m).powi(2)).sum::<f64>() / self.data.len().max(1) as f64).sqrt()
    }
}

/// What one render did (for benchmarks and tests).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RenderStats {
    /// Motion blur length over the exposure, largest over the image corners (px).
    pub blur_px: f64,
    /// Time samples used.
    pub time_samples: u32,
    /// The illumination gain of this frame (1 = nominal).
    pub gain: f64,
}

/// The simulated floor camera: its floor, its sensor noise state and its precomputed tables.
pub struct FloorCamera {
    cfg: FloorCameraConfig,
    texture: FloorTexture,
    rng: ChaCha8Rng,
    gain_phases_rad: [f64; 2],
    /// Illumination factor per pixel (light ring falloff), row-major.
    vignette: Vec<f32>,
    /// JITTER_PATTERNS x n^2 offsets in [-0.5, 0.5) px.
    jitter: Vec<[f32; 2]>,
    /// The jitter pattern of each pixel (a hash of its position, computed once), row-major.
    pattern_of_pixel: Vec<u16>,
    /// The frame's texels, contiguous (reused buffer).
    texels: Vec<u8>,
    last_stats: Option<RenderStats>,
}

impl FloorCamera {
    /// A camera over its floor; fails on an invalid config (the field named).
    pub fn new(cfg: FloorCameraConfig) -> Result<Self, FloorCameraError> {
        cfg.validate()?;
        let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed);
        let two_pi = 2.0 * std::f64::consts::PI;
        let gain_phases_rad =
            [two_pi * (rng.next_u32() as f64 / 4_294_967_296.0), two_pi * (rng.next_u32() as f64 / 4_294_967_296.0)];
        let (w, h) = (cfg.width_px as usize, cfg.height_px as usize);
        let r_corner2 = ((w as f64 / 2.0).powi(2) + (h as f64 / 2.0).powi(2)).max(1.0);
        let mut vignette = Vec::with_capacity(w * h);
        for v in 0..h {
            for u in 0..w {
                let r2 = (u as f64 - cfg.cx_px).powi(2) + (v as f64 - cfg.cy_px).powi(2);
                vignette.push((1.0 - cfg.vignetting_at_corner * (r2 / r_corner2).min(1.5)) as f32);
            }
        }
        let n = cfg.supersampling as usize;
        let mut jitter = Vec::with_capacity(JITTER_PATTERNS * n * n);
        let mut jrng = ChaCha8Rng::seed_from_u64(cfg.seed ^ 0x5EED_0017);
        for _ in 0..JITTER_PATTERNS {
            for sy in 0..n {
                for sx in 0..n {
                    let ju = jrng.next_u32() as f64 / 4_294_967_296.0;
                    let jv = jrng.next_u32() as f64 / 4_294_967_296.0;
                    jitter
                        .push([((sx as f64 + ju) / n as f64 - 0.5) as f32, ((sy as f64 + jv) / n as f64 - 0.5) as f32]);
                }
            }
        }
        let pattern_of_pixel = (0..h)
            .flat_map(|v| {
                (0..w).map(move |u| (mix32((u as u32) | ((v as u32) << 16)) as usize % JITTER_PATTERNS) as u16)
            })
            .collect();
        let texture = FloorTexture::new(cfg.floor.clone());
        Ok(Self {
            cfg,
            texture,
            rng,
            gain_phases_rad,
            vignette,
            jitter,
            pattern_of_pixel,
            texels: Vec::new(),
            last_stats: None,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &FloorCameraConfig {
        &self.cfg
    }

    /// The floor (e.g. to read its cache statistics).
    pub fn texture(&self) -> &FloorTexture {
        &self.texture
    }

    /// What the last successful [`Self::render`] did.
    pub fn last_stats(&self) -> Option<RenderStats> {
        self.last_stats
    }

    /// The slow illumination gain at time `t_s` (1 = nominal).
    pub fn gain_at(&self, t_s: f64) -> f64 {
        let two_pi = 2.0 * std::f64::consts::PI;
        let p = self.cfg.gain_drift_period_s;
        let a = self.cfg.gain_drift_fraction;
        1.0 + a
            * (0.6 * (two_pi * t_s / p + self.gain_phases_rad[0]).sin()
                + 0.4 * (two_pi * t_s / (0.37 * p) + self.gain_phases_rad[1]).sin())
    }

    /// Renders the frame exposed from `world_from_camera_at_exposure_start` to
    /// `world_from_camera_at_exposure_end` (the optical frame's true poses, REP-103: z along the
    /// optical axis; the floor is the world's z = 0 plane), starting at `exposure_start_s` (sim
    /// time, drives the gain drift). The motion in between is interpolated (translation linear,
    /// rotation slerp). Fails if a pose is not finite or the floor is not in view at every
    /// image corner.
    pub fn render(
        &mut self,
        world_from_camera_at_exposure_start: &Isometry3<f64>,
        world_from_camera_at_exposure_end: &Isometry3<f64>,
        exposure_start_s: f64,
    ) -> Result<MonoImage, FloorCameraError> {
        if !exposure_start_s.is_finite() {
            return Err(FloorCameraError::NonFinite { what: "exposure_start_s".into() });
        }
        let (w, h) = (self.cfg.width_px as usize, self.cfg.height_px as usize);
        let start = floor_from_pixel(&self.cfg, world_from_camera_at_exposure_start, "start")?;
        let end = floor_from_pixel(&self.cfg, world_from_camera_at_exposure_end, "end")?;
        let blur_px = blur_length_px(&self.cfg, &start, &end);
        let t_samples =
            ((blur_px * self.cfg.time_samples_per_blur_px).ceil() as u32).clamp(1, self.cfg.max_time_samples);
        // Floor-from-pixel homography (m) per time sample, at the middle of its time slice.
        let mut per_time = Vec::with_capacity(t_samples as usize);
        for k in 0..t_samples {
            let s = (f64::from(k) + 0.5) / f64::from(t_samples);
            let pose = world_from_camera_at_exposure_start.lerp_slerp(world_from_camera_at_exposure_end, s);
            per_time.push(floor_from_pixel(&self.cfg, &pose, "during the exposure")?);
        }
        let gain = self.gain_at(exposure_start_s + 0.5 * self.cfg.exposure_s);
        // The floor rectangle (texels) the exposure sees, with a margin for the jitter.
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for hm in &per_time {
            for (u, v) in [(-1.0, -1.0), (w as f64, -1.0), (-1.0, h as f64), (w as f64, h as f64)] {
                let p = apply(hm, u, v);
                for a in 0..2 {
                    lo[a] = lo[a].min(p[a] / TEXEL_M);
                    hi[a] = hi[a].max(p[a] / TEXEL_M);
                }
            }
        }
        // A window is generated whole and kept while in use: bound it by the cache, or a camera
        // tilted towards the horizon would generate (and hold) kilometres of floor.
        let chunk_m = CHUNK_TEXELS as f64 * TEXEL_M;
        let chunks =
            ((hi[0] - lo[0]) * TEXEL_M / chunk_m + 2.0).ceil() * ((hi[1] - lo[1]) * TEXEL_M / chunk_m + 2.0).ceil();
        if chunks.is_nan() || chunks > self.cfg.floor.max_cached_chunks as f64 {
            return Err(FloorCameraError::FloorTooFar {
                width_m: (hi[0] - lo[0]) * TEXEL_M,
                depth_m: (hi[1] - lo[1]) * TEXEL_M,
                chunks: if chunks.is_finite() { chunks as u64 } else { u64::MAX },
                max_chunks: self.cfg.floor.max_cached_chunks,
            });
        }
        let window = self.texture.window(
            lo[0].floor() as i64 - 2,
            lo[1].floor() as i64 - 2,
            hi[0].ceil() as i64 + 2,
            hi[1].ceil() as i64 + 2,
        );
        let (ox, oy) = window.origin_texels();
        let (tw, th) = window.size_texels();
        window.copy_into(&mut self.texels);
        let (tw, th) = (tw as usize, th as usize);
        // Pixel -> texel (relative to the window origin) homographies, in f32. Looking straight
        // down (the usual case) the projective row is constant: the division is then folded
        // into the first two rows (the same map to ~1e-6 texel).
        let to_texels = Matrix3::new(1.0 / TEXEL_M, 0.0, -(ox as f64), 0.0, 1.0 / TEXEL_M, -(oy as f64), 0.0, 0.0, 1.0);
        let affine = per_time.iter().all(|hm| {
            let m = to_texels * hm;
            m[(2, 0)].abs() * (w as f64) + m[(2, 1)].abs() * (h as f64) < 1e-9 * m[(2, 2)].abs()
        });
        let hs: Vec<[f32; 9]> = per_time
            .iter()
            .map(|hm| {
                let m = to_texels * hm;
                let mut a = [0.0f32; 9];
                for r in 0..3 {
                    for c in 0..3 {
                        a[r * 3 + c] = m[(r, c)] as f32;
                    }
                }
                if affine {
                    let k = 1.0 / m[(2, 2)];
                    for c in 0..3 {
                        a[c] = (m[(0, c)] * k) as f32;
                        a[3 + c] = (m[(1, c)] * k) as f32;
                    }
                }
                a
            })
            .collect();
        let n2 = (self.cfg.supersampling * self.cfg.supersampling) as usize;
        let scale = (self.cfg.brightness_dn * gain) as f32 / (n2 as f32 * t_samples as f32);
        let mut data = vec![0u8; w * h];
        let shot = self.cfg.shot_noise_dn2_per_dn as f32;
        let read2 = (self.cfg.read_noise_dn * self.cfg.read_noise_dn) as f32;
        let texels = &self.texels[..];
        let (tx_max, ty_max) = ((tw - 1) as f32, (th - 1) as f32);
        let lookup = |tx: f32, ty: f32| -> u32 {
            // Clamped to the window (the window has a margin: never reached in practice).
            let (x, y) = (tx.clamp(0.0, tx_max) as usize, ty.clamp(0.0, ty_max) as usize);
            u32::from(texels[y * tw + x])
        };
        for v in 0..h {
            for u in 0..w {
                let idx = v * w + u;
                let pattern = usize::from(self.pattern_of_pixel[idx]);
                let jit = &self.jitter[pattern * n2..(pattern + 1) * n2];
                let mut acc = 0u32;
                for m in &hs {
                    for j in jit {
                        let (pu, pv) = (u as f32 + j[0], v as f32 + j[1]);
                        acc += if affine {
                            lookup(m[0] * pu + m[1] * pv + m[2], m[3] * pu + m[4] * pv + m[5])
                        } else {
                            let iw = 1.0 / (m[6] * pu + m[7] * pv + m[8]);
                            lookup((m[0] * pu + m[1] * pv + m[2]) * iw, (m[3] * pu + m[4] * pv + m[5]) * iw)
                        };
                    }
                }
                let signal = acc as f32 * scale * self.vignette[idx];
                let sigma = (shot * signal + read2).sqrt();
                let dn = signal + sigma * unit_normal(self.rng.next_u64());
                // Round half up and clip: the same as round().clamp() for the result.
                data[idx] = (dn.clamp(0.0, 255.0) + 0.5) as u8;
            }
        }
        self.last_stats = Some(RenderStats { blur_px, time_samples: t_samples, gain });
        Ok(MonoImage { width: self.cfg.width_px, height: self.cfg.height_px, data })
    }
}

/// An approximately standard normal number from 64 random bits: the sum of four 16-bit uniforms
/// (Irwin-Hall, variance matched; tails cut at 3.5 sigma).
fn unit_normal(bits: u64) -> f32 {
    let s = (bits & 0xFFFF) + ((bits >> 16) & 0xFFFF) + ((bits >> 32) & 0xFFFF) + (bits >> 48);
    (s as f32 / 65_536.0 - 2.0) * 3.0f32.sqrt()
}

fn mix32(mut x: u32) -> u32 {
    x ^= x >> 16;
    x = x.wrapping_mul(0x7FEB_352D);
    x ^= x >> 15;
    x = x.wrapping_mul(0x846C_A68B);
    x ^ (x >> 16)
}

fn apply(h: &Matrix3<f64>, u: f64, v: f64) -> [f64; 2] {
    let p = h * Vector3::new(u, v, 1.0);
    [p.x / p.z, p.y / p.z]
}

/// The homography from pixel (u, v, 1) to the floor point (x, y, 1) (m, world) hit by that
/// pixel's ray, for the optical frame at `world_from_camera`: with R, t the pose and r3 the
/// third row of R, p_xy = (t_xy r3^T - t_z R_xy) K^-1 [u v 1] / (r3^T K^-1 [u v 1]).
/// Fails if the pose is not finite or a corner's ray does not reach the floor in front.
fn floor_from_pixel(
    cfg: &FloorCameraConfig,
    world_from_camera: &Isometry3<f64>,
    which: &str,
) -> Result<Matrix3<f64>, FloorCameraError> {
    let r = world_from_camera.rotation.to_rotation_matrix().into_inner();
    let t = world_from_camera.translation.vector;
    if !(r.iter().all(|x| x.is_finite()) && t.iter().all(|x| x.is_finite())) {
        return Err(FloorCameraError::NonFinite { what: format!("camera pose ({which})") });
    }
    let k_inv = Matrix3::new(
        1.0 / cfg.fx_px,
        0.0,
        -cfg.cx_px / cfg.fx_px,
        0.0,
        1.0 / cfg.fy_px,
        -cfg.cy_px / cfg.fy_px,
        0.0,
        0.0,
        1.0,
    );
    let r3 = r.row(2);
    let m = Matrix3::from_rows(&[t.x * r3 - t.z * r.row(0), t.y * r3 - t.z * r.row(1), r3.into_owned()]);
    let h = m * k_inv;
    let (w, hh) = (f64::from(cfg.width_px), f64::from(cfg.height_px));
    for (u, v) in [(-0.5, -0.5), (w - 0.5, -0.5), (-0.5, hh - 0.5), (w - 0.5, hh - 0.5)] {
        let ray_z = (r * k_inv * Vector3::new(u, v, 1.0)).z;
        // The ray must go down from a camera above the floor (ray_z < 0 with t_z > 0).
        if !(t.z > 0.0 && ray_z < -1e-6) {
            return Err(FloorCameraError::FloorNotInView { which: which.into(), height_m: t.z, ray_z });
        }
    }
    Ok(h)
}

/// Largest image motion of a corner's floor point between the start and end poses (px).
fn blur_length_px(cfg: &FloorCameraConfig, start: &Matrix3<f64>, end: &Matrix3<f64>) -> f64 {
    let Some(end_inv) = end.try_inverse() else { return 0.0 };
    let (w, h) = (f64::from(cfg.width_px), f64::from(cfg.height_px));
    let mut worst: f64 = 0.0;
    for (u, v) in [(0.0, 0.0), (w - 1.0, 0.0), (0.0, h - 1.0), (w - 1.0, h - 1.0), (cfg.cx_px, cfg.cy_px)] {
        let p = start * Vector3::new(u, v, 1.0);
        let q = end_inv * p;
        worst = worst.max(((q.x / q.z - u).powi(2) + (q.y / q.z - v).powi(2)).sqrt());
    }
    worst
}

#[cfg(test)]
mod tests {
    use nalgebra::{Translation3, UnitQuaternion};

    use super::*;

    /// The optical frame 0.12 m above (x, y), looking down, image x along world -y (as the URDF
    /// mounts it on a base at yaw 0).
    fn looking_down(x_m: f64, y_m: f64, yaw_rad: f64) -> Isometry3<f64> {
        let base = Isometry3::from_parts(
            Translation3::new(x_m, y_m, 0.0),
            UnitQuaternion::from_euler_angles(0.0, 0.0, yaw_rad),
        );
        let base_from_camera = Isometry3::from_parts(
            Translation3::new(0.0, 0.0, 0.12),
            UnitQuaternion::from_euler_angles(0.0, std::f64::consts::FRAC_PI_2, 0.0)
                * UnitQuaternion::from_euler_angles(-std::f64::consts::FRAC_PI_2, 0.0, -std::f64::consts::FRAC_PI_2),
        );
        base * base_from_camera
    }

    fn camera() -> FloorCamera {
        FloorCamera::new(FloorCameraConfig::default()).unwrap()
    }

    fn still(cam: &mut FloorCamera, pose: &Isometry3<f64>) -> MonoImage {
        cam.render(pose, pose, 1.0).unwrap()
    }

    fn mean_abs_diff(a: &MonoImage, b: &MonoImage) -> f64 {
        a.data.iter().zip(&b.data).map(|(&x, &y)| f64::from(x.abs_diff(y))).sum::<f64>() / a.data.len() as f64
    }

    /// Mean absolute difference between horizontally adjacent pixels: a sharpness measure.
    fn gradient_energy(img: &MonoImage) -> f64 {
        let w = img.width as usize;
        let mut s = 0.0;
        for row in img.data.chunks(w) {
            for p in row.windows(2) {
                s += f64::from(p[0].abs_diff(p[1]));
            }
        }
        s / img.data.len() as f64
    }

    #[test]
    fn same_seed_renders_identical_frames_and_another_seed_differs() {
        let pose = looking_down(1.234, -0.5, 0.3);
        let a = still(&mut camera(), &pose);
        let b = still(&mut camera(), &pose);
        assert_eq!(a, b);
        let other = FloorCameraConfig { seed: 12, ..FloorCameraConfig::default() };
        let c = still(&mut FloorCamera::new(other).unwrap(), &pose);
        assert!(mean_abs_diff(&a, &c) > 0.5, "noise seed changed nothing: {}", mean_abs_diff(&a, &c));
        let mut floor = FloorCameraConfig::default();
        floor.floor.seed = 8;
        let d = still(&mut FloorCamera::new(floor).unwrap(), &pose);
        assert!(mean_abs_diff(&a, &d) > 10.0, "floor seed changed little: {}", mean_abs_diff(&a, &d));
    }

    #[test]
    fn a_tenth_of_a_pixel_shift_changes_the_image_more_than_noise_alone() {
        let cfg = FloorCameraConfig { shot_noise_dn2_per_dn: 0.0, read_noise_dn: 0.0, ..FloorCameraConfig::default() };
        let mut cam = FloorCamera::new(cfg).unwrap();
        let a = still(&mut cam, &looking_down(2.0, 1.0, 0.0));
        let again = still(&mut cam, &looking_down(2.0, 1.0, 0.0));
        // 0.1 px = 0.1 mm on the floor.
        let b = still(&mut cam, &looking_down(2.0001, 1.0, 0.0));
        assert_eq!(mean_abs_diff(&a, &again), 0.0);
        let d = mean_abs_diff(&a, &b);
        assert!(d > 0.3, "a 0.1 px shift changed the image by only {d} DN");
        let whole = still(&mut cam, &looking_down(2.001, 1.0, 0.0));
        assert!(mean_abs_diff(&a, &whole) > 2.0 * d, "1 px shift {} vs 0.1 px {d}", mean_abs_diff(&a, &whole));
    }

    #[test]
    fn blur_grows_with_speed() {
        let mut cam = camera();
        let exposure = cam.config().exposure_s;
        let mut energies = Vec::new();
        for speed in [0.0, 0.25, 1.0] {
            let start = looking_down(3.0, 0.0, 0.0);
            let end = looking_down(3.0 + speed * exposure, 0.0, 0.0);
            let img = cam.render(&start, &end, 2.0).unwrap();
            let stats = cam.last_stats().unwrap();
            energies.push((speed, stats.blur_px, stats.time_samples, gradient_energy(&img)));
        }
        // Motion along base x is image -y: the horizontal gradient measures texture, the
        // vertical blur shows in any gradient as well; use both blur length and sharpness.
        for w in energies.windows(2) {
            assert!(w[1].1 > w[0].1, "blur length did not grow: {energies:?}");
            assert!(w[1].3 < w[0].3, "the image did not get softer: {energies:?}");
        }
        assert!((energies[2].1 - 1.0 * exposure / 0.001).abs() < 0.2, "1 m/s over 4 ms should blur 4 px: {energies:?}");
        assert!(energies[2].2 > 1);
    }

    #[test]
    fn images_are_textured_and_neither_black_nor_saturated() {
        let mut cam = camera();
        for (i, x) in [0.0, 0.37, 5.1, -12.4].into_iter().enumerate() {
            let img = still(&mut cam, &looking_down(x, 0.21 * i as f64, 0.4 * i as f64));
            let (mean, std) = (img.mean_dn(), img.std_dn());
            let saturated = img.data.iter().filter(|&&v| v == 255 || v == 0).count();
            assert!((60.0..200.0).contains(&mean), "mean {mean}");
            assert!(std > 15.0, "std {std}: too little texture");
            assert!(saturated < img.data.len() / 100, "{saturated} clipped pixels");
            assert!(gradient_energy(&img) > 5.0);
        }
    }

    #[test]
    fn vignetting_darkens_the_corners() {
        let mut cam = camera();
        let (w, h) = (cam.config().width_px as usize, cam.config().height_px as usize);
        let (mut centre, mut corner) = (0.0, 0.0);
        for k in 0..20 {
            // Away from grout lines at the image centre (tiles at multiples of 0.3 m).
            let img = still(&mut cam, &looking_down(0.13 + 0.37 * k as f64, 0.07 + 0.011 * k as f64, 0.0));
            let at = |u: usize, v: usize| f64::from(img.data[v * w + u]);
            for d in 0..8 {
                centre += at(w / 2 - 4 + d, h / 2) + at(w / 2, h / 2 - 4 + d);
                corner += at(d, 0) + at(w - 1 - d, h - 1);
            }
        }
        assert!(corner < 0.8 * centre, "corners {corner} vs centre {centre}");
    }

    #[test]
    fn the_gain_drifts_slowly_within_its_amplitude() {
        let cam = camera();
        let gains: Vec<f64> = (0..2000).map(|k| cam.gain_at(k as f64 * 0.05)).collect();
        let (lo, hi) = gains.iter().fold((f64::MAX, f64::MIN), |(a, b), &g| (a.min(g), b.max(g)));
        assert!(hi - lo > 0.05 && hi <= 1.08 + 1e-9 && lo >= 0.92 - 1e-9, "gain range {lo}..{hi}");
        let max_step = gains.windows(2).map(|w| (w[1] - w[0]).abs()).fold(0.0, f64::max);
        assert!(max_step < 0.005, "gain changes {max_step} per frame");
    }

    #[test]
    fn a_camera_that_does_not_see_the_floor_is_an_error_not_a_panic() {
        let mut cam = camera();
        let up = Isometry3::from_parts(Translation3::new(0.0, 0.0, 0.12), UnitQuaternion::identity());
        assert!(matches!(cam.render(&up, &up, 0.0), Err(FloorCameraError::FloorNotInView { .. })));
        let mut nan = looking_down(0.0, 0.0, 0.0);
        nan.translation.x = f64::NAN;
        assert!(matches!(cam.render(&nan, &nan, 0.0), Err(FloorCameraError::NonFinite { .. })));
        assert!(FloorCamera::new(FloorCameraConfig { rate_hz: 10.0, ..FloorCameraConfig::default() }).is_err());
    }

    /// Tilted about the world x axis through the camera by `deg`.
    fn tilted(deg: f64) -> Isometry3<f64> {
        let down = looking_down(0.0, 0.0, 0.0);
        let tilt = UnitQuaternion::from_euler_angles(deg.to_radians(), 0.0, 0.0);
        Isometry3::from_parts(down.translation, tilt * down.rotation)
    }

    #[test]
    fn a_camera_tilted_towards_the_horizon_is_refused_before_it_generates_the_floor_it_sees() {
        // 10 deg (a base on a bump): rendered as usual.
        let mut cam = camera();
        cam.render(&tilted(10.0), &tilted(10.0), 0.0).unwrap();
        // 55 deg (a tipped base): ~1 m of floor, hundreds of chunks: an error naming it, and
        // nothing generated (the fault matrix once grew to 24 GB on a tipped base's frames).
        let before = cam.texture().generated_chunks();
        match cam.render(&tilted(55.0), &tilted(55.0), 0.0) {
            Err(FloorCameraError::FloorTooFar { chunks, max_chunks, .. }) => {
                assert!(chunks > max_chunks as u64, "{chunks} chunks")
            }
            other => panic!("{other:?}"),
        }
        assert_eq!(cam.texture().generated_chunks(), before);
    }

    /// Writes a few frames as PGM to $FLOOR_CAMERA_DUMP (a directory) to look at them.
    #[test]
    fn dump_frames_when_asked() {
        let Ok(dir) = std::env::var("FLOOR_CAMERA_DUMP") else { return };
        let mut cam = camera();
        for (i, (x, y, yaw, speed)) in
            [(0.13, 0.07, 0.0, 0.0), (0.28, 0.27, 0.3, 0.0), (1.0, 2.0, 0.0, 1.0)].into_iter().enumerate()
        {
            let start = looking_down(x, y, yaw);
            let end = looking_down(x + speed * 0.004, y, yaw);
            let img = cam.render(&start, &end, 0.0).unwrap();
            let mut bytes = format!("P5\n{} {}\n255\n", img.width, img.height).into_bytes();
            bytes.extend_from_slice(&img.data);
            std::fs::write(format!("{dir}/frame{i}.pgm"), bytes).unwrap();
        }
    }

    #[test]
    fn camera_info_has_k_and_no_distortion() {
        let info = FloorCameraConfig::default().camera_info();
        assert_eq!(info.k, [120.0, 0.0, 79.5, 0.0, 120.0, 59.5, 0.0, 0.0, 1.0]);
        assert_eq!(info.d, [0.0; 5]);
        assert_eq!(info.distortion_model, "plumb_bob");
        let big = FloorCameraConfig::default().with_resolution(320, 240).camera_info();
        assert_eq!(big.k, [240.0, 0.0, 159.5, 0.0, 240.0, 119.5, 0.0, 0.0, 1.0]);
    }

    #[test]
    fn config_reads_from_yaml_and_refuses_unknown_fields() {
        let cfg: FloorCameraConfig = serde_yaml::from_str("width_px: 192\nfloor: {style: terrazzo}\n").unwrap();
        assert_eq!(cfg.width_px, 192);
        assert!(serde_yaml::from_str::<FloorCameraConfig>("widht_px: 192\n").is_err());
    }
}
