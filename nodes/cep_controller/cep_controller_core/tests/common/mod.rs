//! A test rig for the CEP controller: the real robot model, a hooked start posture found by IK
//! (torso at 0.3 m, hook tip at (0.45, -0.15, -0.2) m in `torso_link` for hook Up, (0.45, -0.30,
//! -0.2) m for hook Left, where the Left posture keeps >= 20 deg from every joint limit), and
//! helpers that build `Inputs` with a wrench given in frame w.
#![allow(dead_code)]

use cep_controller_core::*;
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use robot_model::{frames, IkBudget, IkConfig, IkMode, IkSolver, RobotModel, SerialChain};

pub const TORSO_M: f64 = 0.3;
pub const START_TIP_TORSO_M: [f64; 3] = [0.45, -0.15, -0.2];
pub const START_TIP_LEFT_TORSO_M: [f64; 3] = [0.45, -0.30, -0.2];

pub struct Rig {
    pub model: RobotModel,
    pub arm: SerialChain,
    pub lift: SerialChain,
    pub odom_from_base: Isometry3<f64>,
    pub torso_m: f64,
}

impl Rig {
    pub fn new(odom_from_base: Isometry3<f64>) -> Self {
        let model = RobotModel::epc_robot().unwrap();
        let arm = model.chain(frames::TORSO, frames::HOOK_TIP).unwrap();
        let lift = model.chain(frames::BASE, frames::TORSO).unwrap();
        Self { model, arm, lift, odom_from_base, torso_m: TORSO_M }
    }

    pub fn identity() -> Self {
        Self::new(Isometry3::identity())
    }

    /// A base away from the origin, turned 30 deg.
    pub fn moved_base() -> Self {
        Self::new(Isometry3::from_parts(
            Translation3::new(1.2, -0.7, 0.0),
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 30f64.to_radians()),
        ))
    }

    pub fn controller(&self) -> CepController {
        CepController::new(&self.model, CepConfig::default()).unwrap()
    }

    /// A default controller started at t = 0 on `goal(hook)` at posture `q` with no force, and its
    /// frame w (`odom_from_w`).
    pub fn started(&self, q: &[f64; 7], hook: HookOrientation) -> (CepController, Isometry3<f64>) {
        let mut ctl = self.controller();
        ctl.start(goal(hook), &self.inputs(0.0, q, Wrench::zero(), None)).unwrap();
        let odom_from_w = ctl.odom_from_w().unwrap();
        (ctl, odom_from_w)
    }

    pub fn controller_with(&self, cfg: CepConfig) -> CepController {
        CepController::new(&self.model, cfg).unwrap()
    }

    /// The hooked start posture for `hook` (IK, seeded with the impedance node's nominal posture).
    pub fn start_q(&self, hook: HookOrientation) -> [f64; 7] {
        let solver = IkSolver::new(self.arm.clone(), IkConfig::default()).unwrap();
        let seed: Vec<f64> = [-1.7f64, 29.6, -9.6, 113.2, 29.8, -13.8, 19.8].iter().map(|d| d.to_radians()).collect();
        let [x, y, z] = match hook {
            HookOrientation::Up => START_TIP_TORSO_M,
            HookOrientation::Left => START_TIP_LEFT_TORSO_M,
        };
        let target = Isometry3::from_parts(Translation3::new(x, y, z), hook.target_rotation_in_torso());
        let sol = solver.solve(&target, &seed, IkMode::Pose, IkBudget::deterministic(200)).unwrap();
        let mut q = [0.0; 7];
        q.copy_from_slice(&sol.q);
        q
    }

    pub fn odom_from_torso(&self) -> Isometry3<f64> {
        self.odom_from_base * self.lift.fk(&[self.torso_m]).unwrap()
    }

    pub fn odom_from_hook(&self, q: &[f64; 7]) -> Isometry3<f64> {
        self.odom_from_torso() * self.arm.fk(q).unwrap()
    }

    /// Frame w by its documented definition (crate docs, "Frames"), computed here independently
    /// of the controller.
    pub fn documented_odom_from_w(&self, q: &[f64; 7]) -> Isometry3<f64> {
        let hook = self.odom_from_hook(q);
        let a = hook.rotation * Vector3::x();
        let x = Vector3::new(a.x, a.y, 0.0).normalize();
        let y = Vector3::z().cross(&x);
        let rot = UnitQuaternion::from_basis_unchecked(&[x, y, Vector3::z()]);
        Isometry3::from_parts(Translation3::from(hook.translation.vector), rot)
    }

    /// The wrench in `ft_sensor_link` whose force, rotated into w, is `force_w`.
    pub fn wrench(&self, q: &[f64; 7], odom_from_w: &Isometry3<f64>, force_w: Vector3<f64>) -> Wrench {
        let odom_from_ft = self.odom_from_torso() * self.arm.fk_link(q, frames::FT_SENSOR).unwrap();
        let f_ft = odom_from_ft.rotation.inverse() * (odom_from_w.rotation * force_w);
        Wrench { force_n: f_ft, torque_nm: Vector3::zeros() }
    }

    pub fn inputs(&self, t: f64, q: &[f64; 7], wrench: Wrench, estimate: Option<MechanismEstimate>) -> Inputs {
        Inputs {
            time_s: t,
            q_arm: *q,
            torso_m: self.torso_m,
            odom_from_base: self.odom_from_base,
            wrench_ft: wrench,
            wrench_mean_ft: wrench,
            estimate,
        }
    }
}

/// A rotary estimate with its centre at `center_w` (w) and axis `axis_w` (w), expressed in odom.
pub fn rotary_estimate(
    odom_from_w: &Isometry3<f64>,
    center_w: Point3<f64>,
    axis_w: Vector3<f64>,
    opening: f64,
    stamp_s: f64,
) -> MechanismEstimate {
    MechanismEstimate {
        stamp_ns: (stamp_s * 1e9).round() as i64,
        kind: Some(MechanismKind::Rotary),
        center_odom_m: odom_from_w * center_w,
        axis_odom: odom_from_w.rotation * axis_w,
        radius_m: center_w.coords.xy().norm(),
        fit_residual_m: 0.001,
        num_points: 50,
        opening,
    }
}

/// A prismatic estimate moving along `direction_w` (w), expressed in odom.
pub fn prismatic_estimate(
    odom_from_w: &Isometry3<f64>,
    direction_w: Vector3<f64>,
    opening: f64,
    stamp_s: f64,
) -> MechanismEstimate {
    MechanismEstimate {
        stamp_ns: (stamp_s * 1e9).round() as i64,
        kind: Some(MechanismKind::Prismatic),
        center_odom_m: odom_from_w * Point3::origin(),
        axis_odom: odom_from_w.rotation * direction_w.normalize(),
        radius_m: 0.0,
        fit_residual_m: 0.001,
        num_points: 50,
        opening,
    }
}

pub fn goal(hook: HookOrientation) -> PullGoal {
    PullGoal { hook, goal_angle_rad: 0.0, goal_distance_m: 0.0 }
}
