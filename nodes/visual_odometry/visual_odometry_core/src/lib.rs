//! `visual_odometry_core`: visual odometry from a floor-facing camera with a light ring (A. Jain
//! and C. C. Kemp, "Pulling Open Doors and Drawers: Coordinating an Omni-directional Base and a
//! Compliant Arm with Equilibrium Point Control", ICRA 2010, sec. III): the base pose o in
//! `odom` that the CEP controller re-expresses its equilibrium point with (eq. 3), from the
//! images of a downward camera under the base, through OpenCV. No ROS: time is an argument
//! ([`VisualOdometry::process`]`(frame, stamp_s)`).
//!
//! # The comparison (`cargo run -p benchmarks --bin vo_bench`, `docs/visual_odometry.md`)
//! Both methods on the same 1649 rendered frames of a 21.4 m mixed path (straight runs,
//! strafing, turns in place, an arc, the pull's 2-5 cm/s motions), 160 x 120 px at 20 Hz, on a
//! loaded 2-core VM, OpenCV on one thread:
//!
//! | method | drift % of distance | final heading error | frame median | frame p99 | skipped |
//! |---|---|---|---|---|---|
//! | LK flow (default) | 0.196 % | 0.41 deg | 0.89 ms | 5.4 ms | 0 |
//! | phase correlation | 41.4 % | 126 deg | 1.44 ms | 18.4 ms | 562 |
//!
//! LK flow is the default: it tracks every frame within the 5 ms limit and meets the 0.5 % /
//! 1 deg targets. Its rotation was under-read by 0.5 % until the light ring's vignetting was
//! divided out ([`flat_field`]) and LK windows were kept inside the image ([`LkFlow`]).
//! Phase correlation loses a third of the frames (weak global match beyond ~20 % shift or a
//! few degrees from the keyframe). The log-polar (Fourier-Mellin) rotation alone failed
//! outright: the floor texture is isotropic, so its spectrum carries no orientation; it is one
//! rotation candidate among the prediction and a small search.
//!
//! Modules: [`camera`] (pixel <-> floor in `base_link`), [`frame`] (the image gates),
//! [`flat_field`] (the vignetting divided out before matching),
//! [`estimator`] (the two compared methods behind [`MotionEstimator`]), [`odometry`] (keyframes,
//! the RANSAC fit, motion limits, covariance, gaps), [`config`].

// Product code: no bare unwrap() (an error carries its context); tests may unwrap.
#![cfg_attr(not(test), warn(clippy::unwrap_used))]
#![warn(missing_docs)]

pub mod camera;
pub mod config;
pub mod error;
pub mod estimator;
pub mod flat_field;
pub mod frame;
pub mod odometry;

pub use camera::{CameraIntrinsics, FloorCameraModel};
pub use config::{CovarianceModel, Method, MotionLimits, QualityGates, VoConfig};
pub use error::VoError;
pub use estimator::{Correspondences, LkFlow, MotionEstimator, PhaseCorrelation};
pub use frame::{Frame, SkipCounts, SkipReason};
pub use odometry::{FrameOutcome, Twist2, VisualOdometry, VoOutput};
