//! The robot side of the task (Section 4): the joints the learner drives by angular increments
//! (the paper's elbow roll, several of them side by side, or a three-link arm with dynamics),
//! the two-phase target trajectory each follows, demonstrated with the other arm, and the mean
//! absolute angle error (MAE) by which the paper measures performance.
//!
//! Pure: no IPC, no clock, no I/O. Time is the control tick.

mod joint;
mod model;
mod params;
mod physical;
mod sim_arm;
mod three_link;
mod tracking;
mod trajectory;

pub use joint::Joint;
pub use model::ArmModel;
pub use params::{ArmParams, ArmParamsError, PhysicalParams, ThreeLinkParams, TrajectoryParams};
pub use physical::PhysicalJoint;
pub use sim_arm::{SimArm, SimKind};
pub use three_link::ThreeLinkArm;
pub use tracking::{ArmTracking, Mae, TrackingError};
pub use trajectory::{Targets, Trajectory};

/// The most joints a run may have: room for the Nao's six-joint arm and a seven-joint chain.
pub const MAX_JOINTS: usize = 8;

/// One value per joint (angles, increments, errors); the lanes past a run's joint count are 0.
pub type JointVec = nalgebra::SVector<f64, MAX_JOINTS>;
