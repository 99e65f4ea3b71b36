//! The perception sensors of the simulated robot (paper sec. II-A: the user clicks the handle
//! in the front camera's image; the 3-D point is taken from the tilting laser's point cloud):
//! [`front_camera`] and [`tilt_laser`], both casting rays into a [`scene::Scene`] of the URDF
//! visuals of the robot and the mechanism posed from the simulation
//! ([`crate::Simulation::scene`]). Both are pure: poses and the scene in, pixels and points out,
//! each with its own seeded noise stream; the node renders them off the physics thread.

pub mod front_camera;
pub mod scene;
pub mod tilt_laser;

pub use front_camera::{FrontCamera, FrontCameraConfig, Pinhole, RgbImage};
pub use scene::{FloorPattern, Hit, Material, Scene, SurfaceKind, VisualModel};
pub use tilt_laser::{Cloud, ScanSchedule, ScanTick, SweepAssembler, TiltLaser, TiltLaserConfig};

/// A perception sensor's configuration was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PerceptionError {
    /// A field is out of range.
    #[error("invalid perception config `{field}`: {reason}")]
    InvalidConfig {
        /// The field.
        field: String,
        /// Why.
        reason: String,
    },
}
