//! The multi-process pipeline: every role of the loop in its own OS process, exchanging
//! fixed-size samples through iceoryx2 shared memory ([`ipc`]), started and watched by the
//! supervisor (`acrl run`, [`supervisor`]).

pub mod control;
pub mod ipc;
pub mod live;
pub mod logtail;
pub mod ops;
pub mod orphan;
pub mod pace;
pub mod results;
pub mod roles;
pub mod rt;
pub mod runtime;
pub mod summary;
pub mod supervisor;
pub mod watch;
