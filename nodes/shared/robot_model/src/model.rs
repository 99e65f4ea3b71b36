//! The robot model read from URDF: links (with inertials) and joints as a tree, with the
//! transforms converted to nalgebra. Chains between any two frames are cut from it
//! (see [`crate::chain`]). Used for every kinematic computation of the paper (sec. IV-VIII).

use std::collections::HashMap;
use std::path::Path;

use nalgebra::{Isometry3, Matrix3, Point3, Translation3, Unit, UnitQuaternion, Vector3};

use crate::error::{KinematicsError, Result};

/// The repository's robot description, embedded at compile time (`urdf/epc_robot.urdf`).
pub const EPC_ROBOT_URDF: &str = include_str!("../../../../urdf/epc_robot.urdf");

/// Names of the frames of `urdf/epc_robot.urdf` that other nodes rely on.
pub mod frames {
    /// Omnidirectional base; origin on the floor at the base centre, x forward, z up.
    pub const BASE: &str = "base_link";
    /// The paper's torso frame l: x forward, y left, z up, at shoulder height.
    pub const TORSO: &str = "torso_link";
    /// Wrist F/T sensor frame (tool-side face, z along the tool axis).
    pub const FT_SENSOR: &str = "ft_sensor_link";
    /// The hook body.
    pub const HOOK: &str = "hook_link";
    /// The hook's working point: x = approach axis, z = finger direction.
    pub const HOOK_TIP: &str = "hook_tip";
    /// Floor-facing camera (REP-103 link frame, x = optical axis, pointing down).
    pub const FLOOR_CAMERA: &str = "floor_camera_link";
    /// Floor camera optical frame (z forward, x right, y down).
    pub const FLOOR_CAMERA_OPTICAL: &str = "floor_camera_optical_frame";
    /// Front camera on the torso.
    pub const FRONT_CAMERA: &str = "front_camera_link";
    /// Front camera optical frame (z forward, x right, y down).
    pub const FRONT_CAMERA_OPTICAL: &str = "front_camera_optical_frame";
    /// Tilting laser range finder.
    pub const LASER: &str = "laser_link";
    /// The four Mecanum wheels.
    pub const WHEELS: [&str; 4] = ["wheel_fl_link", "wheel_fr_link", "wheel_rl_link", "wheel_rr_link"];
    /// The arm links, J0 .. J6 children.
    pub const ARM_LINKS: [&str; 7] =
        ["arm_link0", "arm_link1", "arm_link2", "arm_link3", "arm_link4", "arm_link5", "arm_link6"];
    /// The arm joints J0 .. J6 (MEKA angles, rad).
    pub const ARM_JOINTS: [&str; 7] = ["arm_j0", "arm_j1", "arm_j2", "arm_j3", "arm_j4", "arm_j5", "arm_j6"];
    /// The torso lift (prismatic, +z, m).
    pub const TORSO_LIFT_JOINT: &str = "torso_lift_joint";
    /// The laser tilt joint (revolute about y, rad).
    pub const LASER_TILT_JOINT: &str = "laser_tilt_joint";
}

/// How a joint moves.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum JointKind {
    /// Rigid.
    Fixed,
    /// Rotation about `axis`, with limits (rad).
    Revolute,
    /// Rotation about `axis` without limits (rad).
    Continuous,
    /// Translation along `axis`, with limits (m).
    Prismatic,
}

impl JointKind {
    /// True for joints that have a joint variable.
    pub fn is_movable(self) -> bool {
        !matches!(self, JointKind::Fixed)
    }
}

/// One URDF joint, converted.
#[derive(Debug, Clone)]
pub struct ModelJoint {
    /// Joint name.
    pub name: String,
    /// Joint type.
    pub kind: JointKind,
    /// Parent link index in [`RobotModel::links`].
    pub parent: usize,
    /// Child link index in [`RobotModel::links`].
    pub child: usize,
    /// Pose of the joint frame (= child frame at q = 0) in the parent link frame.
    pub parent_from_joint: Isometry3<f64>,
    /// Joint axis in the joint frame (unit).
    pub axis: Unit<Vector3<f64>>,
    /// Lower limit (rad or m); `-inf` for continuous joints.
    pub lower: f64,
    /// Upper limit (rad or m); `+inf` for continuous joints.
    pub upper: f64,
    /// Effort limit (Nm or N).
    pub effort: f64,
    /// Velocity limit (rad/s or m/s).
    pub velocity: f64,
}

/// Mass properties of a link, in the link frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LinkInertial {
    /// Mass (kg).
    pub mass_kg: f64,
    /// Centre of mass in the link frame (m).
    pub com_link_m: Point3<f64>,
    /// Rotational inertia about the centre of mass, axes of the link frame (kg m^2).
    pub inertia_com_link_kg_m2: Matrix3<f64>,
}

/// One URDF link.
#[derive(Debug, Clone)]
pub struct ModelLink {
    /// Link name.
    pub name: String,
    /// Mass and centre of mass.
    pub inertial: LinkInertial,
    /// Index of the joint whose child this link is (`None` for the root).
    pub parent_joint: Option<usize>,
    /// Indices of joints whose parent this link is.
    pub child_joints: Vec<usize>,
}

/// A robot model: a tree of links and joints, read from URDF.
#[derive(Debug, Clone)]
pub struct RobotModel {
    /// Robot name from the URDF.
    pub name: String,
    /// All links.
    pub links: Vec<ModelLink>,
    /// All joints.
    pub joints: Vec<ModelJoint>,
    /// Index of the root link.
    pub root: usize,
    link_index: HashMap<String, usize>,
    joint_index: HashMap<String, usize>,
    urdf_text: String,
}

/// URDF `origin` (xyz + rpy, fixed axes roll about x, then pitch about y, then yaw about z) as
/// an isometry.
pub fn pose_to_isometry(xyz: [f64; 3], rpy: [f64; 3]) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(xyz[0], xyz[1], xyz[2]),
        UnitQuaternion::from_euler_angles(rpy[0], rpy[1], rpy[2]),
    )
}

/// The URDF's links with their inertials (tensors turned into the link's axes), by index.
fn read_links(robot: &urdf_rs::Robot) -> Result<(Vec<ModelLink>, HashMap<String, usize>)> {
    let mut links = Vec::with_capacity(robot.links.len());
    let mut link_index = HashMap::new();
    for l in &robot.links {
        if link_index.insert(l.name.clone(), links.len()).is_some() {
            return Err(KinematicsError::InvalidModel { reason: format!("duplicate link `{}`", l.name) });
        }
        let o = &l.inertial.origin;
        let i = &l.inertial.inertia;
        let inertia_inertial_frame = Matrix3::new(i.ixx, i.ixy, i.ixz, i.ixy, i.iyy, i.iyz, i.ixz, i.iyz, i.izz);
        // The inertial frame's rotation turns the tensor into the link's axes.
        let r = pose_to_isometry(o.xyz.0, o.rpy.0).rotation.to_rotation_matrix();
        links.push(ModelLink {
            name: l.name.clone(),
            inertial: LinkInertial {
                mass_kg: l.inertial.mass.value,
                com_link_m: Point3::new(o.xyz[0], o.xyz[1], o.xyz[2]),
                inertia_com_link_kg_m2: r.matrix() * inertia_inertial_frame * r.matrix().transpose(),
            },
            parent_joint: None,
            child_joints: Vec::new(),
        });
    }
    Ok((links, link_index))
}

/// One URDF joint, checked (a supported type, known links, a unit axis for a movable joint,
/// ordered limits).
fn read_joint(j: &urdf_rs::Joint, link_index: &HashMap<String, usize>) -> Result<ModelJoint> {
    let kind = match j.joint_type {
        urdf_rs::JointType::Fixed => JointKind::Fixed,
        urdf_rs::JointType::Revolute => JointKind::Revolute,
        urdf_rs::JointType::Continuous => JointKind::Continuous,
        urdf_rs::JointType::Prismatic => JointKind::Prismatic,
        ref other => {
            return Err(KinematicsError::UnsupportedJoint { joint: j.name.clone(), joint_type: format!("{other:?}") })
        }
    };
    let link = |name: &String| {
        link_index.get(name).copied().ok_or_else(|| KinematicsError::UnknownLink { name: name.clone() })
    };
    let (parent, child) = (link(&j.parent.link)?, link(&j.child.link)?);
    let axis_v = Vector3::new(j.axis.xyz[0], j.axis.xyz[1], j.axis.xyz[2]);
    let axis = if kind.is_movable() {
        Unit::try_new(axis_v, 1e-9)
            .ok_or_else(|| KinematicsError::InvalidModel { reason: format!("joint `{}` has a zero axis", j.name) })?
    } else {
        Vector3::x_axis()
    };
    let (lower, upper) = match kind {
        JointKind::Continuous => (f64::NEG_INFINITY, f64::INFINITY),
        JointKind::Fixed => (0.0, 0.0),
        _ => (j.limit.lower, j.limit.upper),
    };
    if kind.is_movable() && (lower.is_nan() || upper.is_nan() || lower > upper) {
        return Err(KinematicsError::InvalidModel {
            reason: format!("joint `{}` has limits [{lower}, {upper}]", j.name),
        });
    }
    Ok(ModelJoint {
        name: j.name.clone(),
        kind,
        parent,
        child,
        parent_from_joint: pose_to_isometry(j.origin.xyz.0, j.origin.rpy.0),
        axis,
        lower,
        upper,
        effort: j.limit.effort,
        velocity: j.limit.velocity,
    })
}

/// The URDF's joints, linked into `links` (each child has one parent joint), by index.
fn read_joints(
    robot: &urdf_rs::Robot,
    links: &mut [ModelLink],
    link_index: &HashMap<String, usize>,
) -> Result<(Vec<ModelJoint>, HashMap<String, usize>)> {
    let mut joints = Vec::with_capacity(robot.joints.len());
    let mut joint_index = HashMap::new();
    for j in &robot.joints {
        let joint = read_joint(j, link_index)?;
        if links[joint.child].parent_joint.is_some() {
            return Err(KinematicsError::InvalidModel {
                reason: format!("link `{}` has two parent joints", j.child.link),
            });
        }
        let idx = joints.len();
        if joint_index.insert(j.name.clone(), idx).is_some() {
            return Err(KinematicsError::InvalidModel { reason: format!("duplicate joint `{}`", j.name) });
        }
        links[joint.child].parent_joint = Some(idx);
        links[joint.parent].child_joints.push(idx);
        joints.push(joint);
    }
    Ok((joints, joint_index))
}

impl RobotModel {
    /// The repository's robot (`urdf/epc_robot.urdf`, embedded at build time).
    pub fn epc_robot() -> Result<Self> {
        Self::from_urdf_str(EPC_ROBOT_URDF)
    }

    /// Load a model from a URDF file.
    pub fn from_urdf_file(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path)
            .map_err(|source| KinematicsError::UrdfIo { path: path.to_path_buf(), source })?;
        Self::from_urdf_str(&text)
    }

    /// Load a model from URDF text.
    pub fn from_urdf_str(text: &str) -> Result<Self> {
        let robot =
            urdf_rs::read_from_string(text).map_err(|e| KinematicsError::UrdfParse { message: e.to_string() })?;
        let (mut links, link_index) = read_links(&robot)?;
        let (joints, joint_index) = read_joints(&robot, &mut links, &link_index)?;
        let roots: Vec<usize> = (0..links.len()).filter(|&i| links[i].parent_joint.is_none()).collect();
        let root = match roots.as_slice() {
            [r] => *r,
            _ => {
                return Err(KinematicsError::InvalidModel {
                    reason: format!("expected exactly one root link, found {}", roots.len()),
                })
            }
        };
        Ok(Self { name: robot.name, links, joints, root, link_index, joint_index, urdf_text: text.to_string() })
    }

    /// The URDF text this model was read from (used as a cache key).
    pub fn urdf_text(&self) -> &str {
        &self.urdf_text
    }

    /// Index of a link by name.
    pub fn link_id(&self, name: &str) -> Result<usize> {
        self.link_index.get(name).copied().ok_or_else(|| KinematicsError::UnknownLink { name: name.to_string() })
    }

    /// Index of a joint by name.
    pub fn joint_id(&self, name: &str) -> Result<usize> {
        self.joint_index.get(name).copied().ok_or_else(|| KinematicsError::UnknownJoint { name: name.to_string() })
    }

    /// A joint by name.
    pub fn joint(&self, name: &str) -> Result<&ModelJoint> {
        Ok(&self.joints[self.joint_id(name)?])
    }

    /// True if the model has a link (frame) of this name.
    pub fn has_link(&self, name: &str) -> bool {
        self.link_index.contains_key(name)
    }

    /// Joint indices from `root` (exclusive) down to `tip` (inclusive of the joint above `tip`),
    /// in order root -> tip.
    pub(crate) fn joint_path(&self, root: &str, tip: &str) -> Result<Vec<usize>> {
        let root_id = self.link_id(root)?;
        let tip_id = self.link_id(tip)?;
        let mut path = Vec::new();
        let mut cur = tip_id;
        while cur != root_id {
            match self.links[cur].parent_joint {
                Some(j) => {
                    path.push(j);
                    cur = self.joints[j].parent;
                }
                None => return Err(KinematicsError::NoChain { root: root.to_string(), tip: tip.to_string() }),
            }
        }
        path.reverse();
        Ok(path)
    }

    /// Mass-weighted sum over the subtree hanging from `link` through joints not in
    /// `excluded_joints`, with every such joint at q = 0: (total mass kg, mass * com in the `link`
    /// frame, kg m). Used to lump off-chain bodies into chain segments for gravity.
    /// Rotational inertia (kg m^2) of `link` and everything rigidly attached to it (children
    /// through joints not in `excluded_joints`, at q = 0), about `about_link_m` in `link`'s axes.
    pub(crate) fn lumped_inertia(
        &self,
        link: usize,
        excluded_joints: &[usize],
        about_link_m: &Point3<f64>,
    ) -> Matrix3<f64> {
        let mut total = Matrix3::zeros();
        let mut stack = vec![(link, Isometry3::identity())];
        while let Some((l, link_from_l)) = stack.pop() {
            let inertial = self.links[l].inertial;
            let r = link_from_l.rotation.to_rotation_matrix();
            let d = (link_from_l * inertial.com_link_m) - about_link_m;
            // Parallel axis theorem: I_about = R I_com R^T + m (|d|^2 E - d d^T).
            total += r.matrix() * inertial.inertia_com_link_kg_m2 * r.matrix().transpose()
                + inertial.mass_kg * (Matrix3::identity() * d.norm_squared() - d * d.transpose());
            for &j in &self.links[l].child_joints {
                if excluded_joints.contains(&j) {
                    continue;
                }
                let joint = &self.joints[j];
                stack.push((joint.child, link_from_l * joint.parent_from_joint));
            }
        }
        total
    }

    pub(crate) fn lumped_mass(&self, link: usize, excluded_joints: &[usize]) -> (f64, Vector3<f64>) {
        let mut mass = 0.0;
        let mut moment = Vector3::zeros();
        let mut stack = vec![(link, Isometry3::identity())];
        while let Some((l, link_from_l)) = stack.pop() {
            let inertial = self.links[l].inertial;
            mass += inertial.mass_kg;
            moment += (link_from_l * inertial.com_link_m).coords * inertial.mass_kg;
            for &j in &self.links[l].child_joints {
                if excluded_joints.contains(&j) {
                    continue;
                }
                let joint = &self.joints[j];
                stack.push((joint.child, link_from_l * joint.parent_from_joint));
            }
        }
        (mass, moment)
    }
}
