//! The `cep_controller` executable (see the crate docs).

fn main() -> std::process::ExitCode {
    epc_ros::node::run(cep_controller::run)
}
