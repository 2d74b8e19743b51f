//! `acrl-node`: what a node of an acrl run links, the built-in roles and a user's alike.
//!
//! The [`runtime`] runs a role's lifecycle around its step (the tick protocol, the warm-up
//! round, end marks, state saved after every tick, restarts, hop latencies and results), on
//! the run's iceoryx2 services ([`ipc`]), with the real-time setup of [`rt`]. The message
//! layouts and service names are `acrl-shared`'s. Nothing here runs an async runtime, a web
//! server or a plot: `node/examples/reward_node.rs` is a whole node on this crate alone.

pub mod device_report;
pub mod ipc;
pub mod log_line;
pub mod logtail;
pub mod orphan;
pub mod pace;
pub mod results;
pub mod rt;
pub mod runtime;
