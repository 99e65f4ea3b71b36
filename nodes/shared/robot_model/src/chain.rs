//! Serial chains cut from the robot model between any two frames (e.g. `torso_link` ->
//! `hook_tip` for the arm alone, `base_link` -> `hook_tip` including the torso lift), with
//! forward kinematics, the geometric Jacobian and the gravity torques g(q) used by the arm
//! impedance law tau = -g(q) - Kp (q - q_eq) - Kd qdot (paper sec. IV).
//!
//! Conventions:
//! - joint values `q` are in chain order root -> tip, rad for revolute/continuous, m for
//!   prismatic joints; fixed joints are folded into the transforms and have no value;
//! - every pose and vector is expressed in the chain's root frame: `root_from_tip`;
//! - the Jacobian is 6 x N, rows = linear velocity of the tip point (m/s) then angular velocity
//!   (rad/s), both in the root frame, per unit joint velocity;
//! - `gravity_torques` returns g(q) = the generalised force that gravity exerts on each joint
//!   (Nm or N), i.e. g = -dV/dq with V the potential energy. A controller that commands
//!   tau = -g(q) exactly cancels gravity. Off-chain subtrees (e.g. the cameras on the torso)
//!   are lumped into the chain segment they hang from, with their own joints at q = 0.

use nalgebra::{
    DMatrix, DVector, Isometry3, Matrix3, Matrix6xX, Point3, Translation3, Unit, UnitQuaternion, Vector3, Vector6,
};

use crate::error::{KinematicsError, Result};
use crate::model::{JointKind, RobotModel};

/// One movable joint of a chain.
#[derive(Debug, Clone)]
pub struct ChainJoint {
    /// Joint name (URDF).
    pub name: String,
    /// Revolute, continuous or prismatic.
    pub kind: JointKind,
    /// Lower limit (rad or m), `-inf` if unlimited.
    pub lower: f64,
    /// Upper limit (rad or m), `+inf` if unlimited.
    pub upper: f64,
    /// Effort limit (Nm or N).
    pub effort: f64,
    /// Velocity limit (rad/s or m/s).
    pub velocity: f64,
    /// Pose of this joint's frame at q = 0 in the previous movable joint's (moved) frame, or in
    /// the root frame for the first joint; fixed joints in between are folded in.
    prev_from_joint: Isometry3<f64>,
    /// Joint axis in its own frame.
    axis: Unit<Vector3<f64>>,
    /// Mass of everything rigidly attached after this joint up to the next movable chain joint (kg).
    segment_mass_kg: f64,
    /// Centre of mass of that segment in this joint's (moved) frame (m).
    segment_com_m: Point3<f64>,
    /// Rotational inertia of that segment about its centre of mass, in this joint's axes (kg m^2).
    segment_inertia_kg_m2: Matrix3<f64>,
    /// Chain links rigidly attached to this joint's frame, with their pose in it.
    links: Vec<(String, Isometry3<f64>)>,
}

impl ChainJoint {
    fn motion(&self, q: f64) -> Isometry3<f64> {
        match self.kind {
            JointKind::Prismatic => {
                Isometry3::from_parts(Translation3::from(self.axis.into_inner() * q), UnitQuaternion::identity())
            }
            _ => Isometry3::from_parts(Translation3::identity(), UnitQuaternion::from_axis_angle(&self.axis, q)),
        }
    }
}

/// A serial kinematic chain from `root` to `tip` (see the module docs for conventions).
#[derive(Debug, Clone)]
pub struct SerialChain {
    root: String,
    tip: String,
    joints: Vec<ChainJoint>,
    /// Chain links fixed to the root (before the first movable joint), pose in the root frame.
    root_links: Vec<(String, Isometry3<f64>)>,
    /// Pose of the tip in the last movable joint's frame (or in the root if there is none).
    last_from_tip: Isometry3<f64>,
}

impl SerialChain {
    /// Build the chain `root` -> `tip`; `tip` must descend from `root` in the URDF tree.
    pub fn new(model: &RobotModel, root: &str, tip: &str) -> Result<Self> {
        let path = model.joint_path(root, tip)?;
        let movable: Vec<usize> = path.iter().copied().filter(|&j| model.joints[j].kind.is_movable()).collect();
        let mut joints: Vec<ChainJoint> = Vec::with_capacity(movable.len());
        let mut root_links = Vec::new();
        let mut acc = Isometry3::identity(); // current frame (root or last movable joint) from pending fixed offsets
        for &j in &path {
            let mj = &model.joints[j];
            if mj.kind.is_movable() {
                let next_movable = movable
                    .iter()
                    .copied()
                    .find(|&m| path.iter().position(|&p| p == m) > path.iter().position(|&p| p == j));
                let excluded: Vec<usize> = next_movable.into_iter().collect();
                let (mass, moment) = model.lumped_mass(mj.child, &excluded);
                let com = if mass > 0.0 { Point3::from(moment / mass) } else { Point3::origin() };
                let inertia = model.lumped_inertia(mj.child, &excluded, &com);
                joints.push(ChainJoint {
                    name: mj.name.clone(),
                    kind: mj.kind,
                    lower: mj.lower,
                    upper: mj.upper,
                    effort: mj.effort,
                    velocity: mj.velocity,
                    prev_from_joint: acc * mj.parent_from_joint,
                    axis: mj.axis,
                    segment_mass_kg: mass,
                    segment_com_m: com,
                    segment_inertia_kg_m2: inertia,
                    links: vec![(model.links[mj.child].name.clone(), Isometry3::identity())],
                });
                acc = Isometry3::identity();
            } else {
                acc *= mj.parent_from_joint;
                let entry = (model.links[mj.child].name.clone(), acc);
                match joints.last_mut() {
                    Some(last) => last.links.push(entry),
                    None => root_links.push(entry),
                }
            }
        }
        root_links.insert(0, (root.to_string(), Isometry3::identity()));
        Ok(Self { root: root.to_string(), tip: tip.to_string(), joints, root_links, last_from_tip: acc })
    }

    /// Root frame name.
    pub fn root_frame(&self) -> &str {
        &self.root
    }

    /// Tip frame name.
    pub fn tip_frame(&self) -> &str {
        &self.tip
    }

    /// Number of joint values (movable joints).
    pub fn dof(&self) -> usize {
        self.joints.len()
    }

    /// The movable joints, root -> tip.
    pub fn joints(&self) -> &[ChainJoint] {
        &self.joints
    }

    /// Joint names, root -> tip.
    pub fn joint_names(&self) -> Vec<&str> {
        self.joints.iter().map(|j| j.name.as_str()).collect()
    }

    /// Lower limits (rad or m).
    pub fn lower_limits(&self) -> Vec<f64> {
        self.joints.iter().map(|j| j.lower).collect()
    }

    /// Upper limits (rad or m).
    pub fn upper_limits(&self) -> Vec<f64> {
        self.joints.iter().map(|j| j.upper).collect()
    }

    /// Midpoint of each joint's range (0 for unlimited joints).
    pub fn mid_range(&self) -> Vec<f64> {
        self.joints
            .iter()
            .map(|j| if j.lower.is_finite() && j.upper.is_finite() { 0.5 * (j.lower + j.upper) } else { 0.0 })
            .collect()
    }

    fn check_len(&self, q: &[f64]) -> Result<()> {
        if q.len() != self.joints.len() {
            return Err(KinematicsError::WrongJointCount { expected: self.joints.len(), got: q.len() });
        }
        if q.iter().any(|v| !v.is_finite()) {
            return Err(KinematicsError::NonFinite { what: "joint values".to_string() });
        }
        Ok(())
    }

    /// `Ok` if every value is within its joint's limits, else the first `OutOfLimit`.
    pub fn check_limits(&self, q: &[f64]) -> Result<()> {
        self.check_len(q)?;
        for (j, &v) in self.joints.iter().zip(q) {
            if v < j.lower || v > j.upper {
                return Err(KinematicsError::OutOfLimit {
                    joint: j.name.clone(),
                    position: v,
                    min: j.lower,
                    max: j.upper,
                });
            }
        }
        Ok(())
    }

    /// Clamp each value into its joint's limits, in place.
    pub fn clamp_to_limits(&self, q: &mut [f64]) {
        for (j, v) in self.joints.iter().zip(q.iter_mut()) {
            *v = v.clamp(j.lower, j.upper);
        }
    }

    /// Forward kinematics of the tip: `root_from_tip`.
    pub fn fk(&self, q: &[f64]) -> Result<Isometry3<f64>> {
        self.check_len(q)?;
        Ok(self.fk_unchecked(q))
    }

    pub(crate) fn fk_unchecked(&self, q: &[f64]) -> Isometry3<f64> {
        let mut t = Isometry3::identity();
        for (j, &v) in self.joints.iter().zip(q) {
            t = t * j.prev_from_joint * j.motion(v);
        }
        t * self.last_from_tip
    }

    /// Pose of every movable joint's frame (after its motion) in the root frame, root -> tip.
    pub fn joint_frames(&self, q: &[f64]) -> Result<Vec<Isometry3<f64>>> {
        self.check_len(q)?;
        let mut t = Isometry3::identity();
        Ok(self
            .joints
            .iter()
            .zip(q)
            .map(|(j, &v)| {
                t = t * j.prev_from_joint * j.motion(v);
                t
            })
            .collect())
    }

    /// Forward kinematics of any link on the chain (root, tip or in between): `root_from_link`.
    pub fn fk_link(&self, q: &[f64], link: &str) -> Result<Isometry3<f64>> {
        self.check_len(q)?;
        if link == self.tip {
            return Ok(self.fk_unchecked(q));
        }
        if let Some((_, pose)) = self.root_links.iter().find(|(n, _)| n == link) {
            return Ok(*pose);
        }
        let mut t = Isometry3::identity();
        for (j, &v) in self.joints.iter().zip(q) {
            t = t * j.prev_from_joint * j.motion(v);
            if let Some((_, pose)) = j.links.iter().find(|(n, _)| n == link) {
                return Ok(t * pose);
            }
        }
        Err(KinematicsError::UnknownLink { name: link.to_string() })
    }

    /// Geometric Jacobian of the tip (6 x N: linear then angular, root frame).
    pub fn jacobian(&self, q: &[f64]) -> Result<Matrix6xX<f64>> {
        self.check_len(q)?;
        let mut cols = vec![Vector6::zeros(); self.dof()];
        self.fk_and_jacobian_into(q, &mut cols);
        Ok(Matrix6xX::from_columns(&cols))
    }

    /// Tip pose and Jacobian columns in one pass (no allocation; `cols.len()` must be N).
    pub(crate) fn fk_and_jacobian_into(&self, q: &[f64], cols: &mut [Vector6<f64>]) -> Isometry3<f64> {
        let mut t = Isometry3::identity();
        // First pass: joint frames; store (origin, world axis) in the columns temporarily.
        for ((j, &v), col) in self.joints.iter().zip(q).zip(cols.iter_mut()) {
            t = t * j.prev_from_joint * j.motion(v);
            let z = t.rotation * j.axis.into_inner();
            let p = t.translation.vector;
            *col = Vector6::new(p.x, p.y, p.z, z.x, z.y, z.z);
        }
        let tip = t * self.last_from_tip;
        let p_tip = tip.translation.vector;
        for (j, col) in self.joints.iter().zip(cols.iter_mut()) {
            let p = Vector3::new(col[0], col[1], col[2]);
            let z = Vector3::new(col[3], col[4], col[5]);
            *col = match j.kind {
                JointKind::Prismatic => Vector6::new(z.x, z.y, z.z, 0.0, 0.0, 0.0),
                _ => {
                    let lin = z.cross(&(p_tip - p));
                    Vector6::new(lin.x, lin.y, lin.z, z.x, z.y, z.z)
                }
            };
        }
        tip
    }

    /// Total mass moved by the chain's joints (kg): the sum of the lumped segment masses.
    pub fn moving_mass_kg(&self) -> f64 {
        self.joints.iter().map(|j| j.segment_mass_kg).sum()
    }

    /// Centre of mass of each segment in the root frame (m), with its mass (kg).
    fn segment_coms(&self, q: &[f64]) -> Vec<(Isometry3<f64>, Point3<f64>, f64)> {
        let mut t = Isometry3::identity();
        self.joints
            .iter()
            .zip(q)
            .map(|(j, &v)| {
                t = t * j.prev_from_joint * j.motion(v);
                (t, t * j.segment_com_m, j.segment_mass_kg)
            })
            .collect()
    }

    /// Gravitational potential energy V(q) = -sum m_k g . c_k (J), with `gravity_root_m_per_s2`
    /// the gravity vector in the root frame (e.g. (0, 0, -9.81) for a z-up root).
    pub fn potential_energy_j(&self, q: &[f64], gravity_root_m_per_s2: &Vector3<f64>) -> Result<f64> {
        self.check_len(q)?;
        Ok(self.segment_coms(q).iter().map(|(_, c, m)| -m * gravity_root_m_per_s2.dot(&c.coords)).sum())
    }

    /// g(q): the joint torques (Nm; N for prismatic joints) that gravity exerts, g = -dV/dq.
    /// Commanding tau = -g(q) holds the chain against gravity.
    pub fn gravity_torques(&self, q: &[f64], gravity_root_m_per_s2: &Vector3<f64>) -> Result<DVector<f64>> {
        self.check_len(q)?;
        let segs = self.segment_coms(q);
        let n = self.dof();
        let mut tau = DVector::zeros(n);
        for i in 0..n {
            let (ti, _, _) = &segs[i];
            let z = ti.rotation * self.joints[i].axis.into_inner();
            let p = ti.translation.vector;
            let mut s = 0.0;
            for (_, c, m) in &segs[i..] {
                let f = gravity_root_m_per_s2 * *m;
                s += match self.joints[i].kind {
                    JointKind::Prismatic => z.dot(&f),
                    _ => z.cross(&(c.coords - p)).dot(&f),
                };
            }
            tau[i] = s;
        }
        Ok(tau)
    }
}

impl SerialChain {
    /// The joint-space inertia matrix M(q) (N x N; kg m^2, kg for prismatic joints) of the
    /// chain's segments, M = sum_k m_k Jv_k^T Jv_k + Jw_k^T I_k Jw_k with Jv_k, Jw_k the
    /// Jacobians of segment k's centre of mass. Used to choose the impedance damping (sec. IV).
    pub fn mass_matrix(&self, q: &[f64]) -> Result<DMatrix<f64>> {
        self.check_len(q)?;
        let n = self.dof();
        let mut frames = Vec::with_capacity(n);
        let mut t = Isometry3::identity();
        for (j, &v) in self.joints.iter().zip(q) {
            t = t * j.prev_from_joint * j.motion(v);
            frames.push((t, t.rotation * j.axis.into_inner()));
        }
        let mut m = DMatrix::zeros(n, n);
        for k in 0..n {
            let seg = &self.joints[k];
            let (tk, _) = frames[k];
            let c = tk * seg.segment_com_m;
            let r = tk.rotation.to_rotation_matrix();
            let inertia = r.matrix() * seg.segment_inertia_kg_m2 * r.matrix().transpose();
            let mut jv = nalgebra::Matrix3xX::zeros(n);
            let mut jw = nalgebra::Matrix3xX::zeros(n);
            for (i, (ti, z)) in frames.iter().enumerate().take(k + 1) {
                match self.joints[i].kind {
                    JointKind::Prismatic => jv.set_column(i, z),
                    _ => {
                        jv.set_column(i, &z.cross(&(c.coords - ti.translation.vector)));
                        jw.set_column(i, z);
                    }
                }
            }
            m += seg.segment_mass_kg * jv.transpose() * &jv + jw.transpose() * inertia * &jw;
        }
        Ok(m)
    }
}

impl RobotModel {
    /// The serial chain `root` -> `tip` of this model (see [`SerialChain::new`]).
    pub fn chain(&self, root: &str, tip: &str) -> Result<SerialChain> {
        SerialChain::new(self, root, tip)
    }
}
