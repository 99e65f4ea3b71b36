//! The hook-tip track of one pull (paper sec. V-B: the estimator "tracks the hook tip in the
//! world frame"; here the point of the hook where a handle bar sits,
//! [`EstimatorConfig::tracked_point_in_hook_tip_m`]): every sample in `odom` goes into an [`Estimator`] (which bins samples
//! closer than `min_spacing_m` into one fitted point and keeps the mean height); around it the
//! track keeps the first sample, the travel (largest distance of a sample from the first), the
//! stamp of the newest sample, and the jump reset (a sample more than [`JUMP_RESET_M`] from the
//! previous one is a teleport or a simulator reset, not a mechanism: the track restarts there).
//! The `kinematics_estimator` node and the in-process composition feed the same [`Tracker`].

use nalgebra::{Isometry3, Point3, Vector2, Vector3};
use robot_model::RobotKinematics;

use crate::{Estimator, EstimatorConfig, EstimatorError};

/// [m] A hook-tip sample this far from the previous accepted one restarts the track. At 100 Hz
/// that is 50 m/s: no hook pulls a handle that fast; a base teleport or a simulator reset does.
pub const JUMP_RESET_M: f64 = 0.5;

/// What [`Tracker::push`] did with a sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Pushed {
    /// Added to the track.
    Added,
    /// The sample was `jump_m` from the previous one (> [`JUMP_RESET_M`]): the old track
    /// (`dropped_points` fitted points) was cleared and the sample starts a new one.
    Restarted { jump_m: f64, dropped_points: usize },
    /// Not finite: ignored.
    Rejected,
}

/// A copy of the track for one fit.
#[derive(Debug, Clone, PartialEq)]
pub struct Track {
    /// [m] Fitted points, `odom` XY, trajectory order.
    pub points_xy_m: Vec<Vector2<f64>>,
    /// [m] Mean height (odom z) of the samples.
    pub mean_z_m: f64,
    /// [m] The first sample of the track, in `odom`.
    pub first_m: Option<Vector3<f64>>,
    /// [m] Largest distance of a sample from the first one (3-D).
    pub travel_m: f64,
    /// Stamp [ns, node clock] of the newest sample.
    pub newest_stamp_ns: Option<i64>,
    /// Samples accepted since the last reset.
    pub samples: u64,
}

/// The hook-tip track of the current goal.
#[derive(Debug, Clone)]
pub struct Tracker {
    estimator: Estimator,
    first_m: Option<Vector3<f64>>,
    last_m: Option<Vector3<f64>>,
    travel_m: f64,
    newest_stamp_ns: Option<i64>,
    samples: u64,
}

impl Tracker {
    /// An empty track; fails if `cfg` is invalid.
    pub fn new(cfg: EstimatorConfig) -> Result<Self, EstimatorError> {
        Ok(Self {
            estimator: Estimator::new(cfg)?,
            first_m: None,
            last_m: None,
            travel_m: 0.0,
            newest_stamp_ns: None,
            samples: 0,
        })
    }

    /// Forgets every sample; the accumulation settings (`min_spacing_m`, `max_points`) of `cfg`
    /// apply from now on (an invalid `cfg` keeps the previous ones). Returns the number of
    /// fitted points dropped.
    pub fn reset(&mut self, cfg: &EstimatorConfig) -> usize {
        let dropped = self.estimator.points().len();
        match Estimator::new(cfg.clone()) {
            Ok(e) => self.estimator = e,
            Err(_) => self.estimator.reset(),
        }
        self.first_m = None;
        self.last_m = None;
        self.travel_m = 0.0;
        self.newest_stamp_ns = None;
        self.samples = 0;
        dropped
    }

    /// Adds the tracked hook point of one joint sample: `robot`'s forward kinematics of the arm
    /// angles `q_arm` (rad) and torso lift `torso_m` (m) moved by the base pose `odom_from_base`
    /// gives the hook pose ([`Tracker::push_hook_pose`]), stamped `stamp_ns`. A sample the
    /// kinematics cannot evaluate (wrong length, non-finite) is [`Pushed::Rejected`].
    pub fn push_joints(
        &mut self,
        robot: &RobotKinematics,
        odom_from_base: &Isometry3<f64>,
        torso_m: f64,
        q_arm: &[f64],
        stamp_ns: i64,
    ) -> Pushed {
        let pose = robot.odom_from_torso(odom_from_base, torso_m).and_then(|t| Ok(t * robot.arm().fk(q_arm)?));
        match pose {
            Ok(odom_from_hook_tip) => self.push_hook_pose(&odom_from_hook_tip, stamp_ns),
            Err(_) => Pushed::Rejected,
        }
    }

    /// Adds the tracked point ([`EstimatorConfig::tracked_point_in_hook_tip_m`]) of the hook at
    /// `odom_from_hook_tip`, stamped `stamp_ns`.
    pub fn push_hook_pose(&mut self, odom_from_hook_tip: &Isometry3<f64>, stamp_ns: i64) -> Pushed {
        let point = Point3::from(self.estimator.config().tracked_point_in_hook_tip_m);
        self.push((odom_from_hook_tip * point).coords, stamp_ns)
    }

    /// Adds the tracked sample `p_m` [m, odom] stamped `stamp_ns` (node clock).
    pub fn push(&mut self, p_m: Vector3<f64>, stamp_ns: i64) -> Pushed {
        if !p_m.iter().all(|v| v.is_finite()) {
            return Pushed::Rejected;
        }
        let mut outcome = Pushed::Added;
        if let Some(last) = self.last_m {
            let jump_m = (p_m - last).norm();
            if jump_m > JUMP_RESET_M {
                let cfg = self.estimator.config().clone();
                let dropped_points = self.reset(&cfg);
                outcome = Pushed::Restarted { jump_m, dropped_points };
            }
        }
        if !self.estimator.push_world(&p_m) {
            return Pushed::Rejected;
        }
        let first = *self.first_m.get_or_insert(p_m);
        self.travel_m = self.travel_m.max((p_m - first).norm());
        self.last_m = Some(p_m);
        self.newest_stamp_ns = Some(stamp_ns);
        self.samples += 1;
        outcome
    }

    /// A copy of the track for a fit.
    pub fn snapshot(&self) -> Track {
        Track {
            points_xy_m: self.estimator.points(),
            mean_z_m: self.estimator.mean_z_m(),
            first_m: self.first_m,
            travel_m: self.travel_m,
            newest_stamp_ns: self.newest_stamp_ns,
            samples: self.samples,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tracker() -> Tracker {
        Tracker::new(EstimatorConfig::default()).unwrap()
    }

    #[test]
    fn samples_accumulate_with_first_point_travel_and_newest_stamp() {
        let mut t = tracker();
        for i in 0..100 {
            assert_eq!(t.push(Vector3::new(-0.003 * i as f64, 0.0, 0.9), 1000 + i), Pushed::Added);
        }
        let s = t.snapshot();
        assert_eq!(s.first_m, Some(Vector3::new(0.0, 0.0, 0.9)));
        assert!((s.travel_m - 0.297).abs() < 1e-12);
        assert_eq!(s.newest_stamp_ns, Some(1099));
        assert_eq!(s.samples, 100);
        assert_eq!(s.points_xy_m.len(), 100);
        assert!((s.mean_z_m - 0.9).abs() < 1e-12);
    }

    #[test]
    fn a_jump_of_more_than_half_a_metre_restarts_the_track_at_the_new_sample() {
        let mut t = tracker();
        for i in 0..50 {
            t.push(Vector3::new(0.004 * i as f64, 0.0, 1.0), i);
        }
        // Just under the threshold: still the same track.
        let before = t.snapshot().points_xy_m.len();
        assert_eq!(t.push(Vector3::new(0.196 + 0.499, 0.0, 1.0), 50), Pushed::Added);
        assert_eq!(t.snapshot().points_xy_m.len(), before + 1);
        let far = Vector3::new(3.0, 2.0, 1.1);
        match t.push(far, 51) {
            Pushed::Restarted { jump_m, dropped_points } => {
                assert!(jump_m > JUMP_RESET_M);
                assert_eq!(dropped_points, before + 1);
            }
            other => panic!("{other:?}"),
        }
        let s = t.snapshot();
        assert_eq!(s.points_xy_m, vec![far.xy()]);
        assert_eq!((s.first_m, s.travel_m, s.samples, s.newest_stamp_ns), (Some(far), 0.0, 1, Some(51)));
        assert!((s.mean_z_m - 1.1).abs() < 1e-12);
    }

    /// A door of radius `r_bar` about the origin, its bar's centre starting at (0, -r_bar)
    /// (the hinge on the handle's +y side: the door swings clockwise seen from above), opened by
    /// 30 deg; the hook (Left: finger along +y_w, approach +x_w) holds the bar at
    /// [`crate::BAR_IN_CROOK_M`] and turns with the door only up to 20 deg and back to 10 deg
    /// (as the CEP controller's capped hook yaw did in the fixed-base trials). Returns the hook
    /// poses.
    fn rotating_hook_poses(r_bar: f64) -> Vec<Isometry3<f64>> {
        use nalgebra::{Translation3, UnitQuaternion};
        let bar_in_hook = Vector3::from(crate::BAR_IN_CROOK_M);
        let finger_left = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), -std::f64::consts::FRAC_PI_2);
        let n = 300;
        (0..n)
            .map(|i| {
                let door = -30f64.to_radians() * i as f64 / (n - 1) as f64;
                let hook_yaw =
                    if door > -20f64.to_radians() { door } else { -30f64.to_radians() - door - 10f64.to_radians() };
                let bar = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), door) * Vector3::new(0.0, -r_bar, 0.0);
                let rot = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), hook_yaw) * finger_left;
                Isometry3::from_parts(Translation3::from(bar - rot * bar_in_hook + Vector3::new(0.0, 0.0, 0.9)), rot)
            })
            .collect()
    }

    #[test]
    fn tracking_the_bar_in_the_crook_gives_the_true_radius_while_the_hook_tip_is_biased() {
        let r_bar = 0.40;
        let fitted = |point: [f64; 3]| {
            let cfg = EstimatorConfig { tracked_point_in_hook_tip_m: point, ..EstimatorConfig::default() };
            let mut t = Tracker::new(cfg.clone()).unwrap();
            for (i, pose) in rotating_hook_poses(r_bar).iter().enumerate() {
                assert_eq!(t.push_hook_pose(pose, i as i64), Pushed::Added);
            }
            let e = crate::estimate(&t.snapshot().points_xy_m, &cfg);
            assert_eq!(e.kind, Some(crate::MechanismKind::Rotary), "{e:?}");
            e
        };
        let bar = fitted(crate::BAR_IN_CROOK_M);
        assert!((bar.radius_m - r_bar).abs() < 0.005, "bar point: radius {}", bar.radius_m);
        assert!(bar.center_m.norm() < 0.005, "bar point: centre {:?}", bar.center_m);
        // The hook tip itself, 18 mm from the bar, does not move on a circle: the fixed-base bias.
        let tip = fitted([0.0; 3]);
        let r_tip0 = (rotating_hook_poses(r_bar)[0].translation.vector.xy()).norm();
        assert!((tip.radius_m - r_tip0).abs() > 0.02, "hook tip: radius {} vs {r_tip0}", tip.radius_m);
    }

    #[test]
    fn an_invalid_tracked_point_is_refused() {
        for bad in [[0.2, 0.0, 0.0], [0.0, f64::NAN, 0.0]] {
            let cfg = EstimatorConfig { tracked_point_in_hook_tip_m: bad, ..EstimatorConfig::default() };
            assert!(Tracker::new(cfg).is_err(), "{bad:?}");
        }
    }

    #[test]
    fn non_finite_samples_are_rejected_and_change_nothing() {
        let mut t = tracker();
        t.push(Vector3::new(0.1, 0.2, 0.9), 1);
        let before = t.snapshot();
        assert_eq!(t.push(Vector3::new(f64::NAN, 0.2, 0.9), 2), Pushed::Rejected);
        assert_eq!(t.push(Vector3::new(0.1, 0.2, f64::INFINITY), 3), Pushed::Rejected);
        assert_eq!(t.snapshot(), before);
    }

    #[test]
    fn reset_clears_everything_and_applies_new_accumulation_settings() {
        let mut t = tracker();
        for i in 0..20 {
            t.push(Vector3::new(0.01 * i as f64, 0.0, 0.9), i);
        }
        let cfg = EstimatorConfig { min_spacing_m: 0.05, ..EstimatorConfig::default() };
        assert_eq!(t.reset(&cfg), 20);
        let s = t.snapshot();
        assert!(
            s.points_xy_m.is_empty()
                && s.first_m.is_none()
                && s.newest_stamp_ns.is_none()
                && s.samples == 0
                && s.travel_m == 0.0
        );
        for i in 0..20 {
            t.push(Vector3::new(0.01 * i as f64, 0.0, 0.9), i);
        }
        assert_eq!(t.snapshot().points_xy_m.len(), 4, "bins of 5 cm");
    }
}
