//! The floor-facing camera of paper sec. III ("visual odometry from a floor-facing camera with a
//! light ring"): a seeded procedural floor ([`texture`]) and the image formation of a downward
//! camera under the base ([`render`]), rendered from the TRUE camera pose so that the visual
//! odometry can be measured against ground truth. The URDF mounts `floor_camera_optical_frame`
//! 0.12 m above the floor under `base_link`, looking straight down (REP-103 optical frame: z
//! along the optical axis, x right, y down; image up = base forward, image right = base right).
//! [`FloorCameraConfig::camera_info`] gives the `sensor_msgs/CameraInfo` numbers (K, D = 0,
//! `plumb_bob`).
//!
//! # Honest images (no "inverse crime")
//! The renderer shares no code and no interpolation with the visual odometry
//! (`visual_odometry_core`): it never calls OpenCV and never resamples an image. The scene is a
//! floor defined on 0.5 mm texels (half an image pixel, generated procedurally in world
//! coordinates); each image pixel is the Monte-Carlo area integral of that scene: 2 x 2
//! stratified jittered rays per pixel (pattern fixed per pixel) through the exact pinhole onto
//! the floor plane, times 1-12 time samples over the exposure (motion blur from the interpolated
//! true pose), nearest-texel lookup. The VO instead works on the 8-bit images only, through
//! OpenCV's image pyramids, bilinear warps, DFTs and Lucas-Kanade windows, and knows nothing of
//! texels, jitter or the exposure. On top come what a real sensor adds and the VO must survive:
//! light-ring vignetting (35 % at the corners), a slow gain drift (+-8 %, 23 s), shot noise
//! (0.04 DN^2/DN) and read noise (1.2 DN), rounding and clipping to 8 bits.
//!
//! # The floor
//! 300 mm tiles with 3 mm grout lines; per-tile speckle (chips of 0.4-1.8 mm: terrazzo stone or
//! vinyl flecks), 16 mm mottling and per-texel grain. [`FloorStyle::VinylPrint`] (default) repeats
//! one print in every tile, as printed vinyl does (the repeated texture a real floor has);
//! [`FloorStyle::Terrazzo`] makes every tile unique. Chunks of 64 mm x 64 mm (16 KiB) are generated
//! on first sight and kept in a least-recently-used cache of 96 chunks (1.5 MiB) whatever the
//! path length; a chunk dropped and seen again is regenerated identically.
//!
//! # Resolution and rate
//! Default 160 x 120 px, fx = fy = 120 px (67 deg horizontal field of view, 1.0 mm of floor per
//! pixel at 0.12 m, a 160 mm x 120 mm footprint), 20 Hz of sim time, 4 ms exposure. Why: a
//! moving-base trial must run >= 20x real time on one core with the camera and the VO on every
//! frame; the 1 kHz physics already takes 20-30 ms per simulated second, leaving ~1 ms per frame
//! at 20 Hz for render + VO, and both cost about linearly in pixels. 160 x 120 is the smallest
//! of the candidates (160 x 120, 192 x 144, 256 x 192) and the only one near that budget:
//! measured with `vo_bench` on a loaded 2-core VM, render median 1.1 ms (CPU mean 1.5 ms, with the
//! floor's chunk generation) and LK VO median 0.9 ms per frame (`docs/visual_odometry.md`); the
//! larger sizes were not yet measured. At 20 Hz the
//! base's 1.3 m/s limit would move 65 mm per frame (over half the footprint's height); the
//! approach and the pull move at 0.02-0.6 m/s, 1-30 mm per frame.

pub mod config;
pub mod render;
pub mod schedule;
pub mod texture;

use nalgebra::Isometry3;
use thiserror::Error;

pub use config::{CameraInfoNumbers, FloorCameraConfig, FloorStyle, FloorTextureConfig};
pub use render::{FloorCamera, MonoImage, RenderStats};
pub use schedule::{Exposure, ExposureSchedule};
pub use texture::{FloorTexture, TEXEL_M};

/// What can go wrong building or running the floor camera.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum FloorCameraError {
    /// A configuration field is out of range.
    #[error("invalid floor camera config field `{field}`: {reason}")]
    InvalidConfig {
        /// Field path.
        field: String,
        /// What is wrong.
        reason: String,
    },
    /// A non-finite number was passed.
    #[error("non-finite value for {what}")]
    NonFinite {
        /// Which argument.
        what: String,
    },
    /// A corner of the image does not see the floor (camera below the floor, or tilted up).
    #[error("the floor is not in view ({which} pose): camera height {height_m} m, corner ray z {ray_z}")]
    FloorNotInView {
        /// Which pose (`start`, `end`, `during the exposure`).
        which: String,
        /// Camera height above the floor (m).
        height_m: f64,
        /// z of the corner ray in the world (must be < 0).
        ray_z: f64,
    },
    /// The image sees more floor than the texture cache holds (the camera tilted towards the
    /// horizon: the base pitched or tipped); rendering it would generate that many chunks.
    #[error(
        "the floor camera sees {width_m:.2} m x {depth_m:.2} m of floor ({chunks} texture chunks > max_cached_chunks {max_chunks}): tilted too far from looking down (the base pitched or tipped?)"
    )]
    FloorTooFar {
        /// Extent of the seen floor along world x (m).
        width_m: f64,
        /// Extent along world y (m).
        depth_m: f64,
        /// Chunks the window would need.
        chunks: u64,
        /// The cache's bound.
        max_chunks: usize,
    },
    /// The robot model lacks the camera frames.
    #[error("robot model: {0}")]
    Model(#[from] robot_model::KinematicsError),
}

/// `base_link` -> `floor_camera_optical_frame` of a robot model (the URDF's fixed joints).
pub fn base_from_floor_camera(model: &robot_model::RobotModel) -> Result<Isometry3<f64>, FloorCameraError> {
    use robot_model::frames;
    Ok(model.chain(frames::BASE, frames::FLOOR_CAMERA_OPTICAL)?.fk(&[])?)
}
