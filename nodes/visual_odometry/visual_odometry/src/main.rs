//! The `visual_odometry` executable (see the crate docs).

// Product code: no bare unwrap() (an error carries its context); tests may unwrap.
#![cfg_attr(not(test), warn(clippy::unwrap_used))]

fn main() -> std::process::ExitCode {
    epc_ros::node::run(visual_odometry::run)
}
