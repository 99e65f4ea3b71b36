//! Door clearance (our addition; not in the paper, whose sec. VI moves the base only to keep the
//! CEP inside the arm's workspace): a door swings towards the robot, and a large one's panel
//! reaches the base before the CEP reaches the workspace boundary. In the generated set 6 of the
//! 11 moving-base failures were the door's panel striking the base or a front wheel (rapier
//! contacts, `gen_1_012`, `_019`, `_020`, `_040`, `_065`, `_068`), after which the force rose
//! past F_th. With a rotary estimate, the panel (from the estimated hinge through the hook tip,
//! `door_panel_margin_m` beyond it) is swept ahead by up to `door_lookahead_rad`; where it comes
//! within `door_clearance_m` of the base's footprint rectangle, the base moves along the panel's
//! motion at that point at `max_speed_m_per_s`, away from it.
//!
//! Frames: the hinge, the hook tip and the panel in the torso frame l (m); the footprint and the
//! result in `base_link` (m, m/s). The sense is the door's opening about +z of l (+1: counter-
//! clockwise seen from above).

use nalgebra::{Isometry3, Point2, Point3, Rotation2, Vector2};

use crate::config::BaseControllerConfig;

/// The door as the estimator sees it, in the torso frame l.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DoorSweep {
    /// The estimated hinge axis' point in l (m).
    pub hinge_l_m: Point2<f64>,
    /// The estimated hinge-to-handle radius (m).
    pub radius_m: f64,
    /// +1 when the door opens counter-clockwise about +z of l, -1 clockwise.
    pub sense: f64,
}

/// What [`door_clearance`] found.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DoorClearance {
    /// The smallest distance of the swept panel from the footprint (m; 0 when they overlap).
    pub distance_m: f64,
    /// The panel's angle ahead of its current one at that point (rad).
    pub ahead_rad: f64,
    /// The base's velocity away from the panel in `base_link` (m/s); zero when the panel stays
    /// `door_clearance_m` away.
    pub v_base_m_per_s: Vector2<f64>,
}

/// Distance from `p` to the axis-aligned rectangle `[x0, x1] x [y0, y1]` (0 inside).
fn rectangle_distance(p: &Point2<f64>, r: &[f64; 4]) -> f64 {
    let dx = (r[0] - p.x).max(p.x - r[1]).max(0.0);
    let dy = (r[2] - p.y).max(p.y - r[3]).max(0.0);
    dx.hypot(dy)
}

/// The swept panel's clearance from the base footprint, and the base's velocity away from it
/// (see the module docs). `None` when the door's geometry is degenerate (the hook tip on the
/// hinge, a non-finite value) or the clearance is off (`door_clearance_m` 0).
pub fn door_clearance(
    door: &DoorSweep,
    hook_tip_l_m: &Point3<f64>,
    base_from_torso: &Isometry3<f64>,
    cfg: &BaseControllerConfig,
) -> Option<DoorClearance> {
    if cfg.door_clearance_m <= 0.0 || !(door.radius_m.is_finite() && door.radius_m > 0.0) {
        return None;
    }
    let out = hook_tip_l_m.xy() - door.hinge_l_m;
    let n = out.norm();
    if !(n.is_finite() && n > 1e-3) {
        return None;
    }
    let u0 = out / n;
    let panel_m = door.radius_m + cfg.door_panel_margin_m;
    let to_base = |p: Point2<f64>| {
        let b = base_from_torso * Point3::new(p.x, p.y, 0.0);
        Point2::new(b.x, b.y)
    };
    const ANGLE_STEPS: usize = 8;
    const ALONG_STEPS: usize = 8;
    let mut best: Option<(f64, f64, Point2<f64>)> = None;
    for i in 0..=ANGLE_STEPS {
        let ahead = cfg.door_lookahead_rad * i as f64 / ANGLE_STEPS as f64;
        let u = Rotation2::new(door.sense * ahead) * u0;
        for j in 1..=ALONG_STEPS {
            let p = door.hinge_l_m + u * (panel_m * j as f64 / ALONG_STEPS as f64);
            let d = rectangle_distance(&to_base(p), &cfg.footprint_m);
            if best.is_none_or(|b| d < b.0) {
                best = Some((d, ahead, p));
            }
        }
    }
    let (distance_m, ahead_rad, p) = best?;
    let mut v = Vector2::zeros();
    if distance_m < cfg.door_clearance_m {
        // The panel's motion at p: sense z x (p - hinge), in base_link.
        let r = p - door.hinge_l_m;
        let motion_l = Vector2::new(-r.y, r.x) * door.sense;
        let b = base_from_torso.rotation * nalgebra::Vector3::new(motion_l.x, motion_l.y, 0.0);
        let dir = Vector2::new(b.x, b.y);
        if dir.norm() > 1e-9 {
            v = dir.normalize() * cfg.max_speed_m_per_s;
        }
    }
    Some(DoorClearance { distance_m, ahead_rad, v_base_m_per_s: v })
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;

    fn cfg() -> BaseControllerConfig {
        BaseControllerConfig::default()
    }

    #[test]
    fn a_panel_swinging_into_the_footprint_moves_the_base_along_its_motion() {
        // base_link = l. The hook tip 0.7 m ahead; a door hinged 0.6 m to the right (-y),
        // opening counter-clockwise towards the robot: its panel sweeps over the base's front.
        // (The closed door below: its panel is the line x = 0.7 from y = -0.6 to 0.06.)
        let door = DoorSweep { hinge_l_m: Point2::new(0.7, -0.6), radius_m: 0.6, sense: 1.0 };
        let tip = Point3::new(0.7, 0.0, 0.0);
        // Closed: 15 deg ahead the panel is still 18 cm from the footprint (front edge x = 0.35).
        let closed = door_clearance(&door, &tip, &Isometry3::identity(), &cfg()).unwrap();
        assert!(closed.distance_m > 0.1 && closed.v_base_m_per_s == Vector2::zeros(), "{closed:?}");
        // Opening (counter-clockwise: the tip moves towards -x), 25 deg open: 15 deg ahead the
        // panel reaches the footprint.
        let turned = Rotation2::new(25f64.to_radians()) * (tip.xy() - door.hinge_l_m);
        let tip25 = door.hinge_l_m + turned;
        let c = door_clearance(&door, &Point3::new(tip25.x, tip25.y, 0.0), &Isometry3::identity(), &cfg()).unwrap();
        assert!(c.distance_m < cfg().door_clearance_m, "{c:?}");
        assert!(c.v_base_m_per_s.x < 0.0, "away from the mechanism: {c:?}");
        assert!((c.v_base_m_per_s.norm() - cfg().max_speed_m_per_s).abs() < 1e-12);
        // Closed and far: nothing.
        let far = DoorSweep { hinge_l_m: Point2::new(1.5, -0.3), radius_m: 0.3, sense: -1.0 };
        let c = door_clearance(&far, &Point3::new(1.5, 0.0, 0.0), &Isometry3::identity(), &cfg()).unwrap();
        assert!(c.distance_m > 0.5 && c.v_base_m_per_s == Vector2::zeros(), "{c:?}");
        // Off, degenerate.
        let off = BaseControllerConfig { door_clearance_m: 0.0, ..cfg() };
        assert!(door_clearance(&door, &tip, &Isometry3::identity(), &off).is_none());
        let on_hinge = Point3::new(0.7, -0.6, 0.0);
        assert!(door_clearance(&door, &on_hinge, &Isometry3::identity(), &cfg()).is_none());
        let _ = Vector3::<f64>::zeros();
    }
}
