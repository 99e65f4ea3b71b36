//! Rigid bodies from URDF links, shared by the robot ([`crate::world`]) and the mechanisms
//! ([`crate::mechanism`]): every link is merged into the body of the nearest simulated joint
//! above it (joints that are not simulated are frozen at zero), its inertial added to the body's
//! mass properties and its collision elements attached as colliders.

use std::collections::HashMap;

use nalgebra::Isometry3;
use rapier3d_f64::prelude::*;
use robot_model::model::ModelJoint;
use robot_model::RobotModel;

use crate::world::{to_pose, urdf_collision_shape, urdf_pose};

/// For every link of `model` (by index): the link that carries its body (the child of the
/// nearest joint above it for which `simulated(joint)` holds, or the root) and the link's pose
/// in that body.
pub(crate) fn link_owners(model: &RobotModel, simulated: impl Fn(usize) -> bool) -> Vec<(usize, Isometry3<f64>)> {
    (0..model.links.len())
        .map(|l| {
            let mut cur = l;
            let mut body_from_l = Isometry3::identity();
            while let Some(j) = model.links[cur].parent_joint {
                if simulated(j) {
                    break;
                }
                body_from_l = model.joints[j].parent_from_joint * body_from_l;
                cur = model.joints[j].parent;
            }
            (cur, body_from_l)
        })
        .collect()
}

/// A body's merged links: summed mass properties (in the body frame) and collision shapes
/// (shape, pose in the body, link index), in link order.
pub(crate) struct MergedLinks {
    pub mass: MassProperties,
    pub shapes: Vec<(SharedShape, Isometry3<f64>, usize)>,
}

/// Merges the links `owner` assigns to `body` (see [`link_owners`]); without `colliders` only
/// the mass properties.
pub(crate) fn merge_links(
    model: &RobotModel,
    urdf_links: &HashMap<&str, &urdf_rs::Link>,
    owner: &[(usize, Isometry3<f64>)],
    body: usize,
    colliders: bool,
) -> MergedLinks {
    let mut merged = MergedLinks { mass: MassProperties::default(), shapes: Vec::new() };
    for (l, (o, body_from_l)) in owner.iter().enumerate() {
        if *o != body {
            continue;
        }
        let Some(ul) = urdf_links.get(model.links[l].name.as_str()) else {
            continue;
        };
        let m = ul.inertial.mass.value;
        if m > 0.0 {
            let i = &ul.inertial.inertia;
            let inertia = Matrix::from_cols_array(&[i.ixx, i.ixy, i.ixz, i.ixy, i.iyy, i.iyz, i.ixz, i.iyz, i.izz]);
            let local = MassProperties::with_inertia_matrix(Vector::ZERO, m, inertia);
            merged.mass += local.transform_by(&to_pose(&(body_from_l * urdf_pose(&ul.inertial.origin))));
        }
        if colliders {
            for c in &ul.collision {
                if let Some((shape, pose)) = urdf_collision_shape(c, body_from_l) {
                    merged.shapes.push((shape, pose, l));
                }
            }
        }
    }
    merged
}

/// Attaches `shapes` (shape, pose in the body, friction coefficient) to body `h` as colliders of
/// zero density in `groups`; returns their handles in order.
pub(crate) fn insert_colliders(
    physics: &mut PhysicsWorld,
    h: RigidBodyHandle,
    shapes: impl IntoIterator<Item = (SharedShape, Isometry3<f64>, f64)>,
    groups: InteractionGroups,
) -> Vec<ColliderHandle> {
    shapes
        .into_iter()
        .map(|(shape, pose, friction)| {
            let col = ColliderBuilder::new(shape)
                .position(to_pose(&pose))
                .density(0.0)
                .friction(friction)
                .collision_groups(groups)
                .solver_groups(groups)
                .build();
            physics.colliders.insert_with_parent(col, h, &mut physics.bodies)
        })
        .collect()
}

/// The frames of a one-DoF multibody joint whose DoF axis is x: (in the parent body, in the child
/// body), for the URDF joint `mj` whose parent link sits at `body_from_parent` in its body.
pub(crate) fn joint_frames(mj: &ModelJoint, body_from_parent: &Isometry3<f64>) -> (Pose, Pose) {
    let a = mj.axis.into_inner();
    let frame_in_child = Pose::from_rotation(Rotation::from_rotation_arc(Vector::X, Vector::new(a.x, a.y, a.z)));
    (to_pose(&(body_from_parent * mj.parent_from_joint)) * frame_in_child, frame_in_child)
}
