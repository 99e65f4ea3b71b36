//! QoS presets, matched to rclpy/rclcpp's defaults so that ROS 2 tools connect without flags.
//!
//! | preset | reliability | durability | history | use |
//! |---|---|---|---|---|
//! | [`sensor`] | best effort | volatile | keep last 5 | camera, laser, F/T, fast joint states (rclpy `qos_profile_sensor_data`) |
//! | [`reliable`] | reliable | volatile | keep last 10 | state, commands, estimates (rclpy default) |
//! | [`latched`] | reliable | transient local | keep last 1 | late-joiner topics: workspace, robot description |
//! | [`services`] | reliable | volatile | keep last 10 | services (`rmw_qos_profile_services_default`) |
//! | [`clock_subscription`] | best effort | volatile | keep last 1 | `/clock` readers: match any publisher (rclcpp `ClockQoS`) |
//!
//! A best-effort publisher does not match a reliable subscriber (rclpy's default), so every
//! topic a ROS user may want to echo with defaults is published reliable.

use std::time::Duration;

use ros2_client::qos::{Durability, History, Reliability, WhenFull};
use ros2_client::QosProfile;

const BLOCK: WhenFull = WhenFull::Wait(Duration::from_millis(100));

pub fn sensor() -> QosProfile {
    QosProfile::subscription_default().reliability(Reliability::BestEffort).history(History::KeepLast { depth: 5 })
}

pub fn reliable() -> QosProfile {
    QosProfile::publisher_default()
        .reliability(Reliability::Reliable { when_full: BLOCK })
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth: 10 })
}

/// Reliable with a deeper history, for lock-step streams where no sample may be dropped.
pub fn reliable_depth(depth: usize) -> QosProfile {
    reliable().history(History::KeepLast { depth })
}

pub fn latched() -> QosProfile {
    reliable().durability(Durability::TransientLocal).history(History::KeepLast { depth: 1 })
}

pub fn services() -> QosProfile {
    reliable()
}

pub fn clock_subscription() -> QosProfile {
    QosProfile::subscription_default().reliability(Reliability::BestEffort).history(History::KeepLast { depth: 1 })
}

/// `/clock` publisher (simulation): reliable, so reliable readers match too.
pub fn clock_publisher() -> QosProfile {
    reliable().history(History::KeepLast { depth: 1 })
}

/// Action server QoS as rclpy's ActionClient expects (status: transient local, depth 1).
pub fn action_server() -> ros2_client::action::ActionServerQosPolicies {
    ros2_client::action::ActionServerQosPolicies {
        goal_service: services(),
        result_service: services(),
        cancel_service: services(),
        feedback_publisher: reliable(),
        status_publisher: latched(),
    }
}

pub fn action_client() -> ros2_client::action::ActionClientQosPolicies {
    ros2_client::action::ActionClientQosPolicies {
        goal_service: services(),
        result_service: services(),
        cancel_service: services(),
        feedback_subscription: reliable(),
        status_subscription: latched(),
    }
}
