//! [`BaseController`]: the 10 Hz base controller as a tick API with all state explicit and time
//! passed in. Three modes: disabled (zero twist), pull (the boundary repulsion of sec. VI,
//! eqs. (9)-(12), with the released code's yaw hold and limits, [`crate::command`]) and
//! move-to ([`MoveTo`]). A tick is its steps, each a function: the input check (missing,
//! stale, non-finite -> zero twist and the reason), the slice choice, eq. (9), eqs. (10)-(12),
//! the command, then our two additions: the standoff ([`standoff_velocity_m_per_s`]: the base
//! backs away as the hook tip comes closer to it than at the pull's start, a `base_link` v_x that
//! replaces a slower one) and the door clearance ([`crate::door`], added), each within
//! `max_speed_m_per_s`.

use nalgebra::{Isometry2, Isometry3, Point2, Point3, UnitQuaternion, Vector2, Vector3};
use robot_model::workspace::WorkspaceBoundary;
use robot_model::{HookOrientation, RobotKinematics, ARM_DOF};

use crate::command::{pull_command, PullCommandDetail};
use crate::config::BaseControllerConfig;
use crate::door::{door_clearance, DoorClearance, DoorSweep};
use crate::error::BaseControllerError;
use crate::move_to::{MoveTo, MoveToState};
use crate::repulsion::{base_direction, x_close, ClosePoint, RepulsionRule};
use crate::types::{wrap_angle_rad, Input, PlanarTwist, Stamped};

/// Everything one tick reads. Points of the arm are in the torso frame l (m); the base pose is
/// planar, in `odom`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BaseInputs {
    /// x_eq^l: the CEP in l (m), stamped.
    pub cep_l_m: Option<Stamped<Point3<f64>>>,
    /// x_ee^l: the hook tip in l (m; forward kinematics of `/joint_states`), stamped.
    pub hook_tip_l_m: Option<Stamped<Point3<f64>>>,
    /// o: `base_link` in `odom` (visual odometry), stamped.
    pub odom_from_base: Option<Stamped<Isometry2<f64>>>,
    /// `base_from_torso` (the torso lift; its planar part does not depend on the lift).
    pub base_from_torso: Isometry3<f64>,
    /// psi: the CEP's hook yaw about z in l (rad; the angle of its approach axis from +x of l,
    /// where both hook orientations point it), when the CEP's orientation is known. With
    /// `follow_hook_yaw_gain_per_s` > 0 the base turns with it.
    pub hook_yaw_l_rad: Option<f64>,
    /// The door in l from the newest rotary estimate, stamped ([`crate::door`]).
    pub door_l: Option<Stamped<DoorSweep>>,
}

/// A rotary mechanism estimate in `odom` (`mechanism/kinematics`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RotaryEstimate {
    /// A point of the hinge axis (m).
    pub center_odom_m: Point3<f64>,
    /// The axis (unit; right-handed with the opening).
    pub axis_odom: Vector3<f64>,
    /// Hinge-to-handle radius (m).
    pub radius_m: f64,
}

/// Measurements as the node receives them, for [`BaseInputs::from_measurements`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Measurements {
    /// Arm joints J0..J6 (rad, MEKA angles) and torso lift (m) from `/joint_states`, stamped.
    pub joints: Option<Stamped<([f64; ARM_DOF], f64)>>,
    /// `base_link` in `odom` (`odom`), stamped.
    pub odom_from_base: Option<Stamped<Isometry3<f64>>>,
    /// The CEP in `odom` (`cep`, published in odom by the CEP controller), stamped.
    pub cep_odom_m: Option<Stamped<Point3<f64>>>,
    /// The CEP's (hook's) orientation in `odom`, from the same message, when known.
    pub cep_odom_rotation: Option<UnitQuaternion<f64>>,
    /// The newest rotary estimate (`mechanism/kinematics`), stamped; `None` without one.
    pub rotary_estimate: Option<Stamped<RotaryEstimate>>,
}

/// The planar pose (x, y, yaw about z) of a 3-D pose.
pub fn planar_pose(pose: &Isometry3<f64>) -> Isometry2<f64> {
    let (_, _, yaw) = pose.rotation.euler_angles();
    Isometry2::new(Vector2::new(pose.translation.x, pose.translation.y), yaw)
}

impl BaseInputs {
    /// Converts the node's measurements: x_ee^l = FK(q); x_eq^l = (o T_base_torso)^-1 x_eq^odom
    /// (eq. (3) with the current base pose); o made planar. Without joints the torso lift is
    /// taken as 0 (only the planar part of `base_from_torso` is used, and it does not depend on
    /// the lift). Fails only when forward kinematics does (a model without the chains).
    pub fn from_measurements(kin: &RobotKinematics, m: &Measurements) -> Result<Self, BaseControllerError> {
        let torso_m = m.joints.map_or(0.0, |j| j.value.1);
        let base_from_torso = kin.base_from_torso(if torso_m.is_finite() { torso_m } else { 0.0 })?;
        let hook_tip_l_m = match m.joints {
            Some(j) if j.value.0.iter().all(|q| q.is_finite()) => {
                Some(Stamped::new(Point3::from(kin.arm().fk(&j.value.0)?.translation.vector), j.stamp_s))
            }
            Some(j) => Some(Stamped::new(Point3::new(f64::NAN, f64::NAN, f64::NAN), j.stamp_s)),
            None => None,
        };
        let cep_l_m = match (m.cep_odom_m, m.odom_from_base) {
            (Some(c), Some(o)) => Some(Stamped::new((o.value * base_from_torso).inverse() * c.value, c.stamp_s)),
            _ => None,
        };
        let hook_yaw_l_rad = match (m.cep_odom_rotation, m.odom_from_base) {
            (Some(r), Some(o)) => {
                let approach_l = (o.value * base_from_torso).rotation.inverse() * (r * Vector3::x());
                Some(approach_l.y.atan2(approach_l.x)).filter(|y| y.is_finite())
            }
            _ => None,
        };
        let door_l = match (m.rotary_estimate, m.odom_from_base) {
            (Some(e), Some(o)) if e.value.axis_odom.z.abs() >= 0.5 => {
                let torso_from_odom = (o.value * base_from_torso).inverse();
                let c = torso_from_odom * e.value.center_odom_m;
                let axis_l = torso_from_odom.rotation * e.value.axis_odom;
                let door = DoorSweep {
                    hinge_l_m: Point2::new(c.x, c.y),
                    radius_m: e.value.radius_m,
                    sense: axis_l.z.signum(),
                };
                Some(Stamped::new(door, e.stamp_s))
            }
            _ => None,
        };
        let odom_from_base = m.odom_from_base.map(|o| Stamped::new(planar_pose(&o.value), o.stamp_s));
        Ok(Self { cep_l_m, hook_tip_l_m, odom_from_base, base_from_torso, hook_yaw_l_rad, door_l })
    }
}

/// What the controller did this tick, or why it commands zero.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum BaseStatus {
    /// Not enabled: zero twist.
    Disabled,
    /// An input never arrived: zero twist.
    InputMissing {
        /// Which.
        input: Input,
    },
    /// An input is older than its timeout (or stamped in the future by more than it): zero.
    InputStale {
        /// Which.
        input: Input,
        /// now - stamp (s).
        age_s: f64,
        /// Its timeout (s).
        timeout_s: f64,
    },
    /// An input is NaN or infinite: zero twist.
    InputNonFinite {
        /// Which.
        input: Input,
    },
    /// Pulling: which rule of eq. (12) gave the translation (the yaw hold acts in every one).
    Pull(RepulsionRule),
    /// Moving to a pose.
    MoveTo(MoveToState),
}

impl BaseStatus {
    /// A line for logs and feedback.
    pub fn describe(&self) -> String {
        match self {
            BaseStatus::Disabled => "disabled".into(),
            BaseStatus::InputMissing { input } => format!("no {input} received: base stopped"),
            BaseStatus::InputStale { input, age_s, timeout_s } => {
                format!("{input} is {age_s:.3} s old (timeout {timeout_s:.3} s): base stopped")
            }
            BaseStatus::InputNonFinite { input } => format!("{input} is not finite: base stopped"),
            BaseStatus::Pull(rule) => format!("pull: {}", rule.as_str()),
            BaseStatus::MoveTo(state) => format!("move_to: {state:?}"),
        }
    }
}

/// Diagnostics of a pull tick (for feedback and plots).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PullReport {
    /// Which point eq. (9) chose.
    pub which: ClosePoint,
    /// x_close in l (m).
    pub x_close_l_m: Point2<f64>,
    /// Its signed distance to the boundary (m; negative outside).
    pub signed_distance_m: f64,
    /// The nearest boundary point (m, l).
    pub nearest_boundary_l_m: Point2<f64>,
    /// Unit outward direction there (l).
    pub outward_l: Vector2<f64>,
    /// Height of the slice used (m, relative to `torso_link`).
    pub slice_z_m: f64,
    /// Unit direction of the eq. (12) translation (l), if any.
    pub direction_l: Option<Vector2<f64>>,
    /// |C| of eq. (11).
    pub points_in_c: usize,
    /// Yaw error held against (rad; current minus held).
    pub yaw_error_rad: f64,
    /// How the command was formed.
    pub command: PullCommandDetail,
    /// The door clearance ([`crate::door`]) when a fresh rotary estimate is known.
    pub door: Option<DoorClearance>,
}

/// The result of a tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BaseCommand {
    /// The twist to publish on `cmd_vel` (`base_link`).
    pub twist: PlanarTwist,
    /// What happened.
    pub status: BaseStatus,
    /// Pull diagnostics (pull ticks that got as far as eq. (9)).
    pub pull: Option<PullReport>,
}

impl BaseCommand {
    fn stop(status: BaseStatus) -> Self {
        Self { twist: PlanarTwist::ZERO, status, pull: None }
    }
}

#[derive(Debug, Clone, PartialEq)]
enum Mode {
    Disabled,
    Pull { held_yaw_odom_rad: Option<f64>, standoff_tip_x_m: Option<f64> },
    MoveTo(Box<MoveTo>),
}

/// The base controller (module docs). One instance per hook orientation's workspace.
#[derive(Debug, Clone, PartialEq)]
pub struct BaseController {
    cfg: BaseControllerConfig,
    /// By increasing z.
    boundaries: Vec<WorkspaceBoundary>,
    mode: Mode,
}

impl BaseController {
    /// A disabled controller with `cfg` (validated) and the boundaries of one hook orientation's
    /// slices (at least one).
    pub fn new(cfg: BaseControllerConfig, mut boundaries: Vec<WorkspaceBoundary>) -> Result<Self, BaseControllerError> {
        cfg.validate()?;
        let first = boundaries.first().ok_or(BaseControllerError::NoBoundary)?.orientation();
        if let Some(other) = boundaries.iter().map(|b| b.orientation()).find(|o| *o != first) {
            return Err(BaseControllerError::MixedOrientations { first, other });
        }
        boundaries.sort_by(|a, b| a.z_m().total_cmp(&b.z_m()));
        Ok(Self { cfg, boundaries, mode: Mode::Disabled })
    }

    /// The hook orientation of the workspace slices.
    pub fn orientation(&self) -> HookOrientation {
        self.boundaries[0].orientation()
    }

    /// The configuration.
    pub fn config(&self) -> &BaseControllerConfig {
        &self.cfg
    }

    /// The slice nearest to height `z_m` (m, relative to `torso_link`); `None` only for a NaN
    /// height (`new` guarantees at least one slice).
    pub fn boundary_near(&self, z_m: f64) -> Option<&WorkspaceBoundary> {
        self.boundaries.iter().min_by(|a, b| (a.z_m() - z_m).abs().total_cmp(&(b.z_m() - z_m).abs()))
    }

    /// Start repelling from the boundary (a pull). The yaw to hold is `held_yaw_odom_rad`
    /// (rad, `base_link` in `odom`), or, when `None` or not finite, the yaw of the first tick
    /// with a usable pose (the released code re-origins VO before the pull and holds yaw 0).
    pub fn enable_pull(&mut self, held_yaw_odom_rad: Option<f64>) {
        self.mode =
            Mode::Pull { held_yaw_odom_rad: held_yaw_odom_rad.filter(|y| y.is_finite()), standoff_tip_x_m: None };
    }

    /// Start driving `base_link` to `goal_odom_from_base` (replaces a pull or another goal).
    pub fn start_move_to(
        &mut self,
        now_s: f64,
        goal_odom_from_base: Isometry2<f64>,
    ) -> Result<(), BaseControllerError> {
        self.mode = Mode::MoveTo(Box::new(MoveTo::new(self.cfg.move_to.clone(), goal_odom_from_base, now_s)?));
        Ok(())
    }

    /// Stop commanding motion (zero twist from the next tick on).
    pub fn disable(&mut self) {
        self.mode = Mode::Disabled;
    }

    /// True in pull or move-to mode.
    pub fn is_enabled(&self) -> bool {
        !matches!(self.mode, Mode::Disabled)
    }

    /// True while a move-to goal runs.
    pub fn is_moving_to(&self) -> bool {
        matches!(self.mode, Mode::MoveTo(_))
    }

    /// One tick at `now_s` (s, the clock of the stamps). Never fails: bad input stops the base.
    /// A move-to that ends (succeeds or fails) disables the controller after this tick.
    pub fn tick(&mut self, now_s: f64, inputs: &BaseInputs) -> BaseCommand {
        if matches!(self.mode, Mode::Disabled) {
            return BaseCommand::stop(BaseStatus::Disabled);
        }
        if !now_s.is_finite() {
            return BaseCommand::stop(BaseStatus::InputNonFinite { input: Input::Clock });
        }
        let odom = self.fresh(now_s, Input::Odom, inputs.odom_from_base.as_ref(), self.cfg.odom_timeout_s, |o| {
            o.translation.vector.iter().all(|v| v.is_finite()) && o.rotation.angle().is_finite()
        });
        if let Mode::MoveTo(move_to) = &mut self.mode {
            let (twist, state) = move_to.tick(now_s, odom.as_ref().ok());
            if state.is_terminal() {
                self.mode = Mode::Disabled;
            }
            let status = match (odom, state.is_terminal()) {
                (Err(status), false) => status,
                _ => BaseStatus::MoveTo(state),
            };
            return BaseCommand { twist, status, pull: None };
        }
        self.pull_tick(now_s, inputs, odom)
    }

    /// An input's value when present, fresh and finite; else the status that stops the base.
    fn fresh<T: Copy>(
        &self,
        now_s: f64,
        input: Input,
        s: Option<&Stamped<T>>,
        timeout_s: f64,
        finite: impl Fn(&T) -> bool,
    ) -> Result<T, BaseStatus> {
        let s = s.ok_or(BaseStatus::InputMissing { input })?;
        let age_s = now_s - s.stamp_s;
        if !age_s.is_finite() || age_s.abs() > timeout_s {
            return Err(BaseStatus::InputStale { input, age_s, timeout_s });
        }
        if !finite(&s.value) {
            return Err(BaseStatus::InputNonFinite { input });
        }
        Ok(s.value)
    }

    fn pull_tick(&mut self, now_s: f64, inputs: &BaseInputs, odom: Result<Isometry2<f64>, BaseStatus>) -> BaseCommand {
        let finite3 = |p: &Point3<f64>| p.iter().all(|v| v.is_finite());
        let cfg = &self.cfg;
        let cep = self.fresh(now_s, Input::Cep, inputs.cep_l_m.as_ref(), cfg.cep_timeout_s, finite3);
        let tip = self.fresh(now_s, Input::JointStates, inputs.hook_tip_l_m.as_ref(), cfg.joints_timeout_s, finite3);
        let (cep, tip, odom) = match (cep, tip, odom) {
            (Ok(c), Ok(t), Ok(o)) => (c, t, o),
            (Err(s), _, _) | (_, Err(s), _) | (_, _, Err(s)) => return BaseCommand::stop(s),
        };
        let yaw_rad = odom.rotation.angle();
        // Following the hook, the yaw held (should the hook's yaw go missing) is the current one.
        let follows_this_hook = cfg.follow_up_hooks || self.orientation() != HookOrientation::Up;
        let follow = inputs
            .hook_yaw_l_rad
            .filter(|y| y.is_finite() && cfg.follow_hook_yaw_gain_per_s > 0.0 && follows_this_hook);
        let held = match &mut self.mode {
            Mode::Pull { held_yaw_odom_rad, .. } if follow.is_some() => *held_yaw_odom_rad.insert(yaw_rad),
            Mode::Pull { held_yaw_odom_rad, .. } => *held_yaw_odom_rad.get_or_insert(yaw_rad),
            _ => yaw_rad,
        };
        // The hook tip's distance ahead of the base at the pull's first usable tick.
        let tip_x_base_m = (inputs.base_from_torso * tip).x;
        let start_tip_x_m = match &mut self.mode {
            Mode::Pull { standoff_tip_x_m, .. } => *standoff_tip_x_m.get_or_insert(tip_x_base_m),
            _ => tip_x_base_m,
        };
        let yaw_error_rad = wrap_angle_rad(yaw_rad - held);
        // The released code: the slice nearest min(CEP z, hook z).
        // Both points are finite here, so neither `None` below can occur; both stop the base.
        let Some(boundary) = self.boundary_near(cep.z.min(tip.z)) else {
            return BaseCommand::stop(BaseStatus::InputNonFinite { input: Input::Cep });
        };
        let Some(x) = x_close(boundary, &cep.xy(), &tip.xy()) else {
            return BaseCommand::stop(BaseStatus::InputNonFinite { input: Input::Cep });
        };
        let repulsion = base_direction(boundary, &x, &self.cfg);
        let standoff = standoff_velocity_m_per_s(start_tip_x_m, tip_x_base_m, cfg);
        let door = inputs
            .door_l
            .filter(|d| (now_s - d.stamp_s).abs() <= cfg.mechanism_timeout_s)
            .and_then(|d| door_clearance(&d.value, &tip, &inputs.base_from_torso, cfg));
        // The standoff and the door clearance join the eq. (12) translation before the speed
        // limit and the turn (`pull_command`, steps 2-4).
        let add = |mut v: Vector2<f64>| {
            if standoff < v.x {
                v.x = standoff;
            }
            door.map_or(v, |c| v + c.v_base_m_per_s)
        };
        let (twist, detail) =
            pull_command(repulsion.direction_l, &cep, &inputs.base_from_torso, yaw_error_rad, follow, add, cfg);
        if !twist.is_finite() {
            return BaseCommand::stop(BaseStatus::InputNonFinite { input: Input::Odom });
        }
        let report = PullReport {
            which: x.which,
            x_close_l_m: x.x_close_l_m,
            signed_distance_m: x.boundary.signed_distance_m,
            nearest_boundary_l_m: x.boundary.nearest_l_m,
            outward_l: x.boundary.outward_l,
            slice_z_m: boundary.z_m(),
            direction_l: repulsion.direction_l,
            points_in_c: repulsion.points_in_c,
            yaw_error_rad,
            command: detail,
            door,
        };
        BaseCommand { twist, status: BaseStatus::Pull(repulsion.rule), pull: Some(report) }
    }
}

/// The base's backward speed that keeps the hook tip's distance ahead of it (our addition, see
/// [`BaseControllerConfig::standoff_gain_per_s`]): `-gain x (start - slack - now)` when the tip has
/// come more than the slack closer than at the pull's start, else 0 (m/s, `base_link` x).
pub fn standoff_velocity_m_per_s(start_tip_x_m: f64, tip_x_m: f64, cfg: &BaseControllerConfig) -> f64 {
    let deficit = start_tip_x_m - cfg.standoff_slack_m - tip_x_m;
    if cfg.standoff_gain_per_s > 0.0 && deficit > 0.0 {
        -cfg.standoff_gain_per_s * deficit
    } else {
        0.0
    }
}
