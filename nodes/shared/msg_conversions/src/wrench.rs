//! geometry_msgs/WrenchStamped on `ft/wrench` <-> [`robot_model::Wrench`]: the force and torque the
//! environment exerts on the hook, in `ft_sensor_link` (the only frame accepted), torque about
//! its origin. Every component must be finite.

use epc_msgs::geometry_msgs::msg::{Wrench as WrenchMsg, WrenchStamped};
use nalgebra::Vector3;
use robot_model::{frames, Wrench};

use crate::error::expect_frame;
use crate::finite::all_finite_at;
use crate::geometry::vector_msg;
use crate::time::{header, TimeNs};
use crate::InputError;

/// The wrench of a `ft/wrench` message.
pub fn wrench_from_msg(msg: &WrenchStamped) -> Result<Wrench, InputError> {
    all_finite_at(&msg.wrench, "wrench")?;
    expect_frame("header.frame_id", &msg.header.frame_id, frames::FT_SENSOR)?;
    let (f, t) = (&msg.wrench.force, &msg.wrench.torque);
    Ok(Wrench { force_n: Vector3::new(f.x, f.y, f.z), torque_nm: Vector3::new(t.x, t.y, t.z) })
}

/// The `ft/wrench` message of `wrench`, stamped `stamp_ns`, in `ft_sensor_link`.
pub fn wrench_msg(stamp_ns: TimeNs, wrench: &Wrench) -> WrenchStamped {
    WrenchStamped {
        header: header(stamp_ns, frames::FT_SENSOR),
        wrench: WrenchMsg { force: vector_msg(&wrench.force_n), torque: vector_msg(&wrench.torque_nm) },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_wrench_round_trips_and_another_frame_or_a_nan_is_refused() {
        let w = Wrench { force_n: Vector3::new(1.0, -2.0, 3.0), torque_nm: Vector3::new(0.1, 0.2, -0.3) };
        assert_eq!(wrench_from_msg(&wrench_msg(3, &w)).unwrap(), w);
        let mut m = wrench_msg(3, &w);
        m.header.frame_id = "hook_link".into();
        assert!(wrench_from_msg(&m).unwrap_err().to_string().contains("expected `ft_sensor_link`"));
        let mut m = wrench_msg(3, &w);
        m.wrench.torque.y = f64::NAN;
        assert_eq!(wrench_from_msg(&m).unwrap_err().to_string(), "field `wrench.torque.y` is NaN (not finite)");
    }
}
