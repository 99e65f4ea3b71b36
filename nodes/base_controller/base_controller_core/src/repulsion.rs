//! The paper's base controller, sec. VI, eqs. (9)-(12), as pure functions of the workspace
//! boundary and two points in the torso frame l (x forward, y left; the plane of the slice):
//!
//! - (9)  x_close = the one of {x_eq^l (CEP), x_ee^l (hook tip)} nearer the boundary. "Nearer"
//!   is by **signed** distance (negative outside), as in the released `segway_motion_repulse`:
//!   a point outside the workspace is always the one to bring back. Ties go to the CEP.
//! - (11) C = { p in Bndry : `repulsion_min_distance_m` < |x_close - p| < `repulsion_radius_m` }
//!   (paper: 0 and 10 cm; the released code's 2 mm lower bound is a division guard).
//! - (10) r = sum over C of (x_close - p) / |x_close - p|^2 (1/m): inside the workspace it points
//!   away from the nearby boundary, into the interior.
//! - (12) v_base = -(r / |r|) * speed, and 0 when x_close is more than 5 cm inside. The base
//!   moves towards the nearby boundary; a point fixed in the world (the handle, and the CEP,
//!   fixed in w) then moves the other way in l, into the interior.
//!
//! The released code's refinements (`segway_motion_repulse`), each a [`BaseControllerConfig`]
//! field: the direction is reversed when x_close is outside (there r points further out); and
//! when |distance| < 1 cm, or |r| < 0.01 /m (boundary points cancel, or none lie within the
//! radius when far outside), the base instead moves along (x_close - mean) / |x_close - mean|,
//! which carries x_close towards the workspace mean in l.
//!
//! Bndry is [`WorkspaceBoundary::boundary_points_l_m`] (points on the cell edges; see
//! `robot_model::workspace` for their 5-7 mm discretisation error).

use nalgebra::{Point2, Vector2};
use robot_model::workspace::{BoundaryDistance, WorkspaceBoundary};

use crate::config::BaseControllerConfig;

/// Which point eq. (9) chose.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ClosePoint {
    /// The Cartesian equilibrium point x_eq.
    Cep,
    /// The hook tip x_ee (forward kinematics of the measured joints).
    HookTip,
}

impl ClosePoint {
    /// Name for logs and feedback.
    pub fn as_str(&self) -> &'static str {
        match self {
            ClosePoint::Cep => "cep",
            ClosePoint::HookTip => "hook_tip",
        }
    }
}

/// x_close of eq. (9) and where it is relative to the boundary.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct XClose {
    /// Which point it is.
    pub which: ClosePoint,
    /// Its position in l (m; the slice plane).
    pub x_close_l_m: Point2<f64>,
    /// Its signed distance to the boundary, nearest boundary point and outward direction.
    pub boundary: BoundaryDistance,
}

/// Eq. (9): the one of the CEP and the hook tip (both in l, m) with the smaller signed distance
/// to the boundary. `None` when either point is not finite.
pub fn x_close(boundary: &WorkspaceBoundary, cep_l_m: &Point2<f64>, hook_tip_l_m: &Point2<f64>) -> Option<XClose> {
    let cep = boundary.distance(cep_l_m)?;
    let tip = boundary.distance(hook_tip_l_m)?;
    Some(if tip.signed_distance_m < cep.signed_distance_m {
        XClose { which: ClosePoint::HookTip, x_close_l_m: *hook_tip_l_m, boundary: tip }
    } else {
        XClose { which: ClosePoint::Cep, x_close_l_m: *cep_l_m, boundary: cep }
    })
}

/// Eqs. (10)-(11): the resultant r (1/m, l) of the boundary points within (`min_m`, `max_m`) of
/// `x_close_l_m`, and how many there were (|C|).
pub fn repulsion_resultant_per_m(
    boundary: &WorkspaceBoundary,
    x_close_l_m: &Point2<f64>,
    min_m: f64,
    max_m: f64,
) -> (Vector2<f64>, usize) {
    boundary.points_near(x_close_l_m, min_m, max_m).fold((Vector2::zeros(), 0), |(r, n), p| {
        let v = x_close_l_m - p;
        (r + v / v.norm_squared(), n + 1)
    })
}

/// Which rule of eq. (12) and its refinements gave the base direction.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum RepulsionRule {
    /// x_close is more than the activation distance inside: no translation (eq. (12)).
    Inactive,
    /// -r / |r| (eq. (12)), reversed when x_close is outside.
    Repel,
    /// Degenerate resultant or too near the boundary: towards the workspace mean.
    TowardsMean,
    /// The fallback with x_close exactly at the mean: no direction (cannot happen for a mean
    /// inside a workspace wider than 2 cm; reported rather than divided by zero).
    Degenerate,
}

impl RepulsionRule {
    /// Name for logs and feedback.
    pub fn as_str(&self) -> &'static str {
        match self {
            RepulsionRule::Inactive => "inactive",
            RepulsionRule::Repel => "repel",
            RepulsionRule::TowardsMean => "towards_mean",
            RepulsionRule::Degenerate => "degenerate",
        }
    }
}

/// The outcome of eq. (12): the unit direction in which to translate the base (l), if any.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Repulsion {
    /// Which rule applied.
    pub rule: RepulsionRule,
    /// Unit direction of the base's translation in l (`None`: do not translate).
    pub direction_l: Option<Vector2<f64>>,
    /// The resultant r of eq. (10) (1/m, l; zero when not computed).
    pub resultant_per_m: Vector2<f64>,
    /// |C| of eq. (11).
    pub points_in_c: usize,
}

/// Eq. (12) with the released refinements (module docs): the direction of base motion for
/// `x` on `boundary`.
pub fn base_direction(boundary: &WorkspaceBoundary, x: &XClose, cfg: &BaseControllerConfig) -> Repulsion {
    let d = x.boundary.signed_distance_m;
    if d > cfg.activation_distance_m {
        return Repulsion {
            rule: RepulsionRule::Inactive,
            direction_l: None,
            resultant_per_m: Vector2::zeros(),
            points_in_c: 0,
        };
    }
    let (r, n) =
        repulsion_resultant_per_m(boundary, &x.x_close_l_m, cfg.repulsion_min_distance_m, cfg.repulsion_radius_m);
    let r_norm = r.norm();
    if d.abs() < cfg.fallback_distance_m || r_norm < cfg.fallback_min_resultant_per_m {
        let from_mean = x.x_close_l_m - boundary.mean_l_m();
        let len = from_mean.norm();
        let (rule, direction_l) = if len > 1e-9 {
            (RepulsionRule::TowardsMean, Some(from_mean / len))
        } else {
            (RepulsionRule::Degenerate, None)
        };
        return Repulsion { rule, direction_l, resultant_per_m: r, points_in_c: n };
    }
    let r_unit = r / r_norm;
    let direction = if d < 0.0 { r_unit } else { -r_unit };
    Repulsion { rule: RepulsionRule::Repel, direction_l: Some(direction), resultant_per_m: r, points_in_c: n }
}
