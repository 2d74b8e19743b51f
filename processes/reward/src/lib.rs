//! The reward sources of Section 4: fixed goal-based, relative goal-based, strictly human, and
//! fixed + human; and the decayed trace that turns key presses into a per-tick human reward.
//!
//! Pure: no IPC, no clock, no I/O.

mod human;
mod params;
mod source;

pub use human::HumanTrace;
pub use params::{RewardParams, RewardParamsError, RewardScope};
pub use source::{RewardParts, RewardSource, UnknownSource};
