//! `base_controller_core`: the controller of the omnidirectional base, after A. Jain and C. C.
//! Kemp, "Pulling Open Doors and Drawers: Coordinating an Omni-directional Base and a Compliant
//! Arm with Equilibrium Point Control", ICRA 2010, sec. VI (eqs. (9)-(12)) and VII, with the
//! constants and refinements of the authors' released code (gt-ros-pkg/hrl,
//! `code_publications/2010_icra_epc_pull`: `segway_motion_calc.py`, `compliant_trajectories.py`).
//! Pure library (no ROS, no DDS, no clock reads): the `base_controller` node and the in-process
//! composition drive the same [`BaseController`] at 10 Hz.
//!
//! # Frames (REP-103: x forward, y left, z up; angles counter-clockwise about z)
//! - `odom`: fixed to the floor; the visual-odometry pose o = `base_link` in `odom` (planar:
//!   x, y, yaw). Move-to goals are poses of `base_link` in `odom`.
//! - `base_link`: the base, origin on the floor at its centre. **Every twist this crate returns
//!   is the velocity of `base_link` expressed in `base_link`** (`cmd_vel`).
//! - `torso_link` = the paper's frame l: identity rotation w.r.t. `base_link`, origin
//!   (0, 0, 0.70 m + torso lift) (urdf/epc_robot.urdf); x_eq^l, x_ee^l and the workspace slices
//!   are in it. Only its planar part matters here, and the code uses `base_from_torso` rather
//!   than assume it.
//! - `w` (the CEP controller's world frame, fixed at the handle) does not appear: the base
//!   controller sees the CEP in l, where the base's motion shows up (eq. (3)).
//!
//! # Signs
//! - Signed distance to the boundary: positive inside the workspace, negative outside (the
//!   released code's convention).
//! - Eq. (12): the base translates along -r/|r|, towards the nearby boundary; the handle and the
//!   CEP (fixed in w) then move the opposite way in l, into the workspace.
//! - Yaw hold: w_z = -0.05 /s x (yaw - held yaw): it turns the base back (counter-clockwise when
//!   it has turned clockwise).
//! - No motion towards the mechanism: the commanded `base_link` v_x is never > 0 during a pull.
//!
//! # Modules
//! - [`repulsion`]: eqs. (9)-(12) as pure functions.
//! - [`command`]: the per-tick pull command of the released `segway_motion_local` (translation,
//!   rotation compensation, yaw hold, clamp, limits).
//! - [`move_to`]: [`MoveTo`], a base pose goal in `odom` (for the approach, sec. III).
//! - [`controller`]: [`BaseController`], the modes, input checks and diagnostics; the standoff
//!   (our addition: the base backs away as the hook tip comes closer than at the pull's start).
//! - [`door`]: the door clearance (our addition: away from a rotary estimate's swinging panel).
//! - [`config`]: every constant with unit, default and source.
//!
//! Units: m, rad, s throughout.

// Product code: no bare unwrap() (an error carries its context); tests may unwrap.
#![cfg_attr(not(test), warn(clippy::unwrap_used))]
#![warn(missing_docs)]

pub mod command;
pub mod config;
pub mod controller;
pub mod door;
pub mod error;
pub mod move_to;
pub mod repulsion;
pub mod types;

pub use command::{pull_command, PullCommandDetail};
pub use config::{BaseControllerConfig, MoveToConfig};
pub use controller::{
    planar_pose, BaseCommand, BaseController, BaseInputs, BaseStatus, Measurements, PullReport, RotaryEstimate,
};
pub use door::{door_clearance, DoorClearance, DoorSweep};
pub use error::BaseControllerError;
pub use move_to::{MoveTo, MoveToFailure, MoveToProgress, MoveToState};
pub use repulsion::{base_direction, repulsion_resultant_per_m, x_close, ClosePoint, Repulsion, RepulsionRule, XClose};
pub use robot_model::workspace::{BoundaryDistance, WorkspaceBoundary};
pub use types::{wrap_angle_rad, Input, PlanarTwist, Stamped};
