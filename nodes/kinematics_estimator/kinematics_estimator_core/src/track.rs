//! The hook-tip track of one pull (paper sec. V-B: the estimator "tracks the hook tip in the
//! world frame"): every hook-tip sample in `odom` goes into an [`Estimator`] (which bins samples
//! closer than `min_spacing_m` into one fitted point and keeps the mean height); around it the
//! track keeps the first sample, the travel (largest distance of a sample from the first), the
//! stamp of the newest sample, and the jump reset (a sample more than [`JUMP_RESET_M`] from the
//! previous one is a teleport or a simulator reset, not a mechanism: the track restarts there).
//! The `kinematics_estimator` node and the in-process composition feed the same [`Tracker`].

use nalgebra::{Vector2, Vector3};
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

    /// Adds the hook tip of one joint sample: `robot`'s forward kinematics of the arm angles
    /// `q_arm` (rad) and torso lift `torso_m` (m) moved by the base pose `odom_from_base`
    /// ([`RobotKinematics::hook_tip_in_odom`]), stamped `stamp_ns`. A sample the kinematics cannot
    /// evaluate (wrong length, non-finite) is [`Pushed::Rejected`].
    pub fn push_joints(
        &mut self,
        robot: &RobotKinematics,
        odom_from_base: &nalgebra::Isometry3<f64>,
        torso_m: f64,
        q_arm: &[f64],
        stamp_ns: i64,
    ) -> Pushed {
        match robot.hook_tip_in_odom(odom_from_base, torso_m, q_arm) {
            Ok(p) => self.push(p.coords, stamp_ns),
            Err(_) => Pushed::Rejected,
        }
    }

    /// Adds the hook-tip sample `p_m` [m, odom] stamped `stamp_ns` (node clock).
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
