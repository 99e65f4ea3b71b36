//! Hook orientations (paper sec. II and VIII-A: the user says whether to hook the handle with
//! the hook pointing up or left; Fig. 7 computes the workspace per orientation).
//!
//! Definition. The `hook_tip` frame of `urdf/epc_robot.urdf` has
//! - x = the approach axis: the tool axis out of the wrist, along the shank, towards the
//!   mechanism;
//! - z = the finger direction (the finger is bent 90 deg from the shank);
//! - y = z cross x.
//!
//! A hook orientation is the desired orientation of `hook_tip` in `torso_link` (frame l):
//! - [`HookOrientation::Up`]: approach +x (facing the mechanism), finger +z (up). The rotation
//!   is the identity: `hook_tip` axes = `torso_link` axes.
//! - [`HookOrientation::Left`]: approach +x, finger +y (to the robot's left); `hook_tip` y
//!   points down (-z). This is a rotation of -90 deg about x.
//!
//! With the released-code kinematics, q = (90 deg, 0, 0, 0, 0, 0, 0) (arm straight forward)
//! puts `hook_tip` exactly in the Up orientation.

use nalgebra::{UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

/// How the hook is held relative to the torso frame (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum HookOrientation {
    /// Finger pointing up (+z of `torso_link`), approach +x.
    Up,
    /// Finger pointing left (+y of `torso_link`), approach +x.
    Left,
}

impl HookOrientation {
    /// Both orientations, in a fixed order.
    pub const ALL: [HookOrientation; 2] = [HookOrientation::Up, HookOrientation::Left];

    /// The desired orientation of `hook_tip` expressed in `torso_link`
    /// (`torso_from_hook_tip.rotation`).
    pub fn target_rotation_in_torso(&self) -> UnitQuaternion<f64> {
        match self {
            HookOrientation::Up => UnitQuaternion::identity(),
            HookOrientation::Left => UnitQuaternion::from_axis_angle(&Vector3::x_axis(), -std::f64::consts::FRAC_PI_2),
        }
    }

    /// Unit finger direction in `torso_link` for this orientation.
    pub fn finger_direction_in_torso(&self) -> Vector3<f64> {
        self.target_rotation_in_torso() * Vector3::z()
    }

    /// Unit approach (tool) direction in `torso_link` for this orientation (+x for both).
    pub fn approach_direction_in_torso(&self) -> Vector3<f64> {
        self.target_rotation_in_torso() * Vector3::x()
    }

    /// Lower-case name (`"up"`, `"left"`), as used in file names and parameters.
    pub fn as_str(&self) -> &'static str {
        match self {
            HookOrientation::Up => "up",
            HookOrientation::Left => "left",
        }
    }
}

impl std::fmt::Display for HookOrientation {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}
