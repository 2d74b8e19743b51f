//! The multi-process pipeline: every role of the loop in its own OS process, exchanging
//! fixed-size samples through iceoryx2 shared memory ([`ipc`]), started and watched by the
//! supervisor (`acrl run`, [`supervisor`]).

pub mod control;
pub mod live;
pub use acrl_node::logtail;
pub mod ops;
pub mod roles;
pub mod summary;
pub mod supervisor;
pub mod watch;
pub mod watch_remote;

// The role runtime and what it stands on are the node crate, which a user's node links too.
pub use acrl_node::{ipc, orphan, pace, results, rt, runtime};
