//! ROS 2 interface types of the epc project, generated at build time from the interface files
//! (never edited by hand):
//!
//! - [`epc_msgs`] (re-exported as [`msg`], [`srv`], [`action`]): this project's messages,
//!   services and actions, from `msgs/msg`, `msgs/srv`, `msgs/action`. The same files build the
//!   ROS 2 package `epc_msgs` for rclpy/rclcpp with `rosidl_generate_interfaces`.
//! - the standard ROS 2 packages the project uses (`std_msgs`, `geometry_msgs`, `sensor_msgs`,
//!   ...), from field-for-field transcriptions of ROS 2's definitions in `msgs/ros2_std/`.
//!
//! Every struct's fields follow its interface file in order, so the CDR encoding of the serde
//! derive is byte-for-byte rosidl's (checked against rclpy in the golden tests).

include!(concat!(env!("OUT_DIR"), "/generated.rs"));

pub use self::epc_msgs::{action, msg, srv};

/// A generated message type and its ROS 2 name.
pub trait RosMessage:
    ros2_client::Message + Clone + Default + PartialEq + std::fmt::Debug + Send + Sync + 'static
{
    /// Interface package, e.g. `geometry_msgs`.
    const PACKAGE: &'static str;
    /// `msg`, `srv` or `action`.
    const KIND: &'static str;
    /// ROS type name inside the package, e.g. `PoseStamped`, `Trigger_Request`, `OpenMechanism_Goal`.
    const NAME: &'static str;

    /// `package/kind/Name`, as the ros2 CLI writes it.
    fn full_name() -> String {
        format!("{}/{}/{}", Self::PACKAGE, Self::KIND, Self::NAME)
    }

    /// The DDS topic type name, for creating topics.
    fn message_type_name() -> ros2_client::MessageTypeName {
        ros2_client::MessageTypeName::new(Self::PACKAGE, Self::NAME)
    }
}

/// A generated service type.
pub trait RosService {
    type Request: RosMessage;
    type Response: RosMessage;
    const PACKAGE: &'static str;
    const NAME: &'static str;

    fn service_type_name() -> ros2_client::ServiceTypeName {
        ros2_client::ServiceTypeName::new(Self::PACKAGE, Self::NAME)
    }
}

/// A generated action type.
pub trait RosAction {
    type Goal: RosMessage;
    type Result: RosMessage;
    type Feedback: RosMessage;
    const PACKAGE: &'static str;
    const NAME: &'static str;

    fn action_type_name() -> ros2_client::ActionTypeName {
        ros2_client::ActionTypeName::new(Self::PACKAGE, Self::NAME)
    }
}
