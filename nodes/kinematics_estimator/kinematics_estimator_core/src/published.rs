//! What the estimator publishes and the CEP controller uses: the estimate of paper sec. V-B in
//! `odom` ([`MechanismEstimate`], shared by every block in `robot_model`). The one mapping from a
//! fitted track to it is [`track_estimate`]: the `kinematics_estimator` node publishes it, the
//! in-process composition hands it to the controller directly.

use nalgebra::Point3;
use robot_model::{MechanismEstimate, MechanismKind};

use crate::{Estimate, Track};

/// The estimate for `track` fitted as `estimate`, in `odom`; `None` gives UNKNOWN whatever the
/// fit (an input is missing or stale, or the hook has not travelled far enough to publish).
/// Stamped with the newest sample's stamp, or `now_ns` for a track without samples.
pub fn track_estimate(track: &Track, estimate: Option<&Estimate>, now_ns: i64) -> MechanismEstimate {
    let mut out = MechanismEstimate::unknown(track.newest_stamp_ns.unwrap_or(now_ns));
    out.num_points = track.points_xy_m.len().min(u32::MAX as usize) as u32;
    if let (Some(xy), Some(p)) = (track.points_xy_m.first(), track.first_m) {
        out.center_odom_m = Point3::new(xy.x, xy.y, p.z);
    }
    let Some(e) = estimate else {
        return out;
    };
    out.fit_residual_m = if e.rms_residual_m.is_finite() { e.rms_residual_m } else { 0.0 };
    match e.kind {
        None => {}
        Some(MechanismKind::Rotary) => {
            out.kind = e.kind;
            out.center_odom_m = Point3::new(e.center_m.x, e.center_m.y, track.mean_z_m);
            out.axis_odom = e.axis;
            out.radius_m = e.radius_m;
            out.opening = e.opening;
        }
        Some(MechanismKind::Prismatic) => {
            out.kind = e.kind;
            out.axis_odom = e.axis;
            out.opening = e.opening;
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{estimate, EstimatorConfig};
    use nalgebra::{Vector2, Vector3};

    fn track(points: Vec<Vector2<f64>>, z: f64) -> Track {
        Track {
            first_m: points.first().map(|p| Vector3::new(p.x, p.y, z)),
            travel_m: points.iter().map(|p| (p - points[0]).norm()).fold(0.0, f64::max),
            points_xy_m: points,
            mean_z_m: z,
            newest_stamp_ns: Some(12_500_000_000),
            samples: 0,
        }
    }

    fn arc(center: Vector2<f64>, r: f64, a0: f64, a1: f64, n: usize) -> Vec<Vector2<f64>> {
        (0..n)
            .map(|i| {
                let a = a0 + (a1 - a0) * i as f64 / (n - 1) as f64;
                center + r * Vector2::new(a.cos(), a.sin())
            })
            .collect()
    }

    #[test]
    fn a_rotary_estimate_has_the_centre_at_mean_height_and_the_axis_with_the_opening() {
        let c = Vector2::new(0.6, 0.5);
        for (a1, axis_z) in [(-1.0, -1.0), (1.0, 1.0)] {
            let t = track(arc(c, 0.5, 0.0, a1, 300), 0.95);
            let e = estimate(&t.points_xy_m, &EstimatorConfig::default());
            let m = track_estimate(&t, Some(&e), 1);
            assert_eq!((m.kind, m.stamp_ns), (Some(MechanismKind::Rotary), 12_500_000_000));
            let centre = m.center_odom_m;
            assert!((centre.x - c.x).abs() < 1e-6 && (centre.y - c.y).abs() < 1e-6 && centre.z == 0.95);
            assert_eq!(m.axis_odom, Vector3::new(0.0, 0.0, axis_z));
            assert!((m.radius_m - 0.5).abs() < 1e-6 && (m.opening - 1.0).abs() < 1e-6 && m.fit_residual_m < 1e-6);
            assert_eq!(m.num_points, 300);
        }
    }

    #[test]
    fn a_prismatic_estimate_has_the_first_point_and_the_direction_of_motion() {
        let d = Vector2::new(-0.8, 0.6);
        let pts: Vec<_> = (0..150).map(|i| Vector2::new(0.7, -0.2) + d * (0.3 * i as f64 / 149.0)).collect();
        let t = track(pts, 0.9);
        let e = estimate(&t.points_xy_m, &EstimatorConfig::default());
        let m = track_estimate(&t, Some(&e), 1);
        assert_eq!(m.kind, Some(MechanismKind::Prismatic));
        assert_eq!(m.center_odom_m, Point3::new(0.7, -0.2, 0.9));
        assert!((m.axis_odom - Vector3::new(d.x, d.y, 0.0)).norm() < 1e-9);
        assert!((m.opening - 0.3).abs() < 1e-9 && m.radius_m == 0.0);
    }

    #[test]
    fn unknown_and_forced_unknown_estimates_carry_only_the_first_point_and_the_count() {
        let t = track(arc(Vector2::new(0.6, 0.5), 0.5, 0.0, 1.0, 300), 0.95);
        let m = track_estimate(&t, None, 7);
        assert_eq!(m.kind, None);
        assert_eq!(m.center_odom_m, Point3::new(t.points_xy_m[0].x, t.points_xy_m[0].y, 0.95));
        assert_eq!((m.axis_odom, m.radius_m, m.opening, m.fit_residual_m), (Vector3::zeros(), 0.0, 0.0, 0.0));
        assert_eq!(m.num_points, 300);
        let empty = Track {
            points_xy_m: vec![],
            mean_z_m: 0.0,
            first_m: None,
            travel_m: 0.0,
            newest_stamp_ns: None,
            samples: 0,
        };
        let e = estimate(&empty.points_xy_m, &EstimatorConfig::default());
        let m = track_estimate(&empty, Some(&e), 3_000_000_001);
        assert_eq!((m.kind, m.num_points, m.stamp_ns), (None, 0, 3_000_000_001));
        assert_eq!(m.center_odom_m, Point3::origin());
    }
}
