//! `acrl`: continuous actor-critic learning from myoelectric control and human feedback
//! (Mathewson & Pilarski), as an in-process experiment runner and a multi-process pipeline.
//!
//! The learning and the world live in the pure cores under `processes/`; this crate holds the
//! command line, the experiment runner, the figures, the benchmarks and the pipeline's process
//! shells and supervisor.

pub mod bench;
pub mod cli;
pub mod dashboard;
pub use acrl_devices as devices;
pub mod experiment;
pub mod logging;
pub mod pipeline;
pub mod plots;
pub use acrl_record as record;
pub mod reference;
pub mod report;
pub mod study;
