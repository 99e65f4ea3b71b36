//! Configuration of the simulated floor camera (paper sec. III: a floor-facing camera with a
//! light ring) and the `sensor_msgs/CameraInfo` numbers it publishes. `Default` is the
//! documented camera; `validate()` names the bad field.

use serde::Deserialize;

use super::FloorCameraError;

/// What the floor looks like.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum FloorStyle {
    /// Vinyl tiles that all carry one print (the speckle and mottling repeat every tile, as a
    /// printed vinyl floor does), a small colour-batch difference per tile, grout lines, and
    /// surface grain that does not repeat. The default: repeated texture is the harder floor.
    #[default]
    VinylPrint,
    /// Terrazzo tiles: every tile has its own chips (stone speckle), brightness and mottling.
    Terrazzo,
}

/// The procedural floor.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FloorTextureConfig {
    /// Which floor (see [`FloorStyle`]). Default `vinyl_print`.
    pub style: FloorStyle,
    /// Tile edge length (m). Default 0.3 (a common 300 mm tile).
    pub tile_size_m: f64,
    /// Grout line width (m). Default 0.003.
    pub grout_width_m: f64,
    /// Seed of the floor's pattern (independent of the sensor noise seed). Default 7.
    pub seed: u64,
    /// How many 64 mm x 64 mm texture chunks are kept (16 KiB each); the least recently used
    /// is dropped beyond it and regenerated, identically, if seen again. Default 96 (1.5 MiB).
    pub max_cached_chunks: usize,
    /// Fraction of the tiles that are texture-poor (a fault to inject: freshly polished or
    /// plain tiles, a rug): on such a tile every layer's contrast about the tile's mean albedo
    /// is scaled by `plain_tile_contrast`, grout lines included. Which tiles: a hash of the
    /// floor's seed and the tile index. Default 0.
    pub plain_tile_fraction: f64,
    /// The contrast left on a texture-poor tile (0..=1). Default 0.05.
    pub plain_tile_contrast: f64,
}

impl Default for FloorTextureConfig {
    fn default() -> Self {
        Self {
            style: FloorStyle::VinylPrint,
            tile_size_m: 0.3,
            grout_width_m: 0.003,
            seed: 7,
            max_cached_chunks: 96,
            plain_tile_fraction: 0.0,
            plain_tile_contrast: 0.05,
        }
    }
}

/// Configuration of [`super::FloorCamera`]. `Default` is the documented camera: 160 x 120 px at
/// 20 Hz, 1.0 mm of floor per pixel from the URDF's 0.12 m height (why: `floor_camera` module
/// docs, "Resolution and rate").
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FloorCameraConfig {
    /// Image width (px). Default 160.
    pub width_px: u32,
    /// Image height (px). Default 120.
    pub height_px: u32,
    /// Focal length along x (px). Default 120 (67 deg horizontal field of view; 1.0 mm/px on
    /// the floor at 0.12 m).
    pub fx_px: f64,
    /// Focal length along y (px). Default 120.
    pub fy_px: f64,
    /// Principal point x (px, OpenCV convention: pixel centres at integers). Default 79.5.
    pub cx_px: f64,
    /// Principal point y (px). Default 59.5.
    pub cy_px: f64,
    /// Frame rate in sim time (Hz); must be >= 20. Default 20.
    pub rate_hz: f64,
    /// Exposure time (s): the motion blur integrates the true motion over it. Default 0.004 (a
    /// light ring allows short exposures).
    pub exposure_s: f64,
    /// Spatial supersampling: n x n jittered samples per pixel and time sample. Default 2.
    pub supersampling: u32,
    /// Time samples per pixel of motion blur length (the blur is integrated with
    /// ceil(blur_px x this) samples, at least 1). Default 1.5.
    pub time_samples_per_blur_px: f64,
    /// Upper bound of the time samples per frame. Default 12.
    pub max_time_samples: u32,
    /// Brightness (DN) of a floor albedo of 1/255 at the image centre, at unit gain. Default
    /// 0.95 (a mid tile reads ~130 DN).
    pub brightness_dn: f64,
    /// Light-ring vignetting: relative loss of illumination at the image corners (quadratic in
    /// the radius). Default 0.35.
    pub vignetting_at_corner: f64,
    /// Slow gain change (auto-exposure hunting, LED warm-up): peak relative amplitude. Default
    /// 0.08.
    pub gain_drift_fraction: f64,
    /// Period of the slow gain change (s). Default 23.
    pub gain_drift_period_s: f64,
    /// Shot noise: variance per DN of signal (DN^2/DN). Default 0.04 (sigma 2.3 DN at 130 DN).
    pub shot_noise_dn2_per_dn: f64,
    /// Read noise, standard deviation (DN). Default 1.2.
    pub read_noise_dn: f64,
    /// Seed of the sensor noise and the gain drift phases. Default 11.
    pub seed: u64,
    /// The floor.
    pub floor: FloorTextureConfig,
}

impl Default for FloorCameraConfig {
    fn default() -> Self {
        Self {
            width_px: 160,
            height_px: 120,
            fx_px: 120.0,
            fy_px: 120.0,
            cx_px: 79.5,
            cy_px: 59.5,
            rate_hz: 20.0,
            exposure_s: 0.004,
            supersampling: 2,
            time_samples_per_blur_px: 1.5,
            max_time_samples: 12,
            brightness_dn: 0.95,
            vignetting_at_corner: 0.35,
            gain_drift_fraction: 0.08,
            gain_drift_period_s: 23.0,
            shot_noise_dn2_per_dn: 0.04,
            read_noise_dn: 1.2,
            seed: 11,
            floor: FloorTextureConfig::default(),
        }
    }
}

/// The numbers of a `sensor_msgs/CameraInfo` for this camera (no distortion: model
/// `plumb_bob`, D = 0; R = identity; P = [K | 0]).
#[derive(Debug, Clone, PartialEq)]
pub struct CameraInfoNumbers {
    /// Image width (px).
    pub width: u32,
    /// Image height (px).
    pub height: u32,
    /// `plumb_bob`.
    pub distortion_model: &'static str,
    /// D: five zeros.
    pub d: [f64; 5],
    /// K, row-major 3x3.
    pub k: [f64; 9],
    /// R, row-major 3x3 (identity: monocular).
    pub r: [f64; 9],
    /// P, row-major 3x4.
    pub p: [f64; 12],
}

impl FloorCameraConfig {
    /// The same camera at another resolution with the same field of view (fx, fy, cx, cy scaled).
    pub fn with_resolution(mut self, width_px: u32, height_px: u32) -> Self {
        let sx = f64::from(width_px) / f64::from(self.width_px);
        let sy = f64::from(height_px) / f64::from(self.height_px);
        self.fx_px *= sx;
        self.fy_px *= sy;
        self.cx_px = (self.cx_px + 0.5) * sx - 0.5;
        self.cy_px = (self.cy_px + 0.5) * sy - 0.5;
        self.width_px = width_px;
        self.height_px = height_px;
        self
    }

    /// Frame period (s).
    pub fn period_s(&self) -> f64 {
        1.0 / self.rate_hz
    }

    /// CameraInfo numbers: K from fx, fy, cx, cy; D = 0 (`plumb_bob`).
    pub fn camera_info(&self) -> CameraInfoNumbers {
        let (fx, fy, cx, cy) = (self.fx_px, self.fy_px, self.cx_px, self.cy_px);
        CameraInfoNumbers {
            width: self.width_px,
            height: self.height_px,
            distortion_model: "plumb_bob",
            d: [0.0; 5],
            k: [fx, 0.0, cx, 0.0, fy, cy, 0.0, 0.0, 1.0],
            r: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
            p: [fx, 0.0, cx, 0.0, 0.0, fy, cy, 0.0, 0.0, 0.0, 1.0, 0.0],
        }
    }

    /// Checks every field; the error names the first bad one.
    pub fn validate(&self) -> Result<(), FloorCameraError> {
        let bad = |field: &str, reason: String| Err(FloorCameraError::InvalidConfig { field: field.into(), reason });
        if !(8..=4096).contains(&self.width_px) {
            return bad("width_px", format!("{} not in 8..=4096", self.width_px));
        }
        if !(8..=4096).contains(&self.height_px) {
            return bad("height_px", format!("{} not in 8..=4096", self.height_px));
        }
        for (name, v) in [("fx_px", self.fx_px), ("fy_px", self.fy_px)] {
            if !(v.is_finite() && v > 0.0) {
                return bad(name, format!("{v} must be finite and > 0"));
            }
        }
        for (name, v, n) in [("cx_px", self.cx_px, self.width_px), ("cy_px", self.cy_px, self.height_px)] {
            if !(v.is_finite() && (0.0..=f64::from(n)).contains(&v)) {
                return bad(name, format!("{v} outside the image (0..={n})"));
            }
        }
        if !(self.rate_hz.is_finite() && self.rate_hz >= 20.0 && self.rate_hz <= 1000.0) {
            return bad("rate_hz", format!("{} not in [20, 1000] Hz", self.rate_hz));
        }
        if !(self.exposure_s.is_finite() && self.exposure_s >= 0.0 && self.exposure_s <= self.period_s()) {
            return bad("exposure_s", format!("{} not in [0, frame period {}] s", self.exposure_s, self.period_s()));
        }
        if !(1..=8).contains(&self.supersampling) {
            return bad("supersampling", format!("{} not in 1..=8", self.supersampling));
        }
        if !(1..=64).contains(&self.max_time_samples) {
            return bad("max_time_samples", format!("{} not in 1..=64", self.max_time_samples));
        }
        let non_negative = [
            ("time_samples_per_blur_px", self.time_samples_per_blur_px),
            ("brightness_dn", self.brightness_dn),
            ("gain_drift_fraction", self.gain_drift_fraction),
            ("shot_noise_dn2_per_dn", self.shot_noise_dn2_per_dn),
            ("read_noise_dn", self.read_noise_dn),
        ];
        for (name, v) in non_negative {
            if !(v.is_finite() && v >= 0.0) {
                return bad(name, format!("{v} must be finite and >= 0"));
            }
        }
        if !(self.vignetting_at_corner.is_finite() && (0.0..1.0).contains(&self.vignetting_at_corner)) {
            return bad("vignetting_at_corner", format!("{} not in [0, 1)", self.vignetting_at_corner));
        }
        if self.gain_drift_fraction >= 0.5 {
            return bad("gain_drift_fraction", format!("{} must be < 0.5", self.gain_drift_fraction));
        }
        if !(self.gain_drift_period_s.is_finite() && self.gain_drift_period_s > 0.0) {
            return bad("gain_drift_period_s", format!("{} must be finite and > 0", self.gain_drift_period_s));
        }
        let f = &self.floor;
        if !(f.tile_size_m.is_finite() && (0.05..=2.0).contains(&f.tile_size_m)) {
            return bad("floor.tile_size_m", format!("{} not in [0.05, 2] m", f.tile_size_m));
        }
        if !(f.grout_width_m.is_finite() && f.grout_width_m >= 0.0 && f.grout_width_m < 0.2 * f.tile_size_m) {
            return bad("floor.grout_width_m", format!("{} not in [0, tile_size_m / 5)", f.grout_width_m));
        }
        for (name, v) in
            [("floor.plain_tile_fraction", f.plain_tile_fraction), ("floor.plain_tile_contrast", f.plain_tile_contrast)]
        {
            if !(v.is_finite() && (0.0..=1.0).contains(&v)) {
                return bad(name, format!("{v} not in [0, 1]"));
            }
        }
        if f.max_cached_chunks < 32 {
            return bad(
                "floor.max_cached_chunks",
                format!("{} < 32 (one frame may need that many)", f.max_cached_chunks),
            );
        }
        Ok(())
    }
}
