//! The `mock_hardware` executable (see the crate docs).

fn main() -> std::process::ExitCode {
    epc_ros::node::run(mock_hardware::run)
}
