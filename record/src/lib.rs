//! The MCAP recording of a run: the pure half (no IPC) of the recorder process, which writes
//! every sample it receives into one MCAP file that Foxglove or Lichtblick open directly, and
//! reads such files back for the tests and for `acrl report`.
//!
//! - [`schema`]: the [`Recordable`] payloads (each a ROS 2 message of `acrl_msgs`, from
//!   [`acrl_shared::ros2::acrl_msgs`], which the bridge shares) and the recording's gap message;
//! - [`writer`]: [`Recording`], the file being written, with the run's configuration as
//!   metadata, per-topic sequence-gap counting, and a summary section on finish;
//! - [`standard`]: the standard ROS 2 messages beside them (`/joint_states`, `/diagnostics`,
//!   `/rosout`), and [`health`], which makes the roles' status into diagnostics;
//! - [`read`]: [`read_summary`] and [`read_topic`], which decode messages into named values
//!   by the definitions stored in the file ([`decode`]);
//! - [`segment`]: a run's recording as the segments its recorder processes wrote: listed,
//!   finished when their writer died ([`segment::recover`]), read as one;
//! - [`size`]: how large a run's recording grows, for the check of free space before it starts.

pub mod decode;
pub mod error;
pub mod interfaces;
pub mod read;
pub mod schema;
pub mod segment;
pub mod size;
pub use acrl_shared::ros2::{health, standard};
pub mod writer;

#[cfg(test)]
mod tests;

pub use decode::{MessageDefinition, Value};
pub use error::{DecodeError, DefinitionError, RecordError};
pub use read::{ReadBack, RecordedMessage, TopicData, read_summary, read_topic, read_topics};
pub use schema::Recordable;
pub use segment::{
    FIRST_SEGMENT, Recovery, Segment, read_segment, read_segments, recover, run_segments, segments,
};
pub use writer::{
    CONFIG_METADATA, GAPS_TOPIC, Mirror, MirrorError, PROFILE, RECORDING_METADATA, RUN_METADATA, Recording,
    RecordingSummary, SegmentFacts, TopicFacts, TopicId,
};
