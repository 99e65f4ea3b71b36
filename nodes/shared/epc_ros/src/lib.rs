//! The node layer of epc: what every node of the project shares, tested once.
//!
//! - [`args`]: ROS 2 command-line arguments (`--ros-args -r __ns:=/robot -r __node:=x
//!   -r from:=to -p name:=value --params-file f.yaml --log-level warn`).
//! - [`names`]: name expansion (relative, absolute, `~/private`) and remapping, as rcl does.
//! - [`params`]: parameters declared once (default, unit, description, range), loaded from
//!   params files and `-p`, validated as a whole, read by nodes as immutable snapshots.
//! - [`param_server`]: the six ROS 2 parameter services (list, get, set, set atomically,
//!   describe, get types) and `/parameter_events`, so rclpy and the ros2 CLI work as usual.
//! - [`qos`]: the QoS presets of the project (sensor, reliable, latched, services, actions).
//! - [`reply`]: service and action replies held until the requester's reply reader is known.
//! - [`clock`]: ROS time: wall time, or `/clock` (rosgraph_msgs/Clock) when `use_sim_time`;
//!   rate loops on that clock.
//! - [`estop`]: the e-stop latch of the actuator-commanding nodes (`e_stop`, `e_stop/reset`,
//!   `~/e_stop`).
//! - [`guard`]: input guards (non-finite fields found by walking any message; ranges) and
//!   rate-limited reporting.
//! - [`log`]: logging to stderr and `/rosout`, with rate-limited warnings.
//! - [`node`]: [`node::EpcNode`], which ties these together, and clean shutdown on
//!   SIGINT/SIGTERM.
//!
//! Algorithms never depend on this crate (see `tests/architecture`); nodes convert messages
//! to math types at their edge and call pure libraries.

// Product code: no bare unwrap() (an error carries its context); tests may unwrap.
#![cfg_attr(not(test), warn(clippy::unwrap_used))]

pub mod action;
pub mod args;
pub mod clock;
pub mod estop;
pub mod guard;
pub mod log;
pub mod names;
pub mod node;
pub mod param_server;
pub mod params;
pub mod qos;
pub mod reply;
pub mod service;
pub mod workspace;

pub use clock::{Rate, RosClock};

/// Lock `m`, carrying on with its data if a thread panicked while holding it: a node's shared
/// state is left consistent between statements, and a poisoned lock must not stop the node.
pub fn lock<T>(m: &std::sync::Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|e| e.into_inner())
}
pub use node::{EpcNode, Shutdown};
pub use params::{NodeParams, ParamSpec, ParamValue, ParamValues};
