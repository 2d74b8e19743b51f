//! The bridge between a run and Zenoh: what a run's `bridge` role publishes for other hosts,
//! and the teacher's presses it takes from them, in rmw_zenoh's conventions so that ROS 2
//! (Jazzy and later, `rmw_zenoh_cpp`) sees and drives it. It
//! links the node crate and Zenoh, nothing of the supervisor or the analysis.

pub mod arm;
pub mod diagnostics;
pub mod emg;
pub mod inbound;
pub mod mirror;
pub mod remote;
pub mod reward;
pub mod role;
pub mod ros2;
pub mod rosout;
pub mod status;
pub mod teacher;

pub use role::Bridge;
