//! The rapier world of the robot, built from the URDF: one reduced-coordinate multibody rooted
//! at `base_link` (fixed, or with the omni base a free-floating root carried by its wheel
//! contacts), with the torso lift (kinematic prismatic DoF, driven by a speed-limited
//! set-point profile) and J0..J6 (revolute, limits enforced, SEA springs as implicit joint
//! springs). Every other URDF joint (fixed joints, wheels, laser tilt) is frozen at zero and
//! its child merged into the parent body: mass properties summed, colliders attached.

use std::collections::HashMap;

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use rapier3d_f64::prelude::*;
use robot_model::{frames, JointKind, RobotModel, GRAVITY_Z_UP_M_PER_S2};

use crate::bodies::{insert_colliders, joint_frames, link_owners, merge_links};
use crate::config::{BaseMode, SimConfig, ARM_DOF};
use crate::error::{Result, SimError};

/// Collision group of the robot's colliders. They filter only [`ENVIRONMENT_COLLISION_GROUP`],
/// so the robot never collides with itself and costs nothing until an environment exists.
pub const ROBOT_COLLISION_GROUP: Group = Group::GROUP_1;
/// Collision group of the environment (doors, drawers, handles).
pub const ENVIRONMENT_COLLISION_GROUP: Group = Group::GROUP_2;

/// nalgebra isometry -> rapier (glam) pose.
pub fn to_pose(iso: &Isometry3<f64>) -> Pose {
    let t = iso.translation.vector;
    let q = iso.rotation.quaternion();
    Pose::from_parts(Vector::new(t.x, t.y, t.z), Rotation::from_xyzw(q.i, q.j, q.k, q.w).normalize())
}

/// rapier (glam) pose -> nalgebra isometry.
pub fn to_isometry(p: &Pose) -> Isometry3<f64> {
    let t = p.translation;
    let r = p.rotation;
    Isometry3::from_parts(
        Translation3::new(t.x, t.y, t.z),
        UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(r.w, r.x, r.y, r.z)),
    )
}

/// glam vector -> nalgebra.
pub fn to_na(v: Vector) -> Vector3<f64> {
    Vector3::new(v.x, v.y, v.z)
}

/// nalgebra vector -> glam.
pub fn to_glam(v: &Vector3<f64>) -> Vector {
    Vector::new(v.x, v.y, v.z)
}

/// Friction coefficient of the robot's colliders other than the hook (painted aluminium).
pub const ROBOT_FRICTION: f64 = 0.3;

/// A URDF collision element as a parry shape and its pose in the owning body (`body_from_l` =
/// pose of the URDF link in that body). Meshes are not supported (`None`; this robot and the
/// mechanisms use none).
pub fn urdf_collision_shape(
    c: &urdf_rs::Collision,
    body_from_l: &Isometry3<f64>,
) -> Option<(SharedShape, Isometry3<f64>)> {
    urdf_geometry_shape(&c.geometry, &(body_from_l * urdf_pose(&c.origin)))
}

/// A URDF geometry (collision or visual) at `pose` as a parry shape and the shape's pose. URDF
/// cylinders and capsules run along z, parry's along y. Meshes: `None`.
pub fn urdf_geometry_shape(
    geometry: &urdf_rs::Geometry,
    pose: &Isometry3<f64>,
) -> Option<(SharedShape, Isometry3<f64>)> {
    let pose = *pose;
    let y_to_z = Isometry3::from_parts(
        Translation3::identity(),
        UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::FRAC_PI_2),
    );
    match geometry {
        urdf_rs::Geometry::Box { size } => {
            Some((SharedShape::cuboid(size.0[0] / 2.0, size.0[1] / 2.0, size.0[2] / 2.0), pose))
        }
        urdf_rs::Geometry::Cylinder { radius, length } => {
            Some((SharedShape::cylinder(length / 2.0, *radius), pose * y_to_z))
        }
        urdf_rs::Geometry::Capsule { radius, length } => {
            Some((SharedShape::capsule_y(length / 2.0, *radius), pose * y_to_z))
        }
        urdf_rs::Geometry::Sphere { radius } => Some((SharedShape::ball(*radius), pose)),
        urdf_rs::Geometry::Mesh { .. } => None,
    }
}

/// Moves the colliders of `bodies` to their bodies' current poses (after the multibody's
/// forward kinematics placed the bodies at build time).
pub fn sync_collider_poses(physics: &mut PhysicsWorld, bodies: &[RigidBodyHandle]) {
    for &h in bodies {
        let pose = *physics.bodies[h].position();
        for &c in physics.bodies[h].colliders().to_vec().iter() {
            if let Some(col) = physics.colliders.get_mut(c) {
                if let Some(rel) = col.position_wrt_parent().copied() {
                    col.set_position(pose * rel);
                }
            }
        }
    }
}

/// Pose of a URDF origin element.
pub fn urdf_pose(p: &urdf_rs::Pose) -> Isometry3<f64> {
    robot_model::model::pose_to_isometry(p.xyz.0, p.rpy.0)
}

/// The built world and the handles the simulation needs.
pub struct RobotWorld {
    /// All rapier state.
    pub physics: PhysicsWorld,
    /// Rigid body per simulated body (base, torso, arm links).
    pub base: RigidBodyHandle,
    /// Multibody of the robot.
    pub multibody: MultibodyIndex,
    /// Multibody link id of the torso lift.
    pub torso_link_id: usize,
    /// Multibody link ids of J0..J6.
    pub arm_link_ids: [usize; ARM_DOF],
    /// Every URDF link -> (body, pose of the link in the body frame).
    pub link_bodies: HashMap<String, (RigidBodyHandle, Isometry3<f64>)>,
    /// Rigid bodies in insertion order (to reset forces).
    pub bodies: Vec<RigidBodyHandle>,
    /// Colliders of every URDF link that has any (the hook's carry the F/T sensor's load).
    pub link_colliders: HashMap<String, Vec<ColliderHandle>>,
}

impl RobotWorld {
    /// Build the world at `q_arm` (J0..J6) and `torso_m`.
    pub fn build(
        model: &RobotModel,
        robot: &urdf_rs::Robot,
        cfg: &SimConfig,
        q_arm: &[f64; ARM_DOF],
        torso_m: f64,
    ) -> Result<Self> {
        let active = simulated_joints(model)?;
        // Owner body of every link: walk up through the frozen joints.
        let owner = link_owners(model, |j| active.contains(&j));
        if model.links[model.root].name != frames::BASE {
            return Err(SimError::InvalidModel { reason: format!("root link must be `{}`", frames::BASE) });
        }
        let mut physics = PhysicsWorld::new();
        physics.gravity = to_glam(&GRAVITY_Z_UP_M_PER_S2);
        physics.integration_parameters.dt = cfg.dt_s;
        physics.integration_parameters.num_solver_iterations = cfg.solver_iterations;
        let parts = insert_bodies(model, robot, cfg, &owner, &active, &mut physics);
        insert_joints(model, &active, &owner, &parts.handle_of_link, &mut physics)?;
        let base = parts.handle_of_link[&model.root];
        let root_id = *physics
            .multibody_joints
            .rigid_body_link(base)
            .ok_or_else(|| SimError::InvalidModel { reason: "no multibody".into() })?;
        let link_id = |physics: &PhysicsWorld, link: usize| -> usize {
            physics.multibody_joints.rigid_body_link(parts.handle_of_link[&link]).map(|l| l.id).unwrap_or(0)
        };
        let torso_link_id = link_id(&physics, model.joints[active[0]].child);
        let arm_link_ids: [usize; ARM_DOF] =
            std::array::from_fn(|i| link_id(&physics, model.joints[active[i + 1]].child));
        let mb = physics
            .multibody_joints
            .get_multibody_mut(root_id.multibody)
            .ok_or_else(|| SimError::InvalidModel { reason: "no multibody".into() })?;
        configure_multibody(mb, cfg, torso_link_id, &arm_link_ids, q_arm, torso_m);
        mb.forward_kinematics(&physics.bodies, true);
        mb.update_rigid_bodies(&mut physics.bodies, true);
        sync_collider_poses(&mut physics, &parts.bodies);
        let link_bodies = owner
            .iter()
            .enumerate()
            .map(|(l, (o, body_from_l))| (model.links[l].name.clone(), (parts.handle_of_link[o], *body_from_l)))
            .collect();
        Ok(Self {
            physics,
            base,
            multibody: root_id.multibody,
            torso_link_id,
            arm_link_ids,
            link_bodies,
            bodies: parts.bodies,
            link_colliders: parts.link_colliders,
        })
    }
}

/// The simulated joints, torso lift first, then J0..J6: the lift prismatic, the arm revolute.
fn simulated_joints(model: &RobotModel) -> Result<Vec<usize>> {
    let torso_joint = model.joint_id(frames::TORSO_LIFT_JOINT)?;
    let mut active = vec![torso_joint];
    for name in frames::ARM_JOINTS {
        let j = model.joint_id(name)?;
        if model.joints[j].kind != JointKind::Revolute {
            return Err(SimError::InvalidModel { reason: format!("`{name}` must be revolute") });
        }
        active.push(j);
    }
    if model.joints[torso_joint].kind != JointKind::Prismatic {
        return Err(SimError::InvalidModel { reason: "`torso_lift_joint` must be prismatic".into() });
    }
    Ok(active)
}

/// The robot's rigid bodies and their colliders.
struct Bodies {
    handle_of_link: HashMap<usize, RigidBodyHandle>,
    bodies: Vec<RigidBodyHandle>,
    link_colliders: HashMap<String, Vec<ColliderHandle>>,
}

/// One body per simulated joint's child (and the fixed root, `base_link`), with the merged links'
/// mass and colliders (hook friction on the hook's, [`ROBOT_FRICTION`] on the rest).
fn insert_bodies(
    model: &RobotModel,
    robot: &urdf_rs::Robot,
    cfg: &SimConfig,
    owner: &[(usize, Isometry3<f64>)],
    active: &[usize],
    physics: &mut PhysicsWorld,
) -> Bodies {
    let [bx, by, byaw] = cfg.base_pose_world;
    // The omni base starts on its tyres at their static sag (the robot's weight on four springs).
    let z0 = match cfg.base_mode {
        BaseMode::Fixed => 0.0,
        BaseMode::Omni => {
            let mass_kg: f64 = model.links.iter().map(|l| l.inertial.mass_kg).sum();
            -mass_kg * GRAVITY_Z_UP_M_PER_S2.z.abs() / (4.0 * cfg.base.tyre_stiffness_n_per_m)
        }
    };
    let world_from_base =
        Isometry3::from_parts(Translation3::new(bx, by, z0), UnitQuaternion::from_axis_angle(&Vector3::z_axis(), byaw));
    let groups = InteractionGroups::new(ROBOT_COLLISION_GROUP, ENVIRONMENT_COLLISION_GROUP, InteractionTestMode::And);
    let urdf_links: HashMap<&str, &urdf_rs::Link> = robot.links.iter().map(|l| (l.name.as_str(), l)).collect();
    let body_links = std::iter::once(model.root).chain(active.iter().map(|&j| model.joints[j].child));
    let mut out = Bodies { handle_of_link: HashMap::new(), bodies: Vec::new(), link_colliders: HashMap::new() };
    for bl in body_links {
        let merged = merge_links(model, &urdf_links, owner, bl, cfg.robot_colliders);
        let builder = if bl == model.root && cfg.base_mode == BaseMode::Fixed {
            RigidBodyBuilder::fixed().pose(to_pose(&world_from_base))
        } else {
            // The arm's links, and the omni base's free root.
            RigidBodyBuilder::dynamic().pose(to_pose(&world_from_base)).additional_mass_properties(merged.mass)
        };
        let h = physics.bodies.insert(builder.can_sleep(false).build());
        let friction = |l: usize| if model.links[l].name == frames::HOOK { cfg.hook_friction } else { ROBOT_FRICTION };
        let shapes = merged.shapes.iter().map(|(s, pose, l)| (s.clone(), *pose, friction(*l)));
        let handles = insert_colliders(physics, h, shapes, groups);
        for ((_, _, l), ch) in merged.shapes.iter().zip(handles) {
            out.link_colliders.entry(model.links[*l].name.clone()).or_default().push(ch);
        }
        out.handle_of_link.insert(bl, h);
        out.bodies.push(h);
    }
    out
}

/// The multibody joints, root -> tip (torso lift first), with the URDF limits.
fn insert_joints(
    model: &RobotModel,
    active: &[usize],
    owner: &[(usize, Isometry3<f64>)],
    handle_of_link: &HashMap<usize, RigidBodyHandle>,
    physics: &mut PhysicsWorld,
) -> Result<()> {
    for (n, &j) in active.iter().enumerate() {
        let mj = &model.joints[j];
        let (parent_owner, body_from_parent) = owner[mj.parent];
        let (frame_in_parent, frame_in_child) = joint_frames(mj, &body_from_parent);
        let (locked, axis) = if n == 0 {
            (JointAxesMask::LOCKED_PRISMATIC_AXES, JointAxis::LinX)
        } else {
            (JointAxesMask::LOCKED_REVOLUTE_AXES, JointAxis::AngX)
        };
        let joint = GenericJointBuilder::new(locked)
            .local_frame1(frame_in_parent)
            .local_frame2(frame_in_child)
            .contacts_enabled(false)
            .limits(axis, [mj.lower, mj.upper]);
        // Note: a kinematic torso DoF would be simpler, but rapier 0.36's joint-limit
        // constraints index the full DoF vector while the solve uses the kinematic-reduced
        // one (LU dimension mismatch panic); the torso is a stiff implicit servo instead.
        let (h1, h2) = (handle_of_link[&parent_owner], handle_of_link[&mj.child]);
        if physics.multibody_joints.insert(h1, h2, joint.build(), true).is_none() {
            return Err(SimError::InvalidModel { reason: format!("cannot insert multibody joint `{}`", mj.name) });
        }
    }
    Ok(())
}

/// No self-contacts; every DoF's damping set explicitly (none left at rapier's hidden default);
/// the torso servo spring; the arm's armature; the initial configuration.
fn configure_multibody(
    mb: &mut Multibody,
    cfg: &SimConfig,
    torso_link_id: usize,
    arm_link_ids: &[usize; ARM_DOF],
    q_arm: &[f64; ARM_DOF],
    torso_m: f64,
) {
    mb.set_self_contacts_enabled(false);
    let mut disp = vec![0.0; mb.ndofs()];
    for d in mb.damping_mut().iter_mut() {
        *d = 0.0;
    }
    let torso_dof = mb.link(torso_link_id).map(|l| l.assembly_id()).unwrap_or(0);
    mb.damping_mut()[torso_dof] = cfg.torso_servo_damping_ns_per_m;
    disp[torso_dof] = torso_m;
    if let Some(l) = mb.link_mut(torso_link_id) {
        l.joint.set_spring(0, cfg.torso_servo_stiffness_n_per_m, torso_m);
    }
    for i in 0..ARM_DOF {
        let dof = mb.link(arm_link_ids[i]).map(|l| l.assembly_id()).unwrap_or(0);
        mb.damping_mut()[dof] = cfg.joint_damping_nms_per_rad[i];
        mb.armature_mut()[dof] = cfg.joint_armature_kg_m2[i];
        disp[dof] = q_arm[i];
    }
    mb.apply_displacements(&disp);
}
