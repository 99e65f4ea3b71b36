//! ROS time (`builtin_interfaces/Time`, `sec` + `nanosec`) as nanoseconds, the unit every node
//! keeps time in.

use epc_msgs::builtin_interfaces::msg::{Duration as DurationMsg, Time};
use epc_msgs::std_msgs::msg::Header;

/// Nanoseconds of ROS time.
pub type TimeNs = i64;

/// `t` in nanoseconds.
pub fn time_to_ns(t: &Time) -> TimeNs {
    t.sec as i64 * 1_000_000_000 + t.nanosec as i64
}

/// Nanoseconds as a `Time` (`nanosec` in [0, 1e9), negative times with a negative `sec`).
pub fn ns_to_time(ns: TimeNs) -> Time {
    let sec = ns.div_euclid(1_000_000_000);
    Time { sec: sec as i32, nanosec: ns.rem_euclid(1_000_000_000) as u32 }
}

/// A `std::time::Duration` as `builtin_interfaces/Duration`.
pub fn duration_to_msg(d: std::time::Duration) -> DurationMsg {
    DurationMsg { sec: d.as_secs() as i32, nanosec: d.subsec_nanos() }
}

/// A `builtin_interfaces/Duration` in seconds.
pub fn duration_s(d: &DurationMsg) -> f64 {
    d.sec as f64 + d.nanosec as f64 * 1e-9
}

/// The header's stamp in nanoseconds, or `None` when it is zero (not stamped).
pub fn stamp_ns(header: &Header) -> Option<TimeNs> {
    let ns = time_to_ns(&header.stamp);
    (ns != 0).then_some(ns)
}

/// A header stamped `ns` in `frame_id`.
pub fn header(ns: TimeNs, frame_id: &str) -> Header {
    Header { stamp: ns_to_time(ns), frame_id: frame_id.into() }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nanoseconds_round_trip_through_time_including_negative_times() {
        for ns in [0, 1, 999_999_999, 1_000_000_000, 12_500_000_000, -1, -1_500_000_000] {
            assert_eq!(time_to_ns(&ns_to_time(ns)), ns);
        }
        assert_eq!(ns_to_time(-1), Time { sec: -1, nanosec: 999_999_999 });
        assert_eq!(stamp_ns(&header(0, "odom")), None);
        assert_eq!(stamp_ns(&header(7, "odom")), Some(7));
    }
}
