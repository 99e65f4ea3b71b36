//! Doors and drawers (paper sec. IX: the ten mechanisms of Table I): a mechanism is a URDF file
//! (`urdf/mechanisms/*.urdf`) with one movable joint, read into a rapier multibody of its own
//! (fixed root `cabinet` + one revolute or prismatic DoF) whose colliders the hook touches.
//!
//! # File format
//! A plain URDF plus one `<epc_mechanism>` element (ignored by other URDF tools):
//! ```xml
//! <epc_mechanism paper_name="Right Door 1" joint="hinge" grasp_link="handle_grasp" hook="left"
//!                bar_radius="0.008" spring_stiffness="0" spring_rest="0" handle_height="0.95"/>
//! ```
//! - the root link is the *mechanism frame*: origin at the centre of the handle bar where the hook
//!   sits (the grasp point) with the mechanism closed, x into the mechanism (normal to its front,
//!   away from the robot), z up;
//! - `joint`: the one revolute (door hinge; positive = opening, so the axis sign says which way it
//!   opens) or prismatic (drawer slide, axis towards the robot) joint; its URDF `<limit>` is the
//!   travel (closed = 0 = lower limit) and `<dynamics damping friction>` are the viscous damping
//!   (Nms/rad or Ns/m) and the Coulomb friction (Nm or N) of the hinge or slide;
//! - `spring_stiffness`, `spring_rest`: an optional closing spring (Nm/rad or N/m) about the
//!   joint, rest position in joint units (soft-close hinges, self-closing doors);
//! - `grasp_link`: a link whose origin is the grasp point (moves with the handle);
//! - `hook`: the hook orientation (`up` or `left`) the handle is meant for;
//! - `handle` (optional): `bar` (default; a bar on two posts standing off the front) or
//!   `recessed` (a slot through the front with a pocket behind it that reaches under the front on
//!   the hook side: the hook holds the lip; urdf/mechanisms/generate.py writes both);
//! - `bar_radius`: the radius of the handle bar at the grasp point (m); for a recessed handle half
//!   the lip's thickness (the grasp point is the middle of the lip's edge);
//! - `handle_height`: the height of the grasp point above the floor (m) where the mechanism is
//!   placed by default.
//!
//! # Physics
//! Links above the joint are merged into the fixed root, links below it into the moving body
//! (inertials summed, as for the robot). rapier's multibody joint carries the URDF limits as
//! joint limits, the damping as multibody DoF damping, the friction as rapier's per-DoF dry
//! friction (a Coulomb friction constraint solved with the contacts) and the closing spring as
//! an implicit joint spring. Colliders are in [`ENVIRONMENT_COLLISION_GROUP`] and touch only the
//! robot; friction coefficient `MECHANISM_FRICTION` (the hook's rubber against a painted or
//! metal handle: rapier averages the two coefficients).

use std::collections::HashMap;
use std::path::Path;

use nalgebra::{Isometry3, Point3, Unit, Vector3};
use rapier3d_f64::prelude::*;
pub use robot_model::MechanismKind;
use robot_model::{HookOrientation, JointKind, RobotModel};
use serde::Deserialize;

use crate::bodies::{insert_colliders, joint_frames, link_owners, merge_links};
use crate::error::{Result, SimError};
use crate::world::{sync_collider_poses, to_isometry, to_pose, ENVIRONMENT_COLLISION_GROUP, ROBOT_COLLISION_GROUP};

/// The repository's mechanism files (`urdf/mechanisms/`): the paper's ten doors and drawers.
pub const REPOSITORY_MECHANISM_DIR: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../../urdf/mechanisms");

/// Friction coefficient of the mechanisms' colliders (painted wood, metal handles).
pub const MECHANISM_FRICTION: f64 = 0.5;

#[derive(Debug, Deserialize)]
struct ExtensionFile {
    epc_mechanism: Option<Extension>,
}

#[derive(Debug, Deserialize)]
struct Extension {
    #[serde(rename = "@paper_name", default)]
    paper_name: String,
    #[serde(rename = "@joint")]
    joint: String,
    #[serde(rename = "@grasp_link")]
    grasp_link: String,
    #[serde(rename = "@hook")]
    hook: String,
    #[serde(rename = "@spring_stiffness", default)]
    spring_stiffness: f64,
    #[serde(rename = "@spring_rest", default)]
    spring_rest: f64,
    #[serde(rename = "@handle_height")]
    handle_height: f64,
    #[serde(rename = "@bar_radius")]
    bar_radius: f64,
    #[serde(rename = "@handle", default)]
    handle: Option<String>,
}

/// What the hook holds: a bar standing off the front, or the lip of a recess in it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum HandleKind {
    /// A bar on posts (the paper's ten mechanisms).
    #[default]
    Bar,
    /// A slot through the front with a pocket behind it (paper sec. VIII-C: the hooking "works
    /// for recessed handles too").
    Recessed,
}

impl HandleKind {
    /// `bar` or `recessed`, as in the file.
    pub fn as_str(&self) -> &'static str {
        match self {
            Self::Bar => "bar",
            Self::Recessed => "recessed",
        }
    }
}

/// A mechanism read from its file (see the module docs).
#[derive(Debug, Clone)]
pub struct MechanismSpec {
    /// URDF robot name (e.g. `right_door_1`).
    pub name: String,
    /// Name in the paper's Table I (e.g. `Right Door 1`), or empty.
    pub paper_name: String,
    /// Rotary or prismatic.
    pub kind: MechanismKind,
    /// Name of the movable joint.
    pub joint: String,
    /// Joint travel: (closed, fully open) (rad or m).
    pub limits: (f64, f64),
    /// Coulomb friction of the joint (Nm or N).
    pub friction: f64,
    /// Viscous damping of the joint (Nms/rad or Ns/m).
    pub damping: f64,
    /// Closing spring stiffness (Nm/rad or N/m) and rest position.
    pub spring: (f64, f64),
    /// Hook orientation the handle is made for.
    pub hook: HookOrientation,
    /// Default height of the grasp point above the floor (m).
    pub handle_height_m: f64,
    /// Radius of the handle bar at the grasp point (m); half the lip's thickness for a recess.
    pub bar_radius_m: f64,
    /// A bar or a recess.
    pub handle: HandleKind,
    /// Link whose origin is the grasp point.
    pub grasp_link: String,
    /// The kinematic tree.
    pub model: RobotModel,
    pub(crate) urdf: urdf_rs::Robot,
}

impl MechanismSpec {
    /// Read a mechanism file.
    pub fn from_file(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path)
            .map_err(|source| SimError::UrdfIo { path: path.display().to_string(), source })?;
        Self::from_urdf_str(&text).map_err(|e| match e {
            SimError::InvalidMechanism { name, reason } if name.is_empty() => {
                SimError::InvalidMechanism { name: path.display().to_string(), reason }
            }
            other => other,
        })
    }

    /// Read a mechanism from URDF text.
    pub fn from_urdf_str(text: &str) -> Result<Self> {
        let bad = |reason: String| SimError::InvalidMechanism { name: String::new(), reason };
        let model = RobotModel::from_urdf_str(text).map_err(|e| bad(e.to_string()))?;
        let urdf = urdf_rs::read_from_string(text).map_err(|e| bad(e.to_string()))?;
        let ext: ExtensionFile = quick_xml::de::from_str(text).map_err(|e| bad(format!("<epc_mechanism>: {e}")))?;
        let ext = ext.epc_mechanism.ok_or_else(|| bad("no <epc_mechanism> element".into()))?;
        let bad = |reason: String| SimError::InvalidMechanism { name: model.name.clone(), reason };
        let j = model.joint(&ext.joint).map_err(|e| bad(e.to_string()))?;
        let kind = match j.kind {
            JointKind::Revolute => MechanismKind::Rotary,
            JointKind::Prismatic => MechanismKind::Prismatic,
            other => {
                return Err(bad(format!(
                    "joint `{}` is {other:?}; a mechanism needs a revolute or prismatic joint",
                    j.name
                )))
            }
        };
        let movable = model.joints.iter().filter(|j| j.kind.is_movable()).count();
        if movable != 1 {
            return Err(bad(format!("{movable} movable joints; a mechanism has exactly one")));
        }
        if !(j.lower.is_finite() && j.upper.is_finite() && j.upper > j.lower) {
            return Err(bad(format!("joint limits [{}, {}] must be finite with upper > lower", j.lower, j.upper)));
        }
        let dynamics =
            urdf.joints.iter().find(|u| u.name == ext.joint).and_then(|u| u.dynamics.clone()).unwrap_or_default();
        let finite_nonneg = |what: &str, v: f64| {
            if v.is_finite() && v >= 0.0 {
                Ok(v)
            } else {
                Err(bad(format!("{what} = {v} must be finite and >= 0")))
            }
        };
        let friction = finite_nonneg("friction", dynamics.friction)?;
        let damping = finite_nonneg("damping", dynamics.damping)?;
        let spring_k = finite_nonneg("spring_stiffness", ext.spring_stiffness)?;
        if !ext.spring_rest.is_finite() {
            return Err(bad("spring_rest must be finite".into()));
        }
        if !(ext.handle_height.is_finite() && (0.0..=3.0).contains(&ext.handle_height)) {
            return Err(bad(format!("handle_height = {} must be in [0, 3] m", ext.handle_height)));
        }
        if !(ext.bar_radius.is_finite() && ext.bar_radius > 0.0 && ext.bar_radius < 0.05) {
            return Err(bad(format!("bar_radius = {} must be in (0, 0.05) m", ext.bar_radius)));
        }
        let handle = match ext.handle.as_deref() {
            None | Some("bar") => HandleKind::Bar,
            Some("recessed") => HandleKind::Recessed,
            Some(other) => return Err(bad(format!("handle = `{other}`: must be `bar` or `recessed`"))),
        };
        let hook = match ext.hook.as_str() {
            "up" => HookOrientation::Up,
            "left" => HookOrientation::Left,
            other => return Err(bad(format!("hook = `{other}`: must be `up` or `left`"))),
        };
        model.link_id(&ext.grasp_link).map_err(|e| bad(e.to_string()))?;
        Ok(Self {
            name: model.name.clone(),
            paper_name: ext.paper_name,
            kind,
            joint: ext.joint,
            limits: (j.lower, j.upper),
            friction,
            damping,
            spring: (spring_k, ext.spring_rest),
            hook,
            handle_height_m: ext.handle_height,
            bar_radius_m: ext.bar_radius,
            handle,
            grasp_link: ext.grasp_link,
            model,
            urdf,
        })
    }

    /// Pose of `link` in the mechanism frame (the root) at opening `q`.
    pub fn root_from_link(&self, link: &str, q: f64) -> Result<Isometry3<f64>> {
        let mut cur = self
            .model
            .link_id(link)
            .map_err(|e| SimError::InvalidMechanism { name: self.name.clone(), reason: e.to_string() })?;
        let mut pose = Isometry3::identity();
        while let Some(j) = self.model.links[cur].parent_joint {
            let mj = &self.model.joints[j];
            let motion = match mj.kind {
                JointKind::Revolute | JointKind::Continuous => Isometry3::from_parts(
                    nalgebra::Translation3::identity(),
                    nalgebra::UnitQuaternion::from_axis_angle(&mj.axis, q),
                ),
                JointKind::Prismatic => {
                    Isometry3::from_parts((mj.axis.into_inner() * q).into(), nalgebra::UnitQuaternion::identity())
                }
                JointKind::Fixed => Isometry3::identity(),
            };
            pose = mj.parent_from_joint * motion * pose;
            cur = mj.parent;
        }
        Ok(pose)
    }

    fn joint(&self) -> &robot_model::model::ModelJoint {
        // Checked at construction.
        self.model.joint(&self.joint).expect("mechanism joint exists")
    }

    /// The joint axis in the mechanism frame: a point on it and its unit direction (positive
    /// opening about / along it).
    pub fn axis_in_root(&self) -> (Point3<f64>, Unit<Vector3<f64>>) {
        let mj = self.joint();
        let root_from_parent =
            self.root_from_link(&self.model.links[mj.parent].name, 0.0).unwrap_or_else(|_| Isometry3::identity());
        let root_from_joint = root_from_parent * mj.parent_from_joint;
        (
            Point3::from(root_from_joint.translation.vector),
            Unit::new_normalize(root_from_joint.rotation * mj.axis.into_inner()),
        )
    }
}

/// Loads every `*.urdf` mechanism file of a directory, sorted by file name.
pub fn load_directory(dir: impl AsRef<Path>) -> Result<Vec<MechanismSpec>> {
    let dir = dir.as_ref();
    let mut paths: Vec<_> = std::fs::read_dir(dir)
        .map_err(|source| SimError::UrdfIo { path: dir.display().to_string(), source })?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "urdf"))
        .collect();
    paths.sort();
    paths.iter().map(MechanismSpec::from_file).collect()
}

/// A mechanism placed in the world: its spec and the pose of its root frame.
#[derive(Debug, Clone)]
pub struct PlacedMechanism {
    /// What it is.
    pub spec: MechanismSpec,
    /// Pose of the mechanism frame (root link) in the world.
    pub world_from_root: Isometry3<f64>,
}

impl PlacedMechanism {
    /// Place `spec` so that its grasp point (mechanism closed) is at `world_from_grasp`.
    pub fn with_grasp_at(spec: MechanismSpec, world_from_grasp: Isometry3<f64>) -> Result<Self> {
        let root_from_grasp = spec.root_from_link(&spec.grasp_link, spec.limits.0.max(0.0).min(spec.limits.1))?;
        Ok(Self { world_from_root: world_from_grasp * root_from_grasp.inverse(), spec })
    }
}

/// The rapier side of a placed mechanism.
#[derive(Debug, Clone)]
pub struct MechanismBodies {
    /// The fixed root body.
    pub root: RigidBodyHandle,
    /// The moving body (door panel or drawer, with the handle).
    pub moving: RigidBodyHandle,
    /// The mechanism's multibody.
    pub multibody: MultibodyIndex,
    /// Its movable link id in the multibody.
    pub link_id: usize,
    /// Every URDF link -> (body, pose of the link in the body frame).
    pub link_bodies: HashMap<String, (RigidBodyHandle, Isometry3<f64>)>,
}

/// Adds a placed mechanism to `physics` at opening `q` (clamped to its travel): its two bodies
/// (the fixed root, the moving part), their colliders, and the one-DoF multibody joint with its
/// limits, damping, dry friction and closing spring.
pub fn build(physics: &mut PhysicsWorld, placed: &PlacedMechanism, q: f64) -> Result<MechanismBodies> {
    let spec = &placed.spec;
    let model = &spec.model;
    let bad = |reason: String| SimError::InvalidMechanism { name: spec.name.clone(), reason };
    let q = q.clamp(spec.limits.0, spec.limits.1);
    let active = model.joint_id(&spec.joint).map_err(|e| bad(e.to_string()))?;
    let child_link = model.joints[active].child;
    // Owner of each link: the moving body if the active joint is among its ancestors.
    let owner = link_owners(model, |j| j == active);
    let handles = insert_bodies(physics, placed, &owner, child_link, q)?;
    let link = insert_joint(physics, spec, &owner, active, handles)?;
    let mb = physics.multibody_joints.get_multibody_mut(link.multibody).ok_or_else(|| bad("no multibody".into()))?;
    let dof = mb.link(link.id).map(|l| l.assembly_id()).unwrap_or(0);
    for d in mb.damping_mut().iter_mut() {
        *d = 0.0;
    }
    mb.damping_mut()[dof] = spec.damping;
    mb.frictions_mut()[dof] = spec.friction;
    if let Some(l) = mb.link_mut(link.id) {
        if spec.spring.0 > 0.0 {
            let dof_axis = match spec.kind {
                MechanismKind::Rotary => 3,
                MechanismKind::Prismatic => 0,
            };
            l.joint.set_spring(dof_axis, spec.spring.0, spec.spring.1);
        }
    }
    let mut disp = vec![0.0; mb.ndofs()];
    disp[dof] = q;
    mb.apply_displacements(&disp);
    mb.forward_kinematics(&physics.bodies, true);
    mb.update_rigid_bodies(&mut physics.bodies, true);
    sync_collider_poses(physics, &handles);
    let link_bodies = owner
        .iter()
        .enumerate()
        .map(|(l, (o, body_from_l))| {
            (model.links[l].name.clone(), (handles[usize::from(*o == child_link)], *body_from_l))
        })
        .collect();
    Ok(MechanismBodies {
        root: handles[0],
        moving: handles[1],
        multibody: link.multibody,
        link_id: link.id,
        link_bodies,
    })
}

/// The fixed root body and the moving body (at opening `q`), with their colliders.
fn insert_bodies(
    physics: &mut PhysicsWorld,
    placed: &PlacedMechanism,
    owner: &[(usize, Isometry3<f64>)],
    child_link: usize,
    q: f64,
) -> Result<[RigidBodyHandle; 2]> {
    let spec = &placed.spec;
    let model = &spec.model;
    let urdf_links: HashMap<&str, &urdf_rs::Link> = spec.urdf.links.iter().map(|l| (l.name.as_str(), l)).collect();
    let groups = InteractionGroups::new(ENVIRONMENT_COLLISION_GROUP, ROBOT_COLLISION_GROUP, InteractionTestMode::And);
    let world_from_child = placed.world_from_root * spec.root_from_link(&model.links[child_link].name, q)?;
    let mut handles = [RigidBodyHandle::invalid(); 2];
    for (b, body) in [model.root, child_link].into_iter().enumerate() {
        let merged = merge_links(model, &urdf_links, owner, body, true);
        let rb = if body == child_link {
            if merged.mass.mass() <= 0.0 {
                return Err(SimError::InvalidMechanism {
                    name: spec.name.clone(),
                    reason: "the moving part has no mass".into(),
                });
            }
            RigidBodyBuilder::dynamic().pose(to_pose(&world_from_child)).additional_mass_properties(merged.mass)
        } else {
            RigidBodyBuilder::fixed().pose(to_pose(&placed.world_from_root))
        };
        let h = physics.bodies.insert(rb.can_sleep(false).build());
        insert_colliders(
            physics,
            h,
            merged.shapes.into_iter().map(|(s, pose, _)| (s, pose, MECHANISM_FRICTION)),
            groups,
        );
        handles[b] = h;
    }
    Ok(handles)
}

/// The mechanism's joint between its two bodies: revolute about or prismatic along the URDF
/// axis, with the travel as joint limits.
fn insert_joint(
    physics: &mut PhysicsWorld,
    spec: &MechanismSpec,
    owner: &[(usize, Isometry3<f64>)],
    active: usize,
    handles: [RigidBodyHandle; 2],
) -> Result<MultibodyLinkId> {
    let bad = |reason: &str| SimError::InvalidMechanism { name: spec.name.clone(), reason: reason.into() };
    let mj = &spec.model.joints[active];
    let (frame_in_parent, frame_in_child) = joint_frames(mj, &owner[mj.parent].1);
    let (locked, axis) = match spec.kind {
        MechanismKind::Rotary => (JointAxesMask::LOCKED_REVOLUTE_AXES, JointAxis::AngX),
        MechanismKind::Prismatic => (JointAxesMask::LOCKED_PRISMATIC_AXES, JointAxis::LinX),
    };
    let joint = GenericJointBuilder::new(locked)
        .local_frame1(frame_in_parent)
        .local_frame2(frame_in_child)
        .limits(axis, [spec.limits.0, spec.limits.1])
        .contacts_enabled(false)
        .build();
    physics
        .multibody_joints
        .insert(handles[0], handles[1], joint, true)
        .ok_or_else(|| bad("cannot insert the multibody joint"))?;
    physics.multibody_joints.rigid_body_link(handles[1]).copied().ok_or_else(|| bad("no multibody"))
}

/// Opening (rad or m) and its rate of a built mechanism.
pub fn opening(physics: &PhysicsWorld, bodies: &MechanismBodies, kind: MechanismKind) -> (f64, f64) {
    let Some(mb) = physics.multibody_joints.get_multibody(bodies.multibody) else {
        return (0.0, 0.0);
    };
    match mb.link(bodies.link_id) {
        Some(l) => {
            let c = match kind {
                MechanismKind::Rotary => l.joint().coords()[3],
                MechanismKind::Prismatic => l.joint().coords()[0],
            };
            (c, mb.generalized_velocity()[l.assembly_id()])
        }
        None => (0.0, 0.0),
    }
}

/// Pose of a mechanism link in the world.
pub fn world_from_link(physics: &PhysicsWorld, bodies: &MechanismBodies, link: &str) -> Option<Isometry3<f64>> {
    bodies.link_bodies.get(link).map(|(h, body_from_l)| to_isometry(physics.bodies[*h].position()) * body_from_l)
}
