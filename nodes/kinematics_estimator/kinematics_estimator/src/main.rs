//! The `kinematics_estimator` executable (see the crate docs).

fn main() -> std::process::ExitCode {
    epc_ros::node::run(kinematics_estimator::run)
}
