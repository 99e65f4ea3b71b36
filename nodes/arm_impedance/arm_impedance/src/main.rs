//! The `arm_impedance` executable (see the crate docs).

fn main() -> std::process::ExitCode {
    epc_ros::node::run(arm_impedance::run)
}
