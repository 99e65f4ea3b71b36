//! `visual_odometry_core`: visual odometry from a floor-facing camera with a light ring (A. Jain
//! and C. C. Kemp, "Pulling Open Doors and Drawers: Coordinating an Omni-directional Base and a
//! Compliant Arm with Equilibrium Point Control", ICRA 2010, sec. III): the base pose o in
//! `odom` that the CEP controller re-expresses its equilibrium point with (eq. 3), from the
//! images of a downward camera under the base, through OpenCV. No ROS: time is an argument
//! ([`VisualOdometry::process`]`(frame, stamp_s)`).
//!
//! Modules: [`camera`] (pixel <-> floor in `base_link`), [`frame`] (the image gates),
//! [`estimator`] (the two compared methods behind [`MotionEstimator`]), [`odometry`] (keyframes,
//! the RANSAC fit, motion limits, covariance, gaps), [`config`].

// Product code: no bare unwrap() (an error carries its context); tests may unwrap.
#![cfg_attr(not(test), warn(clippy::unwrap_used))]
#![warn(missing_docs)]

pub mod camera;
pub mod config;
pub mod error;
pub mod estimator;
pub mod frame;
pub mod odometry;

pub use camera::{CameraIntrinsics, FloorCameraModel};
pub use config::{CovarianceModel, Method, MotionLimits, QualityGates, VoConfig};
pub use error::VoError;
pub use estimator::{Correspondences, LkFlow, MotionEstimator, PhaseCorrelation};
pub use frame::{Frame, SkipCounts, SkipReason};
pub use odometry::{FrameOutcome, Twist2, VisualOdometry, VoOutput};
