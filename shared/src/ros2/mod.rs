//! ROS 2 messages as the run writes them: the CDR encoding and the standard messages
//! (`sensor_msgs/msg/JointState`, `diagnostic_msgs/msg/DiagnosticArray`, `rcl_interfaces/msg/Log`)
//! that the recording holds and the bridge to Zenoh publishes, and the roles' health as
//! diagnostics.

pub mod acrl_msgs;
pub mod cdr;
pub mod health;
pub mod standard;
