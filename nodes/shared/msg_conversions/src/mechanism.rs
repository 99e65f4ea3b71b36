//! epc_msgs/MechanismKinematics <-> [`MechanismEstimate`], the estimate of paper sec. V-B: the
//! `kinematics_estimator` publishes it, the `cep_controller` reads it (and reports it in its
//! action's feedback and result). The rule: `header.frame_id` is the expected frame (`odom`);
//! `kind` one of KIND_UNKNOWN, KIND_ROTARY, KIND_PRISMATIC; every number finite.

use epc_msgs::epc_msgs::msg::MechanismKinematics;
use nalgebra::{Point3, Vector3};
use robot_model::{MechanismEstimate, MechanismKind};

use crate::error::expect_frame;
use crate::finite::all_finite;
use crate::geometry::{point_msg, vector_msg};
use crate::time::{header, time_to_ns};
use crate::InputError;

/// The estimate of a MechanismKinematics in `frame`.
pub fn mechanism_estimate(msg: &MechanismKinematics, frame: &str) -> Result<MechanismEstimate, InputError> {
    all_finite(msg)?;
    expect_frame("header.frame_id", &msg.header.frame_id, frame)?;
    let kind = match msg.kind {
        MechanismKinematics::KIND_UNKNOWN => None,
        MechanismKinematics::KIND_ROTARY => Some(MechanismKind::Rotary),
        MechanismKinematics::KIND_PRISMATIC => Some(MechanismKind::Prismatic),
        other => {
            return Err(InputError::UnknownValue {
                field: "kind".into(),
                value: other.into(),
                expected: "KIND_UNKNOWN (0), KIND_ROTARY (1), KIND_PRISMATIC (2)".into(),
            })
        }
    };
    let (c, a) = (&msg.rotation_center, &msg.axis);
    Ok(MechanismEstimate {
        stamp_ns: time_to_ns(&msg.header.stamp),
        kind,
        center_odom_m: Point3::new(c.x, c.y, c.z),
        axis_odom: Vector3::new(a.x, a.y, a.z),
        radius_m: msg.radius,
        fit_residual_m: msg.fit_residual,
        num_points: msg.num_points,
        opening: msg.opening,
    })
}

/// The MechanismKinematics of `e` in `frame`.
pub fn mechanism_kinematics_msg(e: &MechanismEstimate, frame: &str) -> MechanismKinematics {
    MechanismKinematics {
        header: header(e.stamp_ns, frame),
        kind: match e.kind {
            None => MechanismKinematics::KIND_UNKNOWN,
            Some(MechanismKind::Rotary) => MechanismKinematics::KIND_ROTARY,
            Some(MechanismKind::Prismatic) => MechanismKinematics::KIND_PRISMATIC,
        },
        rotation_center: point_msg(&e.center_odom_m),
        axis: vector_msg(&e.axis_odom),
        radius: e.radius_m,
        fit_residual: e.fit_residual_m,
        num_points: e.num_points,
        opening: e.opening,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_estimate_round_trips_and_unknown_kinds_frames_and_nans_are_refused() {
        let e = MechanismEstimate {
            stamp_ns: 12_500_000_000,
            kind: Some(MechanismKind::Rotary),
            center_odom_m: Point3::new(0.6, 0.5, 0.95),
            axis_odom: -Vector3::z(),
            radius_m: 0.5,
            fit_residual_m: 0.001,
            num_points: 300,
            opening: 1.0,
        };
        let m = mechanism_kinematics_msg(&e, "odom");
        assert_eq!((m.header.stamp.sec, m.header.stamp.nanosec, m.kind), (12, 500_000_000, 1));
        assert_eq!(mechanism_estimate(&m, "odom").unwrap(), e);
        let reason = |m: &MechanismKinematics| mechanism_estimate(m, "odom").unwrap_err().to_string();
        let mut bad = m.clone();
        bad.kind = 7;
        assert!(reason(&bad).contains("field `kind` = 7 is not one of"), "{}", reason(&bad));
        let mut bad = m.clone();
        bad.header.frame_id = String::new();
        assert!(reason(&bad).contains("expected `odom`"));
        let mut bad = m;
        bad.radius = f64::NAN;
        assert!(reason(&bad).contains("radius"));
        let unknown = MechanismEstimate::unknown(3);
        assert_eq!(mechanism_estimate(&mechanism_kinematics_msg(&unknown, "odom"), "odom").unwrap(), unknown);
    }
}
