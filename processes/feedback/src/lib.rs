//! Human feedback (Section 4): the person rewards the agent by pressing a positive key
//! (`r_h = 1`) or a negative key (`r_h = -0.5`) while controlling it through EMG. A live person
//! presses on a keyboard; for batch experiments the [`Teacher`] plays that person.
//!
//! Pure: no IPC, no clock, no I/O. Time is the control tick.

mod arm;
mod params;
mod teacher;

pub use arm::{ArmTeacher, JointPress};
pub use params::{
    Ask, FeedbackParams, FeedbackParamsError, Judge, KeyName, KeyNameError, KeyParams, Scope, TeacherParams,
};
pub use teacher::{Press, SeenAction, Sight, Teacher};
