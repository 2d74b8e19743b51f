//! The bridge between a run and Zenoh: what a run's `bridge` role publishes for other hosts,
//! in rmw_zenoh's conventions so that ROS 2 (Jazzy and later, `rmw_zenoh_cpp`) sees it. It
//! links the node crate and Zenoh, nothing of the supervisor or the analysis.

pub mod role;
pub mod ros2;

pub use role::Bridge;
