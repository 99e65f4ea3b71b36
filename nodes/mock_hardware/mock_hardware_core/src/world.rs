//! The rapier world of the robot, built from the URDF: one reduced-coordinate multibody rooted
//! at `base_link`, with the torso lift (kinematic prismatic DoF, driven by a speed-limited
//! set-point profile) and J0..J6 (revolute, limits enforced, SEA springs as implicit joint
//! springs). Every other URDF joint (fixed joints, wheels, laser tilt) is frozen at zero and
//! its child merged into the parent body: mass properties summed, colliders attached.

use std::collections::HashMap;

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use rapier3d_f64::prelude::*;
use robot_model::{frames, JointKind, RobotModel};

use crate::config::{SimConfig, ARM_DOF};
use crate::error::{Result, SimError};

/// Collision group of the robot's colliders. They filter only [`ENVIRONMENT_COLLISION_GROUP`],
/// so the robot never collides with itself and costs nothing until an environment exists.
pub const ROBOT_COLLISION_GROUP: Group = Group::GROUP_1;
/// Collision group for the environment (doors, handles) of the next issue.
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
/// pose of the URDF link in that body). URDF cylinders and capsules run along z, parry's along
/// y. Meshes are not supported (`None`; this robot and the mechanisms use none).
pub fn urdf_collision_shape(
    c: &urdf_rs::Collision,
    body_from_l: &Isometry3<f64>,
) -> Option<(SharedShape, Isometry3<f64>)> {
    let pose = body_from_l * urdf_pose(&c.origin);
    let y_to_z = Isometry3::from_parts(
        Translation3::identity(),
        UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::FRAC_PI_2),
    );
    match &c.geometry {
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

        // Owner body of every link: walk up through non-active joints (frozen at q = 0).
        let mut owner: Vec<(usize, Isometry3<f64>)> = Vec::with_capacity(model.links.len());
        for l in 0..model.links.len() {
            let mut cur = l;
            let mut body_from_l = Isometry3::identity();
            loop {
                match model.links[cur].parent_joint {
                    Some(j) if !active.contains(&j) => {
                        body_from_l = model.joints[j].parent_from_joint * body_from_l;
                        cur = model.joints[j].parent;
                    }
                    _ => break,
                }
            }
            owner.push((cur, body_from_l));
        }
        let body_links: Vec<usize> =
            std::iter::once(model.root).chain(active.iter().map(|&j| model.joints[j].child)).collect();
        if model.links[model.root].name != frames::BASE {
            return Err(SimError::InvalidModel { reason: format!("root link must be `{}`", frames::BASE) });
        }
        let urdf_links: HashMap<&str, &urdf_rs::Link> = robot.links.iter().map(|l| (l.name.as_str(), l)).collect();

        let mut physics = PhysicsWorld::new();
        physics.gravity = Vector::new(0.0, 0.0, -9.81);
        physics.integration_parameters.dt = cfg.dt_s;
        physics.integration_parameters.num_solver_iterations = cfg.solver_iterations;

        let [bx, by, byaw] = cfg.base_pose_world;
        let world_from_base = Isometry3::from_parts(
            Translation3::new(bx, by, 0.0),
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), byaw),
        );
        let groups =
            InteractionGroups::new(ROBOT_COLLISION_GROUP, ENVIRONMENT_COLLISION_GROUP, InteractionTestMode::And);
        let mut handle_of_link: HashMap<usize, RigidBodyHandle> = HashMap::new();
        let mut bodies = Vec::new();
        let mut link_colliders: HashMap<String, Vec<ColliderHandle>> = HashMap::new();
        for &bl in &body_links {
            let mut mprops = MassProperties::default();
            let mut shapes: Vec<(SharedShape, Isometry3<f64>, f64, String)> = Vec::new();
            for (l, (o, body_from_l)) in owner.iter().enumerate() {
                if *o != bl {
                    continue;
                }
                let Some(ul) = urdf_links.get(model.links[l].name.as_str()) else {
                    continue;
                };
                let m = ul.inertial.mass.value;
                if m > 0.0 {
                    let i = &ul.inertial.inertia;
                    let inertia =
                        Matrix::from_cols_array(&[i.ixx, i.ixy, i.ixz, i.ixy, i.iyy, i.iyz, i.ixz, i.iyz, i.izz]);
                    let local = MassProperties::with_inertia_matrix(Vector::ZERO, m, inertia);
                    mprops += local.transform_by(&to_pose(&(body_from_l * urdf_pose(&ul.inertial.origin))));
                }
                if cfg.robot_colliders {
                    for c in &ul.collision {
                        if let Some((shape, pose)) = urdf_collision_shape(c, body_from_l) {
                            let friction =
                                if model.links[l].name == frames::HOOK { cfg.hook_friction } else { ROBOT_FRICTION };
                            shapes.push((shape, pose, friction, model.links[l].name.clone()));
                        }
                    }
                }
            }
            let builder = if bl == model.root {
                RigidBodyBuilder::fixed().pose(to_pose(&world_from_base))
            } else {
                RigidBodyBuilder::dynamic().pose(to_pose(&world_from_base)).additional_mass_properties(mprops)
            };
            let rb = builder.can_sleep(false).build();
            let h = physics.bodies.insert(rb);
            for (shape, pose, friction, link_name) in shapes {
                let col = ColliderBuilder::new(shape)
                    .position(to_pose(&pose))
                    .density(0.0)
                    .friction(friction)
                    .collision_groups(groups)
                    .solver_groups(groups)
                    .build();
                let ch = physics.colliders.insert_with_parent(col, h, &mut physics.bodies);
                link_colliders.entry(link_name).or_default().push(ch);
            }
            handle_of_link.insert(bl, h);
            bodies.push(h);
        }

        // Joints, root -> tip (torso lift first).
        for (n, &j) in active.iter().enumerate() {
            let mj = &model.joints[j];
            let (parent_owner, body_from_parent) = owner[mj.parent];
            let a = mj.axis.into_inner();
            let frame_rot = Rotation::from_rotation_arc(Vector::X, Vector::new(a.x, a.y, a.z));
            let frame_in_child = Pose::from_rotation(frame_rot);
            let frame_in_parent = to_pose(&(body_from_parent * mj.parent_from_joint)) * frame_in_child;
            let (locked, axis) = if n == 0 {
                (JointAxesMask::LOCKED_PRISMATIC_AXES, JointAxis::LinX)
            } else {
                (JointAxesMask::LOCKED_REVOLUTE_AXES, JointAxis::AngX)
            };
            let mut b = GenericJointBuilder::new(locked)
                .local_frame1(frame_in_parent)
                .local_frame2(frame_in_child)
                .contacts_enabled(false);
            b = b.limits(axis, [mj.lower, mj.upper]);
            let h1 = handle_of_link[&parent_owner];
            let h2 = handle_of_link[&mj.child];
            // Note: a kinematic torso DoF would be simpler, but rapier 0.36's joint-limit
            // constraints index the full DoF vector while the solve uses the kinematic-reduced
            // one (LU dimension mismatch panic); the torso is a stiff implicit servo instead.
            let inserted = physics.multibody_joints.insert(h1, h2, b.build(), true);
            if inserted.is_none() {
                return Err(SimError::InvalidModel { reason: format!("cannot insert multibody joint `{}`", mj.name) });
            }
        }
        let base = handle_of_link[&model.root];
        let root_id = *physics
            .multibody_joints
            .rigid_body_link(base)
            .ok_or_else(|| SimError::InvalidModel { reason: "no multibody".into() })?;
        let link_id = |physics: &PhysicsWorld, link: usize| -> usize {
            physics.multibody_joints.rigid_body_link(handle_of_link[&link]).map(|l| l.id).unwrap_or(0)
        };
        let torso_link_id = link_id(&physics, model.joints[torso_joint].child);
        let mut arm_link_ids = [0; ARM_DOF];
        for i in 0..ARM_DOF {
            arm_link_ids[i] = link_id(&physics, model.joints[active[i + 1]].child);
        }

        {
            let mb = physics
                .multibody_joints
                .get_multibody_mut(root_id.multibody)
                .ok_or_else(|| SimError::InvalidModel { reason: "no multibody".into() })?;
            mb.set_self_contacts_enabled(false);
            let ndofs = mb.ndofs();
            let mut disp = vec![0.0; ndofs];
            // Damping: every DoF set explicitly (none left at rapier's hidden default).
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
            mb.forward_kinematics(&physics.bodies, true);
            mb.update_rigid_bodies(&mut physics.bodies, true);
        }
        sync_collider_poses(&mut physics, &bodies);

        let mut link_bodies = HashMap::new();
        for (l, (o, body_from_l)) in owner.iter().enumerate() {
            link_bodies.insert(model.links[l].name.clone(), (handle_of_link[o], *body_from_l));
        }
        Ok(Self {
            physics,
            base,
            multibody: root_id.multibody,
            torso_link_id,
            arm_link_ids,
            link_bodies,
            bodies,
            link_colliders,
        })
    }
}
