//! The `click_ui` executable (see the crate docs).

// Product code: no bare unwrap() (an error carries its context); tests may unwrap.
#![cfg_attr(not(test), warn(clippy::unwrap_used))]

fn main() -> std::process::ExitCode {
    epc_ros::node::run(click_ui::run)
}
