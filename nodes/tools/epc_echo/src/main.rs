//! The `epc_echo` executable (see the crate docs).

fn main() -> std::process::ExitCode {
    epc_ros::node::run(epc_echo::run)
}
